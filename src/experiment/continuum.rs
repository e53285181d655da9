//! `method = "continuum"`: a sample that is the onset of its infinite strip.
//!
//! The linear stability analysis of [`crate::lsa`], with the settings
//! `ribbon onset` uses, gives a ribbon's onset `alpha_c`, its wavelength
//! and its phase in a fraction of a second and without a mesh. Run as a
//! job, it lands in the database like any sample, so a campaign can span
//! the whole `(h/W, T)` plane and `ribbon report` fit the continuum's own
//! exponents. The strip is linear: it has no wrinkled branch, so the
//! wrinkled wavelength, `r_wr`, `sigma_c`, the stress points and the
//! amplitude onset stay `None` (empty), and the result's
//! `continuum.not_computed` names them. It builds no mesh and runs no
//! solver: node counts, solves and work counts are zero (the strip's dense
//! factorisations are not the mesh's, and `evaluations` counts them in
//! `alpha(k)` evaluations); its whole time is stability analysis.

use std::time::Instant;

use super::error::SampleError;
use super::params::SampleParams;
use super::progress::SampleProgress;
use super::result::{ContinuumSummary, SampleResult, SampleTimings};
use super::wrinkles::Phase;
use crate::lsa::{self, LsaError, LsaOnset, LsaSettings, StripSpec};
use crate::work::WorkCounts;

/// The result's fields a strip has no value for: what needs the wrinkled
/// branch (wavelength, `r_wr`, residual stress), the mesh's stress
/// (`sigma_c`, stress points) or its onset criteria (bracket, amplitude,
/// the mode's share and the next eigenvalue).
pub const NOT_COMPUTED: [&str; 8] = [
    "alpha_c_bracket",
    "alpha_c_amplitude",
    "lambda_over_l",
    "r_wr_over_w",
    "sigma_c_over_t",
    "stress",
    "mode_centre_fraction",
    "second_eigenvalue_at_onset",
];

/// The strip of a sample: its thickness, tension, material and aspect.
pub fn strip(p: &SampleParams) -> StripSpec {
    StripSpec {
        h_over_w: p.h_over_w,
        tension: p.tension,
        poisson: p.poisson,
        aspect: p.aspect(),
    }
}

/// The analysis' settings: those of `ribbon onset` (32 elements, `alpha_c`
/// converged to 3e-6 down to h/W = 1e-4), so a job and the command agree.
pub fn settings() -> LsaSettings {
    LsaSettings::default()
}

/// Run the continuum sample of `p` (`p.method` is `continuum`). A `resume`
/// is refused: the sample offers no checkpoints (it takes milliseconds).
/// A strip stable up to the analysis' ceiling (`alpha = 1e4`) is phase
/// `stable` with no onset, as a mesh stable up to `alpha_max` is.
pub fn run_continuum(
    p: &SampleParams,
    resume: Option<SampleProgress>,
) -> Result<SampleResult, SampleError> {
    if resume.is_some() {
        return Err(SampleError::Resume(
            "continuum jobs offer no checkpoints; run them from the start".into(),
        ));
    }
    p.validate()?;
    let start = Instant::now();
    let work = WorkCounts::now();
    let settings = settings();
    let onset = match lsa::onset(&strip(p), &settings) {
        Ok(o) => Some(o),
        Err(LsaError::Stable) => None,
        Err(e) => return Err(SampleError::Continuum(e.to_string())),
    };
    let counts = WorkCounts::now() - work;
    let wall_s = start.elapsed().as_secs_f64();
    Ok(result(p, onset, settings.elements, counts, wall_s))
}

/// The result of a strip: its onset where it has one, nothing else.
fn result(
    p: &SampleParams,
    onset: Option<LsaOnset>,
    elements: usize,
    counts: WorkCounts,
    wall_s: f64,
) -> SampleResult {
    let phase = onset.as_ref().map_or(Phase::Stable, |o| phase(o.phase));
    SampleResult {
        inv_eps: p.inv_eps(),
        alpha_c: onset.as_ref().map(|o| o.alpha_c),
        alpha_c_bracket: None,
        alpha_c_amplitude: None,
        lambda_over_l: None,
        lambda_alpha: None,
        lambda_over_l_onset: onset.as_ref().map(|o| o.lambda_over_l),
        r_wr_over_w: None,
        sigma_c_over_t: None,
        stress: Vec::new(),
        phase,
        mode_centre_fraction: None,
        second_eigenvalue_at_onset: None,
        nodes: 0,
        unknowns: 0,
        solves: 0,
        onset_solves: 0,
        eigen_solves: 0,
        counts,
        wrinkled_branch_stable: false,
        calibration: None,
        timings: SampleTimings {
            stability_s: wall_s,
            ..SampleTimings::default()
        },
        wall_s,
        steps: Vec::new(),
        dynamics: None,
        min_angle_deg: None,
        probe: None,
        continuum: Some(summary(onset, elements)),
    }
}

