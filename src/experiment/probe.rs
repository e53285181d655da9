//! Probe jobs (`probe = "explicit_step"`): a numerical measurement of the
//! method run in place of the twist protocol, stored like a sample's
//! result (`results.result_json`, field `probe`) with every observable
//! `NULL`, so a campaign can chart where a method stops working next to
//! the samples that use it (`ribbon report --study stability`).
//!
//! `explicit_step`: the largest stable step of the explicit integrator at
//! the equilibrium at `probe_alpha` (default 0: untwisted, under tension),
//! by bisection ([`explicit_stable_step`](super::dynamic::explicit_stable_step)),
//! beside the stiffest element's estimate. The search is shortened from
//! its defaults to [`PROBE_STEPS`] Verlet steps per probe and a bracket of
//! [`PROBE_TOLERANCE`] so that a 3 000-node probe takes about a minute.

use std::time::Instant;

use super::dynamic::{explicit_stable_step_on, StableStepSearch};
use super::error::SampleError;
use super::params::{Probe, SampleParams};
use super::progress::SampleProgress;
use super::result::{ProbeResult, SampleResult};
use super::stepper::Stepper;
use super::wrinkles::Phase;

/// Verlet steps per probed step size. A mode just above the limit grows
/// by a factor `|mu| > 1` per step; over 600 steps it passes the energy
/// growth of 100 once `ln 100 / 600 < ln |mu|`, i.e. within about 1 % of
/// the true limit (checked against the 2 000-step search in the tests).
pub const PROBE_STEPS: usize = 600;
/// Relative width of the final bracket of a probe.
pub const PROBE_TOLERANCE: f64 = 0.02;

/// Run the probe of `p` (`p.probe` must be set). A `resume` is refused:
/// probes offer no checkpoints.
pub fn run_probe(
    p: &SampleParams,
    resume: Option<SampleProgress>,
) -> Result<SampleResult, SampleError> {
    if resume.is_some() {
        return Err(SampleError::Resume(
            "probe jobs offer no checkpoints; run them from the start".into(),
        ));
    }
    let kind = p
        .probe
        .ok_or_else(|| SampleError::Resume("run_probe needs a probe job".into()))?;
    let start = Instant::now();
    let (mut r, calibration) = Stepper::new(p)?;
    let alpha = p.probe_alpha.unwrap_or(0.0);
    let measured = match kind {
        Probe::ExplicitStep => {
            let search = StableStepSearch::default()
                .steps(PROBE_STEPS)
                .tolerance(PROBE_TOLERANCE)
                .alpha(alpha);
            explicit_stable_step_on(&mut r, p, &search)?
        }
    };
    let quality = r.ribbon.mesh.quality();
    let probe = ProbeResult {
        kind,
        alpha,
        measured_step: measured.measured,
        bracket: measured.bracket,
        estimate: measured.estimate,
        probes: measured.probes,
        steps_per_probe: PROBE_STEPS,
        spacing: r.ribbon.mesh.spacing,
        min_angle_deg: quality.min_angle_deg,
    };
    Ok(SampleResult {
        phase: Phase::Other,
        eigen_solves: 0,
        probe: Some(probe),
        ..r.unmeasured(calibration, start.elapsed().as_secs_f64())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::result_rows;

    #[test]
    fn probe_result_round_trips_through_the_stored_json() {
        let p = SampleParams {
            nodes: 500,
            h_over_w: 0.01,
            probe: Some(Probe::ExplicitStep),
            ..Default::default()
        };
        p.validate().unwrap();
        let res = run_probe(&p, None).unwrap();
        let probe = res.probe.unwrap();
        assert!(res.alpha_c.is_none() && res.steps.is_empty());
        // The bracket is a real one, around a limit near the estimate
        // (1.31 times it on the 500-node reference mesh, tests/dynamics.rs).
        let [lo, hi] = probe.bracket;
        assert!(
            lo < hi && hi - lo <= PROBE_TOLERANCE * lo * 1.0001,
            "{probe:?}"
        );
        let ratio = probe.measured_step / probe.estimate;
        assert!((0.8..2.5).contains(&ratio), "{probe:?}");
        let (row, _) = result_rows(&res);
        assert!(row.alpha_c.is_none());
        let json: serde_json::Value = serde_json::from_str(&row.result_json).unwrap();
        let back: ProbeResult = serde_json::from_value(json["probe"].clone()).unwrap();
        assert_eq!(back, probe);
        assert_eq!(json["probe"]["kind"], "explicit_step");
    }
}
