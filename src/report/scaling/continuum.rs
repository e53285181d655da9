//! Each sample against the continuum onset of its infinite strip
//! ([`crate::lsa`], milliseconds per sample): the ratio of the mesh's
//! `alpha_c` to the strip's, and whether the two agree on the phase, so a
//! reader sees where and how a discretisation drifts across a campaign.
//!
//! The strip has no clamps and no finite length (docs/model.md): a ratio
//! within a few per cent of 1 on a converged mesh is the finite ribbon, not
//! an error. Only the onset is compared: `alpha_c`, the onset wavelength,
//! and the centre stress at onset, which on the helicoid is
//! `sigma_c(0)/T = 1 - alpha_c/24` (the strip has no post-buckling
//! quantities).

use std::collections::BTreeMap;
use std::sync::Mutex;

use rayon::prelude::*;
use serde::Serialize;

use super::SampleRecord;
use crate::lsa::{self, LsaSettings, StripSpec};

/// One sample beside its strip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContinuumRow {
    /// Canonical job id.
    pub job_id: String,
    /// Thickness ratio, width (m) and bendability of the sample.
    pub h_over_w: f64,
    pub width: f64,
    pub inv_eps: f64,
    /// The sample's onset (`None`: it found none).
    pub alpha_c: Option<f64>,
    /// The strip's onset.
    pub continuum_alpha_c: f64,
    /// `alpha_c / continuum_alpha_c`.
    pub ratio: Option<f64>,
    /// The sample's `lambda / L`, the strip's, and their ratio (none where
    /// the strip is transverse: its `lambda / L = 1` is then the
    /// convention for a mode with no wave along the ribbon, not a
    /// wavelength to compare with).
    pub lambda_over_l: Option<f64>,
    pub continuum_lambda_over_l: f64,
    pub lambda_ratio: Option<f64>,
    /// The sample's `sigma_c(0)/T`, the helicoid's at the strip's onset
    /// (`1 - continuum_alpha_c / 24`), and their ratio.
    pub sigma_c_over_t: Option<f64>,
    pub continuum_sigma_c_over_t: f64,
    pub sigma_c_ratio: Option<f64>,
    /// The sample's phase and the strip's (`longitudinal` or `transverse`).
    pub phase: String,
    pub continuum_phase: &'static str,
    /// Both longitudinal, or both not.
    pub phase_agrees: bool,
}

/// The strip of every sample whose parameters the strip takes; a sample it
/// cannot solve (parameters outside its range) is left out with the reason.
pub fn compare(samples: &[SampleRecord]) -> (Vec<ContinuumRow>, Vec<(String, String)>) {
    let solved: Vec<_> = samples.par_iter().map(|s| (s, strip_onset(s))).collect();
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    for (s, onset) in solved {
        match onset {
            Ok(o) => rows.push(ContinuumRow {
                job_id: s.job_id.clone(),
                h_over_w: s.h_over_w,
                width: s.width,
                inv_eps: s.inv_eps,
                alpha_c: s.alpha_c,
                continuum_alpha_c: o.alpha_c,
                ratio: s.alpha_c.map(|a| a / o.alpha_c),
                lambda_over_l: s.lambda_over_l,
                continuum_lambda_over_l: o.lambda_over_l,
                lambda_ratio: s
                    .lambda_over_l
                    .filter(|_| o.phase == "longitudinal")
                    .map(|l| l / o.lambda_over_l),
                sigma_c_over_t: s.sigma_c_over_t,
                continuum_sigma_c_over_t: helicoid_centre_stress(o.alpha_c),
                sigma_c_ratio: s
                    .sigma_c_over_t
                    .map(|v| v / helicoid_centre_stress(o.alpha_c)),
                phase: s.phase.clone(),
                continuum_phase: o.phase,
                phase_agrees: (s.phase == "longitudinal") == (o.phase == "longitudinal"),
            }),
            Err(e) => failed.push((s.job_id.clone(), e)),
        }
    }
    (rows, failed)
}

/// The helicoid's centreline stress over the tension at confinement
/// `alpha` (docs/model.md): `1 - alpha/24`.
fn helicoid_centre_stress(alpha: f64) -> f64 {
    1.0 - alpha / 24.0
}

