//! Element kernels (stretching, bending) with analytic gradients and Hessians, and their assembly.
//!
//! Each kernel is a pure function of its stencil's current positions and
//! rest data (libshell / ipc-toolkit style); assembly into the global sparse
//! system lives in `assembly`.

pub mod assembly;
pub mod cst;
pub mod hinge;
pub mod kernel;
pub mod ribbon;
mod scatter;
pub mod shell;
pub mod spring;
pub mod symmetry;

use serde::{Deserialize, Serialize};

/// In-plane (stretching) model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StretchModel {
    /// Edge springs with Van Gelder stiffness (the published model).
    Springs,
    /// Constant-strain triangles, plane-stress Saint Venant–Kirchhoff.
    Cst,
}

impl std::fmt::Display for StretchModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StretchModel::Springs => "springs",
            StretchModel::Cst => "cst",
        })
    }
}

impl std::str::FromStr for StretchModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "springs" => Ok(StretchModel::Springs),
            "cst" => Ok(StretchModel::Cst),
            _ => Err(format!(
                "unknown stretch model `{s}` (expected `springs` or `cst`)"
            )),
        }
    }
}

/// Bending model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BendModel {
    /// Dihedral hinges `k theta^2` on interior edges, with a measured
    /// calibration constant (bending Poisson ratio -1/3 on a lattice,
    /// whatever the material's).
    Hinge,
    /// Shell elements on triangles (`shell`, a shape operator fitted to three dihedral angles): the plate's energy
    /// with the material's Poisson ratio, no calibration.
    Shell,
}

impl std::fmt::Display for BendModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BendModel::Hinge => "hinge",
            BendModel::Shell => "shell",
        })
    }
}

impl std::str::FromStr for BendModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hinge" => Ok(BendModel::Hinge),
            "shell" => Ok(BendModel::Shell),
            _ => Err(format!(
                "unknown bending model `{s}` (expected `hinge` or `shell`)"
            )),
        }
    }
}
