//! A sample's resumable state ([`SampleProgress`]) and its checkpoint
//! encoding.
//!
//! `run_sample_from` offers a [`SampleProgress`] at step boundaries (the
//! head of each iteration of the helicoid, onset and wrinkled loops), where
//! everything the rest of the sample reads is either in it or recomputed
//! identically from the parameters (mesh, calibration, schedule). A run
//! resumed from it takes bit for bit the steps the uninterrupted run would
//! have taken: the state vectors, the Newton regularisation shift and the
//! Lanczos start vector and shift carry over exactly.
//!
//! A dynamic sample (`run_dynamic`) offers one at its sampling points: the
//! trajectory's state (positions, velocities, time) and what the twisting
//! loop tracks ([`DynamicLeg`]); the integrator's force buffer and the
//! imperfection load are recomputed from them, bit for bit.
//!
//! The checkpoint bytes (format, version and job checks) are
//! `store::checkpoint`'s.

use serde::{Deserialize, Serialize};

use super::result::{SampleTimings, StepRecord, StressPoint};
use super::wrinkles::Phase;

/// Everything a sample needs to continue from a step boundary.
///
/// Opaque outside `experiment`: it is made by `run_sample_from`, encoded
/// by `store::checkpoint::encode`, stored, decoded by
/// `store::checkpoint::decode` and handed back to `run_sample_from`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SampleProgress {
    pub(crate) stage: Stage,
    /// The clamps' turn at the boundary (the next solve turns its start by
    /// the difference to the new twist).
    pub(crate) theta: f64,
    /// `NewtonWorkspace::regularization_shift`.
    pub(crate) newton_shift: f64,
    /// The last positive Lanczos shift (first shift tried next time).
    pub(crate) lanczos_shift: f64,
    /// The last eigenvector: the next Lanczos start vector.
    pub(crate) mode: Option<Vec<f64>>,
    pub(crate) solves: usize,
    pub(crate) eigen_solves: usize,
    pub(crate) timings: SampleTimings,
    /// Wall time spent on the sample before this boundary, over all runs.
    pub(crate) elapsed_s: f64,
    /// Every step recorded so far (step `i` at index `i`).
    pub(crate) steps: Vec<StepRecord>,
    /// Stress points recorded so far.
    pub(crate) stress: Vec<StressPoint>,
    /// The sample's work counts at the boundary, over all runs.
    pub(crate) work: crate::work::WorkCounts,
}

/// Which stage the quasi-static sample is in, with that stage's state at
/// an iteration head (see `experiment::quasistatic`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) enum Stage {
    Helicoid(HelicoidLeg),
    Onset(OnsetLeg),
    Wrinkled(WrinkledLeg),
    /// A dynamic sample's trajectory (`experiment::dynamic`).
    Dynamic(DynamicLeg),
}

/// An equilibrium on the helicoid branch.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Bound {
    pub(crate) alpha: f64,
    pub(crate) q: Vec<f64>,
}

/// The continuum's onset and mode (`lsa`), the scale and the start vector
/// of the search.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Prediction {
    pub(crate) alpha_c: f64,
    /// Wavenumber `k W` along the ribbon.
    pub(crate) k: f64,
    /// The mode across the width, at equally spaced `x` from `-1/2` to `1/2`.
    pub(crate) profile: Vec<f64>,
}

/// Visiting the helicoid branch below the onset: the stress confinements,
/// then probes above the predicted onset until one is unstable.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct HelicoidLeg {
    /// The continuum onset, if it could be had.
    pub(crate) predicted: Option<Prediction>,
    /// The next probe.
    pub(crate) probe: f64,
    /// The last equilibrium visited (the start of the next).
    pub(crate) last: Option<Bound>,
    /// The highest stable equilibrium visited.
    pub(crate) lower: Option<Bound>,
}

/// The lowest eigenpair's parts that the sample keeps.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Pair {
    pub(crate) value: f64,
    pub(crate) second: f64,
    pub(crate) vector: Vec<f64>,
}

/// An equilibrium of the onset refinement, with what its steps need: the
/// branch tangent, the lowest eigenpair and its slope.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Evaluated {
    pub(crate) alpha: f64,
    pub(crate) q: Vec<f64>,
    /// `dq/dalpha` along the branch (the predictor of the next solve).
    pub(crate) tangent: Vec<f64>,
    /// The lowest eigenpair.
    pub(crate) pair: Pair,
    /// `d lambda_min / d alpha` along the branch (Hellmann–Feynman).
    pub(crate) slope: f64,
}

