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
//! beyond round-off. Each trial shift costs a factorisation, so a run of
//! indefinite iterates (a wrinkled branch crossing a non-convex stretch of
//! its soft valley) starts its trials from a quarter of the previous
//! iterate's shift, and skips the exact factorisation where it would fail
//! anyway ([`Shifted`]).

use std::time::Instant;

use faer::Par;

use super::linear::{FactorError, SparseCholesky};
use crate::mechanics::assembly::{EnergyParts, Model, Pattern};
use crate::mechanics::symmetry::Reflection;
use crate::work::{count, Op};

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
    /// Give up ([`Termination::Stagnated`]) when the gradient has not
    /// halved its best value in this many iterations: for attempts that
    /// are retried closer anyway (a start outside Newton's basin, beside a
    /// singular Hessian, wanders at a nearly constant gradient). `None`:
    /// never.
    pub stagnation_window: Option<usize>,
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
            stagnation_window: None,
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
    /// Give up after `n` iterations without halving the best gradient.
    pub fn stagnation_window(mut self, n: Option<usize>) -> Self {
        self.stagnation_window = n;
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
    /// Gradient below tolerance, or within `1e3` of it with the Newton
    /// decrement below the energy's round-off (the floor of the gradient).
    Converged,
    /// Iteration cap reached.
    MaxIterations,
    /// The gradient did not halve in [`NewtonSettings::stagnation_window`] iterations.
    Stagnated,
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
    /// Iterations that took the exact step of an indefinite Hessian
    /// (`L D L^T`, symmetric subspace only).
    pub indefinite: usize,
    /// Final largest gradient component.
    pub gradient_norm: f64,
    /// Final energy.
    pub energy: EnergyParts,
    /// Largest relative linear residual seen.
    pub max_residual: f64,
    /// Time split.
    pub timings: Timings,
    /// Negative eigenvalues of the Hessian at the last iterate, from its
    /// unregularised factorisation (0 after a Cholesky; the pivots of
    /// `L D L^T` in the symmetric subspace), which the workspace then
    /// still holds (`NewtonWorkspace::cholesky`): the stability of the
    /// equilibrium, and a factor for tangent solves, at no extra cost.
    /// `None` when the last iteration was regularised or none was taken.
    pub inertia: Option<usize>,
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
    symmetry: Option<Reflection>,
    inertia: Option<Inertia>,
}

/// A diagonal quadratic added to the model's energy,
/// `1/2 sum_i w_i (q_i - c_i)^2`: the inertia term of an implicit time
/// step's incremental potential (`w = M (1 + c dt) / dt^2`, `c` the
/// predicted position; see `solver::dynamics`). It adds `w` to the
/// Hessian's diagonal, so for small steps the system is positive definite.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertia {
    /// Weight per unknown.
    pub weight: Vec<f64>,
    /// Centre per unknown.
    pub centre: Vec<f64>,
}

impl Inertia {
    fn energy(&self, q: &[f64]) -> f64 {
        self.weight
            .iter()
            .zip(&self.centre)
            .zip(q)
            .map(|((w, c), x)| 0.5 * w * (x - c) * (x - c))
            .sum()
    }

    /// Add the gradient.
    fn add_gradient(&self, q: &[f64], grad: &mut [f64]) {
        for (i, ((w, c), x)) in self.weight.iter().zip(&self.centre).zip(q).enumerate() {
            grad[i] += w * (x - c);
        }
    }

    /// Add the gradient and the Hessian diagonal.
    fn add_derivatives(&self, q: &[f64], pattern: &Pattern, grad: &mut [f64], hess: &mut [f64]) {
        for (i, ((w, c), x)) in self.weight.iter().zip(&self.centre).zip(q).enumerate() {
            grad[i] += w * (x - c);
            hess[pattern.diag[i]] += w;
        }
    }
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
            symmetry: None,
            inertia: None,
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

    /// The last Hessian and the factorisation together (a split borrow, so
    /// a stability check can refactorise without copying the Hessian).
    pub fn hessian_and_cholesky(&mut self) -> (&[f64], &mut SparseCholesky) {
        (&self.hess, &mut self.chol)
    }

    /// Restrict the following minimisations to the subspace invariant under
    /// `symmetry` (`None` lifts the restriction).
    pub fn restrict_to(&mut self, symmetry: Option<Reflection>) {
        self.symmetry = symmetry;
    }

