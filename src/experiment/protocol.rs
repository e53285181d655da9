//! The twist protocol of one sample: build the mesh and calibrated model,
//! then raise the twist step by step at fixed tension, solving for
//! equilibrium at each step (quasi-static continuation).

use std::time::Instant;

use serde::Deserialize;

use super::calibration::{measure_bending, measure_stretch, BendCalibration, StretchCalibration};
use super::observables::StressProfile;
use super::params::{ParamError, SampleParams};
use super::sample::Stepper;
use crate::mechanics::ribbon::{Elasticity, Ribbon};
use crate::mechanics::StretchModel;
use crate::mesh::{Mesh, MeshError, MeshSpec};
use crate::solver::newton::{NewtonSettings, Termination};
use crate::solver::FailureClass;
use crate::units;

/// The branches a step can be on (the values of [`StepRecord::branch`]):
/// `dynamic` is every sampled state of a time-integrated sample.
pub const BRANCHES: [&str; 4] = ["helicoid", "onset", "wrinkled", "dynamic"];

/// A branch name, one of [`BRANCHES`]. An alias rather than `&'static str`
/// written out: serde's derive treats a literal `&str` field as borrowed
/// from the input, which would tie a decoded [`StepRecord`] (a checkpoint's
/// steps) to the lifetime of its bytes.
pub type Branch = &'static str;

/// Read a branch name back as one of [`BRANCHES`] (a checkpoint's steps).
fn branch_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Branch, D::Error> {
    let name = String::deserialize(d)?;
    BRANCHES
        .iter()
        .copied()
        .find(|b| *b == name)
        .ok_or_else(|| serde::de::Error::custom(format!("unknown branch `{name}`")))
}

/// One finished twist step.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// Step number (0 = untwisted).
    pub step: usize,
    /// `eta = theta W / L`.
    pub eta: f64,
    /// `alpha = eta^2 / T`.
    pub alpha: f64,
    /// Stretching energy (units of `E h W^2`).
    pub energy_stretch: f64,
    /// Bending energy (units of `E h W^2`).
    pub energy_bend: f64,
    /// Total potential energy including the load.
    pub energy_total: f64,
    /// End-to-end extension `u / L` of the rods.
    pub extension: f64,
    /// Newton iterations of this step.
    pub newton_iterations: usize,
    /// Iterations that needed the regularised Hessian.
    pub regularized_iterations: usize,
    /// Final largest gradient component.
    pub gradient_norm: f64,
    /// Centreline `<sigma_yy(0)>_y / T`.
    pub sigma0_over_t: f64,
    /// Smallest eigenvalue of `H v = lambda M v` (when computed).
    pub min_eigenvalue: Option<f64>,
    /// Whether the equilibrium is stable (Hessian positive definite), when checked.
    pub stable: Option<bool>,
    /// Largest symmetry-breaking out-of-helicoid deflection over the middle
    /// half (see `Ribbon::wrinkle_deflection`), in units of `h`.
    #[serde(rename = "amplitude_over_h")]
    pub amplitude: f64,
    /// Which branch: `helicoid`, `onset` (refinement of the onset) or `wrinkled`.
    #[serde(deserialize_with = "branch_name")]
    pub branch: Branch,
    /// Wall time of the step in seconds.
    pub wall_s: f64,
    /// The stress profile, `sigma_yy / T` at bin centres `x / W`.
    pub profile: StressProfile,
}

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

/// Why a sample failed.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// A parameter is out of range.
    #[error("invalid parameter: {0}")]
    Params(#[from] ParamError),
    /// The mesh could not be built.
    #[error("mesh: {0}")]
    Mesh(#[from] MeshError),
    /// The equilibrium solve failed at some twist.
    #[error("{class}: equilibrium failed at step {step} (alpha = {alpha:.4}, eta = {eta:.5}): {termination:?} after {iterations} Newton iterations, |grad| = {gradient_norm:.3e}", class = termination.failure_class())]
    Solve {
        /// Step number.
        step: usize,
        /// Confinement.
        alpha: f64,
        /// Twist strain.
        eta: f64,
        /// How Newton stopped.
        termination: Termination,
        /// Iterations taken.
        iterations: usize,
        /// Final gradient norm.
        gradient_norm: f64,
    },
    /// A time step of a dynamic sample failed.
    #[error("{class}: {method} time step {step} failed at t = {time:.6e} t0 (alpha = {alpha:.4}, eta = {eta:.5}, dt = {dt:.4e} t0): {reason}")]
    Dynamics {
        /// Failure class.
        class: FailureClass,
        /// `implicit` or `explicit`.
        method: &'static str,
        /// Time steps taken before the failing one.
        step: usize,
        /// Time at the start of the failing step (units of `t0`).
        time: f64,
        /// Confinement there.
        alpha: f64,
        /// Twist strain there.
        eta: f64,
        /// Step size.
        dt: f64,
        /// What happened.
        reason: String,
    },
    /// The stability analysis found no factorisable shift of the Hessian.
    #[error("factorization_failed: stability analysis at alpha = {alpha:.4}: no shift made the Hessian factorisable")]
    Stability {
        /// Confinement.
        alpha: f64,
    },
    /// Calibration failed.
    #[error("calibration: {0}")]
    Calibration(String),
    /// A resumed state does not belong to this sample.
    #[error("resume: {0}")]
    Resume(String),
}

impl SampleError {
    /// The failure class of a method's failure (`None` for bad parameters,
    /// meshes, calibrations and checkpoints, which are not the method's).
    /// The error's message starts with the class word and `": "`.
    pub fn class(&self) -> Option<FailureClass> {
        match self {
            SampleError::Solve { termination, .. } => Some(termination.failure_class()),
            SampleError::Dynamics { class, .. } => Some(*class),
            SampleError::Stability { .. } => Some(FailureClass::FactorizationFailed),
            _ => None,
        }
    }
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

/// The finished twist protocol.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TwistRun {
    /// Nodes of the mesh actually built.
    pub nodes: usize,
    /// Unknowns of the equilibrium problem.
    pub unknowns: usize,
    /// Calibration on the mesh.
    pub calibration: Calibration,
    /// Every step.
    pub steps: Vec<StepRecord>,
    /// Total wall time in seconds.
    pub wall_s: f64,
}

/// Twist the ribbon from 0 to `alpha_max` in increments of `alpha_step`,
/// calling `on_step` after each converged step. The same solve and
/// measurement as the full sample's helicoid steps (`sample::Stepper`),
/// without the stability analysis.
pub fn run_twist(
    p: &SampleParams,
    mut on_step: impl FnMut(&StepRecord),
) -> Result<TwistRun, SampleError> {
    let start = Instant::now();
    let (mut s, calibration) = Stepper::new(p)?;
    let n_steps = (p.alpha_max / p.alpha_step).ceil() as usize;
    let mut q = s.ribbon.helicoid();
    for step in 0..=n_steps {
        let t0 = Instant::now();
        let alpha = (step as f64 * p.alpha_step).min(p.alpha_max);
        let (qn, report) = s.solve(alpha, &q)?;
        let record = s.record(alpha, &qn, &report, None, "helicoid", t0);
        on_step(&record);
        q = qn;
    }
    Ok(TwistRun {
        nodes: s.ribbon.mesh.nodes.len(),
        unknowns: s.ribbon.model.n_unknowns,
        calibration,
        steps: s.steps,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
