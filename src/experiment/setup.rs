//! A sample's mesh and calibrated model: what every method (quasi-static,
//! dynamic, probe) starts from, recomputed identically from the parameters
//! (so a checkpoint need not hold it).
//!
//! The mesh and its calibrations depend on a few of the parameters only
//! ([`MeshKey`]), and a campaign's samples share a handful of meshes (the
//! paper's 96 share two), so the samples of one process share them
//! ([`sample_ribbon`]): building them is 0.7 s of a 15 s sample on
//! 11 171 nodes and 1.5 s on 22 587 (measured). Both are deterministic, so
//! a shared one is the one the sample would have built.

use std::sync::{Arc, Mutex};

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

/// What a sample's mesh and calibrations depend on: two samples with the
/// same key build the same mesh and measure the same calibrations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct MeshKey {
    aspect_bits: u64,
    nodes: usize,
    kind: crate::mesh::MeshKind,
    seed: u64,
    mirror: bool,
    jitter_bits: Option<u64>,
    stretch: StretchModel,
    poisson_bits: u64,
}

impl MeshKey {
    fn of(p: &SampleParams) -> MeshKey {
        MeshKey {
            aspect_bits: p.aspect().to_bits(),
            nodes: p.nodes,
            kind: p.mesh,
            seed: p.seed,
            mirror: p.mirror,
            jitter_bits: p.mesh_jitter.map(f64::to_bits),
            stretch: p.stretch,
            poisson_bits: p.poisson.to_bits(),
        }
    }
}

/// A mesh with the calibrations measured on it.
#[derive(Debug)]
struct MeshSetup {
    mesh: Mesh,
    stretch_raw: StretchCalibration,
    bend: BendCalibration,
}

impl MeshSetup {
    fn measure(p: &SampleParams, mesh: Mesh) -> Result<MeshSetup, SampleError> {
        let stretch_raw =
            measure_stretch(&mesh, p.stretch, p.poisson, 1.0).map_err(SampleError::Calibration)?;
        let bend = measure_bending(&mesh);
        Ok(MeshSetup {
            mesh,
            stretch_raw,
            bend,
        })
    }
}

/// Meshes kept for the next samples of this process (most recent last).
const SHARED_MESHES: usize = 4;

/// Meshes above this many nodes are not kept: a few hundred megabytes each
/// near the 2 000 000-node limit, and their setup is a small part of such
/// a sample anyway.
const SHARED_MAX_NODES: usize = 200_000;

static SHARED: Mutex<Vec<(MeshKey, Arc<MeshSetup>)>> = Mutex::new(Vec::new());

/// The mesh and calibrations of `p`: a shared one if this process built
/// it already, else built now (outside the lock, so workers do not wait
/// for each other) and kept for the next samples.
fn shared_setup(p: &SampleParams) -> Result<Arc<MeshSetup>, SampleError> {
    let key = MeshKey::of(p);
    let lock = || SHARED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, s)) = lock().iter().find(|(k, _)| *k == key) {
        return Ok(Arc::clone(s));
    }
    let built = Arc::new(MeshSetup::measure(p, sample_mesh(p)?)?);
    if p.nodes > SHARED_MAX_NODES {
        return Ok(built);
    }
    let mut shared = lock();
    if !shared.iter().any(|(k, _)| *k == key) {
        if shared.len() == SHARED_MESHES {
            shared.remove(0);
        }
        shared.push((key, Arc::clone(&built)));
    }
    Ok(built)
}

/// The calibrated ribbon of `p` at zero twist, its mesh and calibrations
/// shared with earlier samples of this process that had the same ones.
pub fn sample_ribbon(p: &SampleParams) -> Result<(Ribbon, Calibration), SampleError> {
    let setup = shared_setup(p)?;
    Ok(ribbon_on(
        p,
        setup.mesh.clone(),
        setup.stretch_raw,
        setup.bend,
    ))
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
    let MeshSetup {
        mesh,
        stretch_raw,
        bend,
    } = MeshSetup::measure(p, mesh)?;
    Ok(ribbon_on(p, mesh, stretch_raw, bend))
}

