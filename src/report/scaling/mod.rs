//! The scaling report: power-law fits across samples with their
//! uncertainties, the `1/eps` lower-bound scan, its figures and its HTML page.
//!
//! The input is a slice of [`SampleRecord`]s (one per sample, whatever store
//! they come from); [`write_report`] writes everything into one directory.
//!
//! * [`fit`]: power-law fits in log–log space with standard errors and a
//!   seeded (Poisson) bootstrap; the threshold law with `alpha_0` free.
//! * [`scan`]: the six laws (onset, wavelength in three normalisations,
//!   critical and residual stress) against `eps` for a scan of lower
//!   bounds on `1/eps`, exclusions, and the near-threshold boundary.
//! * [`laws`]: fits beside the scan: residual stress per confinement,
//!   wavelength against tension, the wavelength collapse across widths.
//! * [`figures`]: the figures, one function each.
//! * [`continuum`]: each sample against its infinite strip (`lsa`).
//! * [`difference`]: one law on two sets of samples and the interval of the
//!   difference of the exponents (`--compare`, the methods section).
//! * [`html`]: the self-contained `report.html`.
//! * [`synthetic`]: campaigns drawn from known laws, for tests and benchmarks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

pub mod continuum;
pub mod difference;
pub(crate) mod figures;
pub mod fit;
pub(crate) mod html;
pub mod laws;
pub mod scan;
pub mod synthetic;

use super::methods::{self, MethodsSummary, Protocol};
use super::plot::FigureFile;
use super::ReportError;
use fit::{fit_threshold_power_law, BootstrapOptions, FitFailure, ThresholdFit};
use laws::{
    residual_by_confinement, wavelength_collapse, wavelength_vs_tension, Collapse, SideFit,
};
use scan::{nt_boundary, partition, run_scan, Exclusion, NtBoundary, Scan, ScanRow, NT_MIN_POINTS};

/// The centreline stress recorded at one chosen confinement: the
/// simulation's type, as the store holds it (`sigma0_over_t` is
/// `sigma_yy(0) / T`, stress in units of `E h` divided by `T`; `buckled`
/// says whether the ribbon had wrinkled there).
pub use crate::experiment::StressPoint;

/// What the report needs of one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Canonical job id.
    pub job_id: String,
    /// Thickness ratio `h/W`.
    pub h_over_w: f64,
    /// Width `W` in metres.
    pub width: f64,
    /// Length `L` in metres.
    pub length: f64,
    /// Tensional strain `T`.
    pub tension: f64,
    /// Poisson's ratio (what the continuum onset of the sample needs).
    #[serde(default = "default_poisson")]
    pub poisson: f64,
    /// Bendability `1/eps = T (W/h)^2`.
    pub inv_eps: f64,
    /// Critical confinement at onset, the one the fits use: the stability
    /// criterion (`results.alpha_c`) for a quasi-static or continuum sample;
    /// for a dynamic one, which computes no eigenvalues, its only onset, the
    /// amplitude one (`results.alpha_c_amplitude`).
    pub alpha_c: Option<f64>,
    /// Critical confinement seen by amplitude (`results.alpha_c_amplitude`):
    /// for a quasi-static sample its amplitude onset on the quasi-static
    /// branch, for a dynamic one the same as `alpha_c`.
    #[serde(default)]
    pub alpha_c_amplitude: Option<f64>,
    /// How the onset was seen: the method, and the rate, step and damping of
    /// a dynamic run (the methods section groups samples by it).
    #[serde(default)]
    pub protocol: Protocol,
    /// Wrinkle wavelength over the ribbon length, `lambda_lon / L`.
    pub lambda_over_l: Option<f64>,
    /// Centreline stress at onset over the tension, `sigma_c(0)/T`.
    pub sigma_c_over_t: Option<f64>,
    /// Centreline stress at the chosen confinements.
    pub stress: Vec<StressPoint>,
    /// Phase of the first instability (`"longitudinal"` enters the fits).
    pub phase: String,
}

impl SampleRecord {
    /// The ribbon this sample belongs to, `(h/W, W, L)`: the samples of a
    /// campaign that differ only in tension.
    pub fn ribbon(&self) -> (f64, f64, f64) {
        (self.h_over_w, self.width, self.length)
    }

