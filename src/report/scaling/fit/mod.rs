//! Power-law fits with uncertainties.
//!
//! * [`fit_power_law`]: `y = A x^p` by ordinary least squares on
//!   `(ln x, ln y)`, with the textbook standard errors of `p` and `ln A`, the
//!   residual standard deviation (in `ln y`), and a seeded bootstrap over the
//!   points for percentile 95 % intervals.
//! * [`fit_threshold_power_law`]: `alpha_c = alpha_0 + A eps^gamma` with the
//!   threshold `alpha_0` free, by nonlinear least squares.
//!
//! # Bootstrap
//!
//! The bootstrap is the *Poisson bootstrap*: in every resample each point
//! (each sample of the campaign) gets an independent weight `w ~ Poisson(1)`
//! and the weighted fit is redone. It is asymptotically equivalent to the
//! classic multinomial "draw n with replacement" bootstrap (Hanley &
//! MacGibbon 2006; Chamandy et al. 2012), and it has one property the scan
//! needs: a sample's weight does not depend on which other samples are in the
//! fit, so one set of weights per resample serves every lower bound of a
//! `1/eps` scan at once (prefix sums over samples sorted by `1/eps`), making
//! the scan cost `O(resamples * samples)` instead of
//! `O(resamples * samples * lower bounds)`. The random stream of resample `b`
//! is `ChaCha8Rng::seed_from_u64(seed)` with stream number `b`, so results do
//! not depend on the number of threads. Resamples whose weighted points do
//! not determine the fit (fewer than two distinct `x` with positive weight)
//! are discarded and counted; the interval is reported only when at least
//! half of the resamples (and at least [`MIN_VALID_RESAMPLES`]) are valid.
//! Intervals are percentile intervals (2.5 % and 97.5 % quantiles, linear
//! interpolation between order statistics).
//!
//! The same generator also draws one weight per *block* instead of per
//! sample ([`Resampled::Blocks`]): the scan's second interval resamples
//! whole ribbons, whose samples share a mesh, a material and a calibration.
//!
//! Degenerate inputs never panic and never produce NaN: they give a
//! [`FitFailure`] that says what went wrong.

use std::fmt;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod threshold;
#[cfg(test)]
pub(crate) use threshold::{brent_min, ThresholdData};
pub use threshold::{fit_threshold_power_law, ThresholdFit};

/// Confidence level of every interval in the report.
pub const CI_LEVEL: f64 = 0.95;

/// Smallest number of valid bootstrap resamples for an interval to be given.
pub const MIN_VALID_RESAMPLES: usize = 20;

/// Default number of bootstrap resamples.
pub const DEFAULT_RESAMPLES: usize = 2000;

/// Settings of the seeded bootstrap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BootstrapOptions {
    /// Number of resamples (0 disables the bootstrap: no intervals).
    pub resamples: usize,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        BootstrapOptions {
            resamples: DEFAULT_RESAMPLES,
            seed: 2026,
        }
    }
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureKind {
    /// No points at all.
    Empty,
    /// `x` and `y` of different lengths.
    LengthMismatch { x_len: usize, y_len: usize },
    /// Fewer usable points than the fit needs.
    TooFewPoints { needed: usize },
    /// Every `x` is the same: the exponent is not determined.
    AllXEqual { x: f64 },
    /// The points lie exactly on a power law: no residual variance, so no
    /// uncertainty can be estimated. The exact exponent is given.
    ZeroResidualVariance { exponent: f64 },
    /// The optimum of a bounded search is on the bound.
    BoundaryOptimum { parameter: String, value: f64 },
    /// The fitted amplitude of the threshold law is not positive: the data
    /// do not rise above a threshold.
    NonPositiveAmplitude { amplitude: f64 },
}

