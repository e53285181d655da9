//! Ribbon meshes: node sampling, Delaunay triangulation, topology, quality.
//!
//! [`Mesh::generate`] turns a [`MeshSpec`] into a triangulated rectangle
//! `x in [-W/2, W/2]`, `y in [-L/2, L/2]` with its edges, hinges and clamp
//! sets. Everything is deterministic: the same spec gives the same mesh bit
//! for bit (seeded ChaCha8, no hash-map iteration, no threads).
//!
//! ```
//! use ribbon::mesh::{Mesh, MeshKind, MeshSpec};
//! let spec = MeshSpec { width: 1.0, length: 6.0, target_nodes: 500,
//!                       kind: MeshKind::Random, seed: 1, mirror: true };
//! let mesh = Mesh::generate(&spec).unwrap();
//! let q = mesh.quality();
//! assert!((q.total_area - 6.0).abs() < 1e-9);
//! assert!(mesh.mirror_map().is_some());
//! for h in &mesh.hinges {
//!     let ([a, b], [c, d]) = (h.edge, h.wings);
//!     // (a, b, c) and (b, a, d) are counter-clockwise triangles of the mesh.
//!     # let _ = (a, b, c, d);
//! }
//! ```
//!
//! # Clamps
//!
//! A rigid rod grips a strip at each short end, clamping the slope as well as
//! the position (a single clamped row would act as a free hinge for
//! discrete-shell bending). Each clamp set is therefore two rows:
//! the boundary row (`y = -L/2` or `+L/2`) and a second row at distance
//! `dx sqrt(3)/2` inward, where `dx = W / nx` is the boundary-row spacing.
//! For [`MeshKind::Random`] the second row is built, not sampled: `nx` nodes
//! offset by `dx/2` from the boundary row (forming equilateral triangles with
//! it) plus the two side nodes at the same `y`; Poisson samples are kept at
//! least `spacing/2` (and the disk radius) away from it. For
//! [`MeshKind::Structured`] it is simply the next lattice row.
//!
//! # Node order
//!
//! Nodes are sorted by `(y, x)`, so the clamp rows come first and last and
//! the stiffness matrix is banded (bandwidth about one row of nodes).

mod jitter;
mod quality;
mod random;
mod sampling;
mod structured;
mod topology;
mod triangulate;

pub use quality::MeshQuality;

use serde::{Deserialize, Serialize};

/// How the nodes of a ribbon mesh are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshKind {
    /// Blue-noise (Poisson-disk) interior nodes, evenly spaced edge nodes, Delaunay.
    Random,
    /// Equilateral triangular lattice.
    Structured,
}

impl std::fmt::Display for MeshKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            MeshKind::Random => "random",
            MeshKind::Structured => "structured",
        })
    }
}

impl std::str::FromStr for MeshKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "random" => Ok(MeshKind::Random),
            "structured" => Ok(MeshKind::Structured),
            _ => Err(format!(
                "unknown mesh kind `{s}` (expected `random` or `structured`)"
            )),
        }
    }
}

/// What mesh to build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshSpec {
    /// Ribbon width `W` (the short side, along `x`), any unit.
    pub width: f64,
    /// Ribbon length `L` (along `y`, between the clamps), `L > W`.
    pub length: f64,
    /// Desired number of nodes (at least 50); met within a few per cent.
    pub target_nodes: usize,
    pub kind: MeshKind,
    /// Seed of the ChaCha8 generator (random meshes only).
    pub seed: u64,
    /// Make a random mesh exactly symmetric under `x -> -x` (structured
    /// meshes are symmetric anyway and ignore this).
    pub mirror: bool,
}

/// A bending hinge on an interior edge.
///
/// For `edge = [a, b]` (`a < b`) and `wings = [c, d]`, the triangle holding
/// `c` is `(a, b, c)` counter-clockwise and the one holding `d` is
/// `(b, a, d)` counter-clockwise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Hinge {
    pub edge: [usize; 2],
    pub wings: [usize; 2],
}

/// A triangulated ribbon in its flat reference configuration.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub width: f64,
    pub length: f64,
    /// Reference positions `(x, y)`, `x in [-W/2, W/2]`, `y in [-L/2, L/2]`,
    /// sorted by `(y, x)`.
    pub nodes: Vec<[f64; 2]>,
    /// Counter-clockwise in the `(x, y)` plane, positive area; each starts
    /// with its smallest node index, and the list is sorted.
    pub triangles: Vec<[usize; 3]>,
    /// Every edge once, `[i, j]` with `i < j`, sorted lexicographically.
    pub edges: Vec<[usize; 2]>,
    /// Triangles sharing each edge. Slot 0 is always `Some`: for an interior
    /// edge `[i, j]` it is the triangle traversing `i -> j` counter-clockwise
    /// and slot 1 the one traversing `j -> i`; for a boundary edge slot 1 is
    /// `None`.
    pub edge_triangles: Vec<[Option<usize>; 2]>,
    /// One per interior edge, in edge order (see [`Hinge`] for orientation).
    pub hinges: Vec<Hinge>,
    /// Nodes gripped by the rod at `y = -L/2` (two rows, sorted).
    pub clamp_bottom: Vec<usize>,
    /// Nodes gripped by the rod at `y = +L/2` (two rows, sorted).
    pub clamp_top: Vec<usize>,
    /// Nominal node spacing used: the lattice constant for structured
    /// meshes; for random meshes the equilateral-lattice spacing of the
    /// target density, `sqrt(2 W L / (sqrt(3) N))`, which sets the boundary
    /// rows (rounded to fit) and the margins.
    pub spacing: f64,
}