    /// The key that matches samples across campaigns or onset protocols
    /// ([`match_key`]).
    pub fn match_key(&self) -> [String; 4] {
        match_key(self.h_over_w, self.width, self.length, self.tension)
    }
}

/// The distinct ribbons `(h/W, W, L)` of `samples` in order of first
/// appearance, and each sample's index among them.
pub fn ribbons_of(samples: &[&SampleRecord]) -> (Vec<(f64, f64, f64)>, Vec<usize>) {
    let mut keys: Vec<(f64, f64, f64)> = Vec::new();
    let index = samples
        .iter()
        .map(|s| {
            let key = s.ribbon();
            keys.iter().position(|&k| k == key).unwrap_or_else(|| {
                keys.push(key);
                keys.len() - 1
            })
        })
        .collect();
    (keys, index)
}

/// The key that says two samples are the same ribbon at the same tension:
/// each value to nine significant digits (the sweeps write them to fewer,
/// so values read back through JSON or SQL still match).
pub fn match_key(h_over_w: f64, width: f64, length: f64, tension: f64) -> [String; 4] {
    [h_over_w, width, length, tension].map(|v| format!("{v:.8e}"))
}

/// The reference material's Poisson ratio, for records written without one.
fn default_poisson() -> f64 {
    1.0 / 3.0
}

/// Settings of a report. Every one of them is written to `fits.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportOptions {
    /// Bootstrap resamples and seed.
    pub bootstrap: BootstrapOptions,
    /// A lower bound stays in the scan while at least this many samples
    /// remain above it; fits with fewer points are null.
    pub min_points: usize,
    /// Largest number of non-zero lower bounds in the scan.
    pub max_lower_bounds: usize,
    /// Points the gamma and delta fits need at a lower bound to count in
    /// the near-threshold rule (see [`nt_rule`]).
    pub nt_min_points: usize,
    /// Threshold subtracted in the `alpha_c` law (`alpha_0 = 24`).
    pub alpha_0: f64,
    /// Lower bounds on `1/eps` the user asked for (`--lower-bound`): each is
    /// added to the scan and gets its `alpha_0`-free fit; the first sets
    /// the thresholded-fit figure instead of `nt_boundary`.
    #[serde(default)]
    pub lower_bounds: Vec<f64>,
    /// The relative onset lag within which another onset method counts as
    /// the reference's (`--lag-tolerance`; the methods section).
    #[serde(default = "default_lag_tolerance")]
    pub lag_tolerance: f64,
    /// Title of the HTML page.
    pub title: String,
}

impl ReportOptions {
    /// These options with the bootstrap seeded `k` further on: a second
    /// set of samples fitted with them is bootstrapped independently of the
    /// first (see [`difference`]).
    pub fn offset_seed(&self, k: u64) -> Self {
        ReportOptions {
            bootstrap: BootstrapOptions {
                seed: self.bootstrap.seed.wrapping_add(k),
                ..self.bootstrap
            },
            ..self.clone()
        }
    }
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            bootstrap: BootstrapOptions::default(),
            min_points: NT_MIN_POINTS,
            max_lower_bounds: MAX_LOWER_BOUNDS,
            nt_min_points: NT_MIN_POINTS,
            alpha_0: 24.0,
            lower_bounds: Vec::new(),
            lag_tolerance: DEFAULT_LAG_TOLERANCE,
            title: "ribbon report".to_string(),
        }
    }
}

/// Default of [`ReportOptions::lag_tolerance`]: the 2 % on `alpha_c` the
/// converged campaigns are meshed for (`sweeps/paper-converged.toml`,
/// `sweeps/onset-methods.toml`), below which a lag cannot be told from the
/// discretisation's own error.
pub const DEFAULT_LAG_TOLERANCE: f64 = 0.02;

fn default_lag_tolerance() -> f64 {
    DEFAULT_LAG_TOLERANCE
}

/// Default of [`ReportOptions::max_lower_bounds`]: high enough that the
/// scan visits every distinct `1/eps` of a campaign of hundreds of samples,
/// bounded so that one of tens of thousands stays a few seconds.
pub const MAX_LOWER_BOUNDS: usize = 1000;

