//! Stages 2 and 3 of the quasi-static sample: the onset refined inside its
//! bracket, then the critical mode's wavelength and phase.
//!
//! Each iterate is an equilibrium on the symmetric helicoid branch whose
//! stability is the inertia of its Hessian's `L D L^T`; each is then
//! evaluated ([`Evaluated`]): the branch tangent (on that factor), the
//! lowest eigenpair of `H v = lambda M v` (shift-invert Lanczos, on the
//! same factor for a stable state, on `H + s M` for an unstable one) and
//! its slope along the branch by Hellmann–Feynman, `v^T (dH/dalpha) v`
//! with `dH/dalpha` one Hessian assembly along the tangent. The next
//! iterate is Newton's step on `lambda_min` from the latest iterate,
//! whichever side it is on:
//!
//! - Past the onset the longitudinal wrinkle modes' eigenvalues are concave
//!   in `alpha` (measured), so the steps approach the onset from the
//!   unstable side, where the wrinkle mode is the lowest one. Several
//!   wrinkle modes (neighbouring wavenumbers) are unstable there, each with
//!   its own root, and `lambda_min` is their minimum: the steps hop from
//!   root to root, converging about tenfold per step rather than
//!   quadratically (a model of the Hessian on the lowest four modes did
//!   not do better, and its roots were fragile).
//! - An eigenvalue convex in `alpha` (the transverse mode's, measured)
//!   overshoots onto the stable side instead, where the lowest mode near
//!   the onset is the critical one: Newton from there converges from below.
//! - A step that leaves the bracket falls back on the secant between its
//!   ends (with both evaluated) or its middle; two moves that did not halve
//!   the distance between iterates bisect (the lowest mode can change at a
//!   kink of `lambda_min`, where below the onset a string mode of the
//!   tensioned ribbon, `~T (pi/L)^2`, takes over).
//!
//! A step below `onset_tolerance / 10` converges; the other side of the
//! converged `alpha_c` (`1 -+ onset_tolerance / 2`) is then checked, which
//! brackets it. The critical mode is the eigenvector at the last unstable
//! iterate, its state gives `sigma_c`.

use std::time::Instant;

use super::error::SampleError;
use super::observables::centreline_stress;
use super::progress::{Bound, Evaluated, Onset, OnsetLeg, Pair, Stage};
use super::result::StepRecord;
use super::stepper::{Checkpoints, Stability, Stepper};
use super::wrinkles::{self, Phase};

/// Lanczos tolerance at the refinement's iterates: the last unstable one's
/// eigenvector is the critical mode, whose wavelength and shape are
/// reported (near-degenerate long-wave modes on coarse meshes need it).
const EIGEN_TOLERANCE: f64 = 1e-9;
/// Refinement iterations before the onset search gives up.
const MAX_ITERATIONS: usize = 40;

/// The refinement from the first unstable equilibrium `hi` (evaluated),
/// with the highest stable one visited before it (`lower`), if any.
pub(crate) fn start(r: &Stepper, lower: Option<Bound>, hi: Evaluated) -> OnsetLeg {
    let (a_lo, q_lo) = match lower {
        Some(b) => (b.alpha, Some(b.q)),
        None => (0.0, None),
    };
    OnsetLeg {
        iteration: 0,
        a_lo,
        q_lo,
        lo: None,
        hi,
        previous_hi: None,
        latest_stable: false,
        moves: Vec::new(),
        alpha_c: None,
        solves_before: r.solves,
    }
}

/// Evaluate the equilibrium `q` at `alpha` (just solved; `negative`
/// eigenvalues counted, their factor in the workspace): the tangent on that
/// factor, the lowest eigenpair (a stable state on the same factor; an
/// unstable one shift-inverted from `expected`, a guess of `-lambda_min`,
/// or the last mode's Rayleigh quotient), then its slope.
pub(crate) fn evaluate(
    r: &mut Stepper,
    alpha: f64,
    q: Vec<f64>,
    negative: usize,
    expected: f64,
) -> Result<Evaluated, SampleError> {
    let tangent = r.tangent(&q).ok_or(SampleError::Stability { alpha })?;
    let pair = if negative == 0 {
        r.eigen_of_stable(EIGEN_TOLERANCE)?
    } else {
        let shift = r.shift_for_unstable(expected);
        r.eigen(EIGEN_TOLERANCE, Some(shift))?
    };
    let slope = r.eigen_slope(&q, &tangent, &pair);
    Ok(Evaluated {
        alpha,
        q,
        tangent,
        pair: Pair {
            value: pair.value,
            second: pair.second,
            vector: pair.vector,
        },
        slope,
    })
}

