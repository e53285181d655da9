//! Measure the coarsest mesh a sample can run on (the floor behind
//! `experiment::params::min_nodes`): for each mesh kind, stretch model,
//! aspect ratio `L/W` and seed, scan the node count upwards and run what a
//! sample needs first: the triangulation, the calibration (uniaxial
//! stretch, bending hinges) and the first equilibria (`alpha = 0` and one
//! twist step).
//!
//! `cargo run --release --example mesh_floor [-- ASPECT...]` prints, per
//! case, the largest node count that failed (and why) and the smallest one
//! above which every count worked, as target nodes and as nodes across the
//! width `sqrt(sqrt(3) N W / (2 L))`. With `--check` it runs the floor that
//! `params::min_nodes` derives from these, and the five counts above it, on
//! a finer set of aspects, and prints any that fail.

use ribbon::experiment::params::min_nodes;
use ribbon::experiment::run_sample;
use ribbon::experiment::setup::{calibrated_ribbon, sample_mesh};
use ribbon::experiment::{Observe, SampleParams};
use ribbon::mechanics::StretchModel;
use ribbon::mesh::MeshKind;

/// Where a sample on this mesh stops, or `None` when it runs.
fn failure(p: &SampleParams) -> Option<String> {
    let mesh = match sample_mesh(p) {
        Ok(m) => m,
        Err(e) => return Some(format!("mesh: {e}")),
    };
    match calibrated_ribbon(p, mesh) {
        Ok((_, cal)) if cal.bend.hinges == 0 || !cal.bend.c.is_finite() => {
            return Some(format!(
                "calibration: {} interior hinges, c = {}",
                cal.bend.hinges, cal.bend.c
            ))
        }
        Ok(_) => {}
        Err(e) => return Some(format!("calibration: {e}")),
    }
    run_sample(p, |_| {})
        .err()
        .map(|e| format!("equilibrium: {e}"))
}

/// Nodes across the width of an `N`-node mesh of aspect `L/W`: the
/// equilateral-lattice spacing `sqrt(2 W L / (sqrt(3) N))` into `W`.
fn across(n: usize, aspect: f64) -> f64 {
    (3f64.sqrt() * n as f64 / (2.0 * aspect)).sqrt()
}

/// The node count with `k` nodes across the width.
fn count(k: f64, aspect: f64) -> usize {
    (2.0 * aspect * k * k / 3f64.sqrt()).round() as usize
}

/// The sample at `min_nodes` and the next five counts, on many aspects.
fn check() {
    let mut failed = 0;
    let mut runs = 0;
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for tenths in (11..=30)
            .chain((32..=100).step_by(4))
            .chain([150, 250, 400, 600])
        {
            let aspect = f64::from(tenths) / 10.0;
            let floor = min_nodes(kind, aspect);
            for n in floor..floor + 6 {
                for seed in [1, 2] {
                    let p = SampleParams {
                        length: aspect * 0.0254,
                        mesh: kind,
                        seed,
                        nodes: n,
                        alpha_max: 2.0,
                        alpha_step: 2.0,
                        stress_alphas: vec![],
                        observe: Observe::Onset,
                        ..SampleParams::default()
                    };
                    runs += 1;
                    if let Some(why) = failure(&p) {
                        failed += 1;
                        println!("{kind} L/W {aspect} N {n} (floor {floor}) seed {seed}: {why}");
                    }
                }
            }
        }
    }
    println!("{runs} runs at and above the floor, {failed} failed");
}

fn main() {
    if std::env::args().any(|a| a == "--check") {
        return check();
    }
    let aspects: Vec<f64> = {
        let a: Vec<f64> = std::env::args()
            .skip(1)
            .filter_map(|s| s.parse().ok())
            .collect();
        if a.is_empty() {
            vec![2.0, 6.0, 18.0, 36.0]
        } else {
            a
        }
    };
    println!("kind       stretch L/W  seed  last failure (N, across, why)                                     runs from N (across)");
    for kind in [MeshKind::Random, MeshKind::Structured] {
        for stretch in [StretchModel::Springs, StretchModel::Cst] {
            for &aspect in &aspects {
                let seeds: &[u64] = if kind == MeshKind::Random {
                    &[1, 2, 3]
                } else {
                    &[1]
                };
                for &seed in seeds {
                    let base = SampleParams {
                        length: aspect * 0.0254,
                        mesh: kind,
                        stretch,
                        seed,
                        alpha_max: 2.0,
                        alpha_step: 2.0,
                        stress_alphas: vec![],
                        observe: Observe::Onset,
                        ..SampleParams::default()
                    };
                    // From 2 to 9 nodes across the width, a tenth at a time.
                    let mut last_fail: Option<(usize, String)> = None;
                    let mut ok_from = None;
                    let mut prev = 0;
                    for tenth in 20..=90 {
                        let n = count(f64::from(tenth) / 10.0, aspect).max(50);
                        if n == prev {
                            continue;
                        }
                        prev = n;
                        let p = SampleParams {
                            nodes: n,
                            ..base.clone()
                        };
                        match failure(&p) {
                            Some(why) => {
                                last_fail = Some((n, why));
                                ok_from = None;
                            }
                            None => {
                                ok_from.get_or_insert(n);
                            }
                        }
                    }
                    let fail = match &last_fail {
                        Some((f, why)) => {
                            let short: String = why.chars().take(60).collect();
                            format!("{f} ({:.2}, {short})", across(*f, aspect))
                        }
                        None => "none".to_string(),
                    };
                    let ok = ok_from.map_or("never".to_string(), |n| {
                        format!("{n} ({:.2})", across(n, aspect))
                    });
                    println!(
                        "{:<10} {:<7} {:<4} {:<5} {:<78} {ok}",
                        kind.to_string(),
                        stretch.to_string(),
                        aspect,
                        seed,
                        fail,
                    );
                }
            }
        }
    }
}
