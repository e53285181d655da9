//! `ribbon report --compare A B`: two campaigns side by side, so a reader
//! sees what a discretisation does to the scaling laws.
//!
//! * The exponent table: every law of the scaling report over all samples
//!   and above each `--lower-bound`, for A and for B with both bootstrap
//!   intervals (samples, ribbons), and the difference `B - A` with its
//!   interval.
//! * Per sample (matched by ribbon and tension): `alpha_c`, `lambda / L` and
//!   `sigma_c(0)/T` of A, of B and of the continuum strip, and the figure of
//!   their ratios to the continuum against `1/eps`.
//!
//! # The difference's interval
//!
//! A and B are bootstrapped independently: B's weights come from the seed
//! plus one, so resample `b` of A and resample `b` of B are independent
//! draws, and `B_b - A_b` over the resamples is the bootstrap distribution
//! of the difference; its interval is the percentile one (2.5 %, 97.5 %;
//! `scaling::difference`, shared with the methods section). Where both
//! campaigns simulate the same ribbons, their errors may be correlated
//! (same tensions, same clamps); treating them as independent then makes
//! the interval of the difference wider, not narrower, than a paired one.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::scaling::continuum::{self, ContinuumRow};
use super::scaling::difference::paired;
pub use super::scaling::difference::SideExponent;
use super::scaling::scan::{Quantity, Scan};
use super::scaling::{write_report, ReportOptions, ReportSummary, SampleRecord};
use super::{FigureFile, ReportError};

mod figures;
mod markdown;

/// One campaign of the comparison.
pub struct Side<'a> {
    /// What it is called in the tables (a campaign name or a file stem).
    pub label: String,
    /// Its finished samples.
    pub samples: &'a [SampleRecord],
}

/// One law at one lower bound, A beside B.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExponentRow {
    pub quantity: &'static str,
    pub exponent_name: &'static str,
    pub law: &'static str,
    pub lower_bound: f64,
    pub a: SideExponent,
    pub b: SideExponent,
    /// `B - A`.
    pub difference: Option<f64>,
    /// Its bootstrap interval (see the module documentation).
    pub difference_ci95: Option<(f64, f64)>,
}

/// One ribbon and tension in both campaigns, beside the continuum strip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleRow {
    pub h_over_w: f64,
    pub width: f64,
    pub length: f64,
    pub tension: f64,
    pub inv_eps: f64,
    /// The two samples beside the strip (A's strip; the strip is the same).
    pub a: ContinuumRow,
    pub b: ContinuumRow,
}

/// One side's near-threshold boundary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NtSide {
    pub value: Option<f64>,
    pub reason: String,
}

impl NtSide {
    fn of(r: &ReportSummary) -> Self {
        NtSide {
            value: r.nt_boundary,
            reason: r.nt_boundary_reason.clone(),
        }
    }
}

/// What `--compare` found and wrote.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    /// Samples and longitudinal samples of each.
    pub a_samples: usize,
    pub b_samples: usize,
    pub a_longitudinal: usize,
    pub b_longitudinal: usize,
    pub exponents: Vec<ExponentRow>,
    /// Each side's near-threshold boundary (`None`: none found) and why.
    pub nt_boundary: [NtSide; 2],
    /// Ribbons and tensions in both, by `1/eps`.
    pub matched: Vec<SampleRow>,
    /// Samples in only one of the two.
    pub only_a: usize,
    pub only_b: usize,
    /// Each side's full report (in `DIR/<label>/`).
    #[serde(skip)]
    pub reports: [ReportSummary; 2],
    /// `compare.json`, `compare.md` and the figures (not in the JSON, which
    /// then does not depend on where it was written).
    #[serde(skip)]
    pub files: Vec<PathBuf>,
    #[serde(skip)]
    pub figures: Vec<FigureFile>,
}

