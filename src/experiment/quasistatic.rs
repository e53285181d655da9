//! The quasi-static sample (PHYSICS.md, "What one sample measures"), with
//! equilibria only where the answer is unknown.
//!
//! 1. Helicoid branch, in the mirror-symmetric subspace: the equilibria at
//!    the stress confinements below the onset, then a probe just above the
//!    continuum onset (`lsa`, milliseconds; `onset_probe` times it), and
//!    further ones, [`PROBE_GROWTH`] apart, while they are stable. The
//!    stability test of each equilibrium is the inertia of the `L D L^T`
//!    factorisation its last Newton step used.
//! 2. Onset: from the first unstable equilibrium, Newton's method on
//!    `lambda_min(alpha)` from the unstable side, where the wrinkle mode is
//!    the lowest one (below the onset the lowest mode is a stable string
//!    mode of the tensioned ribbon, ~`T (pi/L)^2`, blind to the twist).
//!    Newton's step with the Hellmann–Feynman slope `v^T (dH/dalpha) v`,
//!    each solve started from the tangent predictor, safeguarded by the
//!    bracket (`experiment::onset`, where the details are).
//! 3. Critical mode: the eigenvector at the last unstable iterate gives the
//!    onset wavelength and the phase; its state gives `sigma_c`.
//! 4. Branch switching (full space): just past `alpha_c`, the critical
//!    state plus the mode (amplitude `h`), relaxed; the result must be off
//!    the helicoid and stable, else the perturbation grows or follows the
//!    new critical mode.
//! 5. Wrinkled branch: adaptive steps from `min(alpha_step, 0.02 alpha_c)`
//!    until the wavelength is read (first state with 5x the amplitude
//!    threshold); then one step to each stress confinement left (tangent
//!    predictor, halved on a slow or stagnating solve, and from such a
//!    failure on under the step control until the next snap), and no further:
//!    the branch up to `max(1.25 alpha_c, the largest stress confinement)`
//!    is followed only while the reading is still missing.
//!
//! Every recorded state has its stability (`stable`); the lowest
//! eigenvalue (`min_eigenvalue`) is computed where the protocol needs it:
//! the onset's unstable side and the branch switch.
//!
//! # Resume
//!
//! The stages offer a [`SampleProgress`] to the checkpoint callback at
//! their iteration heads (see `stepper::Checkpoints`); the branch switch is
//! short and offers none. Handed back, a progress continues the sample
//! exactly where it was: the resumed result equals the uninterrupted one in
//! every field but the wall times.

use std::time::Instant;

use super::error::SampleError;
use super::params::{Observe, SampleParams};
use super::progress::{
    Bound, FailedTarget, HelicoidLeg, Onset, Prediction, SampleProgress, Stage, WrinkledLeg,
};
use super::result::{SampleResult, StepRecord, StressPoint};
use super::stepper::{Checkpoints, Stability, Stepper};
use super::wrinkles::{self, Phase};
use crate::solver::newton::{NewtonReport, Termination};
use crate::units;

/// How far past `alpha_c` (relative) the branch switch happens.
const SWITCH_OFFSET: f64 = 0.01;
/// Amplitude (units of h) below which a state counts as back on the helicoid.
const ON_HELICOID: f64 = 1e-3;
/// Amplitude (multiples of the threshold) at which the wrinkled wavelength is read.
pub(crate) const APPRECIABLE: f64 = 5.0;
/// Newton iterations above which a wrinkled-branch step is retried with half the increment.
const MAX_BRANCH_ITERATIONS: usize = 20;
/// Iterations without halving the gradient after which a wrinkled-branch
/// attempt that can be retried closer is given up. Beside a fold or a
/// secondary bifurcation of the branch an attempt from outside Newton's
/// basin wanders at a nearly constant gradient (`|g| ~ 1e-7`) until the
/// cap. Measured on the traces of the demo's 9 samples and of h/W 0.005,
/// T 0.002 on 11 250 and 22 500 random and 11 784 structured nodes: of 26
/// failed attempts, 24 would stop after 11 to 17 iterations instead of 21;
/// none of the 50 that converged would stop (the longest wander before
/// converging: 14 iterations without halving, h/W 0.005, T 0.0015 from
/// alpha 35.3 to 40, which a window of 5 would have cut).
const STAGNATION_WINDOW: usize = 10;
/// Iteration budget of a snap, relative to a solve's: where the branch
/// folds (no step however short converges in [`MAX_BRANCH_ITERATIONS`]),
/// the state past the fold lies on another branch, and the line-searched
/// descent from the last state takes longer to reach it.
const SNAP_BUDGET: usize = 10;
/// Ratio of successive probes while they are stable.
pub(crate) const PROBE_GROWTH: f64 = 1.1;

