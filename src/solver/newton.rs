//! Newton's method with a backtracking (Armijo) line search on the energy.
//!
//! Each iteration assembles the gradient and Hessian, factorises with the
//! reused symbolic Cholesky, solves, checks the residual and backtracks on
//! the energy. When the Hessian is not positive definite (past a buckling
//! point, or far from equilibrium), the exact Hessian plus a diagonal shift
//! grown until the factorisation succeeds gives the step (on a symmetric
//! saddle such as the helicoid past its onset this stays close to a Newton
//! step, so convergence stays fast); past a large shift the projected
//! (positive semi-definite) element Hessians are used instead. Every step is
//! a descent direction and the line search never accepts an uphill step
//! beyond round-off.

use std::time::Instant;

use faer::Par;

use super::linear::{FactorError, SparseCholesky};
use crate::mechanics::assembly::{EnergyParts, Model};

/// Newton settings, built argmin-style: `NewtonSettings::default().gradient_tolerance(1e-10)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when the largest gradient component is at most this.
    pub gradient_tolerance: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Backtracking halvings before the line search gives up.
    pub max_backtracks: usize,
    /// Use the line search (off = full Newton steps, for stability studies).
    pub line_search: bool,
    /// Relative linear residual `|H p + g| / |g|` above which a solve is refined.
    pub residual_tolerance: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            gradient_tolerance: 1e-10,
            max_iterations: 60,
            armijo: 1e-4,
            max_backtracks: 40,
            line_search: true,
            residual_tolerance: 1e-8,
        }
    }
}

impl NewtonSettings {
    /// Set the gradient tolerance.
    pub fn gradient_tolerance(mut self, tol: f64) -> Self {
        self.gradient_tolerance = tol;
        self
    }
    /// Set the iteration cap.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }
    /// Turn the line search on or off.
    pub fn line_search(mut self, on: bool) -> Self {
        self.line_search = on;
        self
    }
}

/// Why Newton stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// Gradient below tolerance.
    Converged,
    /// Iteration cap reached.
    MaxIterations,
    /// No step along the search direction decreased the energy.
    Stalled,
    /// The energy or gradient became NaN or infinite.
    NonFinite,
    /// Even the shifted Hessian could not be factorised.
    FactorizationFailed,
}

/// Wall time spent in each part of the iterations, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Gradient and Hessian assembly.
    pub assembly: f64,
    /// Numeric Cholesky factorisations (including failed attempts).
    pub factorization: f64,
    /// Triangular solves and residual checks.
    pub solve: f64,
    /// Energy evaluations of the line search.
    pub line_search: f64,
}

/// The outcome of one minimisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonReport {
    /// Why it stopped.
    pub termination: Termination,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Iterations whose Hessian had to be projected and shifted.
    pub regularized: usize,
    /// Final largest gradient component.
    pub gradient_norm: f64,
    /// Final energy.
    pub energy: EnergyParts,
    /// Largest relative linear residual seen.
    pub max_residual: f64,
    /// Time split.
    pub timings: Timings,
}

impl NewtonReport {
    /// Whether the minimisation converged.
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }
}

/// Buffers and the reusable factorisation for one model's pattern.
pub struct NewtonWorkspace {
    chol: SparseCholesky,
    grad: Vec<f64>,
    hess: Vec<f64>,
    step: Vec<f64>,
    trial: Vec<f64>,
    residual: Vec<f64>,
    last_shift: f64,
}

impl NewtonWorkspace {
    /// Analyse the model's pattern once.
    pub fn new(model: &Model, par: Par) -> Result<Self, FactorError> {
        let n = model.n_unknowns;
        Ok(NewtonWorkspace {
            chol: SparseCholesky::analyze(model.pattern(), par)?,
            grad: vec![0.0; n],
            hess: vec![0.0; model.pattern().nnz()],
            step: vec![0.0; n],
            trial: vec![0.0; n],
            residual: vec![0.0; n],
            last_shift: 0.0,
        })
    }

    /// The sparse factorisation (for stability checks on the last Hessian).
    pub fn cholesky(&mut self) -> &mut SparseCholesky {
        &mut self.chol
    }

    /// Gradient at the last assembled point.
    pub fn gradient(&self) -> &[f64] {
        &self.grad
    }