/// How the residual stress is measured (printed in the report).
pub const RESIDUAL_STRESS_RULE: &str = "the sigma_res fit (gamma'_res) takes every recorded \
stress point marked buckled, at every recorded confinement alpha (the fixed ones and the \
multiples of each sample's own onset, `stress_onset_ratios`), as one point \
(-sigma_yy(0)/T, eps): n counts points and `samples` the samples they come from; the \
bootstrap resamples samples (or ribbons), so a sample's points move together. Each \
confinement (a fixed alpha, or a multiple of alpha_c) is also fitted alone \
(`residual_stress_by_confinement`), which shows whether the law depends on alpha. Samples \
with no buckled stress point are counted as missing.";

/// Wall time of the stages of [`write_report`], in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timings {
    /// The lower-bound scan (all four quantities, with bootstrap).
    pub scan: f64,
    /// The `alpha_0`-free fits (with bootstrap) and the samples' strips.
    pub threshold_fits: f64,
    pub figures: f64,
    /// The methods section (0 when there is none).
    pub methods: f64,
    pub html: f64,
    pub total: f64,
}

/// What [`write_report`] wrote and found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportSummary {
    /// `fits.json`.
    pub fits_json: PathBuf,
    /// `report.html`.
    pub report_html: PathBuf,
    /// Every figure (PNG and SVG).
    pub figures: Vec<FigureFile>,
    /// Samples the main fits consider: all given, unless they hold more than
    /// one onset protocol (then those of [`methods::main_protocol`]).
    pub n_samples: usize,
    /// Samples in the longitudinal fits.
    pub n_longitudinal: usize,
    /// Samples excluded from them.
    pub n_excluded: usize,
    /// The near-threshold boundary.
    pub nt_boundary: Option<f64>,
    /// Why it is what it is (see [`NtBoundary::reason`]).
    pub nt_boundary_reason: String,
    /// Fitted `alpha_0` of the threshold-free fit over all samples, if it
    /// succeeded.
    pub alpha_0_free: Option<f64>,
    /// Number of scan rows that are null.
    pub null_fits: usize,
    /// The samples against their infinite strips.
    pub continuum: ContinuumSummary,
    /// The wavelength normalisation that collapses the ribbons best (see
    /// [`laws::Collapse`]).
    pub wavelength_collapse_best: Option<&'static str>,
    /// The methods section, when the samples hold more than one onset
    /// protocol (see [`methods`]).
    pub methods: Option<MethodsSummary>,
    /// Stage timings.
    pub timings: Timings,
    /// The exponents against the lower bound the report drew (not in the
    /// JSON: `fits.json` has them), for a comparison of two reports.
    #[serde(skip)]
    pub scan: Scan,
}

/// The samples against their infinite strips, in brief (every row is in
/// `fits.json`, `continuum`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContinuumSummary {
    /// Samples compared (the strip solved, an onset found).
    pub n: usize,
    /// Smallest, mean and largest `alpha_c / alpha_c(continuum)`.
    pub ratio_min: Option<f64>,
    pub ratio_mean: Option<f64>,
    pub ratio_max: Option<f64>,
    /// Samples whose phase the strip calls otherwise, by job id.
    pub phase_disagreements: Vec<String>,
}

impl ContinuumSummary {
    fn of(rows: &[continuum::ContinuumRow]) -> Self {
        let ratios: Vec<f64> = rows.iter().filter_map(|r| r.ratio).collect();
        let n = ratios.len();
        ContinuumSummary {
            n,
            ratio_min: ratios.iter().copied().reduce(f64::min),
            ratio_mean: (n > 0).then(|| ratios.iter().sum::<f64>() / n as f64),
            ratio_max: ratios.iter().copied().reduce(f64::max),
            phase_disagreements: rows
                .iter()
                .filter(|r| !r.phase_agrees)
                .map(|r| r.job_id.clone())
                .collect(),
        }
    }
}

#[derive(Serialize)]
struct BootstrapInfo {
    method: &'static str,
    interval: &'static str,
    confidence: f64,
    resamples: usize,
    seed: u64,
    generator: &'static str,
}

