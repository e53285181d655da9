//! Check 2: uniaxial tension of the flat strip measures the effective
//! modulus and Poisson ratio. CST must be exact (1 %); springs, once scaled
//! by the modulus measured on the mesh, must recover `E` within 2 %; their
//! uncalibrated modulus and Poisson ratio are reported.

use serde_json::json;

use super::CheckReport;
use crate::experiment::calibration::measure_stretch;
use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let nu = 1.0 / 3.0;
    let mut figures = serde_json::Map::new();
    let mut pass = true;
    for kind in [MeshKind::Random, MeshKind::Structured] {
        let mesh = super::reference_mesh(nodes, kind, 1)?;
        let cst = measure_stretch(&mesh, StretchModel::Cst, nu, 1.0)?;
        let raw = measure_stretch(&mesh, StretchModel::Springs, nu, 1.0)?;
        let calibrated = measure_stretch(&mesh, StretchModel::Springs, nu, 1.0 / raw.modulus)?;
        let cst_ok = (cst.modulus - 1.0).abs() < 0.01 && (cst.poisson - nu).abs() < 0.01 * nu;
        let springs_ok = (calibrated.modulus - 1.0).abs() < 0.02;
        pass &= cst_ok && springs_ok;
        figures.insert(
            kind.to_string(),
            json!({
                "nodes": mesh.nodes.len(),
                "cst": { "modulus_over_e": cst.modulus, "poisson": cst.poisson, "pass": cst_ok },
                "springs_uncalibrated": { "modulus_over_e": raw.modulus, "poisson": raw.poisson },
                "springs_calibrated": { "spring_scale": 1.0 / raw.modulus, "modulus_over_e": calibrated.modulus, "poisson": calibrated.poisson, "pass": springs_ok },
            }),
        );
    }
    Ok(CheckReport {
        name: "stretch".into(),
        pass,
        criteria: "cst: E and nu within 1 %; springs scaled by the measured modulus: E within 2 % (Poisson ratio reported)".into(),
        figures: serde_json::Value::Object(figures),
    })
}