/// The refinement (stage 2), then the critical mode (stage 3).
/// `Err(Other)` when even the untwisted ribbon is unstable.
pub(crate) fn refine(
    r: &mut Stepper,
    mut leg: OnsetLeg,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<Result<Critical, Phase>, SampleError> {
    let tol = r.p.onset_tolerance;
    r.symmetric(true);
    while leg.iteration < MAX_ITERATIONS {
        cp.offer(r, || Stage::Onset(leg.clone()));
        leg.iteration += 1;
        let t0 = Instant::now();
        // A converged alpha_c is checked on the side opposite the iterate
        // it came from.
        let (a_new, check) = match leg.alpha_c {
            Some(ac) if leg.latest_stable => (ac * (1.0 + 0.5 * tol), true),
            Some(ac) => (ac * (1.0 - 0.5 * tol), true),
            None => (next_iterate(&leg), false),
        };
        if leg.q_lo.is_none() && a_new < 0.05 * leg.hi.alpha {
            // Heading for zero twist: is the untwisted ribbon stable at all?
            if !untwisted_stable(r, on_step)? {
                return Ok(Err(Phase::Other));
            }
            continue;
        }
        let from = if leg.latest_stable {
            leg.lo.as_ref().unwrap_or(&leg.hi)
        } else {
            &leg.hi
        };
        let previous = from.alpha;
        // The helicoid is nonlinear in the twist: the co-rotating tangent
        // predictor or the turned state, whichever is nearer equilibrium.
        let start = r.start_towards(&from.q, Some(&from.tangent), from.alpha, a_new);
        let (q, report) = r.solve_at_twist(a_new, start)?;
        let negative = r.negative_eigenvalues()?;
        // The lowest eigenvalue extrapolated here, and a fraction of the
        // last one (a mode next in line), size an unstable state's shift.
        let hi = &leg.hi;
        let expected =
            (-(hi.pair.value + hi.slope * (a_new - hi.alpha))).max(0.1 * hi.pair.value.abs());
        let e = evaluate(r, a_new, q, negative, expected)?;
        let rec = r.record(
            a_new,
            &e.q,
            &report,
            Stability::from_pair(&e.pair),
            "onset",
            t0,
        );
        on_step(&rec);
        let stable = negative == 0;
        if check && stable != leg.latest_stable {
            // The other side, as expected: bracketed.
            if stable {
                leg.a_lo = a_new;
                leg.q_lo = Some(e.q.clone());
                leg.lo = Some(e);
            } else {
                leg.hi = e;
            }
            break;
        }
        let step = e.step();
        leg.moves.push((a_new - previous).abs());
        leg.latest_stable = stable;
        leg.alpha_c = (step.is_finite() && step.abs() <= 0.1 * tol * a_new).then_some(a_new + step);
        if stable {
            leg.a_lo = a_new;
            leg.q_lo = Some(e.q.clone());
            leg.lo = Some(e);
        } else {
            leg.previous_hi = Some((leg.hi.alpha, leg.hi.pair.value));
            leg.hi = e;
        }
        if leg.hi.alpha - leg.a_lo <= tol * leg.hi.alpha {
            break;
        }
    }
    let alpha_c = leg
        .alpha_c
        .unwrap_or(0.5 * (leg.a_lo + leg.hi.alpha))
        .clamp(leg.a_lo, leg.hi.alpha);
    Ok(Ok(critical(r, leg, alpha_c)))
}

/// The untwisted equilibrium, recorded, and whether it is stable.
fn untwisted_stable(
    r: &mut Stepper,
    on_step: &mut dyn FnMut(&StepRecord),
) -> Result<bool, SampleError> {
    let t0 = Instant::now();
    r.ribbon.set_twist(0.0);
    let start = r.ribbon.helicoid();
    let (q0, report) = r.solve_at_twist(0.0, start)?;
    let stable = r.negative_eigenvalues()? == 0;
    let rec = r.record(
        0.0,
        &q0,
        &report,
        Stability::checked(stable),
        "helicoid",
        t0,
    );
    on_step(&rec);
    Ok(stable)
}

/// The next iterate inside the bracket `(a_lo, hi)`: Newton's step from the
/// latest iterate; where it leaves the bracket (a kink of `lambda_min`: its
/// slope has the wrong sign), the secant through the last two unstable
/// iterates, or between the evaluated ends, else the middle; the middle
/// too when the last two moves did not halve the one before.
fn next_iterate(leg: &OnsetLeg) -> f64 {
    let (lo, hi) = (leg.a_lo, leg.hi.alpha);
    let width = hi - lo;
    // Strictly inside: an end itself was evaluated already.
    let margin = 1e-9 * hi;
    let inside = |a: f64| a.is_finite() && a > lo + margin && a < hi - margin;
    let middle = lo + 0.5 * width;
    let m = &leg.moves;
    if m.len() >= 3 && m[m.len() - 1] > 0.5 * m[m.len() - 3] {
        return middle;
    }
    let latest = match (&leg.lo, leg.latest_stable) {
        (Some(e), true) => e,
        _ => &leg.hi,
    };
    let newton = latest.alpha + latest.step();
    if inside(newton) {
        return newton;
    }
    if let Some((a_prev, l_prev)) = leg.previous_hi {
        let (a, l) = (leg.hi.alpha, leg.hi.pair.value);
        let secant = a - l * (a - a_prev) / (l - l_prev);
        if inside(secant) {
            return secant;
        }
    }
    match &leg.lo {
        Some(e) if e.pair.value > 0.0 => {
            let (l_lo, l_hi) = (e.pair.value, leg.hi.pair.value);
            let secant = lo + l_lo * width / (l_lo - l_hi);
            if inside(secant) {
                secant
            } else {
                middle
            }
        }
        _ => middle,
    }
}

/// The onset at `alpha_c` (bracketed by `leg`), its state and its mode:
/// the critical state is the last unstable iterate, whose eigenvector is
/// the critical mode.
fn critical(r: &mut Stepper, leg: OnsetLeg, alpha_c: f64) -> Critical {
    let p = r.p;
    let solves = r.solves - leg.solves_before;
    let l = r.ribbon.length();
    let t = Instant::now();
    let hi = leg.hi;
    r.ribbon.set_twist(r.theta(hi.alpha));
    let sigma_c_over_t = centreline_stress(&r.ribbon, &hi.q) / p.tension;
    let w_mode = r.ribbon.mode_deflection(&hi.q, &hi.pair.vector);
    let lambda = wrinkles::mode_wavelength(&r.ribbon.mesh, l, &w_mode);
    let phase = wrinkles::classify(&r.ribbon.mesh, l, &w_mode);
    let (centre_fraction, _) = wrinkles::mode_distribution(&r.ribbon.mesh, l, &w_mode);
    r.timings.observables_s += t.elapsed().as_secs_f64();
    Critical {
        onset: Onset {
            alpha_c,
            bracket: [leg.a_lo, hi.alpha],
            solves,
            sigma_c_over_t,
            lambda,
            phase,
            centre_fraction,
            second: hi.pair.second,
        },
        mode_amp: w_mode.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        q_c: hi.q,
        mode: hi.pair.vector,
    }
}

/// The onset, its equilibrium and its critical mode: where the branch
/// switch starts.
pub(crate) struct Critical {
    pub(crate) onset: Onset,
    pub(crate) q_c: Vec<f64>,
    pub(crate) mode: Vec<f64>,
    /// The mode's largest deflection (sizes the kick).
    pub(crate) mode_amp: f64,
}