/// The `alpha_0`-free fit on the samples with `1/eps > lower_bound`.
#[derive(Debug, Clone, PartialEq)]
pub struct ThresholdFree {
    /// Lower bound on `1/eps`.
    pub lower_bound: f64,
    /// The fit, or why there is none.
    pub result: Result<ThresholdFit, FitFailure>,
}

#[derive(Serialize)]
struct Alpha0Free<'a> {
    lower_bound: f64,
    law: &'static str,
    fit: Option<&'a ThresholdFit>,
    error: Option<String>,
}

#[derive(Serialize)]
struct FitsJson<'a> {
    schema: &'static str,
    n_samples: usize,
    n_longitudinal: usize,
    n_excluded: usize,
    excluded: &'a [Exclusion],
    excluded_by_phase: std::collections::BTreeMap<&'a str, usize>,
    options: &'a ReportOptions,
    bootstrap: BootstrapInfo,
    residual_stress_rule: &'static str,
    lower_bounds: &'a [f64],
    rows: &'a [ScanRow],
    alpha0_free: Vec<Alpha0Free<'a>>,
    nt_boundary: &'a NtBoundary,
    thresholded_figure_lower_bound: f64,
    residual_stress_by_confinement: &'a [SideFit],
    wavelength_vs_tension: &'a [SideFit],
    wavelength_collapse: &'a Collapse,
    continuum: &'a [continuum::ContinuumRow],
    continuum_unsolved: &'a [(String, String)],
    /// Which samples the fits use when several onset protocols are present,
    /// and where the methods section is (`null`: one protocol).
    methods: Option<&'a MethodsSummary>,
    figures: Vec<String>,
}

/// Fit, draw and write the whole report into `out_dir` (created if needed):
/// `fits.json`, every figure as `<name>.png` and `<name>.svg`, and
/// `report.html`.
///
/// Only samples with `phase == "longitudinal"` (and a finite positive
/// `1/eps`) enter the fits; the others are listed with the reason.
/// Degenerate fits are `null` with a message, never NaN. Samples of more
/// than one onset protocol are never pooled: the fits use one protocol's
/// ([`methods::main_samples`]) and the methods section (`methods.md`,
/// `methods.json`, `onset_lag_vs_eps`, a section of the page) fits each.
pub fn write_report(
    all_samples: &[SampleRecord],
    out_dir: &Path,
    opts: &ReportOptions,
) -> Result<ReportSummary, ReportError> {
    let t0 = Instant::now();
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    let main = methods::main_samples(all_samples);
    let samples: &[SampleRecord] = &main;
    let (used, excluded) = partition(samples);
    let scan = run_scan(&used, opts);
    let nt_full = nt_boundary(&scan, opts.nt_min_points);
    let nt = nt_full.value;
    let t_scan = t0.elapsed().as_secs_f64();
    let (threshold_index, threshold_why) = threshold_choice(&scan, &nt_full, opts);
    let threshold_lb = scan
        .lower_bounds
        .get(threshold_index)
        .copied()
        .unwrap_or(0.0);
    let threshold_free = threshold_free_fits(&used, threshold_lb, opts);
    let side = SideFits {
        residual_by_confinement: residual_by_confinement(&used, opts),
        wavelength_vs_tension: wavelength_vs_tension(&used, opts),
        collapse: wavelength_collapse(&used, &scan),
    };
    let (continuum_rows, continuum_unsolved) = continuum::compare(samples);
    let t_fits = t0.elapsed().as_secs_f64();

    let others: Vec<&SampleRecord> = samples
        .iter()
        .filter(|s| s.phase != "longitudinal")
        .collect();
    let figs = figures::write_figures(
        &figures::FigureInput {
            used: &used,
            others: &others,
            scan: &scan,
            threshold: &threshold_free,
            nt_boundary: nt,
            threshold_index,
            threshold_why,
            alpha_0: opts.alpha_0,
            continuum: &continuum_rows,
            side: &side,
        },
        out_dir,
    )?;
    let t_figs = t0.elapsed().as_secs_f64();
    let methods = methods::write_methods(all_samples, out_dir, opts)?;
    let methods_summary = methods.as_ref().map(methods::Methods::summary);
    let t_methods = t0.elapsed().as_secs_f64();
    // every figure written, the methods section's too (the page embeds the
    // scaling figures in its own section and the lag figure in the methods')
    let mut listed = figs.clone();
    listed.extend(methods.iter().flat_map(|m| m.figures.iter().cloned()));

    let fits_json = write_fits_json(
        &Fitted {
            n_samples: samples.len(),
            used: &used,
            excluded: &excluded,
            others: &others,
            scan: &scan,
            nt: &nt_full,
            threshold_lb,
            threshold_free: &threshold_free,
            side: &side,
            continuum: &continuum_rows,
            continuum_unsolved: &continuum_unsolved,
            methods: methods_summary.as_ref(),
        },
        opts,
        &listed,
        out_dir,
    )?;

    let report_html = html::write_html(
        &html::HtmlInput {
            opts,
            n_samples: samples.len(),
            n_used: used.len(),
            excluded: &excluded,
            others: &others,
            scan: &scan,
            threshold: &threshold_free,
            nt_boundary: &nt_full,
            side: &side,
            figures: &figs,
            main_fits_note: methods_summary
                .as_ref()
                .map(|m| main_fits_note(m, samples.len())),
        },
        out_dir,
    )?;
    if let Some(m) = &methods {
        super::html::append_section(&report_html, &methods::html_section(m)?)?;
    }
    let total = t0.elapsed().as_secs_f64();
    Ok(ReportSummary {
        fits_json,
        report_html,
        n_samples: samples.len(),
        n_longitudinal: used.len(),
        n_excluded: excluded.len(),
        nt_boundary: nt,
        nt_boundary_reason: nt_full.reason.clone(),
        alpha_0_free: threshold_free[0].result.as_ref().ok().map(|t| t.alpha_0),
        null_fits: scan.rows.iter().filter(|r| r.exponent.is_none()).count(),
        continuum: ContinuumSummary::of(&continuum_rows),
        wavelength_collapse_best: side.collapse.best,
        figures: listed,
        methods: methods_summary,
        timings: Timings {
            scan: t_scan,
            threshold_fits: t_fits - t_scan,
            figures: t_figs - t_fits,
            methods: t_methods - t_figs,
            html: total - t_methods,
            total,
        },
        scan,
    })
}