/// A fit that could not be made, with the counts that explain it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitFailure {
    /// What went wrong.
    pub kind: FailureKind,
    /// Usable points (after dropping).
    pub n: usize,
    /// Points dropped because a value was non-finite or could not be logged.
    pub dropped: usize,
}

impl fmt::Display for FitFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            FailureKind::Empty => write!(f, "no points")?,
            FailureKind::LengthMismatch { x_len, y_len } => {
                write!(f, "x has {x_len} values but y has {y_len}")?
            }
            FailureKind::TooFewPoints { needed } => write!(
                f,
                "only {} usable point{} (at least {needed} needed)",
                self.n,
                if self.n == 1 { "" } else { "s" }
            )?,
            FailureKind::AllXEqual { x } => write!(
                f,
                "all {} points have the same x = {x:.6e}: the exponent is undetermined",
                self.n
            )?,
            FailureKind::ZeroResidualVariance { exponent } => write!(
                f,
                "the {} points lie exactly on a power law (exponent {exponent:.6}): \
                 zero residual variance, no uncertainty can be estimated",
                self.n
            )?,
            FailureKind::BoundaryOptimum { parameter, value } => write!(
                f,
                "the best {parameter} is on the search bound ({value:.4}): no interior optimum"
            )?,
            FailureKind::NonPositiveAmplitude { amplitude } => write!(
                f,
                "fitted amplitude {amplitude:.4e} is not positive: no threshold law"
            )?,
        }
        if self.dropped > 0 {
            write!(
                f,
                "; {} point{} dropped (non-finite, or non-positive where a logarithm is needed)",
                self.dropped,
                if self.dropped == 1 { "" } else { "s" }
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for FitFailure {}

/// Outcome of the bootstrap of one fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BootstrapSummary {
    /// Resamples requested.
    pub requested: usize,
    /// Resamples that gave a determined fit.
    pub valid: usize,
    /// Why no interval is given, if none is.
    pub note: Option<String>,
}

/// `y = A x^p`, fitted in log–log space.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerLawFit {
    /// Exponent `p`.
    pub exponent: f64,
    /// Standard error of `p` (least squares, `n - 2` degrees of freedom).
    pub exponent_stderr: f64,
    /// `ln A`.
    pub ln_prefactor: f64,
    /// Standard error of `ln A`.
    pub ln_prefactor_stderr: f64,
    /// `A`.
    pub prefactor: f64,
    /// Residual standard deviation of `ln y` (`sqrt(SSR / (n - 2))`).
    pub residual_std: f64,
    /// Points used.
    pub n: usize,
    /// Points dropped (non-finite or non-positive).
    pub dropped: usize,
    /// Bootstrap percentile 95 % interval of `p`.
    pub exponent_ci95: Option<(f64, f64)>,
    /// Bootstrap percentile 95 % interval of `A`.
    pub prefactor_ci95: Option<(f64, f64)>,
    /// How the bootstrap went.
    pub bootstrap: BootstrapSummary,
}

impl PowerLawFit {
    /// `A x^p`.
    pub fn eval(&self, x: f64) -> f64 {
        (self.ln_prefactor + self.exponent * x.ln()).exp()
    }
}

/// Least-squares line `ly = a + b lx` on already-logged data.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub slope: f64,
    pub intercept: f64,
    pub slope_se: f64,
    pub intercept_se: f64,
    pub residual_std: f64,
}

/// Relative tolerance under which the spread of `x` counts as zero.
const X_SPREAD_TOL: f64 = 1e-12;