/// Compare `a` with `b`: each side's full report in `out_dir/<label>/`, then
/// `compare.json`, `compare.md` and the figures in `out_dir`.
pub fn write_comparison(
    a: &Side<'_>,
    b: &Side<'_>,
    out_dir: &Path,
    opts: &ReportOptions,
) -> Result<Comparison, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    let (dir_a, dir_b) = side_dirs(&a.label, &b.label);
    let opts_b = opts.offset_seed(1);
    let report_a = write_report(a.samples, &out_dir.join(&dir_a), opts)?;
    let report_b = write_report(b.samples, &out_dir.join(&dir_b), &opts_b)?;
    // The exponents each side's report fitted (one onset protocol's samples).
    let exponents = exponent_rows(&report_a.scan, &report_b.scan, opts);
    let (matched, only_a, only_b) = match_samples(a.samples, b.samples);
    let mut cmp = Comparison {
        a: a.label.clone(),
        b: b.label.clone(),
        a_samples: a.samples.len(),
        b_samples: b.samples.len(),
        a_longitudinal: report_a.n_longitudinal,
        b_longitudinal: report_b.n_longitudinal,
        exponents,
        nt_boundary: [NtSide::of(&report_a), NtSide::of(&report_b)],
        matched,
        only_a,
        only_b,
        reports: [report_a, report_b],
        files: Vec::new(),
        figures: Vec::new(),
    };
    cmp.figures = figures::write_figures(&cmp, out_dir)?;
    let json = out_dir.join("compare.json");
    let text = serde_json::to_string_pretty(&cmp)?;
    std::fs::write(&json, text).map_err(|e| ReportError::io(&json, e))?;
    let md = out_dir.join("compare.md");
    std::fs::write(&md, markdown::render(&cmp)).map_err(|e| ReportError::io(&md, e))?;
    cmp.files = vec![json, md];
    cmp.files.extend(
        cmp.figures
            .iter()
            .flat_map(|f| [f.png.clone(), f.svg.clone()]),
    );
    Ok(cmp)
}

/// The two sides' report directories: their labels made file-safe, told
/// apart when they are the same.
fn side_dirs(a: &str, b: &str) -> (String, String) {
    let safe = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    let (da, db) = (safe(a), safe(b));
    if da == db {
        (format!("{da}-a"), format!("{db}-b"))
    } else {
        (da, db)
    }
}

/// Every law at lower bound 0 and at each bound asked for, A beside B.
fn exponent_rows(a: &Scan, b: &Scan, opts: &ReportOptions) -> Vec<ExponentRow> {
    let mut bounds = vec![0.0];
    bounds.extend(opts.lower_bounds.iter().copied().filter(|&x| x > 0.0));
    let mut rows = Vec::new();
    for lb in bounds {
        for q in Quantity::ALL {
            let Some(p) = paired(a, b, q, lb, opts.bootstrap.resamples) else {
                continue;
            };
            rows.push(ExponentRow {
                quantity: q.name(),
                exponent_name: q.exponent_name(),
                law: q.law(),
                lower_bound: lb,
                a: p.a,
                b: p.b,
                difference: p.difference,
                difference_ci95: p.difference_ci95,
            });
        }
    }
    rows
}

/// The samples in both campaigns beside the strip, by `1/eps`, and how many
/// are in only one.
fn match_samples(a: &[SampleRecord], b: &[SampleRecord]) -> (Vec<SampleRow>, usize, usize) {
    let by_id = |samples: &[SampleRecord]| -> HashMap<String, [String; 4]> {
        samples
            .iter()
            .map(|s| (s.job_id.clone(), s.match_key()))
            .collect()
    };
    let (keys_a, keys_b) = (by_id(a), by_id(b));
    let (rows_a, _) = continuum::compare(a);
    let (rows_b, _) = continuum::compare(b);
    let b_by_key: HashMap<&[String; 4], &ContinuumRow> = rows_b
        .iter()
        .filter_map(|r| Some((keys_b.get(&r.job_id)?, r)))
        .collect();
    let samples_a: HashMap<&str, &SampleRecord> =
        a.iter().map(|s| (s.job_id.as_str(), s)).collect();
    let mut matched: Vec<SampleRow> = rows_a
        .iter()
        .filter_map(|ra| {
            let rb = b_by_key.get(keys_a.get(&ra.job_id)?)?;
            let s = samples_a.get(ra.job_id.as_str())?;
            Some(SampleRow {
                h_over_w: s.h_over_w,
                width: s.width,
                length: s.length,
                tension: s.tension,
                inv_eps: s.inv_eps,
                a: ra.clone(),
                b: (*rb).clone(),
            })
        })
        .collect();
    matched.sort_by(|x, y| x.inv_eps.total_cmp(&y.inv_eps));
    let n = matched.len();
    (matched, a.len() - n, b.len() - n)
}

#[cfg(test)]
mod tests;
