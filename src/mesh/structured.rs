//! `MeshKind::Structured`: an equilateral triangular lattice fitted to the
//! rectangle.
//!
//! Rows of constant `y` run from `y = -L/2` to `y = +L/2` (both exactly on
//! the ends, an even number of row gaps so the mesh is also symmetric under
//! `y -> -y`). Even rows hold `nx + 1` nodes at `x = -W/2 + i dx`; odd rows
//! are offset by `dx / 2` and closed by two extra nodes on `x = +-W/2`,
//! giving half cells (30-60-90 triangles) at the side edges. The row gap is
//! chosen as close to `dx sqrt(3)/2` as the integer row count allows, with
//! the node count allowed up to 6 % off the target: the spring and hinge
//! normalisations are exact only on an equilateral lattice, so shape wins
//! over count (at 11250 nodes on the 18:1 ribbon the lattice has ~11700).

use super::{sym, MeshError, MeshSpec, RawMesh, TAG_BOTTOM, TAG_FREE, TAG_TOP};

fn count(nx: usize, nr: usize) -> usize {
    (0..=nr)
        .map(|k| if k % 2 == 0 { nx + 1 } else { nx + 2 })
        .sum()
}

/// Pick `(nx, nr)`: `nx` cells across, `nr` (even) row gaps along.
fn choose(spec: &MeshSpec) -> Option<(usize, usize)> {
    let n = spec.target_nodes as f64;
    let a0 = (2.0 * spec.width * spec.length / (3f64.sqrt() * n)).sqrt();
    let est = (spec.width / a0).round() as usize;
    let mut best: Option<(bool, f64, usize, usize)> = None; // (!within, score, nx, nr)
    for nx in est.saturating_sub(3).max(2)..=est + 3 {
        let dx = spec.width / nx as f64;
        let f = spec.length / (dx * 3f64.sqrt() / 2.0);
        let lo = ((0.9 * f).floor() as usize).max(2);
        let hi = ((1.1 * f).ceil() as usize).max(2);
        for nr in (lo..=hi).filter(|r| r % 2 == 0) {
            let err = (count(nx, nr) as f64 / n - 1.0).abs();
            let distortion = (f / nr as f64 - 1.0).abs();
            let within = err <= 0.06;
            // Inside the count window minimise distortion; else the count error.
            let key = (!within, if within { distortion } else { err }, nx, nr);
            if best.is_none_or(|b| (key.0, key.1) < (b.0, b.1)) {
                best = Some(key);
            }
        }
    }
    best.map(|b| (b.2, b.3))
}

pub(crate) fn generate(spec: &MeshSpec) -> Result<RawMesh, MeshError> {
    let (nx, nr) = choose(spec).ok_or_else(|| {
        MeshError::Degenerate("no lattice fits the requested node count".to_string())
    })?;
    let (w2, l2) = (spec.width / 2.0, spec.length / 2.0);
    let dx = spec.width / nx as f64;
    let mut nodes = Vec::new();
    let mut tags = Vec::new();
    let mut rows: Vec<Vec<usize>> = Vec::with_capacity(nr + 1);
    for k in 0..=nr {
        let y = sym(l2, 2 * k as i64 - nr as i64, nr);
        let tag = if k <= 1 {
            TAG_BOTTOM
        } else if k + 1 >= nr {
            TAG_TOP
        } else {
            TAG_FREE
        };
        let xs: Vec<f64> = if k % 2 == 0 {
            (0..=nx)
                .map(|i| sym(w2, 2 * i as i64 - nx as i64, nx))
                .collect()
        } else {
            [-w2]
                .into_iter()
                .chain((0..nx).map(|i| sym(w2, 2 * i as i64 + 1 - nx as i64, nx)))
                .chain([w2])
                .collect()
        };
        let mut row = Vec::with_capacity(xs.len());
        for x in xs {
            row.push(nodes.len());
            nodes.push([x, y]);
            tags.push(tag);
        }
        rows.push(row);
    }
    let mut triangles = Vec::new();
    for pair in rows.windows(2) {
        zip_rows(&nodes, &pair[0], &pair[1], &mut triangles);
    }
    Ok(RawMesh {
        nodes,
        tags,
        triangles,
        spacing: dx,
    })
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Triangulate the strip between two rows (each sorted by `x`, sharing the
/// same first and last `x`) by merging them, each step taking the shorter new diagonal. Triangles are
/// counter-clockwise when `upper` lies above `lower`.
fn zip_rows(nodes: &[[f64; 2]], lower: &[usize], upper: &[usize], out: &mut Vec<[usize; 3]>) {
    let (mut i, mut j) = (0, 0);
    while i + 1 < lower.len() || j + 1 < upper.len() {
        let advance_lower = if i + 1 == lower.len() {
            false
        } else if j + 1 == upper.len() {
            true
        } else {
            // The shorter new diagonal; ties broken by x order.
            let d_lower = dist2(nodes[lower[i + 1]], nodes[upper[j]]);
            let d_upper = dist2(nodes[lower[i]], nodes[upper[j + 1]]);
            d_lower < d_upper
                || (d_lower == d_upper && nodes[lower[i + 1]][0] < nodes[upper[j + 1]][0])
        };
        if advance_lower {
            out.push([lower[i], lower[i + 1], upper[j]]);
            i += 1;
        } else {
            out.push([lower[i], upper[j + 1], upper[j]]);
            j += 1;
        }
    }
}