    /// Hessian values (lower triangle) at the last assembled point.
    pub fn hessian(&self) -> &[f64] {
        &self.hess
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(
        0.0,
        |m, x| if x.is_nan() { f64::NAN } else { m.max(x.abs()) },
    )
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimise the model's energy from `q` (updated in place).
pub fn minimize(
    model: &Model,
    q: &mut [f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
) -> NewtonReport {
    let mut timings = Timings::default();
    let mut regularized = 0;
    let mut max_residual: f64 = 0.0;
    let pattern = model.pattern();
    let mut iterations = 0;
    loop {
        let t = Instant::now();
        let energy = model.assemble(q, false, &mut ws.grad, &mut ws.hess);
        timings.assembly += t.elapsed().as_secs_f64();
        let gnorm = inf_norm(&ws.grad);
        let report =
            |termination, gradient_norm, energy, iterations, regularized, max_residual, timings| {
                NewtonReport {
                    termination,
                    iterations,
                    regularized,
                    gradient_norm,
                    energy,
                    max_residual,
                    timings,
                }
            };
        if !gnorm.is_finite() || !energy.total().is_finite() {
            return report(
                Termination::NonFinite,
                gnorm,
                energy,
                iterations,
                regularized,
                max_residual,
                timings,
            );
        }
        if gnorm <= settings.gradient_tolerance {
            return report(
                Termination::Converged,
                gnorm,
                energy,
                iterations,
                regularized,
                max_residual,
                timings,
            );
        }
        if iterations >= settings.max_iterations {
            return report(
                Termination::MaxIterations,
                gnorm,
                energy,
                iterations,
                regularized,
                max_residual,
                timings,
            );
        }
        iterations += 1;

        // Factorise; on failure add a diagonal shift (starting from the last one
        // that worked), and past a large shift fall back to projected element Hessians.
        let t = Instant::now();
        let mut ok = ws.chol.factorize(&ws.hess).is_ok();
        if !ok {
            regularized += 1;
            let scale =
                pattern.diag.iter().map(|&s| ws.hess[s].abs()).sum::<f64>() / pattern.n() as f64;
            let scale = scale.max(f64::MIN_POSITIVE);
            let mut shift = (0.1 * ws.last_shift).max(1e-10 * scale);
            let mut applied = 0.0;
            let mut projected = false;
            for _ in 0..60 {
                if !projected && shift > 1e-2 * scale {
                    // Far from any equilibrium: positive semi-definite element Hessians.
                    let t_asm = Instant::now();
                    model.assemble(q, true, &mut ws.grad, &mut ws.hess);
                    timings.assembly += t_asm.elapsed().as_secs_f64();
                    projected = true;
                    applied = 0.0;
                    shift = 1e-8 * scale;
                }
                for &s in &pattern.diag {
                    ws.hess[s] += shift - applied;
                }
                applied = shift;
                if ws.chol.factorize(&ws.hess).is_ok() {
                    ok = true;
                    if !projected {
                        ws.last_shift = shift;
                    }
                    break;
                }
                shift *= 4.0;
            }
        }
        timings.factorization += t.elapsed().as_secs_f64();
        if !ok {
            return report(
                Termination::FactorizationFailed,
                gnorm,
                energy,
                iterations,
                regularized,
                max_residual,
                timings,
            );
        }

        // Solve H p = -g, check the residual, refine once if needed.
        let t = Instant::now();
        for (s, g) in ws.step.iter_mut().zip(&ws.grad) {
            *s = -g;
        }
        ws.chol.solve_in_place(&mut ws.step);
        let gl2 = dot(&ws.grad, &ws.grad).sqrt();
        let mut rel = f64::INFINITY;
        for _ in 0..2 {
            pattern.sym_mul(&ws.hess, &ws.step, &mut ws.residual);
            for (r, g) in ws.residual.iter_mut().zip(&ws.grad) {
                *r += g;
            }
            rel = dot(&ws.residual, &ws.residual).sqrt() / gl2;
            if rel <= settings.residual_tolerance {
                break;
            }
            for r in ws.residual.iter_mut() {
                *r = -*r;
            }
            ws.chol.solve_in_place(&mut ws.residual);
            for (s, r) in ws.step.iter_mut().zip(&ws.residual) {
                *s += r;
            }
        }
        max_residual = max_residual.max(rel);
        timings.solve += t.elapsed().as_secs_f64();

        let mut slope = dot(&ws.grad, &ws.step);
        if slope.is_nan() || slope >= 0.0 {
            // Not a descent direction (should not happen with a positive definite solve): steepest descent.
            for (s, g) in ws.step.iter_mut().zip(&ws.grad) {
                *s = -g;
            }
            slope = -gl2 * gl2;
        }

        // Backtracking line search on the energy.
        let t = Instant::now();
        let e0 = energy.total();
        let magnitude = energy.stretch.abs() + energy.bend.abs() + energy.load.abs();
        let mut alpha = 1.0;
        let mut accepted = false;
        let tries = if settings.line_search {
            settings.max_backtracks
        } else {
            1
        };
        for _ in 0..tries {
            for ((tq, qi), si) in ws.trial.iter_mut().zip(q.iter()).zip(&ws.step) {
                *tq = qi + alpha * si;
            }
            let e = model.energy(&ws.trial).total();
            let roundoff = 1e-14 * magnitude;
            if !settings.line_search
                || (e.is_finite() && e <= e0 + settings.armijo * alpha * slope + roundoff)
            {
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        timings.line_search += t.elapsed().as_secs_f64();
        if !accepted {
            return report(
                Termination::Stalled,
                gnorm,
                energy,
                iterations,
                regularized,
                max_residual,
                timings,
            );
        }
        q.copy_from_slice(&ws.trial);
    }
}
