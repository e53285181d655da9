//! Check 1: every element's gradient and Hessian against central finite
//! differences on random non-degenerate configurations, and the assembled
//! gradient and Hessian (with clamps and the rod unknown) against finite
//! differences of the assembled energy and gradient.

use nalgebra::{SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use super::CheckReport;
use crate::experiment::SampleParams;
use crate::mechanics::cst::{self, PlaneStress, TriangleRest};
use crate::mechanics::kernel::fd;
use crate::mechanics::ribbon::{Elasticity, Ribbon};
use crate::mechanics::{hinge, spring, BendModel, StretchModel};
use crate::mesh::MeshKind;

const TOL: f64 = 1e-5;

fn kernels(rng: &mut ChaCha8Rng) -> (f64, f64, f64) {
    let (mut es, mut ec, mut eh) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..50 {
        let x = SVector::<f64, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let (rest, k) = (rng.random_range(0.2..1.5), rng.random_range(0.5..2.0));
        let v = |x: &SVector<f64, 6>| {
            (
                Vector3::new(x[0], x[1], x[2]),
                Vector3::new(x[3], x[4], x[5]),
            )
        };
        let (a, b) = fd::check(
            &x,
            |x| {
                let (p, q) = v(x);
                spring::energy(&p, &q, rest, k)
            },
            |x| {
                let (p, q) = v(x);
                let d = spring::derivatives(&p, &q, rest, k, false);
                (d.gradient, d.hessian)
            },
            1e-6,
        );
        es = es.max(a).max(b);

        let mat = PlaneStress::new(1.0, rng.random_range(0.0..0.49));
        let tri = TriangleRest::new([
            [0.0, 0.0],
            [rng.random_range(0.5..1.5), rng.random_range(-0.2..0.2)],
            [rng.random_range(-0.3..0.6), rng.random_range(0.5..1.5)],
        ]);
        let x = SVector::<f64, 9>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let n3 = |x: &SVector<f64, 9>| -> [Vector3<f64>; 3] {
            std::array::from_fn(|n| Vector3::new(x[3 * n], x[3 * n + 1], x[3 * n + 2]))
        };
        let (a, b) = fd::check(
            &x,
            |x| {
                let n = n3(x);
                cst::energy([&n[0], &n[1], &n[2]], &tri, &mat)
            },
            |x| {
                let n = n3(x);
                let d = cst::derivatives([&n[0], &n[1], &n[2]], &tri, &mat);
                (d.gradient, d.hessian)
            },
            1e-6,
        );
        ec = ec.max(a).max(b);

        let fold: f64 = rng.random_range(-2.5..2.5);
        let dy = rng.random_range(-1.0..-0.4);
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [rng.random_range(0.1..0.9), rng.random_range(0.4..1.0), 0.0],
            [rng.random_range(0.1..0.9), dy * fold.cos(), dy * fold.sin()],
        ];
        let x = SVector::<f64, 12>::from_fn(|r, _| p[r / 3][r % 3] + rng.random_range(-0.1..0.1));
        let k = rng.random_range(0.1..3.0);
        let n4 = |x: &SVector<f64, 12>| -> [Vector3<f64>; 4] {
            std::array::from_fn(|n| Vector3::new(x[3 * n], x[3 * n + 1], x[3 * n + 2]))
        };
        let (a, b) = fd::check(
            &x,
            |x| {
                let n = n4(x);
                hinge::energy([&n[0], &n[1], &n[2], &n[3]], k)
            },
            |x| {
                let n = n4(x);
                let d = hinge::derivatives([&n[0], &n[1], &n[2], &n[3]], k, false);
                (d.gradient, d.hessian)
            },
            1e-6,
        );
        eh = eh.max(a).max(b);
    }
    (es, ec, eh)
}