    /// The diagonal shift that last made the regularised Hessian factorisable
    /// (the next regularisation starts from a tenth of it). It carries over
    /// from one minimisation to the next, so it is part of a resumable state:
    /// a run restored with [`NewtonWorkspace::set_regularization_shift`]
    /// takes exactly the steps an uninterrupted one would.
    pub fn regularization_shift(&self) -> f64 {
        self.last_shift
    }

    /// Restore [`NewtonWorkspace::regularization_shift`].
    pub fn set_regularization_shift(&mut self, shift: f64) {
        self.last_shift = shift;
    }

    /// Add an inertia term to the energy the following minimisations see
    /// (`None` removes it). The report's energy parts stay the model's.
    pub fn set_inertia(&mut self, inertia: Option<Inertia>) {
        self.inertia = inertia;
    }

    /// The inertia term, if any (to update its centre in place each step).
    pub fn inertia_mut(&mut self) -> Option<&mut Inertia> {
        self.inertia.as_mut()
    }

    /// The symmetry the minimisations are restricted to, if any.
    pub fn symmetry(&self) -> Option<&Reflection> {
        self.symmetry.as_ref()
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

/// Relative round-off of the energy under which a Newton step's predicted
/// decrease means the iterate cannot improve (the line search's tolerance
/// is `1e-14` of the energy's magnitude).
const ROUNDOFF_DECREMENT: f64 = 1e-13;

/// A stalled line search at the round-off floor counts as converged when the
/// gradient is within this factor of its tolerance.
const FLOOR_GRADIENT_FACTOR: f64 = 1e3;

/// Below this relative size of the predicted decrease the energy cannot
/// judge a step (its evaluation noise on `1e5` terms reaches a few `1e-14`
/// of its magnitude): the full Newton step is then taken when it halves the
/// gradient. Without this, thin ribbons on large meshes (h/W 0.0025, 17 000
/// nodes, at a saddle past the onset) stagnated at `|g| ~ 5e-10`,
/// backtracking on energy noise for 60 iterations (measured).
const ENERGY_BLIND_DECREMENT: f64 = 1e-11;

/// Counters of one minimisation, turned into its report when it stops.
#[derive(Default)]
struct Tally {
    iterations: usize,
    /// Smallest gradient seen (halving steps only) and the iteration it was seen at.
    best_gradient: (f64, usize),
    regularized: usize,
    indefinite: usize,
    max_residual: f64,
    timings: Timings,
    inertia: Option<usize>,
    /// The previous iteration's regularisation, if it had one.
    shifted: Option<Shifted>,
}

/// A regularised iteration's diagonal shift, and whether it had to grow
/// past its first trial (the Hessian is getting more indefinite, not less).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Shifted {
    shift: f64,
    grew: bool,
}

impl Shifted {
    /// The first shift to try at an iterate after `previous`: a quarter of
    /// its shift if it was regularised (in a run of indefinite iterates the
    /// shift they need changes by a few times from one to the next), else a
    /// tenth of `last`, the last shift that worked in any minimisation.
    fn first_trial(previous: Option<Shifted>, last: f64) -> f64 {
        match previous {
            Some(p) => 0.25 * p.shift,
            None => 0.1 * last,
        }
    }