/// OLS on logged data with at least 3 points.
pub(crate) fn ols_line(lx: &[f64], ly: &[f64]) -> Result<Line, FailureKind> {
    let n = lx.len();
    if n == 0 {
        return Err(FailureKind::Empty);
    }
    if n < 3 {
        return Err(FailureKind::TooFewPoints { needed: 3 });
    }
    let nf = n as f64;
    let mx = lx.iter().sum::<f64>() / nf;
    let my = ly.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&x, &y) in lx.iter().zip(ly) {
        let (dx, dy) = (x - mx, y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= X_SPREAD_TOL * X_SPREAD_TOL * nf * (1.0 + mx * mx) {
        return Err(FailureKind::AllXEqual { x: mx.exp() });
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ssr: f64 = lx
        .iter()
        .zip(ly)
        .map(|(&x, &y)| {
            let r = y - intercept - slope * x;
            r * r
        })
        .sum();
    let s2 = ssr / (nf - 2.0);
    let scale = 1.0 + ly.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if s2.sqrt() <= 1e-12 * scale || syy == 0.0 {
        return Err(FailureKind::ZeroResidualVariance { exponent: slope });
    }
    let slope_se = (s2 / sxx).sqrt();
    let intercept_se = (s2 * (1.0 / nf + mx * mx / sxx)).sqrt();
    Ok(Line {
        slope,
        intercept,
        slope_se,
        intercept_se,
        residual_std: s2.sqrt(),
    })
}

/// Whether a point `(x, y)` enters a log–log fit: both finite and positive.
pub(crate) fn loggable(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

/// Keep the pairs where both values are finite and positive; count the rest.
pub(crate) fn log_pairs(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>, usize) {
    let mut lx = Vec::with_capacity(x.len());
    let mut ly = Vec::with_capacity(x.len());
    let mut dropped = 0;
    for (&a, &b) in x.iter().zip(y) {
        if loggable(a, b) {
            lx.push(a.ln());
            ly.push(b.ln());
        } else {
            dropped += 1;
        }
    }
    (lx, ly, dropped)
}

/// Fit `y = A x^p` in log–log space with standard errors and a seeded
/// bootstrap (see the module documentation) for 95 % intervals.
///
/// Points with a non-finite or non-positive `x` or `y` are dropped and
/// counted in `dropped`.
pub fn fit_power_law(
    x: &[f64],
    y: &[f64],
    boot: &BootstrapOptions,
) -> Result<PowerLawFit, FitFailure> {
    if x.len() != y.len() {
        return Err(FitFailure {
            kind: FailureKind::LengthMismatch {
                x_len: x.len(),
                y_len: y.len(),
            },
            n: 0,
            dropped: 0,
        });
    }
    let (lx, ly, dropped) = log_pairs(x, y);
    let n = lx.len();
    let line = ols_line(&lx, &ly).map_err(|kind| FitFailure { kind, n, dropped })?;
    let series = BootSeries {
        rank: (0..n).collect(),
        lx,
        ly,
        ends: vec![n],
    };
    let draws = joint_bootstrap(&Resampled::Items(n), std::slice::from_ref(&series), boot);
    Ok(assemble_fit(line, n, dropped, &draws[0][0], boot.resamples))
}

/// Build a [`PowerLawFit`] from the full-data line and its bootstrap draws.
pub(crate) fn assemble_fit(
    line: Line,
    n: usize,
    dropped: usize,
    draws: &[Draw],
    requested: usize,
) -> PowerLawFit {
    let (exponent_ci95, prefactor_ci95, note) = match interval_gate(draws.len(), requested) {
        Some(note) => (None, None, Some(note)),
        None => {
            let mut s: Vec<f64> = draws.iter().map(|d| d.slope).collect();
            let mut a: Vec<f64> = draws.iter().map(|d| d.intercept).collect();
            let e = percentile_interval(&mut s);
            let l = percentile_interval(&mut a);
            let p = l.and_then(|(lo, hi)| {
                let (lo, hi) = (lo.exp(), hi.exp());
                (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
            });
            (e, p, None)
        }
    };
    let prefactor = line.intercept.exp();
    PowerLawFit {
        exponent: line.slope,
        exponent_stderr: line.slope_se,
        ln_prefactor: line.intercept,
        ln_prefactor_stderr: line.intercept_se,
        prefactor,
        residual_std: line.residual_std,
        n,
        dropped,
        exponent_ci95,
        prefactor_ci95,
        bootstrap: BootstrapSummary {
            requested,
            valid: draws.len(),
            note,
        },
    }
}

/// `None` if an interval may be given from `valid` of `requested`
/// resamples, otherwise the reason it may not.
pub(crate) fn interval_gate(valid: usize, requested: usize) -> Option<String> {
    if requested == 0 {
        Some("bootstrap disabled (0 resamples)".to_string())
    } else if valid < MIN_VALID_RESAMPLES || 2 * valid < requested {
        Some(format!(
            "only {valid} of {requested} bootstrap resamples gave a determined fit: no interval"
        ))
    } else {
        None
    }
}

/// The 95 % percentile interval of the draws' slopes, or `None` when too
/// few of the `requested` resamples were valid (see [`interval_gate`]).
pub(crate) fn slope_interval(draws: &[Draw], requested: usize) -> Option<(f64, f64)> {
    if interval_gate(draws.len(), requested).is_some() {
        return None;
    }
    let mut slopes: Vec<f64> = draws.iter().map(|d| d.slope).collect();
    percentile_interval(&mut slopes)
}

/// 2.5 % and 97.5 % quantiles (sorts `v`; linear interpolation between
/// order statistics). `None` for an empty or non-finite set.
pub(crate) fn percentile_interval(v: &mut [f64]) -> Option<(f64, f64)> {
    if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let a = (1.0 - CI_LEVEL) / 2.0;
    Some((quantile_sorted(v, a), quantile_sorted(v, 1.0 - a)))
}

/// The median (sorts `v`; the mean of the middle two of an even count).
/// `None` for an empty set.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(quantile_sorted(v, 0.5))
}

pub(crate) fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    let pos = q * (v.len() - 1) as f64;
    let i = pos.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    let t = pos - i as f64;
    v[i] * (1.0 - t) + v[j] * t
}

/// Random stream of resample `b`.
pub(crate) fn resample_rng(seed: u64, b: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(b as u64);
    rng
}

/// One draw from Poisson(1), by inversion of the CDF.
#[inline]
pub(crate) fn poisson1<R: Rng>(rng: &mut R) -> u32 {
    let u: f64 = rng.random();
    let mut k = 0u32;
    let mut p = (-1.0f64).exp();
    let mut c = p;
    while u > c && k < 30 {
        k += 1;
        p /= k as f64;
        c += p;
    }
    k
}

/// One quantity's points for the joint bootstrap: `rank[i]` is the index of
/// the sample that point `i` comes from (ascending), `ends` the prefix
/// lengths (in points) at which a fit is wanted.
pub(crate) struct BootSeries {
    pub rank: Vec<usize>,
    pub lx: Vec<f64>,
    pub ly: Vec<f64>,
    pub ends: Vec<usize>,
}

/// One valid bootstrap fit. The resample index is kept so that fits of
/// different series and prefixes from the same resample can be paired
/// (the simultaneous band of the near-threshold rule needs that).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Draw {
    pub resample: u32,
    pub slope: f64,
    pub intercept: f64,
}

/// Valid draws per series and per prefix end.
pub(crate) type Draws = Vec<Vec<Vec<Draw>>>;

/// What one Poisson weight is drawn for.
pub(crate) enum Resampled<'a> {
    /// Each of `n` items (samples) independently.
    Items(usize),
    /// Each block: `blocks[i]` is the block of item `i` (`0..n_blocks`), and
    /// every item of a block carries its block's weight (a block, or
    /// cluster, bootstrap: samples of one ribbon share its mesh, material
    /// and calibration, so their errors are not independent).
    Blocks {
        blocks: &'a [usize],
        n_blocks: usize,
    },
}