/// The page's sentence on which samples its fits use, when the campaign
/// holds several onset protocols.
fn main_fits_note(m: &MethodsSummary, n: usize) -> String {
    let others: Vec<String> = m
        .groups
        .iter()
        .filter(|(label, _)| {
            *label != m.main_fits && !label.starts_with(&format!("{}, ", m.main_fits))
        })
        .map(|(label, k)| format!("{k} “{label}”"))
        .collect();
    format!(
        "This campaign holds more than one way of seeing the onset, and a law fitted across \
         them would mix onsets that differ by construction: the fits, tables and figures of \
         this page use only the {n} “{}” samples; the others ({}) are fitted group by group in \
         the section “Onset methods” (methods.md, methods.json).",
        m.main_fits,
        others.join(", ")
    )
}

/// The scan index of the thresholded-fit figure's lower bound, and why it
/// is that one: the first `--lower-bound` given, else `nt_boundary`, else the
/// middle of the scan.
fn threshold_choice(scan: &Scan, nt: &NtBoundary, opts: &ReportOptions) -> (usize, &'static str) {
    let asked = opts
        .lower_bounds
        .first()
        .and_then(|&x| scan.lower_bounds.iter().position(|&lb| lb == x));
    match (asked, nt.index) {
        (Some(k), _) => (k, "the lower bound asked for (--lower-bound)"),
        (None, Some(k)) => (k, "the near-threshold boundary nt_boundary"),
        (None, None) => (
            scan.lower_bounds.len() / 2,
            "the middle of the scan (nt_boundary is null)",
        ),
    }
}

