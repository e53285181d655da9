//! The methods section of `ribbon report`: does the way the onset is seen
//! change the scaling laws? (issue 19.)
//!
//! # Groups
//!
//! Each sample carries its [`Protocol`]: quasi-static, continuum, or a
//! dynamic method (`implicit`, `explicit`) with its twist rate, time step
//! and damping. [`groups`] sorts a campaign's samples into onset
//! definitions: `quasi-static` (the stability onset, `results.alpha_c`),
//! `quasi-static, amplitude` (the same samples by their amplitude onset on
//! the quasi-static branch, where they have one), `continuum`, and one group
//! per dynamic protocol (its amplitude onset, the only one it has).
//!
//! # What the main fits use
//!
//! The scaling report never pools protocols into one law: a dynamic
//! sample's onset lags the quasi-static one and its wavelength is read on a
//! different state, so pooling would fit neither. When a campaign holds
//! more than one protocol, the main fits (and every figure and table of the
//! scaling report) use the quasi-static samples, or, without any, the first
//! protocol in [`Protocol::order`] (continuum, then the slowest dynamic
//! rate) ([`main_samples`]); the page and `fits.json` (`methods`) say so. A
//! campaign with one protocol is reported as it always was, and writes no
//! methods section (the amplitude group of its quasi-static samples alone
//! does not make one).
//!
//! # The section
//!
//! With more than one protocol, [`write_methods`] fits every group ([`fits`]:
//! `gamma`, `delta_w`, `gamma'` over all its longitudinal samples and above
//! each `--lower-bound`, 20 if none, with sample and ribbon intervals),
//! takes each group's differences to the reference group (the one the main
//! fits use) with the interval of independent bootstraps (group `k` seeded
//! `seed + k`; `scaling::difference`), computes the onset lag of every
//! sample against the reference at its ribbon and tension ([`lag`]), and
//! writes `methods.md`, `methods.json`, the figure `onset_lag_vs_eps` and a
//! section of `report.html` ([`html_section`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

mod figures;
pub mod fits;
pub mod groups;
mod html;
pub mod lag;
mod markdown;
mod protocol;
pub mod rate;

pub use groups::{groups, main_protocol, main_samples, protocols, Criterion, Group};
pub use html::html_section;
pub use protocol::Protocol;

use super::plot::FigureFile;
use super::{ReportError, ReportOptions, SampleRecord};
use fits::{group_fits, scans, GroupFit};
use lag::{lag_rows, LagRow};

/// One onset definition's fits and lag.
#[derive(Debug, Clone, Serialize)]
pub struct GroupReport {
    pub label: String,
    pub protocol: Protocol,
    pub criterion: Criterion,
    /// Samples of the group, and of them those in the fits (longitudinal).
    pub n_samples: usize,
    pub n_longitudinal: usize,
    /// The bootstrap seed of the group's fits.
    pub seed: u64,
    /// Whether this is the reference the differences are taken to.
    pub is_reference: bool,
    pub fits: Vec<GroupFit>,
    /// Every sample's lag behind the reference (empty for the reference).
    pub lag: Vec<LagRow>,
}

/// What the methods section found (`methods.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Methods {
    pub schema: &'static str,
    /// The group the main fits use, which is also the reference.
    pub reference: String,
    /// The lower bounds besides 0 (`--lower-bound`, else 20).
    pub lower_bounds: Vec<f64>,
    pub groups: Vec<GroupReport>,
    /// `--lag-tolerance`: the relative lag within which a group's onset
    /// counts as the reference's.
    pub lag_tolerance: f64,
    /// Where each group with lags is within the tolerance.
    pub agreement: Vec<rate::Agreement>,
    /// How the lag of each dynamic family falls with the twist rate.
    pub rate_scaling: Vec<rate::RateScaling>,
    /// `methods.md`, `methods.json`, and the figure (not in the JSON).
    #[serde(skip)]
    pub files: Vec<PathBuf>,
    #[serde(skip)]
    pub figures: Vec<FigureFile>,
}

