//! Why a sample failed, with the failure class of the method's failures.

use super::params::ParamError;
use crate::mesh::MeshError;
use crate::solver::newton::Termination;
use crate::solver::FailureClass;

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
    /// The strip's analysis (`method = "continuum"`) found no onset it
    /// could trust (`crate::lsa::LsaError`).
    #[error("continuum: {0}")]
    Continuum(String),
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