/// Run the quasi-static sample on `r` from `resume` (or the start).
pub(crate) fn run(
    r: &mut Stepper,
    calibration: super::setup::Calibration,
    resume: Option<SampleProgress>,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<SampleResult, SampleError> {
    let p = r.p;
    let mut stage = match resume {
        None => {
            let predicted = super::resolution::predict_mode(p).ok().map(|m| Prediction {
                alpha_c: m.alpha_c,
                k: m.k,
                profile: m.mode,
            });
            // Without a continuum onset (outside its range), probe from 24,
            // the thin limit, up.
            let first = predicted.as_ref().map_or(24.0, |m| m.alpha_c);
            Stage::Helicoid(HelicoidLeg {
                probe: p.onset_probe * first,
                predicted,
                last: None,
                lower: None,
            })
        }
        Some(pr) => r.restore(pr),
    };
    let end = loop {
        stage = match stage {
            Stage::Helicoid(leg) => match helicoid(r, leg, on_step, cp)? {
                Ok(next) => next,
                Err(phase) => break End::NoOnset(phase),
            },
            Stage::Onset(leg) => match super::onset::refine(r, leg, on_step, cp)? {
                Ok(critical) if p.observe == Observe::Onset => {
                    break End::OnsetOnly(Box::new(critical.onset))
                }
                Ok(critical) => Stage::Wrinkled(switch_branch(r, critical, on_step)?),
                Err(phase) => break End::NoOnset(phase),
            },
            Stage::Wrinkled(leg) => break End::Wrinkled(Box::new(wrinkled(r, leg, on_step, cp)?)),
            Stage::Dynamic(_) => {
                return Err(SampleError::Resume(
                    "a dynamic sample's checkpoint cannot resume a quasi-static one".into(),
                ))
            }
        };
    };
    Ok(finish(r, calibration, cp.elapsed_s(), end))
}

/// How the sample ended.
enum End {
    /// No instability up to `alpha_max` (`Stable`), or unstable from the
    /// start (`Other`).
    NoOnset(Phase),
    /// Through the onset, then stopped (`Observe::Onset`).
    OnsetOnly(Box<Onset>),
    /// Through the onset and along the wrinkled branch.
    Wrinkled(Box<WrinkledLeg>),
}

/// The result of the finished stages.
fn finish(
    r: &mut Stepper,
    calibration: super::setup::Calibration,
    wall_s: f64,
    end: End,
) -> SampleResult {
    let p = r.p;
    let l = r.ribbon.length();
    let mut res = SampleResult {
        wrinkled_branch_stable: true,
        ..r.unmeasured(calibration, wall_s)
    };
    match end {
        End::NoOnset(phase) => res.phase = phase,
        End::OnsetOnly(o) => set_onset(&mut res, &o, l),
        End::Wrinkled(w) => {
            set_onset(&mut res, &w.onset, l);
            // Amplitude onset: first crossing of the threshold, interpolated
            // in amplitude^2 (which grows linearly in alpha past a pitchfork).
            let thr = p.amplitude_threshold;
            res.alpha_c_amplitude = w
                .amplitude_trace
                .windows(2)
                .find(|w| w[0].1 < thr && w[1].1 >= thr)
                .map(|w| {
                    let (a0, x0) = (w[0].0, w[0].1 * w[0].1);
                    let (a1, x1) = (w[1].0, w[1].1 * w[1].1);
                    a0 + (a1 - a0) * (thr * thr - x0) / (x1 - x0)
                });
            let reading = w.reading.or(w.last_reading);
            res.lambda_over_l = reading.map(|x| x.1);
            res.lambda_alpha = reading.map(|x| x.0);
            res.r_wr_over_w = reading.and_then(|x| x.2);
            res.wrinkled_branch_stable = w.all_stable;
        }
    }
    r.stress.sort_by(|a, b| a.alpha.total_cmp(&b.alpha));
    res.stress = std::mem::take(&mut r.stress);
    res.steps = std::mem::take(&mut r.steps);
    res
}

/// Fill in what the onset established (free length `l`).
fn set_onset(res: &mut SampleResult, o: &Onset, l: f64) {
    res.alpha_c = Some(o.alpha_c);
    res.alpha_c_bracket = Some(o.bracket);
    res.lambda_over_l_onset = o.lambda.map(|x| x / l);
    res.sigma_c_over_t = Some(o.sigma_c_over_t);
    res.phase = o.phase;
    res.mode_centre_fraction = Some(o.centre_fraction);
    res.second_eigenvalue_at_onset = Some(o.second);
    res.onset_solves = o.solves;
}

/// The next confinement to visit on the helicoid: the stress confinements
/// below the probe, then the probe (or `alpha_max`), and whether it is the
/// probe. A stress confinement at the probe, `alpha_max` included, is
/// visited once, as the probe (which records its stress too).
fn next_visit(p: &SampleParams, leg: &HelicoidLeg) -> (f64, bool) {
    let done = leg.last.as_ref().map_or(f64::NEG_INFINITY, |b| b.alpha);
    let probe = leg.probe.min(p.alpha_max);
    match stress_between(p, done, probe) {
        Some(s) => (s, false),
        None => (probe, true),
    }
}

/// The smallest stress confinement in `(after, below)`.
fn stress_between(p: &SampleParams, after: f64, below: f64) -> Option<f64> {
    p.stress_alphas
        .iter()
        .copied()
        .filter(|&s| s > after + 1e-12 && s < below - 1e-12)
        .min_by(f64::total_cmp)
}

/// Stage 1: the helicoid below the onset, until the first unstable
/// equilibrium (then the onset refinement, `Ok`), or the phase if there is
/// none (`Err`: `Stable` up to `alpha_max`).
fn helicoid(
    r: &mut Stepper,
    mut leg: HelicoidLeg,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<Result<Stage, Phase>, SampleError> {
    let p = r.p;
    r.symmetric(true);
    loop {
        cp.offer(r, || Stage::Helicoid(leg.clone()));
        let (alpha, probe) = next_visit(p, &leg);
        let t0 = Instant::now();
        let (q, report) = match &leg.last {
            Some(b) => r.solve(alpha, &b.q.clone())?,
            None => {
                // The analytic helicoid at this twist.
                r.ribbon.set_twist(r.theta(alpha));
                let start = r.ribbon.helicoid();
                r.solve_at_twist(alpha, start)?
            }
        };
        let unstable = r.negative_eigenvalues()?;
        if unstable > 0 {
            if r.mode.is_none() {
                // The continuum's mode: the start vector and the shift.
                r.mode = leg
                    .predicted
                    .as_ref()
                    .map(|m| r.continuum_mode(m.k, &m.profile));
            }
            // No eigenvalue known yet: the tension sets the scale of the
            // wrinkle modes' (`lambda ~ -T` some ten per cent past the
            // onset, measured), from which the shift grows if it must.
            let hi = super::onset::evaluate(r, alpha, q, unstable, 0.5 * p.tension)?;
            let stability = Stability::from_pair(&hi.pair);
            let rec = r.record(alpha, &hi.q, &report, stability, "helicoid", t0);
            on_step(&rec);
            return Ok(Ok(Stage::Onset(super::onset::start(r, leg.lower, hi))));
        }
        let rec = r.record(alpha, &q, &report, Stability::stable(), "helicoid", t0);
        on_step(&rec);
        if r.is_stress_alpha(alpha) {
            r.stress.push(StressPoint {
                alpha,
                sigma0_over_t: rec.sigma0_over_t,
                buckled: false,
                onset_ratio: None,
            });
        }
        if probe {
            if alpha >= p.alpha_max {
                return Ok(Err(Phase::Stable));
            }
            leg.probe = PROBE_GROWTH * alpha;
        }
        leg.lower = Some(Bound {
            alpha,
            q: q.clone(),
        });
        leg.last = Some(Bound { alpha, q });
    }
}

/// Stage 4, branch switching just past the onset, in the full space: the
/// critical state plus the mode (amplitude `h`), relaxed; pushed harder if
/// it falls back onto the helicoid, following the new unstable mode if it
/// lands on a saddle. Returns the wrinkled branch set up at its first state.
fn switch_branch(
    r: &mut Stepper,
    crit: super::onset::Critical,
    on_step: &mut dyn FnMut(&StepRecord),
) -> Result<WrinkledLeg, SampleError> {
    let p = r.p;
    let h = p.h_over_w;
    let l = r.ribbon.length();
    let super::onset::Critical {
        onset,
        mut q_c,
        mut mode,
        mode_amp,
    } = crit;
    r.symmetric(false);
    let alpha_c = onset.alpha_c;
    let alpha_end = p.alpha_max.min(
        (1.25 * alpha_c)
            .max(p.stress_alphas.iter().copied().fold(0.0, f64::max))
            .max(
                onset_ratio_stops(p, alpha_c)
                    .map(|(_, a)| a)
                    .fold(0.0, f64::max),
            ),
    );
    let mut alpha = (alpha_c * (1.0 + SWITCH_OFFSET)).min(alpha_end);
    let mut kick = h / mode_amp.max(f64::MIN_POSITIVE);
    let mut wrinkled: Option<Vec<f64>> = None;
    for _attempt in 0..6 {
        let t0 = Instant::now();
        let start_state: Vec<f64> = q_c.iter().zip(&mode).map(|(a, v)| a + kick * v).collect();
        let (qn, report) = r.solve(alpha, &start_state)?;
        let amp = wrinkles::amplitude(&r.ribbon.mesh, l, &r.ribbon.wrinkle_deflection(&qn)) / h;
        if amp < ON_HELICOID {
            // Fell back onto the helicoid: push harder, a little further past the onset.
            kick *= 4.0;
            alpha = (alpha * (1.0 + SWITCH_OFFSET)).min(alpha_end);
            continue;
        }
        if !r.stable()? {
            // A saddle: follow its own unstable mode.
            let shift = r.shift_for_unstable(0.0);
            let eig = r.eigen(1e-6, Some(shift))?;
            let w = r.ribbon.mode_deflection(&qn, &eig.vector);
            let amp_mode = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            mode = eig.vector.clone();
            kick = h / amp_mode.max(f64::MIN_POSITIVE);
            q_c = qn;
            continue;
        }
        let rec = r.record(alpha, &qn, &report, Stability::stable(), "wrinkled", t0);
        on_step(&rec);
        wrinkled = Some(qn);
        break;
    }
    let Some(q_w) = wrinkled else {
        return Err(SampleError::Solve {
            step: r.steps.len(),
            alpha,
            eta: units::eta(r.theta(alpha), 1.0, l),
            termination: Termination::Stalled,
            iterations: 0,
            gradient_norm: f64::NAN,
        });
    };
    // 5. The wrinkled branch starts here, stopping at the stress confinements.
    let mut stops: Vec<f64> = p
        .stress_alphas
        .iter()
        .copied()
        .chain(onset_ratio_stops(p, alpha_c).map(|(_, a)| a))
        .filter(|&s| s > alpha && s <= alpha_end)
        .collect();
    stops.push(alpha_end);
    stops.sort_by(f64::total_cmp);
    let amplitude_trace = vec![
        (alpha_c, 0.0),
        (alpha, r.steps.last().map(|s| s.amplitude).unwrap_or(0.0)),
    ];
    let mut reading = None;
    let mut last_reading = None;
    if let Some(x) = r.read_observables(&q_w, alpha) {
        last_reading = Some(x);
        if amplitude_trace[1].1 >= APPRECIABLE * p.amplitude_threshold {
            reading = Some(x);
        }
    }
    Ok(WrinkledLeg {
        onset,
        alpha,
        alpha_end,
        stops,
        step: p.alpha_step.min(0.02 * alpha_c).max(1e-3),
        all_stable: true,
        amplitude_trace,
        reading,
        last_reading,
        previous: None,
        tangent: None,
        q_w,
        failed: None,
        fast_step: None,
    })
}

/// The `stress_onset_ratios` stops of a sample whose onset is `alpha_c`:
/// `(multiple, confinement)` for every multiple that `alpha_max` allows.
fn onset_ratio_stops(p: &SampleParams, alpha_c: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
    p.stress_onset_ratios
        .iter()
        .map(move |&m| (m, m * alpha_c))
        .filter(|&(_, a)| a <= p.alpha_max)
}

/// Whether two confinements are the same stop (computed the same way, so
/// equal up to round-off).
fn same_alpha(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(1.0)
}

/// Stage 5: follow the wrinkled branch with adaptive steps until the
/// wavelength is read, then straight to each stress confinement left.
fn wrinkled(
    r: &mut Stepper,
    mut leg: WrinkledLeg,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<WrinkledLeg, SampleError> {
    let p = r.p;
    r.symmetric(false);
    let max_step = p.alpha_step;
    let alpha_c = leg.onset.alpha_c;
    let last_stress = p
        .stress_alphas
        .iter()
        .copied()
        .chain(onset_ratio_stops(p, alpha_c).map(|(_, a)| a))
        .filter(|&s| s <= leg.alpha_end)
        .fold(f64::NEG_INFINITY, f64::max);
    while leg.alpha < leg.alpha_end - 1e-12 {
        if leg.reading.is_some() && leg.alpha >= last_stress - 1e-12 {
            break;
        }
        cp.offer(r, || Stage::Wrinkled(leg.clone()));
        let alpha = leg.alpha;
        let next_stop = leg
            .stops
            .iter()
            .copied()
            .find(|&s| s > alpha + 1e-12)
            .unwrap_or(leg.alpha_end);
        let fast = leg.reading.is_some();
        // A failed attempt is retried closer (half the step, or a stop
        // halfway) down to a floor; one that may be a fold is then
        // bisected towards, and at the floor the branch folds there:
        // snap, with a larger budget.
        let floor = 1e-3 * alpha_c;
        let target = if fast {
            leg.fast_step
                .map_or(next_stop, |s| (alpha + s).min(next_stop))
        } else {
            (alpha + leg.step).min(next_stop)
        };
        let aim = FailedTarget::aim(leg.failed, alpha, target, floor);
        let target = aim.target;
        let can_retry = !aim.snap
            && if fast {
                target - alpha > floor
            } else {
                leg.step > floor
            };
        let cap = if can_retry {
            r.settings.max_iterations.min(MAX_BRANCH_ITERATIONS + 1)
        } else {
            SNAP_BUDGET * r.settings.max_iterations
        };
        let t0 = Instant::now();
        let stagnation = can_retry.then_some(STAGNATION_WINDOW);
        let attempt = attempt_step(r, &leg, target, fast, cap, stagnation);
        let solved = match attempt {
            Ok(x) if x.1.iterations <= MAX_BRANCH_ITERATIONS || !can_retry => x,
            Err(e) if !can_retry => return Err(e),
            failure => {
                retry_closer(&mut leg, target, fast, poor_start(&failure));
                r.ribbon.set_twist(r.theta(alpha));
                continue;
            }
        };
        let iterations = accept(r, &mut leg, target, solved, t0, on_step)?;
        leg.failed = FailedTarget::after_accepted(leg.failed, target);
        if aim.snap {
            // Past a fold the branch is a new one: straight to the stops again.
            leg.fast_step = None;
        }
        // Aim at about six Newton iterations per step.
        if iterations <= 6 {
            leg.step = (leg.step * 1.6).min(max_step);
            leg.fast_step = leg.fast_step.map(|s| s * 1.6);
        } else if iterations > 10 {
            leg.step *= 0.7;
            leg.fast_step = leg.fast_step.map(|s| s * 0.7);
        }
    }
    Ok(leg)
}

/// After the attempt from `leg.alpha` at `target` failed: remember it
/// unless it was a `poor_start`, and shorten the next step (`fast`: a
/// stop halfway, and the step control from here on; else half the step).
fn retry_closer(leg: &mut WrinkledLeg, target: f64, fast: bool, poor_start: bool) {
    let alpha = leg.alpha;
    if !poor_start {
        leg.failed = Some(FailedTarget {
            alpha: target,
            closer_accepted: false,
        });
    }
    if fast {
        leg.fast_step = Some(0.5 * (target - alpha));
        let mid = 0.5 * (alpha + target);
        let at = leg.stops.partition_point(|&s| s < mid);
        leg.stops.insert(at, mid);
    } else {
        leg.step *= 0.5;
    }
}

/// Whether a failed wrinkled-branch attempt was only a poor start: its
/// Newton run was still halving the gradient when the iteration cap came
/// (or converged past [`MAX_BRANCH_ITERATIONS`]). Past a fold an attempt
/// wanders instead, and stops [`Termination::Stagnated`]: all 22 failed
/// attempts in the traces of the 22 500-node bench sample and of h/W
/// 0.005, W 5.08 cm, T 0.004 (six folds between them) did. On the
/// global-phase branch of h/W 0.02, T 0.0065, which has no fold (each
/// failed target was reached later, in 2-3 iterations), 6 of 15 failures
/// were still halving. Only a fold suspect is remembered and bisected
/// towards ([`FailedTarget`]); a poor start is retried closer under the
/// step control, which may reach it in one longer step.
fn poor_start(failure: &Result<(Vec<f64>, NewtonReport), SampleError>) -> bool {
    match failure {
        Ok(_) => true,
        Err(SampleError::Solve { termination, .. }) => *termination == Termination::MaxIterations,
        Err(_) => false,
    }
}

/// One attempt at the wrinkled branch's next state at `target` (at most
/// `cap` Newton iterations, and `stagnation` without halving the
/// gradient). From the reading on (`fast`), straight to the next stop from
/// the co-rotating tangent predictor or the turned state, whichever is
/// nearer equilibrium (see `onset`); before it, from the secant through the
/// last two accepted states.
fn attempt_step(
    r: &mut Stepper,
    leg: &WrinkledLeg,
    target: f64,
    fast: bool,
    cap: usize,
    stagnation: Option<usize>,
) -> Result<(Vec<f64>, NewtonReport), SampleError> {
    let alpha = leg.alpha;
    if fast {
        let start = r.start_towards(&leg.q_w, leg.tangent.as_deref(), alpha, target);
        return r.solve_capped(target, start, cap, stagnation);
    }
    // Secant predictor: extrapolate the last two accepted states linearly
    // in alpha (the wrinkle pattern moves smoothly along the branch;
    // turning the cross-sections alone would shear it).
    let predicted: Vec<f64> = match &leg.previous {
        Some((a_prev, q_prev)) if alpha > *a_prev => {
            let f = (target - alpha) / (alpha - a_prev);
            leg.q_w
                .iter()
                .zip(q_prev)
                .map(|(a, b)| a + f * (a - b))
                .collect()
        }
        _ => leg.q_w.clone(),
    };
    // The predictor already carries the new twist.
    r.solve_capped(target, predicted, cap, stagnation)
}

/// Record the accepted wrinkled state `qn` at `target` (its solve
/// started at `t0`): its stability, stress point, amplitude and wavelength
/// reading, and the tangent the next step's predictor needs. Returns the
/// Newton iterations it took, for the step control.
fn accept(
    r: &mut Stepper,
    leg: &mut WrinkledLeg,
    target: f64,
    (qn, report): (Vec<f64>, NewtonReport),
    t0: Instant,
    on_step: &mut dyn FnMut(&StepRecord),
) -> Result<usize, SampleError> {
    let p = r.p;
    let alpha = leg.alpha;
    let stable = r.stable()?;
    leg.all_stable &= stable;
    let rec = r.record(
        target,
        &qn,
        &report,
        Stability::checked(stable),
        "wrinkled",
        t0,
    );
    on_step(&rec);
    let ratio = onset_ratio_stops(p, leg.onset.alpha_c).find(|&(_, a)| same_alpha(a, target));
    if ratio.is_some() || r.is_stress_alpha(target) {
        r.stress.push(StressPoint {
            alpha: target,
            sigma0_over_t: rec.sigma0_over_t,
            buckled: true,
            onset_ratio: ratio.map(|(m, _)| m),
        });
    }
    leg.amplitude_trace.push((target, rec.amplitude));
    if let Some(x) = r.read_observables(&qn, target) {
        leg.last_reading = Some(x);
        if leg.reading.is_none() && rec.amplitude >= APPRECIABLE * p.amplitude_threshold {
            leg.reading = Some(x);
        }
    }
    // From the reading on, steps go straight to the stops: keep the
    // tangent of the accepted state for their predictor.
    leg.tangent = if leg.reading.is_some() {
        r.tangent(&qn)
    } else {
        None
    };
    leg.previous = Some((alpha, std::mem::replace(&mut leg.q_w, qn)));
    leg.alpha = target;
    Ok(report.iterations)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wrinkled leg at `alpha` with its wavelength read (the fast mode).
    fn leg(alpha: f64) -> WrinkledLeg {
        WrinkledLeg {
            onset: Onset {
                alpha_c: 44.0,
                bracket: [43.99, 44.0],
                solves: 0,
                sigma_c_over_t: -0.7,
                lambda: None,
                phase: Phase::Longitudinal,
                centre_fraction: 0.5,
                second: 0.0,
            },
            alpha,
            alpha_end: 66.0,
            stops: vec![55.0, 60.0, 66.0],
            step: 0.8,
            all_stable: true,
            amplitude_trace: Vec::new(),
            reading: Some((alpha, 0.1, None)),
            last_reading: None,
            previous: None,
            tangent: None,
            q_w: Vec::new(),
            failed: None,
            fast_step: None,
        }
    }

    fn failure(termination: Termination) -> Result<(Vec<f64>, NewtonReport), SampleError> {
        Err(SampleError::Solve {
            step: 3,
            alpha: 55.0,
            eta: 0.3,
            termination,
            iterations: 21,
            gradient_norm: 1e-6,
        })
    }

    #[test]
    fn only_a_wandering_attempt_is_a_fold_suspect() {
        assert!(poor_start(&failure(Termination::MaxIterations)));
        assert!(!poor_start(&failure(Termination::Stagnated)));
        assert!(!poor_start(&failure(Termination::Stalled)));
        assert!(!poor_start(&Err(SampleError::Resume("x".into()))));
    }

    #[test]
    fn a_failed_jump_to_a_stop_is_retried_halfway_and_remembered_only_if_it_wandered() {
        // Stagnated (a fold suspect): remembered, a stop halfway, and the
        // fast mode's steps controlled from half the failed distance.
        let mut fold = leg(50.0);
        retry_closer(&mut fold, 55.0, true, false);
        assert_eq!(
            fold.failed,
            Some(FailedTarget {
                alpha: 55.0,
                closer_accepted: false
            })
        );
        assert_eq!(fold.stops, vec![52.5, 55.0, 60.0, 66.0]);
        assert_eq!(fold.fast_step, Some(2.5));
        // Still halving at the cap (a poor start): the same retry, nothing
        // remembered, so no bisection towards 55 follows.
        let mut poor = leg(50.0);
        retry_closer(&mut poor, 55.0, true, true);
        assert_eq!(poor.failed, None);
        assert_eq!(poor.stops, fold.stops);
        assert_eq!(poor.fast_step, Some(2.5));
        // Before the reading: half the step, no stop, no fast step.
        let mut slow = leg(50.0);
        slow.reading = None;
        retry_closer(&mut slow, 50.8, false, true);
        assert_eq!((slow.step, slow.fast_step), (0.4, None));
        assert_eq!(slow.stops, vec![55.0, 60.0, 66.0]);
    }
}
