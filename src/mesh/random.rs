//! `MeshKind::Random`: evenly spaced boundary and clamp rows, blue-noise
//! interior, Delaunay triangulation; optionally exactly mirror-symmetric.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::sampling::{poisson_disk, Rect};
use super::triangulate::{delaunay, mirror_half};
use super::{lin, sym, MeshError, MeshSpec, RawMesh, TAG_BOTTOM, TAG_FREE, TAG_TOP};

/// Minimum distance of Poisson samples from the boundary and clamp rows (and
/// from the centreline of a mirrored mesh), in units of the spacing.
const MARGIN: f64 = 0.5;

/// First guess of the packing density `n r^2` of the samples over the
/// sampling domain (Bridson, 30 attempts, with the exclusion around the fixed
/// rows: measured 0.61-0.62); the radius is then corrected, usually once.
const DENSITY_GUESS: f64 = 0.615;

/// Node count tolerance (relative) at which the radius search stops.
const COUNT_TOL: f64 = 0.01;

/// The evenly spaced rows: boundary rows, clamp rows, side columns (and the
/// centreline for a half mesh). Returns nodes, tags and the sampling domain.
struct Rows {
    nodes: Vec<[f64; 2]>,
    tags: Vec<u8>,
    domain: Rect,
}

fn rows(spec: &MeshSpec, h: f64, nx: usize, half: bool) -> Result<Rows, MeshError> {
    let (w2, l2) = (spec.width / 2.0, spec.length / 2.0);
    let dx = spec.width / nx as f64;
    let yc = dx * 3f64.sqrt() / 2.0;
    let mut nodes = Vec::new();
    let mut tags = Vec::new();
    let mut push = |p: [f64; 2], t: u8| {
        nodes.push(p);
        tags.push(t);
    };
    // x positions of the boundary rows and of the (half-offset) clamp rows.
    let (x_row, x_clamp): (Vec<f64>, Vec<f64>) = if half {
        let nh = nx / 2;
        (
            (0..=nh).map(|k| lin(0.0, w2, nh, k)).collect(),
            (0..nh)
                .map(|k| lin(0.0, w2, 2 * nh, 2 * k + 1))
                .chain([w2])
                .collect(),
        )
    } else {
        (
            (0..=nx)
                .map(|k| sym(w2, 2 * k as i64 - nx as i64, nx))
                .collect(),
            [-w2]
                .into_iter()
                .chain((0..nx).map(|k| sym(w2, 2 * k as i64 + 1 - nx as i64, nx)))
                .chain([w2])
                .collect(),
        )
    };
    for &x in &x_row {
        push([x, -l2], TAG_BOTTOM);
        push([x, l2], TAG_TOP);
    }
    let (ya, yb) = (-l2 + yc, l2 - yc);
    for &x in &x_clamp {
        push([x, ya], TAG_BOTTOM);
        push([x, yb], TAG_TOP);
    }
    // Side columns between the clamp rows, each with an inner column offset
    // by half a spacing at depth `dy sqrt(3)/2`: the free edges are lined
    // with near-equilateral triangles, where the Van Gelder spring stiffness
    // is exact (with Poisson samples there, the spring network's edge layer
    // is several per cent too stiff and the helicoid's edge stress is off).
    let ns = (((yb - ya) / h).round() as usize).max(1);
    let dys = (yb - ya) / ns as f64;
    let depth = dys * 3f64.sqrt() / 2.0;
    let sides: &[f64] = if half { &[1.0] } else { &[-1.0, 1.0] };
    for k in 1..ns {
        let y = lin(ya, yb, ns, k);
        for &s in sides {
            push([s * w2, y], TAG_FREE);
        }
    }
    for k in 1..ns.saturating_sub(1) {
        let y = lin(ya, yb, 2 * ns, 2 * k + 1);
        for &s in sides {
            push([s * (w2 - depth), y], TAG_FREE);
        }
    }
    let mut x0 = -w2 + depth + MARGIN * h;
    if half {
        // Centreline x = 0, between the second rows above the clamp rows
        // (the clamp rows have no node at x = 0).
        let (ca, cb) = (-l2 + 2.0 * yc, l2 - 2.0 * yc);
        if cb - ca < 0.5 * h {
            return Err(MeshError::Degenerate(format!(
                "ribbon too short for a mirrored random mesh at spacing {h:.4}: \
                 raise target_nodes or length"
            )));
        }
        let nc = (((cb - ca) / h).round() as usize).max(1);
        for k in 0..=nc {
            push([0.0, lin(ca, cb, nc, k)], TAG_FREE);
        }
        x0 = MARGIN * h;
    }
    let domain = Rect {
        x0,
        x1: w2 - depth - MARGIN * h,
        y0: ya + MARGIN * h,
        y1: yb - MARGIN * h,
    };
    Ok(Rows {
        nodes,
        tags,
        domain,
    })
}

pub(crate) fn generate(spec: &MeshSpec, h: f64) -> Result<RawMesh, MeshError> {
    let half = spec.mirror;
    let nx = if half {
        2 * ((spec.width / (2.0 * h)).round() as usize).max(1)
    } else {
        ((spec.width / h).round() as usize).max(2)
    };
    let rows = rows(spec, h, nx, half)?;
    // Node counts of the full mesh: fixed nodes and samples.
    let (n_fixed, mult) = if half {
        let on_axis = rows.nodes.iter().filter(|p| p[0] == 0.0).count();
        (2 * rows.nodes.len() - on_axis, 2)
    } else {
        (rows.nodes.len(), 1)
    };
    let want = spec.target_nodes as f64 - n_fixed as f64;
    let mut samples = Vec::new();
    if want >= 1.0 && rows.domain.area() > 0.0 {
        let area = mult as f64 * rows.domain.area();
        let mut r = (DENSITY_GUESS * area / want).sqrt();
        let mut best: Option<(f64, Vec<[f64; 2]>)> = None;
        for _ in 0..4 {
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            let s = poisson_disk(&mut rng, rows.domain, r, &rows.nodes);
            let got = (mult * s.len()) as f64;
            let err = (got - want).abs();
            let stop = err <= COUNT_TOL * spec.target_nodes as f64 || s.is_empty();
            if best.as_ref().is_none_or(|(e, _)| err < *e) {
                best = Some((err, s));
            }
            if stop {
                break;
            }
            r *= (got / want).sqrt();
        }
        samples = best.map(|b| b.1).unwrap_or_default();
    }
    let mut nodes = rows.nodes;
    let mut tags = rows.tags;
    tags.resize(nodes.len() + samples.len(), TAG_FREE);
    nodes.extend(samples);
    let tris = delaunay(&nodes)?;
    let (nodes, tags, triangles) = if half {
        mirror_half(&nodes, &tags, &tris)
    } else {
        (nodes, tags, tris)
    };
    Ok(RawMesh {
        nodes,
        tags,
        triangles,
        spacing: h,
    })
}
