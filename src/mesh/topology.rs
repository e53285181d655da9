//! Edges, edge-triangle adjacency and bending hinges of a triangle mesh.

use super::{Hinge, MeshError};

/// Edges, edge triangles and hinges of counter-clockwise `triangles`.
///
/// * `edges`: every edge once as `[i, j]`, `i < j`, sorted lexicographically.
/// * `edge_triangles[e]`: slot 0 always holds a triangle. For an interior
///   edge `[i, j]`, slot 0 is the triangle that traverses `i -> j`
///   counter-clockwise (the one on the left of `i -> j`) and slot 1 the one
///   traversing `j -> i`; for a boundary edge slot 1 is `None`.
/// * `hinges`: one per interior edge, in edge order; for edge `[a, b]` and
///   wings `[c, d]`, `(a, b, c)` and `(b, a, d)` are the two triangles,
///   both counter-clockwise.
#[allow(clippy::type_complexity)]
pub(crate) fn build(
    triangles: &[[usize; 3]],
) -> Result<(Vec<[usize; 2]>, Vec<[Option<usize>; 2]>, Vec<Hinge>), MeshError> {
    // (lo, hi, reversed, triangle, opposite vertex); sorting gives the
    // deterministic lexicographic edge order with the i -> j side first.
    let mut half: Vec<(usize, usize, bool, usize, usize)> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            half.push((a.min(b), a.max(b), a > b, t, c));
        }
    }
    half.sort_unstable();
    let mut edges = Vec::new();
    let mut edge_triangles = Vec::new();
    let mut hinges = Vec::new();
    let mut k = 0;
    while k < half.len() {
        let (lo, hi, rev, t, c) = half[k];
        let same = k + 1 < half.len() && half[k + 1].0 == lo && half[k + 1].1 == hi;
        if same {
            let (_, _, rev2, t2, d) = half[k + 1];
            if rev || !rev2 || (k + 2 < half.len() && half[k + 2].0 == lo && half[k + 2].1 == hi) {
                return Err(MeshError::Triangulation(format!(
                    "edge [{lo}, {hi}] is not shared by exactly two consistently oriented triangles"
                )));
            }
            edges.push([lo, hi]);
            edge_triangles.push([Some(t), Some(t2)]);
            hinges.push(Hinge {
                edge: [lo, hi],
                wings: [c, d],
            });
            k += 2;
        } else {
            edges.push([lo, hi]);
            edge_triangles.push([Some(t), None]);
            k += 1;
        }
    }
    Ok((edges, edge_triangles, hinges))
}