/// The strip's onset: `alpha_c`, wavelength and phase.
#[derive(Debug, Clone, Copy)]
struct StripOnset {
    alpha_c: f64,
    lambda_over_l: f64,
    phase: &'static str,
}

/// Strips solved in this process, by their parameters' bits. The dashboard
/// redraws a campaign's report each time a sample finishes; a sample's strip
/// never changes, so each is solved once.
static SOLVED: Mutex<BTreeMap<[u64; 4], Result<StripOnset, String>>> = Mutex::new(BTreeMap::new());

/// The onset of a sample's strip, from [`SOLVED`] or solved now.
fn strip_onset(s: &SampleRecord) -> Result<StripOnset, String> {
    let spec = strip_of(s);
    let key = [spec.h_over_w, spec.tension, spec.poisson, spec.aspect].map(f64::to_bits);
    if let Some(known) = SOLVED.lock().ok().and_then(|m| m.get(&key).cloned()) {
        return known;
    }
    let onset = lsa::onset(&spec, &settings())
        .map(|o| StripOnset {
            alpha_c: o.alpha_c,
            lambda_over_l: o.lambda_over_l,
            phase: o.phase,
        })
        .map_err(|e| e.to_string());
    if let Ok(mut m) = SOLVED.lock() {
        m.insert(key, onset.clone());
    }
    onset
}

/// The strip of a sample.
fn strip_of(s: &SampleRecord) -> StripSpec {
    StripSpec {
        h_over_w: s.h_over_w,
        tension: s.tension,
        poisson: s.poisson,
        aspect: s.length / s.width,
    }
}

/// 16 elements across the width: `alpha_c` within 1e-5 of the 32-element
/// reference (measured: 17.92831 against 17.92821 at h/W 0.01, T 0.008), at
/// a fifth of its cost (17 ms a sample), so a report of a thousand samples
/// takes seconds.
fn settings() -> LsaSettings {
    LsaSettings {
        elements: 16,
        ..LsaSettings::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(phase: &str, alpha_c: f64) -> SampleRecord {
        SampleRecord {
            job_id: phase.into(),
            h_over_w: 0.01,
            width: 0.0254,
            length: 0.457,
            tension: 0.002,
            poisson: 1.0 / 3.0,
            inv_eps: 20.0,
            alpha_c: Some(alpha_c),
            alpha_c_amplitude: None,
            protocol: Default::default(),
            lambda_over_l: None,
            sigma_c_over_t: None,
            stress: vec![],
            phase: phase.into(),
        }
    }

    #[test]
    fn a_sample_at_the_strips_onset_has_ratio_one_and_its_phase() {
        // `ribbon onset --h-over-w 0.01 --tension 0.002` (32 elements): 50.90389.
        let (rows, failed) = compare(&[record("longitudinal", 50.90389), record("global", 45.0)]);
        assert!(failed.is_empty());
        assert!((rows[0].ratio.unwrap() - 1.0).abs() < 2e-5, "{:?}", rows[0]);
        assert_eq!(rows[0].continuum_phase, "longitudinal");
        assert!(rows[0].phase_agrees);
        assert!((rows[1].ratio.unwrap() - 45.0 / 50.90389).abs() < 2e-5);
        assert!(!rows[1].phase_agrees);
    }

    #[test]
    fn a_wavelength_is_compared_only_with_a_longitudinal_strip() {
        // h/W 0.005, W 2.54 cm, T 0.004 (1/eps 160): the strip is transverse
        // (`ribbon onset`), so its lambda/L = 1 is no wavelength.
        let longitudinal = SampleRecord {
            lambda_over_l: Some(0.05),
            ..record("longitudinal", 50.0)
        };
        let thin = SampleRecord {
            h_over_w: 0.005,
            tension: 0.004,
            inv_eps: 160.0,
            ..longitudinal.clone()
        };
        let (rows, _) = compare(&[longitudinal, thin]);
        assert_eq!(rows[0].continuum_phase, "longitudinal");
        let expected = 0.05 / rows[0].continuum_lambda_over_l;
        assert_eq!(rows[0].lambda_ratio, Some(expected));
        assert_eq!(rows[1].continuum_phase, "transverse");
        assert_eq!(rows[1].lambda_ratio, None);
    }
}