impl Resampled<'_> {
    fn n_items(&self) -> usize {
        match self {
            Resampled::Items(n) => *n,
            Resampled::Blocks { blocks, .. } => blocks.len(),
        }
    }

    /// Draw the weights of resample `rng` into `w` (one per item).
    fn draw<R: Rng>(&self, rng: &mut R, w: &mut [f64], block_w: &mut Vec<f64>) {
        match self {
            Resampled::Items(_) => w.iter_mut().for_each(|wi| *wi = poisson1(rng) as f64),
            Resampled::Blocks { blocks, n_blocks } => {
                block_w.clear();
                block_w.extend((0..*n_blocks).map(|_| poisson1(rng) as f64));
                for (wi, &b) in w.iter_mut().zip(blocks.iter()) {
                    *wi = block_w[b];
                }
            }
        }
    }
}

/// Poisson bootstrap shared by several series over the same items (see
/// [`Resampled`]). Returns, per series and per prefix end, the valid draws
/// in resample order.
pub(crate) fn joint_bootstrap(
    items: &Resampled<'_>,
    series: &[BootSeries],
    boot: &BootstrapOptions,
) -> Draws {
    const CHUNK: usize = 32;
    let n_chunks = boot.resamples.div_ceil(CHUNK);
    let chunks: Vec<Draws> = (0..n_chunks)
        .into_par_iter()
        .map(|c| {
            let mut out: Draws = series
                .iter()
                .map(|s| vec![Vec::with_capacity(CHUNK); s.ends.len()])
                .collect();
            let mut w = vec![0.0f64; items.n_items()];
            let mut block_w = Vec::new();
            for b in c * CHUNK..((c + 1) * CHUNK).min(boot.resamples) {
                let mut rng = resample_rng(boot.seed, b);
                items.draw(&mut rng, &mut w, &mut block_w);
                for (s, o) in series.iter().zip(out.iter_mut()) {
                    prefix_fits(s, &w, b as u32, o);
                }
            }
            out
        })
        .collect();
    let mut merged: Draws = series
        .iter()
        .map(|s| vec![Vec::with_capacity(boot.resamples); s.ends.len()])
        .collect();
    for chunk in chunks {
        for (m, c) in merged.iter_mut().zip(chunk) {
            for (mm, cc) in m.iter_mut().zip(c) {
                mm.extend(cc);
            }
        }
    }
    merged
}