/// What the strip gave beyond the columns (`None` and an empty mode for
/// a strip without an onset).
fn summary(onset: Option<LsaOnset>, elements: usize) -> ContinuumSummary {
    ContinuumSummary {
        elements,
        k: onset.as_ref().map(|o| o.k),
        lambda_over_w: onset.as_ref().map(|o| o.wavelength_over_w),
        mode_half_width: onset.as_ref().map(|o| o.half_width),
        evaluations: onset.as_ref().map(|o| o.evaluations),
        mode: onset.map_or_else(Vec::new, |o| o.mode),
        not_computed: NOT_COMPUTED.to_vec(),
    }
}

/// The phase word of the strip (`longitudinal` or `transverse`) as the
/// samples' [`Phase`], so the report's phase filter treats both alike.
fn phase(word: &str) -> Phase {
    match word {
        "longitudinal" => Phase::Longitudinal,
        "transverse" => Phase::Transverse,
        _ => Phase::Other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{run_sample, Method};
    use crate::runner::result_rows;

    fn job(h_over_w: f64, tension: f64) -> SampleParams {
        SampleParams {
            h_over_w,
            tension,
            ..SampleParams::default()
        }
        .with_method(Method::Continuum)
    }

    #[test]
    fn a_job_is_the_onset_ribbon_onset_prints() {
        let res = run_sample(&job(0.005, 0.002), |_| panic!("no steps")).unwrap();
        // `ribbon onset --h-over-w 0.005 --tension 0.002`: its flags' defaults.
        let spec = StripSpec {
            h_over_w: 0.005,
            tension: 0.002,
            poisson: 1.0 / 3.0,
            aspect: 0.457 / 0.0254,
        };
        let direct = lsa::onset(&spec, &LsaSettings::default().elements(32)).unwrap();
        assert_eq!(res.alpha_c, Some(direct.alpha_c));
        assert_eq!(res.lambda_over_l_onset, Some(direct.lambda_over_l));
        // The value the documentation states (README, "Continuum reference").
        let alpha_c = res.alpha_c.unwrap();
        assert!((alpha_c - 36.018).abs() < 1e-3, "{alpha_c}");
        let lambda = res.lambda_over_l_onset.unwrap();
        assert!((lambda - 0.0303).abs() < 1e-4, "{lambda}");
        assert_eq!(res.phase, Phase::Longitudinal);
    }

    #[test]
    fn thin_jobs_wrinkle_at_alpha_24_with_the_near_threshold_exponent() {
        // T = 0.4 h/W, so eps = 2.5 h/W: eps 6.4e-5 and 1.6e-5.
        let excess = |h: f64| {
            run_sample(&job(h, 0.4 * h), |_| {})
                .unwrap()
                .alpha_c
                .unwrap()
                - 24.0
        };
        let (thick, thin) = (excess(2.5e-5), excess(6.25e-6));
        assert!(
            thin > 0.0 && thin < 0.5,
            "alpha_c - 24 = {thin} at eps 1.6e-5"
        );
        let gamma = (thick / thin).ln() / 4f64.ln();
        assert!((gamma - 0.5).abs() < 0.03, "gamma {gamma}");
    }

    #[test]
    fn the_stored_result_has_no_post_buckling_quantities() {
        let res = run_sample(&job(0.01, 0.002), |_| {}).unwrap();
        let (row, stress) = result_rows(&res);
        assert!(row.alpha_c.is_some() && row.lambda_over_l_onset.is_some());
        assert!(row.lambda_over_l.is_none() && row.r_wr_over_w.is_none());
        assert!(row.sigma_c_over_t.is_none() && row.alpha_c_amplitude.is_none());
        assert!(stress.is_empty());
        assert_eq!((row.nodes, row.solves), (0, 0));
        let json: serde_json::Value = serde_json::from_str(&row.result_json).unwrap();
        assert_eq!(json["step_count"], 0);
        assert!(json["calibration"].is_null() && json["min_angle_deg"].is_null());
        for (op, n) in json["counts"].as_object().unwrap() {
            assert_eq!(n, 0, "{op}");
        }
        let c = &json["continuum"];
        assert_eq!(c["elements"], 32);
        assert_eq!(c["mode"].as_array().unwrap().len(), 33);
        let not: Vec<&str> = c["not_computed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        for field in ["lambda_over_l", "r_wr_over_w", "sigma_c_over_t", "stress"] {
            assert!(not.contains(&field), "{field}");
            assert!(json[field].is_null() || json[field] == serde_json::json!([]));
        }
    }

    #[test]
    fn a_strip_that_buckles_across_its_width_is_transverse() {
        // The lsa's own case: h/W 0.005, T 0.01 (alpha_c ~ 7).
        let res = run_sample(&job(0.005, 0.01), |_| {}).unwrap();
        assert_eq!(res.phase, Phase::Transverse);
        assert!(res.alpha_c.unwrap() < 12.0);
    }

    #[test]
    fn mesh_settings_are_refused_not_ignored() {
        let p = SampleParams {
            nodes: 3000,
            ..job(0.01, 0.002)
        };
        let e = run_sample(&p, |_| {}).unwrap_err().to_string();
        assert!(e.contains("`nodes`") && e.contains("continuum"), "{e}");
    }
}