/// The methods section in brief, for `fits.json` and the report's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodsSummary {
    /// The group the main fits use.
    pub main_fits: String,
    /// Every group and its number of samples.
    pub groups: Vec<(String, usize)>,
    /// The files of the section, by name.
    pub files: Vec<String>,
}

impl Methods {
    /// Every group's fit in the exponent tables' order: law by law and
    /// bound by bound (the first group's order), each group in turn.
    pub(crate) fn table_rows(&self) -> impl Iterator<Item = (&GroupReport, &GroupFit)> {
        let keys = self.groups.first().map_or(&[][..], |g| &g.fits[..]);
        keys.iter().flat_map(move |k| {
            self.groups.iter().filter_map(move |g| {
                let f = g
                    .fits
                    .iter()
                    .find(|f| (f.quantity, f.lower_bound) == (k.quantity, k.lower_bound))?;
                Some((g, f))
            })
        })
    }

    pub fn summary(&self) -> MethodsSummary {
        MethodsSummary {
            main_fits: self.reference.clone(),
            groups: self
                .groups
                .iter()
                .map(|g| (g.label.clone(), g.n_samples))
                .collect(),
            files: self
                .files
                .iter()
                .filter_map(|f| Some(f.file_name()?.to_string_lossy().into_owned()))
                .collect(),
        }
    }
}

/// Fit every onset definition of `samples` and write the section's files
/// into `out_dir`; `None` (nothing written) when the samples hold one
/// protocol or none.
pub fn write_methods(
    samples: &[SampleRecord],
    out_dir: &Path,
    opts: &ReportOptions,
) -> Result<Option<Methods>, ReportError> {
    if protocols(samples).len() <= 1 {
        return Ok(None);
    }
    let mut m = analyse(samples, opts);
    m.figures = figures::write_figures(&m, out_dir)?;
    let json = out_dir.join("methods.json");
    std::fs::write(&json, serde_json::to_string_pretty(&m)?)
        .map_err(|e| ReportError::io(&json, e))?;
    let md = out_dir.join("methods.md");
    std::fs::write(&md, markdown::render(&m)).map_err(|e| ReportError::io(&md, e))?;
    m.files = vec![md, json];
    m.files.extend(
        m.figures
            .iter()
            .flat_map(|f| [f.png.clone(), f.svg.clone()]),
    );
    Ok(Some(m))
}

/// The groups, their fits beside the reference's, and their lags (no
/// files).
pub fn analyse(samples: &[SampleRecord], opts: &ReportOptions) -> Methods {
    let groups = groups(samples);
    let main = main_protocol(samples);
    let r = groups
        .iter()
        .position(|g| Some(g.protocol) == main)
        .unwrap_or(0);
    let scans = scans(&groups, opts);
    let reports = groups
        .iter()
        .enumerate()
        .map(|(k, g)| GroupReport {
            label: g.label.clone(),
            protocol: g.protocol,
            criterion: g.criterion,
            n_samples: g.samples.len(),
            n_longitudinal: super::partition(&g.samples).0.len(),
            seed: opts.bootstrap.seed.wrapping_add(k as u64),
            is_reference: k == r,
            fits: group_fits(&scans[r], &scans[k], k == r, opts),
            lag: if k == r {
                Vec::new()
            } else {
                lag_rows(&groups[r].samples, &g.samples)
            },
        })
        .collect();
    let mut m = Methods {
        schema: "ribbon.report.methods/2",
        reference: groups.get(r).map_or_else(String::new, |g| g.label.clone()),
        lower_bounds: fits::lower_bounds(opts),
        groups: reports,
        lag_tolerance: opts.lag_tolerance,
        agreement: Vec::new(),
        rate_scaling: Vec::new(),
        files: Vec::new(),
        figures: Vec::new(),
    };
    let tol = opts.lag_tolerance;
    m.agreement = m
        .groups
        .iter()
        .filter_map(|g| rate::agreement(g, tol))
        .collect();
    let bounds: Vec<f64> = std::iter::once(0.0)
        .chain(m.lower_bounds.iter().copied())
        .collect();
    m.rate_scaling = rate::rate_scaling(&m, tol, &bounds);
    m
}

#[cfg(test)]
mod tests;
