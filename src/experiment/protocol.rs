//! The twist protocol of one sample: build the mesh and calibrated model,
//! then raise the twist step by step at fixed tension, solving for
//! equilibrium at each step (quasi-static continuation).

use std::time::Instant;

use super::calibration::{measure_bending, measure_stretch, BendCalibration, StretchCalibration};
use super::observables::{bins_for, centreline_stress, stress_profile, StressProfile};
use super::params::{ParamError, SampleParams};
use crate::mechanics::ribbon::{Elasticity, Ribbon};
use crate::mechanics::StretchModel;
use crate::mesh::{Mesh, MeshError, MeshSpec};
use crate::solver::newton::{minimize, NewtonSettings, NewtonWorkspace, Termination};
use crate::units;

/// One finished twist step.
#[derive(Debug, Clone, serde::Serialize)]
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
    pub amplitude: f64,
    /// Which branch: `helicoid`, `onset` (refinement of the onset) or `wrinkled`.
    pub branch: &'static str,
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
    #[error("equilibrium failed at step {step} (alpha = {alpha:.4}, eta = {eta:.5}): {termination:?} after {iterations} Newton iterations, |grad| = {gradient_norm:.3e}")]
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
    /// Calibration failed.
    #[error("calibration: {0}")]
    Calibration(String),
}

/// The scaled mesh of a sample (`W = 1`). The rods grip strips one row
/// deep at each end, so the mesh is made longer by those strips: the free
/// length between the clamps is the sample's `L` (to a fraction of a
/// spacing, as the strip depth follows the spacing the generator picks).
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
    Ok(mesh)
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
/// calling `on_step` after each converged step.
pub fn run_twist(
    p: &SampleParams,
    mut on_step: impl FnMut(&StepRecord),
) -> Result<TwistRun, SampleError> {
    p.validate()?;
    let start = Instant::now();
    let mesh = sample_mesh(p)?;
    let (mut ribbon, calibration) = calibrated_ribbon(p, mesh)?;
    let settings = newton_settings(&ribbon);
    let mut ws = NewtonWorkspace::new(&ribbon.model, faer::Par::Seq)
        .map_err(|e| SampleError::Calibration(e.to_string()))?;
    let l = ribbon.length();
    let n_steps = (p.alpha_max / p.alpha_step).ceil() as usize;
    let mut q = ribbon.helicoid();
    let mut steps = Vec::with_capacity(n_steps + 1);
    for step in 0..=n_steps {
        let t0 = Instant::now();
        let alpha = (step as f64 * p.alpha_step).min(p.alpha_max);
        let theta = units::theta_for_alpha(alpha, p.tension, 1.0, l);
        let dtheta = theta - ribbon.theta;
        q = ribbon.rotate_by(&q, dtheta);
        ribbon.set_twist(theta);
        let report = minimize(&ribbon.model, &mut q, &settings, &mut ws);
        let eta = units::eta(theta, 1.0, l);
        if !report.converged() {
            return Err(SampleError::Solve {
                step,
                alpha,
                eta,
                termination: report.termination,
                iterations: report.iterations,
                gradient_norm: report.gradient_norm,
            });
        }
        let mut profile = stress_profile(
            &ribbon,
            &q,
            bins_for(ribbon.mesh.width, ribbon.mesh.spacing),
        );
        profile.sigma_yy.iter_mut().for_each(|s| *s /= p.tension);
        let sigma0_over_t = centreline_stress(&ribbon, &q) / p.tension;
        let record = StepRecord {
            step,
            eta,
            alpha,
            energy_stretch: report.energy.stretch,
            energy_bend: report.energy.bend,
            energy_total: report.energy.total(),
            extension: q[ribbon.rod] / l,
            newton_iterations: report.iterations,
            regularized_iterations: report.regularized,
            gradient_norm: report.gradient_norm,
            sigma0_over_t,
            min_eigenvalue: None,
            stable: None,
            amplitude: super::wrinkles::amplitude(&ribbon.mesh, l, &ribbon.wrinkle_deflection(&q))
                / p.h_over_w,
            branch: "helicoid",
            wall_s: t0.elapsed().as_secs_f64(),
            profile,
        };
        on_step(&record);
        steps.push(record);
    }
    Ok(TwistRun {
        nodes: ribbon.mesh.nodes.len(),
        unknowns: ribbon.model.n_unknowns,
        calibration,
        steps,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
