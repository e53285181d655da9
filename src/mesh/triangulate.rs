//! Delaunay triangulation (spade) and mirroring of half meshes.

use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::MeshError;

/// Delaunay triangles of `nodes`, indices into `nodes`, counter-clockwise.
///
/// Uses `bulk_load_stable`, so spade's vertex indices are the input indices
/// and the result depends only on the input (no hashing, no threads).
pub(crate) fn delaunay(nodes: &[[f64; 2]]) -> Result<Vec<[usize; 3]>, MeshError> {
    let pts: Vec<Point2<f64>> = nodes.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let dt = DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(pts)
        .map_err(|e| MeshError::Triangulation(format!("{e:?}")))?;
    if dt.num_vertices() != nodes.len() {
        return Err(MeshError::Triangulation(format!(
            "{} duplicate nodes",
            nodes.len() - dt.num_vertices()
        )));
    }
    let tris = dt
        .inner_faces()
        .map(|f| {
            let v = f.vertices();
            [v[0].fix().index(), v[1].fix().index(), v[2].fix().index()]
        })
        .collect();
    Ok(tris)
}

/// Mirror a mesh of the half `x >= 0` under `x -> -x`.
///
/// Nodes with `x == 0` (the centreline) are shared; every other node gets a
/// mirror copy with exactly negated `x`. Mirrored triangles have their
/// orientation restored. Returns the full node list, per-node tags and
/// triangles.
pub(crate) fn mirror_half(
    nodes: &[[f64; 2]],
    tags: &[u8],
    tris: &[[usize; 3]],
) -> (Vec<[f64; 2]>, Vec<u8>, Vec<[usize; 3]>) {
    let mut out_nodes = nodes.to_vec();
    let mut out_tags = tags.to_vec();
    let mut image = vec![0usize; nodes.len()];
    for (i, p) in nodes.iter().enumerate() {
        debug_assert!(p[0] >= 0.0);
        if p[0] == 0.0 {
            out_nodes[i][0] = 0.0; // normalise a possible -0.0
            image[i] = i;
        } else {
            image[i] = out_nodes.len();
            out_nodes.push([-p[0], p[1]]);
            out_tags.push(tags[i]);
        }
    }
    let mut out_tris = tris.to_vec();
    out_tris.extend(tris.iter().map(|t| [image[t[0]], image[t[2]], image[t[1]]]));
    (out_nodes, out_tags, out_tris)
}
