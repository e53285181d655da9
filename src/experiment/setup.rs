//! A sample's mesh and calibrated model: what every method (quasi-static,
//! dynamic, probe) starts from, recomputed identically from the parameters
//! (so a checkpoint need not hold it).

use super::calibration::{measure_bending, measure_stretch, BendCalibration, StretchCalibration};
use super::error::SampleError;
use super::params::SampleParams;
use crate::mechanics::ribbon::{Elasticity, Ribbon};
use crate::mechanics::StretchModel;
use crate::mesh::{Mesh, MeshError, MeshSpec};
use crate::solver::newton::NewtonSettings;
use crate::units;

/// Calibration of the discrete model on this sample's mesh.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Calibration {
    /// Uniaxial tension of the uncalibrated model.
    pub stretch_raw: StretchCalibration,
    /// Spring scale applied (`1 / modulus`; 1 for CST).
    pub spring_scale: f64,
    /// Hinge calibration.
    pub bend: BendCalibration,
}

/// The scaled mesh of a sample (`W = 1`). The rods grip strips one row
/// deep at each end, so the mesh is made longer by those strips: the free
/// length between the clamps is the sample's `L` (to a fraction of a
/// spacing, as the strip depth follows the spacing the generator picks).
/// A `mesh_jitter` then moves the free nodes (`Mesh::jittered`; the clamps
/// stay, so the free length does too).
pub fn sample_mesh(p: &SampleParams) -> Result<Mesh, MeshError> {
    let spec = |length: f64| MeshSpec {
        width: 1.0,
        length,
        target_nodes: p.nodes,
        kind: p.mesh,
        seed: p.seed,
        mirror: p.mirror,
    };
    let target = p.aspect();
    let mut length = target;
    let mut mesh = Mesh::generate(&spec(length))?;
    for _ in 0..2 {
        length += target - crate::mechanics::ribbon::free_length(&mesh);
        mesh = Mesh::generate(&spec(length))?;
    }
    match p.mesh_jitter {
        Some(j) if j > 0.0 => mesh.jittered(j, p.seed),
        _ => Ok(mesh),
    }
}

/// Calibrate the discrete model on the mesh and build the ribbon at zero twist.
pub fn calibrated_ribbon(
    p: &SampleParams,
    mesh: Mesh,
) -> Result<(Ribbon, Calibration), SampleError> {
    let stretch_raw =
        measure_stretch(&mesh, p.stretch, p.poisson, 1.0).map_err(SampleError::Calibration)?;
    let spring_scale = match p.stretch {
        StretchModel::Springs => 1.0 / stretch_raw.modulus,
        StretchModel::Cst => 1.0,
    };
    let bend = measure_bending(&mesh);
    let elasticity = Elasticity {
        poisson: p.poisson,
        bending_modulus: units::scaled_bending_modulus(p.h_over_w, p.poisson),
        spring_scale,
        hinge_calibration: bend.c,
        bending: p.bend,
    };
    Ok((
        Ribbon::new(mesh, p.stretch, elasticity, p.tension),
        Calibration {
            stretch_raw,
            spring_scale,
            bend,
        },
    ))
}

/// Newton settings for a ribbon: the gradient tolerance is relative to the
/// nodal force of the tension field, `T * spacing` (see `calibration::gradient_tolerance`).
pub fn newton_settings(ribbon: &Ribbon) -> NewtonSettings {
    NewtonSettings::default().gradient_tolerance(super::calibration::gradient_tolerance(
        ribbon.tension,
        ribbon.mesh.spacing,
    ))
}
