//! Check 3: a strip bent into a cylinder gives `B/2 kappa^2` per unit area.
//! The hinge constant `c` is measured on the mesh with a gentle cylinder
//! curved along the ribbon (see `calibration`); the check then bends the
//! mesh into cylinders of another curvature (`kappa W = 0.2`) curved at 0,
//! 45 and 90 degrees to `x`. Pass: the wrinkle direction (90 degrees, curved
//! along `y`) within 3 % on both mesh kinds, and on the random (default)
//! mesh every orientation within 6 %. Hinge energy is anisotropic on a mesh
//! (measured: 0.3-2.4 % at 0 degrees and 2.9-5.6 % at 45 degrees on random
//! meshes of 2000-11250 nodes, about 10 % on the triangular lattice): the
//! figures report it; a mid-edge bending element is the cure PHYSICS.md names.

use serde_json::json;

use super::CheckReport;
use crate::experiment::calibration::{cylinder_ratio, interior_hinges, measure_bending};
use crate::mesh::MeshKind;

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let mut figures = serde_json::Map::new();
    let mut pass = true;
    for kind in [MeshKind::Random, MeshKind::Structured] {
        let mesh = super::reference_mesh(nodes, kind, 1)?;
        let cal = measure_bending(&mesh);
        let hinges = interior_hinges(&mesh);
        let kappa = 0.2;
        let mut tests = Vec::new();
        for deg in [0.0f64, 45.0, 90.0] {
            // ratio of exact to calibrated energy: 1 when the calibration holds.
            let ratio = cylinder_ratio(&mesh, &hinges, kappa, deg.to_radians(), cal.c);
            let error = 1.0 / ratio - 1.0;
            if deg == 90.0 {
                pass &= error.abs() < 0.03;
            } else if kind == MeshKind::Random {
                pass &= error.abs() < 0.06;
            }
            tests.push(json!({ "angle_deg": deg, "kappa_w": kappa, "energy_over_exact": 1.0 / ratio, "error": error }));
        }
        figures.insert(
            kind.to_string(),
            json!({ "nodes": mesh.nodes.len(), "calibration": cal, "cylinders": tests }),
        );
    }
    Ok(CheckReport {
        name: "bend".into(),
        pass,
        criteria: "calibrated hinge energy of cylinders (kappa W = 0.2) against B/2 kappa^2 A: curved along y (the wrinkle direction) within 3 % on both meshes; at 0 and 45 deg within 6 % on the random mesh (anisotropy reported)".into(),
        figures: serde_json::Value::Object(figures),
    })
}