/// The ribbon of `p` on `mesh`, with the calibrations measured on it.
fn ribbon_on(
    p: &SampleParams,
    mesh: Mesh,
    stretch_raw: StretchCalibration,
    bend: BendCalibration,
) -> (Ribbon, Calibration) {
    let spring_scale = match p.stretch {
        StretchModel::Springs => 1.0 / stretch_raw.modulus,
        StretchModel::Cst => 1.0,
    };
    let elasticity = Elasticity {
        poisson: p.poisson,
        bending_modulus: units::scaled_bending_modulus(p.h_over_w, p.poisson),
        spring_scale,
        hinge_calibration: bend.c,
        bending: p.bend,
    };
    (
        Ribbon::new(mesh, p.stretch, elasticity, p.tension),
        Calibration {
            stretch_raw,
            spring_scale,
            bend,
        },
    )
}

/// Newton settings for a ribbon: the gradient tolerance is relative to the
/// nodal force of the tension field, `T * spacing` (see `calibration::gradient_tolerance`).
pub fn newton_settings(ribbon: &Ribbon) -> NewtonSettings {
    NewtonSettings::default().gradient_tolerance(super::calibration::gradient_tolerance(
        ribbon.tension,
        ribbon.mesh.spacing,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light() -> SampleParams {
        SampleParams {
            nodes: 500,
            ..Default::default()
        }
    }

    #[test]
    fn a_shared_mesh_is_the_one_the_sample_would_build() {
        let p = SampleParams {
            seed: 11,
            ..light()
        };
        let (own, own_cal) = calibrated_ribbon(&p, sample_mesh(&p).unwrap()).unwrap();
        for _ in 0..2 {
            let (shared, cal) = sample_ribbon(&p).unwrap();
            assert_eq!(shared.mesh.nodes, own.mesh.nodes);
            assert_eq!(shared.model.base, own.model.base);
            assert_eq!(cal.stretch_raw, own_cal.stretch_raw);
            assert_eq!(cal.bend, own_cal.bend);
            assert_eq!(shared.elasticity, own.elasticity);
        }
    }

    #[test]
    fn only_samples_with_the_same_mesh_parameters_share() {
        let p = SampleParams {
            seed: 12,
            stretch: StretchModel::Cst,
            ..light()
        };
        let (a, a_cal) = sample_ribbon(&p).unwrap();
        // Another ribbon on the same mesh: same mesh and calibration, its
        // own bending modulus and tension.
        let thinner = SampleParams {
            h_over_w: 0.5 * p.h_over_w,
            tension: 2.0 * p.tension,
            ..p.clone()
        };
        let (b, b_cal) = sample_ribbon(&thinner).unwrap();
        assert_eq!(b.mesh.nodes, a.mesh.nodes);
        assert_eq!(b_cal.stretch_raw, a_cal.stretch_raw);
        assert_eq!(b.tension, 2.0 * a.tension);
        assert!((b.elasticity.bending_modulus - 0.25 * a.elasticity.bending_modulus).abs() < 1e-15);
        // A mesh parameter changed: a mesh of its own.
        let finer = SampleParams {
            nodes: 2 * p.nodes,
            ..p.clone()
        };
        let finer_mesh = sample_ribbon(&finer).unwrap().0.mesh;
        assert!(finer_mesh.nodes.len() > a.mesh.nodes.len());
        // A calibration parameter changed: CST's modulus depends on nu.
        let softer = SampleParams {
            poisson: 0.25,
            ..p.clone()
        };
        let (c, c_cal) = sample_ribbon(&softer).unwrap();
        assert_eq!(c.mesh.nodes, a.mesh.nodes);
        assert_ne!(c_cal.stretch_raw, a_cal.stretch_raw);
    }
}
