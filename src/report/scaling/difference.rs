//! One law fitted on two sets of samples, side by side, and the interval of
//! the difference of the two exponents: what `--compare` (two campaigns)
//! and the methods section (two onset protocols of one campaign) both
//! report, defined once here.
//!
//! The two scans are bootstrapped independently (the second seeded with a
//! different seed, [`super::ReportOptions::offset_seed`]), so resample `b`
//! of one and resample `b` of the other are independent draws and
//! `B_b - A_b` over the resamples valid in both is the bootstrap
//! distribution of `B - A`; its interval is the percentile one. Where the
//! two sets share ribbons (or samples), their errors are correlated and this
//! interval is wider, not narrower, than a paired one.

use serde::Serialize;

use super::fit::{interval_gate, percentile_interval};
use super::scan::{Quantity, Scan, ScanRow};
use crate::report::text::sig;

/// One side's fit of one law at one lower bound.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SideExponent {
    pub exponent: Option<f64>,
    /// Interval resampling samples.
    pub ci95: Option<(f64, f64)>,
    /// Interval resampling ribbons.
    pub block_ci95: Option<(f64, f64)>,
    /// Points and samples in the fit.
    pub n: usize,
    pub samples: usize,
}

impl SideExponent {
    pub fn of(r: &ScanRow) -> Self {
        SideExponent {
            exponent: r.exponent,
            ci95: r.ci95_low.zip(r.ci95_high),
            block_ci95: r.block_ci95_low.zip(r.block_ci95_high),
            n: r.n,
            samples: r.samples,
        }
    }

    /// Markdown cell: exponent, sample interval, ribbon interval, `n`.
    pub(crate) fn cell(&self) -> String {
        match self.exponent {
            Some(e) => format!(
                "{} {} {} (n {})",
                sig(e, 3),
                md_interval(self.ci95),
                md_interval(self.block_ci95),
                self.n
            ),
            None => format!("no fit (n {})", self.n),
        }
    }
}

/// `[lo, hi]` to three significant digits, `–` when there is none.
pub(crate) fn md_interval(c: Option<(f64, f64)>) -> String {
    c.map_or("–".into(), |(a, b)| {
        format!("[{}, {}]", sig(a, 3), sig(b, 3))
    })
}

/// One law at one lower bound on both sides, and `B - A`.
#[derive(Debug, Clone, PartialEq)]
pub struct Paired {
    pub a: SideExponent,
    pub b: SideExponent,
    /// `B - A`.
    pub difference: Option<f64>,
    /// Its interval (see the module documentation).
    pub difference_ci95: Option<(f64, f64)>,
}

/// `q` at lower bound `lb` in both scans (`None` when either scan lacks
/// that bound); `requested` is the resamples each bootstrap drew.
pub fn paired(a: &Scan, b: &Scan, q: Quantity, lb: f64, requested: usize) -> Option<Paired> {
    let (ka, kb) = (index_of(a, lb)?, index_of(b, lb)?);
    let (ra, rb) = (a.row(q, ka)?, b.row(q, kb)?);
    let qi = Quantity::ALL.iter().position(|&x| x == q)?;
    let difference = rb.exponent.zip(ra.exponent).map(|(y, x)| y - x);
    let difference_ci95 = difference.and_then(|_| {
        difference_interval(
            &a.exponent_draws[qi][ka],
            &b.exponent_draws[qi][kb],
            requested,
        )
    });
    Some(Paired {
        a: SideExponent::of(ra),
        b: SideExponent::of(rb),
        difference,
        difference_ci95,
    })
}

fn index_of(scan: &Scan, lb: f64) -> Option<usize> {
    scan.lower_bounds.iter().position(|&x| x == lb)
}

/// Percentile interval of `B_b - A_b` over the resamples valid in both.
pub(crate) fn difference_interval(
    a: &[(u32, f64)],
    b: &[(u32, f64)],
    requested: usize,
) -> Option<(f64, f64)> {
    let mut diffs = Vec::with_capacity(a.len().min(b.len()));
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                diffs.push(b[j].1 - a[i].1);
                i += 1;
                j += 1;
            }
        }
    }
    interval_gate(diffs.len(), requested)
        .is_none()
        .then(|| percentile_interval(&mut diffs))
        .flatten()
}
