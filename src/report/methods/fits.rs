//! Each group's exponents, over all samples and above each lower bound,
//! and their differences to the reference group's (the scan and the
//! difference interval are the scaling report's and `--compare`'s).

use serde::Serialize;

use super::groups::Group;
use crate::report::scaling::difference::{paired, SideExponent};
use crate::report::scaling::scan::{partition, run_scan, Quantity, Scan};
use crate::report::ReportOptions;

/// The laws the methods section fits: the onset (`gamma`), the wavelength
/// in units of the width (`delta_w`, the near-threshold rule's) and the
/// critical stress (`gamma'`).
pub const QUANTITIES: [Quantity; 3] = [Quantity::AlphaC, Quantity::LambdaW, Quantity::SigmaC];

/// Lower bound on `1/eps` used when none is asked for (`--lower-bound`):
/// the near-threshold end of the published campaigns' range.
pub const DEFAULT_LOWER_BOUND: f64 = 20.0;

/// The lower bounds of the section besides 0: those asked for, else
/// [`DEFAULT_LOWER_BOUND`].
pub fn lower_bounds(opts: &ReportOptions) -> Vec<f64> {
    let asked: Vec<f64> = opts
        .lower_bounds
        .iter()
        .copied()
        .filter(|&x| x > 0.0)
        .collect();
    if asked.is_empty() {
        vec![DEFAULT_LOWER_BOUND]
    } else {
        asked
    }
}

/// Group `k`'s options: seed offset by `k` (every group bootstrapped
/// independently), and only lower bound 0 and [`lower_bounds`] (no scan).
fn group_options(opts: &ReportOptions, k: usize) -> ReportOptions {
    ReportOptions {
        max_lower_bounds: 0,
        lower_bounds: lower_bounds(opts),
        ..opts.offset_seed(k as u64)
    }
}

/// Fit every group's longitudinal samples; group `k` seeded `seed + k`.
pub fn scans(groups: &[Group], opts: &ReportOptions) -> Vec<Scan> {
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| run_scan(&partition(&g.samples).0, &group_options(opts, k)))
        .collect()
}

/// One law at one lower bound for one group, beside the reference group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupFit {
    pub quantity: &'static str,
    pub exponent_name: &'static str,
    pub law: &'static str,
    pub lower_bound: f64,
    /// The group's fit.
    pub fit: SideExponent,
    /// The group's exponent minus the reference group's (`None` for the
    /// reference itself or when either fit is null).
    pub difference: Option<f64>,
    /// Its interval (independent bootstraps; `scaling::difference`).
    pub difference_ci95: Option<(f64, f64)>,
    /// Whether the group's and the reference's 95 % intervals (resampling
    /// samples) overlap: "within intervals".
    pub within_intervals: Option<bool>,
}

/// Group `scan`'s fits of [`QUANTITIES`] at 0 and at each lower bound,
/// beside `reference` (`is_reference`: this is the reference group).
pub fn group_fits(
    reference: &Scan,
    scan: &Scan,
    is_reference: bool,
    opts: &ReportOptions,
) -> Vec<GroupFit> {
    let bounds = std::iter::once(0.0).chain(lower_bounds(opts));
    let mut out = Vec::new();
    for lb in bounds {
        for q in QUANTITIES {
            let Some(p) = paired(reference, scan, q, lb, opts.bootstrap.resamples) else {
                continue;
            };
            let compared = !is_reference;
            out.push(GroupFit {
                quantity: q.name(),
                exponent_name: q.exponent_name(),
                law: q.law(),
                lower_bound: lb,
                difference: p.difference.filter(|_| compared),
                difference_ci95: p.difference_ci95.filter(|_| compared),
                within_intervals: compared.then(|| overlap(p.a.ci95, p.b.ci95)).flatten(),
                fit: p.b,
            });
        }
    }
    out
}

/// Whether two intervals share a point (`None` if either is missing).
fn overlap(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<bool> {
    let ((a0, a1), (b0, b1)) = (a?, b?);
    Some(a0 <= b1 && b0 <= a1)
}