    /// Whether the exact (unshifted) factorisation is worth trying after
    /// `previous`: not when its shift had to grow, as the next iterate is
    /// then indefinite too, mostly (7 times out of 10 on the wrinkled
    /// branch of the 11 250-node reference sample, measured), and its
    /// failed factorisation would be wasted.
    fn exact_worth_trying(previous: Option<Shifted>) -> bool {
        !previous.is_some_and(|p| p.grew)
    }
}

impl Tally {
    fn finish(
        &self,
        termination: Termination,
        gradient_norm: f64,
        energy: EnergyParts,
    ) -> NewtonReport {
        NewtonReport {
            termination,
            iterations: self.iterations,
            regularized: self.regularized,
            indefinite: self.indefinite,
            gradient_norm,
            energy,
            max_residual: self.max_residual,
            timings: self.timings,
            inertia: self.inertia,
        }
    }
}

/// Solve `H p = -g` into `ws.step` with the current factorisation, check the
/// residual and refine (at most twice); returns the relative residual.
fn newton_step(pattern: &Pattern, settings: &NewtonSettings, ws: &mut NewtonWorkspace) -> f64 {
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
    rel
}

/// Factorise `H` plus a diagonal shift grown fourfold until it succeeds
/// (from [`Shifted::first_trial`]), and past a large shift the projected
/// element Hessians. Returns whether a factorisation succeeded.
fn factorize_regularized(
    model: &Model,
    q: &[f64],
    ws: &mut NewtonWorkspace,
    tally: &mut Tally,
    previous: Option<Shifted>,
) -> bool {
    let pattern = model.pattern();
    let scale = pattern.diag.iter().map(|&s| ws.hess[s].abs()).sum::<f64>() / pattern.n() as f64;
    let scale = scale.max(f64::MIN_POSITIVE);
    let mut shift = Shifted::first_trial(previous, ws.last_shift).max(1e-10 * scale);
    let start = shift;
    let mut applied = 0.0;
    let mut projected = false;
    for _ in 0..60 {
        if !projected && shift > 1e-2 * scale {
            // Far from any equilibrium: positive semi-definite element Hessians.
            let t_asm = Instant::now();
            model.assemble(q, true, &mut ws.grad, &mut ws.hess);
            if let Some(inertia) = &ws.inertia {
                inertia.add_derivatives(q, pattern, &mut ws.grad, &mut ws.hess);
            }
            tally.timings.assembly += t_asm.elapsed().as_secs_f64();
            projected = true;
            applied = 0.0;
            shift = 1e-8 * scale;
        }
        for &s in &pattern.diag {
            ws.hess[s] += shift - applied;
        }
        applied = shift;
        if ws.chol.factorize(&ws.hess).is_ok() {
            if !projected {
                ws.last_shift = shift;
                tally.shifted = Some(Shifted {
                    shift,
                    grew: shift > start,
                });
            }
            return true;
        }
        shift *= 4.0;
    }
    false
}

/// Minimise the model's energy from `q` (updated in place).
///
/// With a symmetry set on the workspace ([`NewtonWorkspace::restrict_to`]),
/// `q` and every step are symmetrised, and an indefinite Hessian is first
/// factorised as it is (`L D L^T`): inside the symmetric subspace the exact
/// Newton step is still a descent direction when only symmetry-breaking
/// modes are unstable, and Newton converges quadratically onto the saddle.
/// Only if that step fails (inaccurate solve, or not a descent direction)
/// does the shifted Hessian take over.
pub fn minimize(
    model: &Model,
    q: &mut [f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
) -> NewtonReport {
    let mut tally = Tally {
        best_gradient: (f64::INFINITY, 0),
        ..Tally::default()
    };
    count(Op::Equilibrium);
    if let Some(sym) = &ws.symmetry {
        sym.symmetrize(q);
    }
    loop {
        let at = assemble(model, q, ws, &mut tally);
        let gnorm = inf_norm(&ws.grad);
        if let Some(stop) = stop_before_step(settings, &tally, &at, gnorm) {
            return tally.finish(stop, gnorm, at.energy);
        }
        if gnorm < 0.5 * tally.best_gradient.0 {
            tally.best_gradient = (gnorm, tally.iterations);
        }
        tally.iterations += 1;
        count(Op::NewtonIteration);
        if !search_direction(model, q, settings, ws, &mut tally) {
            return tally.finish(Termination::FactorizationFailed, gnorm, at.energy);
        }
        let slope = descent_slope(ws);

        // At the round-off floor the gradient cannot fall further: the
        // predicted decrease of the Newton step (half the decrement) is
        // below the energy's round-off. Converged, if the gradient is near
        // its tolerance.
        if -0.5 * slope <= ROUNDOFF_DECREMENT * at.magnitude
            && gnorm <= FLOOR_GRADIENT_FACTOR * settings.gradient_tolerance
        {
            return tally.finish(Termination::Converged, gnorm, at.energy);
        }
        if !line_search(model, q, settings, ws, &mut tally, &at, gnorm, slope) {
            return tally.finish(Termination::Stalled, gnorm, at.energy);
        }
    }
}

/// The energy at an iterate, with the inertia term's share.
struct Iterate {
    /// The model's energy parts.
    energy: EnergyParts,
    /// The inertia term (0 without one).
    kinetic: f64,
    /// Sum of the parts' magnitudes: the scale of the energy's round-off.
    magnitude: f64,
}

/// Assemble the gradient and Hessian at `q` (with the inertia term, if any)
/// into the workspace.
fn assemble(model: &Model, q: &[f64], ws: &mut NewtonWorkspace, tally: &mut Tally) -> Iterate {
    let t = Instant::now();
    let energy = model.assemble(q, false, &mut ws.grad, &mut ws.hess);
    let kinetic = match &ws.inertia {
        Some(inertia) => {
            inertia.add_derivatives(q, model.pattern(), &mut ws.grad, &mut ws.hess);
            inertia.energy(q)
        }
        None => 0.0,
    };
    tally.timings.assembly += t.elapsed().as_secs_f64();
    let magnitude = energy.stretch.abs() + energy.bend.abs() + energy.load.abs() + kinetic;
    Iterate {
        energy,
        kinetic,
        magnitude,
    }
}

/// Why to stop at an assembled iterate before taking a step, if at all.
fn stop_before_step(
    settings: &NewtonSettings,
    tally: &Tally,
    at: &Iterate,
    gnorm: f64,
) -> Option<Termination> {
    if !gnorm.is_finite() || !(at.energy.total() + at.kinetic).is_finite() {
        Some(Termination::NonFinite)
    } else if gnorm <= settings.gradient_tolerance {
        Some(Termination::Converged)
    } else if tally.iterations >= settings.max_iterations {
        Some(Termination::MaxIterations)
    } else if settings.stagnation_window.is_some_and(|w| {
        gnorm >= 0.5 * tally.best_gradient.0 && tally.iterations - tally.best_gradient.1 >= w
    }) {
        Some(Termination::Stagnated)
    } else {
        None
    }
}

/// Factorise and solve into `ws.step`: the exact Hessian (Cholesky; in the
/// symmetric subspace `L D L^T`, which also takes an indefinite one), else
/// the regularised Hessian. In the full space the exact attempt is skipped
/// after an iterate whose shift had to grow ([`Shifted::exact_worth_trying`]).
/// Returns whether a factorisation succeeded.
fn search_direction(
    model: &Model,
    q: &[f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
    tally: &mut Tally,
) -> bool {
    let pattern = model.pattern();
    let previous = tally.shifted.take();
    // In the symmetric subspace the exact step is the saddle's: always try it.
    let try_exact = ws.symmetry.is_some() || Shifted::exact_worth_trying(previous);
    let t = Instant::now();
    let factored = try_exact
        && if ws.symmetry.is_some() {
            ws.chol.factorize_indefinite(&ws.hess).is_ok()
        } else {
            ws.chol.factorize(&ws.hess).is_ok()
        };
    tally.timings.factorization += t.elapsed().as_secs_f64();
    let mut rel = f64::INFINITY;
    let mut have_step = false;
    tally.inertia = None;
    if factored {
        let t = Instant::now();
        rel = newton_step(pattern, settings, ws);
        if let Some(sym) = &ws.symmetry {
            sym.symmetrize(&mut ws.step);
        }
        tally.timings.solve += t.elapsed().as_secs_f64();
        let negative = ws.chol.negative_pivots().unwrap_or(0);
        // An indefinite step is taken only where it is accurate and
        // goes downhill inside the subspace.
        have_step = negative == 0
            || (rel <= 1e3 * settings.residual_tolerance && dot(&ws.grad, &ws.step) < 0.0);
        if have_step {
            tally.inertia = Some(negative);
            tally.indefinite += usize::from(negative > 0);
        }
    }
    if !have_step {
        tally.regularized += 1;
        let t = Instant::now();
        let ok = factorize_regularized(model, q, ws, tally, previous);
        tally.timings.factorization += t.elapsed().as_secs_f64();
        if !ok {
            return false;
        }
        let t = Instant::now();
        rel = newton_step(pattern, settings, ws);
        if let Some(sym) = &ws.symmetry {
            sym.symmetrize(&mut ws.step);
        }
        tally.timings.solve += t.elapsed().as_secs_f64();
    }
    tally.max_residual = tally.max_residual.max(rel);
    true
}

/// The slope `g . p` of the step, which is turned into steepest descent
/// if it is not a descent direction (it should be, after a positive
/// definite solve).
fn descent_slope(ws: &mut NewtonWorkspace) -> f64 {
    let slope = dot(&ws.grad, &ws.step);
    if !(slope.is_nan() || slope >= 0.0) {
        return slope;
    }
    let gl2 = dot(&ws.grad, &ws.grad).sqrt();
    for (s, g) in ws.step.iter_mut().zip(&ws.grad) {
        *s = -g;
    }
    if let Some(sym) = &ws.symmetry {
        sym.symmetrize(&mut ws.step);
    }
    -gl2 * gl2
}

/// Move `q` along `ws.step`: backtracking (Armijo) on the energy; where the
/// energy is blind to the step, the full step if it halves the gradient.
/// Returns whether a step was accepted.
#[allow(clippy::too_many_arguments)]
fn line_search(
    model: &Model,
    q: &mut [f64],
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
    tally: &mut Tally,
    at: &Iterate,
    gnorm: f64,
    slope: f64,
) -> bool {
    let t = Instant::now();
    if settings.line_search && -0.5 * slope <= ENERGY_BLIND_DECREMENT * at.magnitude {
        for ((tq, qi), si) in ws.trial.iter_mut().zip(q.iter()).zip(&ws.step) {
            *tq = qi + si;
        }
        let mut g = model.gradient(&ws.trial);
        if let Some(inertia) = &ws.inertia {
            inertia.add_gradient(&ws.trial, &mut g);
        }
        if inf_norm(&g) <= 0.5 * gnorm {
            tally.timings.line_search += t.elapsed().as_secs_f64();
            q.copy_from_slice(&ws.trial);
            return true;
        }
    }
    let e0 = at.energy.total() + at.kinetic;
    let tries = if settings.line_search {
        settings.max_backtracks
    } else {
        1
    };
    let mut alpha = 1.0;
    let mut accepted = false;
    for _ in 0..tries {
        for ((tq, qi), si) in ws.trial.iter_mut().zip(q.iter()).zip(&ws.step) {
            *tq = qi + alpha * si;
        }
        let e = model.energy(&ws.trial).total()
            + ws.inertia.as_ref().map_or(0.0, |i| i.energy(&ws.trial));
        let roundoff = 1e-14 * at.magnitude;
        if !settings.line_search
            || (e.is_finite() && e <= e0 + settings.armijo * alpha * slope + roundoff)
        {
            accepted = true;
            break;
        }
        alpha *= 0.5;
    }
    tally.timings.line_search += t.elapsed().as_secs_f64();
    if accepted {
        q.copy_from_slice(&ws.trial);
    }
    accepted
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iterate() -> Iterate {
        Iterate {
            energy: EnergyParts::default(),
            kinetic: 0.0,
            magnitude: 1.0,
        }
    }

    /// The tally after `iterations`, its best gradient `best` seen at `at`.
    fn tally(iterations: usize, best: f64, at: usize) -> Tally {
        Tally {
            iterations,
            best_gradient: (best, at),
            ..Tally::default()
        }
    }

    #[test]
    fn a_run_of_regularised_iterates_starts_from_the_previous_shift() {
        let grew = Shifted {
            shift: 1e-4,
            grew: true,
        };
        let first_try = Shifted {
            shift: 1e-4,
            grew: false,
        };
        // After a regularised iterate: a quarter of its shift, whatever
        // worked before it.
        assert_eq!(Shifted::first_trial(Some(grew), 1.0), 2.5e-5);
        // Otherwise a tenth of the last shift that worked.
        assert_eq!(Shifted::first_trial(None, 4e-6), 4e-7);
        // The exact factorisation is skipped only after a shift that grew.
        assert!(!Shifted::exact_worth_trying(Some(grew)));
        assert!(Shifted::exact_worth_trying(Some(first_try)));
        assert!(Shifted::exact_worth_trying(None));
    }

    #[test]
    fn stagnation_stops_only_a_gradient_that_has_not_halved_for_the_window() {
        let s = NewtonSettings::default().stagnation_window(Some(10));
        let stop = |t: &Tally, g: f64| stop_before_step(&s, t, &iterate(), g);
        // Ten iterations since the best, and not below half of it: stop.
        assert_eq!(
            stop(&tally(12, 1e-6, 2), 8e-7),
            Some(Termination::Stagnated)
        );
        // One fewer: go on.
        assert_eq!(stop(&tally(11, 1e-6, 2), 8e-7), None);
        // Halved now: go on (the caller then records the new best).
        assert_eq!(stop(&tally(12, 1e-6, 2), 4e-7), None);
        // Converged wins over stagnation.
        assert_eq!(
            stop(&tally(30, 1e-6, 2), 1e-11),
            Some(Termination::Converged)
        );
        // Without a window, never.
        let off = NewtonSettings::default();
        assert_eq!(
            stop_before_step(&off, &tally(50, 1e-6, 2), &iterate(), 8e-7),
            None
        );
    }
}