impl Evaluated {
    /// Newton's step on `lambda_min` towards the onset.
    pub(crate) fn step(&self) -> f64 {
        -self.pair.value / self.slope
    }
}

/// Refining the onset inside a bracket: Newton steps on `lambda_min` from
/// the latest end, safeguarded (`experiment::onset`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct OnsetLeg {
    /// Refinement iterations done.
    pub(crate) iteration: usize,
    /// The highest confinement known stable (0 with no state: nothing stable
    /// visited yet), with its state.
    pub(crate) a_lo: f64,
    pub(crate) q_lo: Option<Vec<f64>>,
    /// That stable end evaluated, once the refinement reached one.
    pub(crate) lo: Option<Evaluated>,
    /// The lowest unstable equilibrium evaluated.
    pub(crate) hi: Evaluated,
    /// The unstable one before it, `(alpha, lambda_min)`: with `hi`, the
    /// secant when Newton's step from `hi` leaves the bracket.
    pub(crate) previous_hi: Option<(f64, f64)>,
    /// Whether the latest iterate was the stable end.
    pub(crate) latest_stable: bool,
    /// Distances between successive iterates (the stall safeguard).
    pub(crate) moves: Vec<f64>,
    /// The converged `alpha_c`, once a step is below the tolerance; the
    /// other side of it is then checked.
    pub(crate) alpha_c: Option<f64>,
    /// Solves before the refinement began.
    pub(crate) solves_before: usize,
}

/// What the onset established, needed for the result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Onset {
    pub(crate) alpha_c: f64,
    pub(crate) bracket: [f64; 2],
    pub(crate) solves: usize,
    pub(crate) sigma_c_over_t: f64,
    /// Critical mode's wavelength (in units of `W`, not yet over `L`).
    pub(crate) lambda: Option<f64>,
    pub(crate) phase: Phase,
    pub(crate) centre_fraction: f64,
    pub(crate) second: f64,
}

/// A wavelength reading: `(alpha, lambda / L, r_wr / W)`.
pub(crate) type Reading = (f64, f64, Option<f64>);

/// Following the wrinkled branch.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct WrinkledLeg {
    pub(crate) onset: Onset,
    /// Confinement of the last accepted state.
    pub(crate) alpha: f64,
    pub(crate) alpha_end: f64,
    pub(crate) stops: Vec<f64>,
    /// Next increment of `alpha`.
    pub(crate) step: f64,
    pub(crate) all_stable: bool,
    /// `(alpha, amplitude / h)` along the branch, from `(alpha_c, 0)`.
    pub(crate) amplitude_trace: Vec<(f64, f64)>,
    pub(crate) reading: Option<Reading>,
    pub(crate) last_reading: Option<Reading>,
    /// The accepted state before the last, for the secant predictor.
    pub(crate) previous: Option<(f64, Vec<f64>)>,
    /// `dq/dalpha` at the last accepted state, once the wavelength is read
    /// (the predictor of the steps straight to the stress confinements).
    pub(crate) tangent: Option<Vec<f64>>,
    /// The last accepted state.
    pub(crate) q_w: Vec<f64>,
    /// The nearest attempt that failed, while it may be a fold.
    #[serde(default)]
    pub(crate) failed: Option<FailedTarget>,
    /// From the reading on, the largest step towards the next stop, once a
    /// step straight to it has failed (`None`: straight to the stops).
    #[serde(default)]
    pub(crate) fast_step: Option<f64>,
}

/// A wrinkled-branch attempt that failed, remembered so that after the
/// closer retry is accepted the next attempt bisects towards it instead of
/// retrying it: past a fold no attempt converges. Forgotten only once the
/// branch is past it (a snap). In the traces of the 22 500-node bench
/// sample and of h/W 0.005, W 5.08 cm, T 0.004 (five folds) every failed
/// attempt lay past a fold: retried from the nearer state, each failed
/// again (11-16 Newton iterations each). Where a failure was only a poor
/// start, the bisection creeps up to it in `log2(distance / floor)` short
/// steps (on the strongly curved global-phase branch of h/W 0.02, T 0.0065:
/// 80 equilibria instead of 49). So only a failure that wandered is
/// remembered (`quasistatic::poor_start`), and the steps after a failed
/// jump to a stop are under the step control (`WrinkledLeg::fast_step`):
/// on that branch 56 equilibria and 574 factorisations instead of 80 and
/// 661, the same stresses to 1e-5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) struct FailedTarget {
    pub(crate) alpha: f64,
    /// Whether a closer step was accepted since it failed.
    pub(crate) closer_accepted: bool,
}