/// Weighted least squares at each prefix end of `s`, pushing valid fits.
fn prefix_fits(s: &BootSeries, w: &[f64], resample: u32, out: &mut [Vec<Draw>]) {
    // Centre on the first point of the series for numerical stability.
    let (x0, y0) = match (s.lx.first(), s.ly.first()) {
        (Some(&x), Some(&y)) => (x, y),
        _ => return,
    };
    let (mut s0, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut i = 0;
    // visit the prefixes from the shortest to the longest
    let mut by_len: Vec<usize> = (0..s.ends.len()).collect();
    by_len.sort_by_key(|&k| s.ends[k]);
    for k in by_len {
        let (e, o) = (s.ends[k], &mut out[k]);
        while i < e {
            let wi = w[s.rank[i]];
            if wi > 0.0 {
                let x = s.lx[i] - x0;
                let y = s.ly[i] - y0;
                s0 += wi;
                sx += wi * x;
                sy += wi * y;
                sxx += wi * x * x;
                sxy += wi * x * y;
            }
            i += 1;
        }
        if s0 <= 0.0 {
            continue;
        }
        let vxx = sxx - sx * sx / s0;
        if vxx <= X_SPREAD_TOL * X_SPREAD_TOL * s0 * (1.0 + (x0 + sx / s0).powi(2)) {
            continue;
        }
        let slope = (sxy - sx * sy / s0) / vxx;
        let intercept = y0 + sy / s0 - slope * (x0 + sx / s0);
        if slope.is_finite() && intercept.is_finite() {
            o.push(Draw {
                resample,
                slope,
                intercept,
            });
        }
    }
}