/// The `alpha_0`-free fits: over all samples, over those above the
/// thresholded figure's lower bound (where the law is expected to hold near
/// threshold), and above every lower bound asked for.
fn threshold_free_fits(
    used: &[&SampleRecord],
    threshold_lb: f64,
    opts: &ReportOptions,
) -> Vec<ThresholdFree> {
    let mut bounds = vec![0.0];
    for &lb in std::iter::once(&threshold_lb).chain(&opts.lower_bounds) {
        if lb > 0.0 && !bounds.contains(&lb) {
            bounds.push(lb);
        }
    }
    bounds
        .into_iter()
        .map(|lb| {
            let (eps, alpha): (Vec<f64>, Vec<f64>) = used
                .iter()
                .filter(|s| s.inv_eps > lb)
                .filter_map(|s| Some((1.0 / s.inv_eps, s.alpha_c?)))
                .unzip();
            ThresholdFree {
                lower_bound: lb,
                result: fit_threshold_power_law(&eps, &alpha, &opts.bootstrap),
            }
        })
        .collect()
}

/// The fits beside the scan (see [`laws`]).
pub(crate) struct SideFits {
    pub(crate) residual_by_confinement: Vec<SideFit>,
    pub(crate) wavelength_vs_tension: Vec<SideFit>,
    pub(crate) collapse: Collapse,
}

/// What the fits found, as `fits.json` records it.
struct Fitted<'a> {
    methods: Option<&'a MethodsSummary>,
    n_samples: usize,
    used: &'a [&'a SampleRecord],
    excluded: &'a [Exclusion],
    others: &'a [&'a SampleRecord],
    scan: &'a Scan,
    nt: &'a NtBoundary,
    threshold_lb: f64,
    threshold_free: &'a [ThresholdFree],
    side: &'a SideFits,
    continuum: &'a [continuum::ContinuumRow],
    continuum_unsolved: &'a [(String, String)],
}

/// Write `fits.json` into `out_dir`.
fn write_fits_json(
    f: &Fitted<'_>,
    opts: &ReportOptions,
    figs: &[FigureFile],
    out_dir: &Path,
) -> Result<PathBuf, ReportError> {
    let json = FitsJson {
        schema: "ribbon.report.fits/1",
        n_samples: f.n_samples,
        n_longitudinal: f.used.len(),
        n_excluded: f.excluded.len(),
        excluded: f.excluded,
        excluded_by_phase: f.others.iter().fold(Default::default(), |mut m, s| {
            *m.entry(s.phase.as_str()).or_insert(0) += 1;
            m
        }),
        options: opts,
        bootstrap: BootstrapInfo {
            method: "poisson: ci95_* give every sample an independent Poisson(1) weight per resample; block_ci95_* give every ribbon (h/W, W, L) one, carried by all its samples; both shared by all quantities and lower bounds",
            interval: "percentile",
            confidence: fit::CI_LEVEL,
            resamples: opts.bootstrap.resamples,
            seed: opts.bootstrap.seed,
            generator: "rand_chacha::ChaCha8Rng::seed_from_u64(seed), stream = resample index",
        },
        residual_stress_rule: RESIDUAL_STRESS_RULE,
        lower_bounds: &f.scan.lower_bounds,
        rows: &f.scan.rows,
        alpha0_free: f
            .threshold_free
            .iter()
            .map(|t| Alpha0Free {
                lower_bound: t.lower_bound,
                law: "alpha_c = alpha_0 + A eps^gamma (least squares in alpha_c, 1/eps > lower_bound)",
                fit: t.result.as_ref().ok(),
                error: t.result.as_ref().err().map(|e| e.to_string()),
            })
            .collect(),
        nt_boundary: f.nt,
        thresholded_figure_lower_bound: f.threshold_lb,
        residual_stress_by_confinement: &f.side.residual_by_confinement,
        wavelength_vs_tension: &f.side.wavelength_vs_tension,
        wavelength_collapse: &f.side.collapse,
        continuum: f.continuum,
        continuum_unsolved: f.continuum_unsolved,
        methods: f.methods,
        figures: figs.iter().map(|f| f.name.clone()).collect(),
    };
    let fits_json = out_dir.join("fits.json");
    let text = serde_json::to_string_pretty(&json)?;
    std::fs::write(&fits_json, text).map_err(|e| ReportError::io(&fits_json, e))?;
    Ok(fits_json)
}

#[cfg(test)]
mod tests;
