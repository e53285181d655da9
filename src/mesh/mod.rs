//! Ribbon meshes: node sampling, Delaunay triangulation, topology, quality.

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
