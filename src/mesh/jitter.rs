//! Poorly shaped meshes on purpose: a seeded random displacement of a
//! mesh's nodes with its triangulation kept (`Mesh::jittered`), for the
//! stability study's charts against the minimum angle.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{signed_area, Mesh, MeshError};

/// Stream of the jitter's generator (xor-ed into the sample's seed, so the
/// jitter does not repeat the node sampling's random numbers).
const JITTER_STREAM: u64 = 0x6a17_7e25_5eed_0001;

impl Mesh {
    /// This mesh with every node not gripped by a rod moved by a seeded
    /// random displacement, uniform in `[-amount, amount]` spacings along
    /// each axis; the triangles, edges, hinges and clamp sets are kept
    /// (the triangulation is no longer Delaunay: that is the point).
    ///
    /// Nodes on the long free edges (`x = +-W/2`) move only along them, so
    /// the ribbon keeps its width. On a mirror-symmetric mesh each node and
    /// its image `x -> -x` move as mirror images (centreline nodes only
    /// along `y`): the mesh stays exactly mirror symmetric, so the helicoid
    /// keeps its symmetric subspace and only the shapes change. Nodes keep
    /// their indices (no longer sorted by `(y, x)`).
    ///
    /// A displacement that folds a triangle over (or flattens it) is an
    /// error: `amount` up to `params::MAX_MESH_JITTER` never does on the
    /// generator's meshes, whose edges are about one spacing long.
    pub fn jittered(&self, amount: f64, seed: u64) -> Result<Mesh, MeshError> {
        if !(amount.is_finite() && amount >= 0.0) {
            return Err(MeshError::InvalidSpec(format!(
                "jitter must be a non-negative fraction of the spacing, got {amount}"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ JITTER_STREAM);
        let mirror = self.mirror_map();
        let clamped = self.is_clamped();
        let w2 = 0.5 * self.width;
        let on_edge = |x: f64| (x.abs() - w2).abs() <= 1e-12 * self.width;
        let a = amount * self.spacing;
        let mut nodes = self.nodes.clone();
        for i in 0..nodes.len() {
            let partner = mirror.as_ref().map(|m| m[i]);
            if clamped[i] || partner.is_some_and(|j| j < i) {
                continue;
            }
            let p = self.nodes[i];
            // Two draws per node whatever its kind: the displacement of a
            // node depends only on the seed and its index.
            let (ux, uy): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let dx = if on_edge(p[0]) || partner == Some(i) {
                0.0
            } else {
                a * ux
            };
            nodes[i] = [p[0] + dx, p[1] + a * uy];
            if let Some(j) = partner.filter(|&j| j != i) {
                nodes[j] = [-nodes[i][0], nodes[i][1]];
            }
        }
        let tiny = 1e-12 * self.spacing * self.spacing;
        for t in &self.triangles {
            let area = signed_area(t.map(|i| nodes[i]));
            if area <= tiny {
                return Err(MeshError::Degenerate(format!(
                    "a jitter of {amount} spacings folds triangle {t:?} (signed area {area:e})"
                )));
            }
        }
        Ok(Mesh {
            nodes,
            ..self.clone()
        })
    }
}