/// Where the next wrinkled-branch attempt goes ([`FailedTarget::aim`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aim {
    pub(crate) target: f64,
    /// The bracket below a failed target is resolved to twice the floor
    /// of retries: the attempt at it is the snap.
    pub(crate) snap: bool,
}

impl FailedTarget {
    /// Where to aim from `alpha` instead of `target`: at most the midpoint
    /// towards the failed target right after the failure (the closer
    /// retry), and after an accepted step while half the distance is above
    /// the `floor` of retries; below that, the failed target itself, as
    /// the snap (a retry there would fail again).
    pub(crate) fn aim(this: Option<Self>, alpha: f64, target: f64, floor: f64) -> Aim {
        let free = Aim {
            target,
            snap: false,
        };
        let Some(f) = this else {
            return free;
        };
        let midpoint = 0.5 * (alpha + f.alpha);
        if !f.closer_accepted || midpoint - alpha > floor {
            Aim {
                target: target.min(midpoint),
                snap: false,
            }
        } else if target >= f.alpha {
            Aim {
                target: f.alpha,
                snap: true,
            }
        } else {
            free
        }
    }

    /// What is remembered after a step to `target` was accepted.
    pub(crate) fn after_accepted(this: Option<Self>, target: f64) -> Option<Self> {
        let f = this?;
        (target < f.alpha).then_some(FailedTarget {
            alpha: f.alpha,
            closer_accepted: true,
        })
    }
}

/// What the amplitude onset of a dynamic sample established.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct DynamicOnset {
    /// Threshold crossing, interpolated in `log amplitude`.
    pub(crate) alpha: f64,
    pub(crate) lambda_over_l: Option<f64>,
    pub(crate) phase: Phase,
    pub(crate) centre_fraction: f64,
    pub(crate) sigma_c_over_t: f64,
}

/// A dynamic sample at a sampling point: the trajectory and the twisting
/// loop's bookkeeping (`experiment::dynamic`, `Watch` and `Run`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct DynamicLeg {
    /// Unknowns, their velocities, and the time (units of `t0`).
    pub(crate) q: Vec<f64>,
    pub(crate) v: Vec<f64>,
    pub(crate) t: f64,
    /// The last confinement reached.
    pub(crate) alpha: f64,
    /// The last amplitude check, `(alpha, amplitude)`.
    pub(crate) last: (f64, f64),
    pub(crate) alpha_end: f64,
    pub(crate) next_record: f64,
    pub(crate) step_after: f64,
    pub(crate) onset: Option<DynamicOnset>,
    pub(crate) reading: Option<Reading>,
    pub(crate) last_reading: Option<Reading>,
    /// Wall time in the time integration, over all runs.
    pub(crate) integration_s: f64,
    pub(crate) time_steps: usize,
    pub(crate) newton_iterations: usize,
    /// Newton iterations and regularised ones since the last record.
    pub(crate) since_record: (usize, usize),
    pub(crate) max_speed: f64,
}

impl SampleProgress {
    /// The last step recorded before this boundary (`None` before the first).
    pub fn last_step(&self) -> Option<usize> {
        self.steps.len().checked_sub(1)
    }