/// Relative errors of the assembled gradient (directional derivative) and
/// Hessian-vector product against central differences, over random
/// directions, at a twisted and randomly perturbed configuration.
pub fn assembled_errors(
    ribbon: &Ribbon,
    q: &[f64],
    rng: &mut ChaCha8Rng,
    directions: usize,
) -> (f64, f64) {
    let model = &ribbon.model;
    let n = model.n_unknowns;
    let mut g = vec![0.0; n];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.assemble(q, false, &mut g, &mut h);
    let (mut eg, mut eh) = (0.0f64, 0.0f64);
    let step = 1e-6;
    for _ in 0..directions {
        let v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let shifted = |s: f64| -> Vec<f64> { q.iter().zip(&v).map(|(a, b)| a + s * b).collect() };
        let (qp, qm) = (shifted(step), shifted(-step));
        let dir_fd = (model.energy(&qp).total() - model.energy(&qm).total()) / (2.0 * step);
        let dir: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
        // Relative to the size of the terms summed, not to their sum: a
        // random direction can make `dir` cancel to nearly nothing (at the
        // reference ribbon's T = 0.002, springs + shell: 2e-5 against 1e-9
        // for the other two models), and the difference quotient's error
        // scales with the terms.
        let terms: f64 = g.iter().zip(&v).map(|(a, b)| (a * b).abs()).sum();
        eg = eg.max((dir - dir_fd).abs() / terms.max(1e-300));
        let (gp, gm) = (model.gradient(&qp), model.gradient(&qm));
        let mut hv = vec![0.0; n];
        model.pattern().sym_mul(&h, &v, &mut hv);
        let scale = hv.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = hv
            .iter()
            .zip(gp.iter().zip(&gm))
            .map(|(a, (p, m))| (a - (p - m) / (2.0 * step)).abs())
            .fold(0.0, f64::max);
        eh = eh.max(err / scale);
    }
    (eg, eh)
}

/// A small twisted ribbon with random perturbations, for assembled checks.
pub fn perturbed_ribbon(
    nodes: usize,
    stretch: StretchModel,
    bending: BendModel,
    seed: u64,
) -> Result<(Ribbon, Vec<f64>), String> {
    let p = SampleParams::default();
    let mesh = super::reference_mesh(nodes, MeshKind::Random, seed)?;
    let el = Elasticity {
        poisson: p.poisson,
        bending_modulus: 1e-2,
        spring_scale: 1.0,
        hinge_calibration: 1.0,
        bending,
    };
    let mut ribbon = Ribbon::new(mesh, stretch, el, p.tension);
    ribbon.set_twist(1.5);
    let mut q = ribbon.helicoid();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rod = ribbon.rod;
    for (i, qi) in q.iter_mut().enumerate() {
        if i != rod {
            *qi += rng.random_range(-0.01..0.01);
        }
    }
    Ok((ribbon, q))
}

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let (es, ec, eh) = kernels(&mut rng);
    let mut assembled = serde_json::Map::new();
    let mut worst = es.max(ec).max(eh);
    let models = [
        (StretchModel::Springs, BendModel::Hinge),
        (StretchModel::Cst, BendModel::Hinge),
        (StretchModel::Springs, BendModel::Shell),
    ];
    for (stretch, bending) in models {
        let (ribbon, q) = perturbed_ribbon(nodes, stretch, bending, 5)?;
        let (g, h) = assembled_errors(&ribbon, &q, &mut rng, 4);
        worst = worst.max(g).max(h);
        let name = format!("{stretch}+{bending}");
        assembled.insert(name, json!({ "gradient_rel_error": g, "hessian_rel_error": h, "unknowns": ribbon.model.n_unknowns }));
    }
    Ok(CheckReport {
        name: "derivatives".into(),
        pass: worst < TOL,
        criteria: format!(
            "every relative error against central differences (step 1e-6) below {TOL:e}"
        ),
        figures: json!({
            "kernel_rel_error": { "springs": es, "cst": ec, "hinge": eh },
            "assembled": assembled,
            "max_rel_error": worst,
        }),
    })
}