/// Why a mesh could not be built.
#[derive(thiserror::Error, Debug)]
pub enum MeshError {
    #[error("invalid mesh spec: {0}")]
    InvalidSpec(String),
    #[error("degenerate mesh: {0}")]
    Degenerate(String),
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}

pub(crate) const TAG_FREE: u8 = 0;
pub(crate) const TAG_BOTTOM: u8 = 1;
pub(crate) const TAG_TOP: u8 = 2;

/// Nodes, clamp tags and triangles as produced by a generator, before
/// renumbering and topology.
pub(crate) struct RawMesh {
    pub nodes: Vec<[f64; 2]>,
    pub tags: Vec<u8>,
    pub triangles: Vec<[usize; 3]>,
    pub spacing: f64,
}

/// `k`-th of `n + 1` evenly spaced values from `a` to `b`, exact at both ends.
pub(crate) fn lin(a: f64, b: f64, n: usize, k: usize) -> f64 {
    if k == 0 {
        a
    } else if k == n {
        b
    } else {
        a + (b - a) * (k as f64 / n as f64)
    }
}

/// `a * m / n`: points of `[-a, a]` with `sym(a, -m, n) == -sym(a, m, n)`
/// exactly (IEEE rounding is symmetric), and `sym(a, +-n, n) == +-a`.
pub(crate) fn sym(a: f64, m: i64, n: usize) -> f64 {
    a * (m as f64 / n as f64)
}

impl MeshSpec {
    fn validate(&self) -> Result<(), MeshError> {
        let bad = |m: String| Err(MeshError::InvalidSpec(m));
        if !(self.width.is_finite() && self.width > 0.0) {
            return bad(format!(
                "width must be positive and finite, got {}",
                self.width
            ));
        }
        if !(self.length.is_finite() && self.length > 0.0) {
            return bad(format!(
                "length must be positive and finite, got {}",
                self.length
            ));
        }
        if self.length <= self.width {
            return bad(format!(
                "length must exceed width (the clamps grip the short ends), got length {} <= width {}",
                self.length, self.width
            ));
        }
        if self.target_nodes < 50 {
            return bad(format!(
                "target_nodes must be at least 50, got {}",
                self.target_nodes
            ));
        }
        Ok(())
    }
}

fn signed_area(p: [[f64; 2]; 3]) -> f64 {
    0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
}

impl Mesh {
    /// Build the mesh described by `spec`.
    pub fn generate(spec: &MeshSpec) -> Result<Mesh, MeshError> {
        spec.validate()?;
        let raw = match spec.kind {
            MeshKind::Random => {
                let h = (2.0 * spec.width * spec.length / (3f64.sqrt() * spec.target_nodes as f64))
                    .sqrt();
                random::generate(spec, h)?
            }
            MeshKind::Structured => structured::generate(spec)?,
        };
        Self::assemble(spec, raw)
    }

    fn assemble(spec: &MeshSpec, raw: RawMesh) -> Result<Mesh, MeshError> {
        let n = raw.nodes.len();
        // Renumber nodes in (y, x) order.
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            let (p, q) = (raw.nodes[a], raw.nodes[b]);
            p[1].total_cmp(&q[1]).then(p[0].total_cmp(&q[0]))
        });
        let mut new_index = vec![0usize; n];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }
        let nodes: Vec<[f64; 2]> = order.iter().map(|&o| raw.nodes[o]).collect();
        let tags: Vec<u8> = order.iter().map(|&o| raw.tags[o]).collect();
        let tiny = 1e-12 * raw.spacing * raw.spacing;
        let mut triangles = Vec::with_capacity(raw.triangles.len());
        for t in &raw.triangles {
            let mut t = t.map(|i| new_index[i]);
            let a = signed_area(t.map(|i| nodes[i]));
            if a.abs() <= tiny {
                return Err(MeshError::Triangulation(format!(
                    "degenerate triangle {t:?} (area {a:e})"
                )));
            }
            if a < 0.0 {
                t.swap(1, 2);
            }
            let m = (0..3).min_by_key(|&k| t[k]).unwrap();
            t.rotate_left(m);
            triangles.push(t);
        }
        triangles.sort_unstable();
        let (edges, edge_triangles, hinges) = topology::build(&triangles)?;
        let pick = |tag: u8| (0..n).filter(|&i| tags[i] == tag).collect::<Vec<_>>();
        Ok(Mesh {
            width: spec.width,
            length: spec.length,
            clamp_bottom: pick(TAG_BOTTOM),
            clamp_top: pick(TAG_TOP),
            nodes,
            triangles,
            edges,
            edge_triangles,
            hinges,
            spacing: raw.spacing,
        })
    }

    /// Area of triangle `t` (positive).
    pub fn triangle_area(&self, t: usize) -> f64 {
        signed_area(self.triangles[t].map(|i| self.nodes[i]))
    }

    /// Counts, angle and edge-length statistics, total area.
    pub fn quality(&self) -> MeshQuality {
        quality::compute(self)
    }

    /// Per node: is it gripped by either rod?
    pub fn is_clamped(&self) -> Vec<bool> {
        let mut c = vec![false; self.nodes.len()];
        for &i in self.clamp_bottom.iter().chain(&self.clamp_top) {
            c[i] = true;
        }
        c
    }

    /// If the node set is exactly symmetric under `x -> -x`, the index of
    /// each node's mirror image (centreline nodes map to themselves).
    pub fn mirror_map(&self) -> Option<Vec<usize>> {
        let key = |x: f64, y: f64| ((y + 0.0).to_bits(), (x + 0.0).to_bits());
        let index: std::collections::BTreeMap<_, usize> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, p)| (key(p[0], p[1]), i))
            .collect();
        self.nodes
            .iter()
            .map(|p| index.get(&key(-p[0], p[1])).copied())
            .collect()
    }
}

#[cfg(test)]
mod tests;