    /// Confinement of the last step recorded (0 before the first).
    pub fn alpha(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.alpha)
    }

    /// Steps recorded so far: a run resumed from here reports only the
    /// steps after them through its `on_step`.
    pub fn steps(&self) -> &[StepRecord] {
        &self.steps
    }

    /// Which stage the sample is in: `helicoid`, `onset` or `wrinkled`
    /// (quasi-static), `dynamic` (a trajectory).
    pub fn stage(&self) -> &'static str {
        match self.stage {
            Stage::Helicoid(_) => "helicoid",
            Stage::Onset(_) => "onset",
            Stage::Wrinkled(_) => "wrinkled",
            Stage::Dynamic(_) => "dynamic",
        }
    }

    /// Length of every state vector: the problem's unknowns.
    pub(crate) fn vectors_fit(&self, unknowns: usize) -> bool {
        let ok = |v: &Vec<f64>| v.len() == unknowns;
        let mode = self.mode.as_ref().is_none_or(ok);
        mode && match &self.stage {
            Stage::Helicoid(h) => [&h.last, &h.lower]
                .iter()
                .all(|b| b.as_ref().is_none_or(|b| ok(&b.q))),
            Stage::Onset(o) => {
                let fits = |e: &Evaluated| ok(&e.q) && ok(&e.tangent) && ok(&e.pair.vector);
                o.q_lo.as_ref().is_none_or(ok) && o.lo.as_ref().is_none_or(fits) && fits(&o.hi)
            }
            Stage::Wrinkled(w) => {
                ok(&w.q_w)
                    && w.previous.as_ref().is_none_or(|(_, q)| ok(q))
                    && w.tangent.as_ref().is_none_or(ok)
            }
            Stage::Dynamic(d) => ok(&d.q) && ok(&d.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::FailedTarget;

    const FLOOR: f64 = 0.03;

    fn failed(alpha: f64, closer_accepted: bool) -> Option<FailedTarget> {
        Some(FailedTarget {
            alpha,
            closer_accepted,
        })
    }

    fn aim(f: Option<FailedTarget>, alpha: f64, target: f64) -> (f64, bool) {
        let a = FailedTarget::aim(f, alpha, target, FLOOR);
        (a.target, a.snap)
    }

    #[test]
    fn a_failed_target_is_bisected_towards_then_snapped_to_at_the_floor() {
        assert_eq!(aim(None, 45.0, 50.0), (50.0, false));
        // The closer retry, and after one accepted step: halfway.
        assert_eq!(aim(failed(50.0, false), 45.0, 60.0), (47.5, false));
        assert_eq!(aim(failed(50.0, true), 47.5, 60.0), (48.75, false));
        // A nearer target stays.
        assert_eq!(aim(failed(50.0, true), 47.5, 48.0), (48.0, false));
        // Half the distance at or below the floor: the snap to the failed
        // target, unless a stop comes first.
        assert_eq!(aim(failed(50.0, true), 49.95, 60.0), (50.0, true));
        assert_eq!(aim(failed(50.0, true), 49.95, 49.97), (49.97, false));
        // Right after a failure the retry is halfway however close.
        assert_eq!(aim(failed(50.0, false), 49.95, 60.0), (49.975, false));
    }

    #[test]
    fn a_failed_target_is_forgotten_once_passed() {
        let once = FailedTarget::after_accepted(failed(50.0, false), 47.5);
        assert_eq!(once, failed(50.0, true));
        assert_eq!(
            FailedTarget::after_accepted(once, 48.75),
            failed(50.0, true)
        );
        assert_eq!(
            FailedTarget::after_accepted(failed(50.0, false), 50.0),
            None
        );
        assert_eq!(FailedTarget::after_accepted(None, 50.0), None);
    }

    /// Stepping towards a branch that folds at `fold` (every attempt
    /// beyond it fails): each failure retries halfway, each accepted retry
    /// bisects towards the failure. Returns the attempted targets before
    /// the snap, and the snap's start and target.
    fn attempts_at_a_fold(fold: f64, mut alpha: f64, mut target: f64) -> (Vec<f64>, f64, f64) {
        let mut remembered = None;
        let mut tried = Vec::new();
        loop {
            tried.push(target);
            if target > fold {
                remembered = failed(target, false);
            } else {
                remembered = FailedTarget::after_accepted(remembered, target);
                alpha = target;
            }
            let next = FailedTarget::aim(remembered, alpha, 60.0, FLOOR);
            target = next.target;
            if next.snap || target - alpha <= FLOOR {
                return (tried, alpha, target);
            }
        }
    }

    #[test]
    fn at_a_fold_no_target_is_tried_twice_and_the_snap_starts_within_two_floors() {
        for fold in [45.43, 45.2, 49.99, 40.07] {
            let (tried, start, snap) = attempts_at_a_fold(fold, 40.0, 50.0);
            let mut distinct = tried.clone();
            distinct.sort_by(f64::total_cmp);
            distinct.dedup();
            assert_eq!(
                distinct.len(),
                tried.len(),
                "a target was retried: {tried:?}"
            );
            // The snap (the one attempt with its larger budget) starts below
            // the fold and aims past it, within twice the floor.
            assert!(start <= fold && fold < snap && snap - start <= 2.0 * FLOOR);
            // Bisection of the 10 between the stops down to the floor:
            // about log2(10 / 0.03) = 8.4 attempts.
            assert!(tried.len() <= 10, "{} attempts: {tried:?}", tried.len());
        }
    }
}
