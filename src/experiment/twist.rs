//! The bare twist protocol (no stability analysis): raise the twist in
//! steps of `alpha_step` from 0 to `alpha_max`, one equilibrium each. The
//! physics tests use it for the helicoid and its stress profile.

use std::time::Instant;

use super::error::SampleError;
use super::params::SampleParams;
use super::result::StepRecord;
use super::setup::Calibration;
use super::stepper::{Stability, Stepper};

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
        let record = s.record(alpha, &qn, &report, Stability::default(), "helicoid", t0);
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
