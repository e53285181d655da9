//! The four scaling laws against `eps`, fitted on `1/eps > (1/eps)_lb` for a
//! scan of lower bounds, and the near-threshold boundary.
//!
//! # The scan grid
//!
//! Lower bounds are `0` and then the sorted distinct `1/eps` values of the
//! longitudinal samples, each kept while at least `min_points` samples have a
//! strictly larger `1/eps` (a lower bound equal to a sample's `1/eps`
//! excludes that sample). When more than `max_lower_bounds` such values
//! exist, `max_lower_bounds` of them are taken at evenly spaced ranks, so
//! that each step removes about the same number of samples. The grid is
//! common to all quantities, so `gamma` and `delta` are compared at the same
//! lower bounds.
//!
//! # The near-threshold boundary
//!
//! [`nt_rule`] states the rule; [`nt_boundary`] applies it and says why.

use serde::Serialize;

use super::fit::{
    assemble_fit, joint_bootstrap, ols_line, slope_interval, BootSeries, Draw, FailureKind,
    FitFailure, Resampled,
};
use super::{ReportOptions, SampleRecord};

/// Exponent of `alpha_c - alpha_0` predicted by near-threshold theory.
pub const NT_GAMMA: f64 = 0.5;
/// Exponent of `lambda / L` predicted by near-threshold theory.
pub const NT_DELTA: f64 = 0.25;

/// Default of [`ReportOptions::nt_min_points`]: fewer points than this
/// and a Poisson-bootstrap percentile interval is unreliable (at 5 points a
/// resample keeps about 3 distinct samples), so such fits neither qualify a
/// lower bound nor count against one.
pub const NT_MIN_POINTS: usize = 8;

/// The rule of [`nt_boundary`] for `min_points`, as printed in `fits.json`
/// and the HTML.
pub fn nt_rule(min_points: usize) -> String {
    format!(
        "nt_boundary is the smallest lower bound (1/eps)_lb of the scan such that \
(a) the gamma fit (alpha_c - 24 ~ eps^gamma) and the delta fit (lambda/W ~ eps^delta_w: the \
wavelength scales with the width, so lambda/W is the normalisation that does not mix ribbons \
of different widths; with one width it has the exponent of lambda/L) on 1/eps > (1/eps)_lb each have at least {min_points} points and a bootstrap 95 % interval, and \
these intervals contain 1/2 and 1/4 respectively; and (b) 1/2 and 1/4 stay consistent at \
every larger lower bound: over all gamma and delta fits at lower bounds >= (1/eps)_lb with \
at least {min_points} points and an interval, each |exponent - NT value| <= c s, where \
s = (ci95_high - ci95_low) / 3.92 is that fit's interval in standard-error units and c is the \
95 % quantile, over the bootstrap resamples, of the largest |resampled exponent - exponent| / s \
among the same fits (a simultaneous 95 % band over the tail of the scan). Condition (b) is \
simultaneous rather than 'every pointwise interval contains the value' because the nested \
fits are strongly correlated and there are up to twice as many of them as lower bounds: \
pointwise, some interval misses its value most of the time even on data that follow the \
near-threshold laws exactly. null if no lower bound qualifies, with the reason."
    )
}

/// The near-threshold boundary and how it was decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NtBoundary {
    /// The boundary `(1/eps)_lb`, or `None`.
    pub value: Option<f64>,
    /// Index of the boundary in the scan's lower bounds.
    pub index: Option<usize>,
    /// The rule (see [`nt_rule`]).
    pub rule: String,
    /// Points both fits need at a lower bound.
    pub min_points: usize,
    /// Near-threshold `gamma`.
    pub gamma_nt: f64,
    /// Near-threshold `delta`.
    pub delta_nt: f64,
    /// Lower bounds where both fits have enough points and an interval.
    pub eligible: usize,
    /// Of those, where both pointwise intervals contain the NT values.
    pub pointwise_ok: usize,
    /// At the boundary: the band's critical value `c` (see the rule).
    pub band_critical: Option<f64>,
    /// At the boundary: the largest `|exponent - NT value| / s` of the tail.
    pub tail_max_deviation: Option<f64>,
    /// Why the value is what it is (always given; says why when null).
    pub reason: String,
}

/// Apply the rule [`nt_rule`] to a scan (`min_points`: see
/// [`ReportOptions::nt_min_points`]).
pub fn nt_boundary(scan: &Scan, min_points: usize) -> NtBoundary {
    let w = walk_tail(scan, min_points);
    let reason = nt_reason(scan, &w, min_points);
    let best = w.best;
    NtBoundary {
        value: best.map(|b| scan.lower_bounds[b.0]),
        index: best.map(|b| b.0),
        rule: nt_rule(min_points),
        min_points,
        gamma_nt: NT_GAMMA,
        delta_nt: NT_DELTA,
        eligible: w.eligible,
        pointwise_ok: w.pointwise_ok,
        band_critical: best.map(|b| b.1),
        tail_max_deviation: best.map(|b| b.2),
        reason,
    }
}

/// What the walk of [`nt_rule`] over the lower bounds, from the largest
/// down, found.
#[derive(Clone, Copy)]
struct TailWalk {
    /// The smallest lower bound that passes: (index, band critical value,
    /// largest deviation).
    best: Option<(usize, f64, f64)>,
    /// The tail-failure of the smallest pointwise-ok bound, for the reason.
    tail_fail: Option<(usize, f64, f64)>,
    /// Bounds with both fits in the rule.
    eligible: usize,
    /// Of them, those where both intervals contain the near-threshold values.
    pointwise_ok: usize,
    /// Eligible bounds where gamma's (delta's) interval excludes its value.
    miss_g: usize,
    miss_d: usize,
}

/// The gamma and delta rows of a scan, in that order.
fn gamma_delta_rows(scan: &Scan) -> [&[ScanRow]; 2] {
    [
        scan.rows_of(Quantity::AlphaC),
        scan.rows_of(Quantity::LambdaW),
    ]
}

/// Walk the lower bounds from the largest down, growing the simultaneous
/// band of the tail (see [`nt_rule`]).
fn walk_tail(scan: &Scan, min_points: usize) -> TailWalk {
    use super::fit::quantile_sorted;
    const Z: f64 = 1.959_963_984_540_054;
    let m = scan.lower_bounds.len();
    let rows = gamma_delta_rows(scan);
    let nt = [NT_GAMMA, NT_DELTA];
    let qi = [
        Quantity::ALL
            .iter()
            .position(|&q| q == Quantity::AlphaC)
            .unwrap_or(0),
        Quantity::ALL
            .iter()
            .position(|&q| q == Quantity::LambdaW)
            .unwrap_or(1),
    ];
    // (estimate, s) of a fit that enters the rule
    let member = |j: usize, k: usize| -> Option<(f64, f64)> {
        let r = &rows[j][k];
        let (lo, hi) = r.interval()?;
        let s = (hi - lo) / (2.0 * Z);
        (r.n >= min_points && s > 0.0 && s.is_finite()).then_some((r.exponent?, s))
    };
    let resamples = scan
        .exponent_draws
        .iter()
        .flatten()
        .flatten()
        .map(|d| d.0 as usize + 1)
        .max()
        .unwrap_or(0);
    // tmax[b]: largest studentised deviation of resample b over the tail so far
    let mut tmax: Vec<Option<f64>> = vec![None; resamples];
    let mut dmax = 0.0f64;
    let (mut eligible, mut pointwise_ok) = (0, 0);
    let mut best: Option<(usize, f64, f64)> = None;
    let mut tail_fail: Option<(usize, f64, f64)> = None;
    let (mut miss_g, mut miss_d) = (0, 0);
    for k in (0..m).rev() {
        let mut both = true;
        for j in 0..2 {
            let Some((est, s)) = member(j, k) else {
                both = false;
                continue;
            };
            dmax = dmax.max((est - nt[j]).abs() / s);
            let draws = scan
                .exponent_draws
                .get(qi[j])
                .and_then(|v| v.get(k))
                .map(Vec::as_slice)
                .unwrap_or(&[]);
            for &(b, slope) in draws {
                let t = (slope - est).abs() / s;
                let cur = &mut tmax[b as usize];
                *cur = Some(cur.map_or(t, |c: f64| c.max(t)));
            }
        }
        if !both {
            continue;
        }
        eligible += 1;
        let contains = |j: usize| {
            rows[j][k]
                .interval()
                .is_some_and(|(lo, hi)| lo <= nt[j] && nt[j] <= hi)
        };
        let (g, d) = (contains(0), contains(1));
        miss_g += usize::from(!g);
        miss_d += usize::from(!d);
        if !(g && d) {
            continue;
        }
        pointwise_ok += 1;
        let mut t: Vec<f64> = tmax.iter().flatten().copied().collect();
        if t.is_empty() {
            continue;
        }
        t.sort_by(|a, b| a.total_cmp(b));
        let c = quantile_sorted(&t, super::fit::CI_LEVEL);
        if dmax <= c {
            best = Some((k, c, dmax));
        } else {
            tail_fail = Some((k, c, dmax));
        }
    }
    TailWalk {
        best,
        tail_fail,
        eligible,
        pointwise_ok,
        miss_g,
        miss_d,
    }
}

/// Why the walk ended where it did.
fn nt_reason(scan: &Scan, w: &TailWalk, min_points: usize) -> String {
    let m = scan.lower_bounds.len();
    let rows = gamma_delta_rows(scan);
    let TailWalk {
        best,
        tail_fail,
        eligible,
        pointwise_ok,
        miss_g,
        miss_d,
    } = *w;
    let fmt_lb = |k: usize| format!("{:.4e}", scan.lower_bounds[k]);
    match (best, tail_fail) {
        (Some((k, c, d)), _) => format!(
            "from (1/eps)_lb = {} (lower bound {} of {}; gamma n = {}, delta n = {}) both 95 % \
             intervals contain 1/2 and 1/4, and every gamma and delta fit at and above it lies \
             within the simultaneous band (largest deviation {d:.2} <= c = {c:.2})",
            fmt_lb(k),
            k + 1,
            m,
            rows[0][k].n,
            rows[1][k].n
        ),
        _ if eligible == 0 => format!(
            "no lower bound has both a gamma and a delta fit with a 95 % interval and at least \
             {min_points} points"
        ),
        (None, None) => format!(
            "at none of the {eligible} lower bounds with at least {min_points} points in both \
             fits do both 95 % intervals contain the near-threshold values (gamma's excludes 1/2 \
             at {miss_g} of them, delta's excludes 1/4 at {miss_d})"
        ),
        (None, Some((k, c, d))) => format!(
            "both 95 % intervals contain 1/2 and 1/4 at {pointwise_ok} of the {eligible} eligible \
             lower bounds, but above each of them some fit leaves the simultaneous band (at the \
             smallest, (1/eps)_lb = {}: largest deviation {d:.2} > c = {c:.2})",
            fmt_lb(k)
        ),
    }
}

/// The fitted quantities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// `alpha_c - alpha_0 ~ eps^gamma` (`alpha_0 = 24` unless set otherwise).
    AlphaC,
    /// `lambda / L ~ eps^delta` (the published normalisation).
    Lambda,
    /// `lambda / W ~ eps^delta_w`: the width sets the wavelength, so this is
    /// the normalisation that can collapse ribbons of different widths at
    /// one length; it is the `delta` of the near-threshold rule.
    LambdaW,
    /// `lambda / sqrt(h W) ~ eps^delta_hw` (the tension-field scale).
    LambdaHw,
    /// `-sigma_c_over_t ~ eps^gamma_prime`.
    SigmaC,
    /// `-sigma0_over_t ~ eps^gamma_prime_res` over every buckled stress
    /// point of every sample (see [`residual_stress_points`]).
    SigmaRes,
}

impl Quantity {
    /// All quantities, in report order.
    pub const ALL: [Quantity; 6] = [
        Quantity::AlphaC,
        Quantity::Lambda,
        Quantity::LambdaW,
        Quantity::LambdaHw,
        Quantity::SigmaC,
        Quantity::SigmaRes,
    ];

    /// The wavelength normalisations, compared by [`super::collapse`].
    pub const WAVELENGTHS: [Quantity; 3] =
        [Quantity::Lambda, Quantity::LambdaW, Quantity::LambdaHw];

    /// Name used in `fits.json`.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::AlphaC => "alpha_c",
            Quantity::Lambda => "lambda",
            Quantity::LambdaW => "lambda_over_w",
            Quantity::LambdaHw => "lambda_over_sqrt_hw",
            Quantity::SigmaC => "sigma_c",
            Quantity::SigmaRes => "sigma_res",
        }
    }

    /// Name of the exponent.
    pub fn exponent_name(self) -> &'static str {
        match self {
            Quantity::AlphaC => "gamma",
            Quantity::Lambda => "delta",
            Quantity::LambdaW => "delta_w",
            Quantity::LambdaHw => "delta_hw",
            Quantity::SigmaC => "gamma_prime",
            Quantity::SigmaRes => "gamma_prime_res",
        }
    }

    /// The law, as printed.
    pub fn law(self) -> &'static str {
        match self {
            Quantity::AlphaC => "alpha_c - 24 ~ eps^gamma",
            Quantity::Lambda => "lambda/L ~ eps^delta",
            Quantity::LambdaW => "lambda/W ~ eps^delta_w",
            Quantity::LambdaHw => "lambda/sqrt(hW) ~ eps^delta_hw",
            Quantity::SigmaC => "-sigma_c(0)/T ~ eps^gamma'",
            Quantity::SigmaRes => "-sigma_res(0)/T ~ eps^gamma'_res",
        }
    }

    /// The fitted `y`s of one sample (before the fitter drops non-positive
    /// values): one for every quantity but the residual stress, which has
    /// one per buckled stress point; empty when the sample has no such
    /// measurement.
    pub fn values(self, s: &SampleRecord, alpha_0: f64) -> Vec<f64> {
        let lambda = || s.lambda_over_l.map(|l| l * s.length);
        let one = match self {
            Quantity::AlphaC => s.alpha_c.map(|a| a - alpha_0),
            Quantity::Lambda => s.lambda_over_l,
            Quantity::LambdaW => lambda().map(|l| l / s.width),
            Quantity::LambdaHw => lambda().map(|l| l / (s.h_over_w * s.width * s.width).sqrt()),
            Quantity::SigmaC => s.sigma_c_over_t.map(|v| -v),
            Quantity::SigmaRes => {
                return residual_stress_points(s)
                    .map(|p| -p.sigma0_over_t)
                    .collect()
            }
        };
        one.into_iter().collect()
    }
}

/// The stress points that measure the residual stress of a sample: every
/// recorded point with `buckled == true` and a finite `alpha` (each is a
/// state on the wrinkled branch, and the law is fitted over all of them).
pub fn residual_stress_points(s: &SampleRecord) -> impl Iterator<Item = &super::StressPoint> + '_ {
    s.stress.iter().filter(|p| p.buckled && p.alpha.is_finite())
}

/// How a stress point's confinement was asked: a fixed `alpha`
/// (`stress_alphas`) or a multiple of the sample's own onset
/// (`stress_onset_ratios`). Points of one confinement are fitted alone and
/// drawn in one colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Confinement {
    /// `alpha` itself.
    Fixed(f64),
    /// `alpha / alpha_c`.
    OnsetRatio(f64),
}

impl Confinement {
    /// The confinement `p` was recorded at.
    pub fn of(p: &super::StressPoint) -> Self {
        match p.onset_ratio {
            Some(m) => Confinement::OnsetRatio(m),
            None => Confinement::Fixed(p.alpha),
        }
    }

    /// Whether `p` was recorded at this confinement.
    pub fn holds(self, p: &super::StressPoint) -> bool {
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        match (self, Confinement::of(p)) {
            (Confinement::Fixed(a), Confinement::Fixed(b)) => near(a, b),
            (Confinement::OnsetRatio(a), Confinement::OnsetRatio(b)) => near(a, b),
            _ => false,
        }
    }

    /// As printed in a law: `alpha = 30` or `alpha = 1.25 alpha_c`.
    pub fn describe(self) -> String {
        match self {
            Confinement::Fixed(a) => format!("alpha = {a}"),
            Confinement::OnsetRatio(m) => format!("alpha = {m} alpha_c"),
        }
    }

    /// The distinct confinements of `points`: the fixed ones by `alpha`,
    /// then the multiples of the onset by multiple.
    pub fn distinct<'a>(points: impl Iterator<Item = &'a super::StressPoint>) -> Vec<Self> {
        let mut out: Vec<Confinement> = Vec::new();
        for p in points.filter(|p| p.alpha.is_finite()) {
            let c = Confinement::of(p);
            if !out.iter().any(|&d| d.holds(p)) {
                out.push(c);
            }
        }
        let key = |c: &Confinement| match *c {
            Confinement::Fixed(a) => (0, a),
            Confinement::OnsetRatio(m) => (1, m),
        };
        out.sort_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        out
    }
}

/// A sample left out of the longitudinal fits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exclusion {
    /// Job id of the sample.
    pub job_id: String,
    /// Its recorded phase.
    pub phase: String,
    /// Why it was left out.
    pub reason: String,
}

/// Why a sample of phase `phase` (not `"longitudinal"`) is left out of the
/// longitudinal fits, in words a reader of the report can act on.
pub fn phase_reason(phase: &str) -> String {
    let why = match phase {
        "stable" => {
            "no instability up to the largest twist, so no onset, wavelength or critical stress"
        }
        "edge" => {
            "the first instability is concentrated at the free edges, not a longitudinal wrinkle"
        }
        "global" => {
            "the first instability is a global mode (a loop or bend), not a longitudinal wrinkle"
        }
        "other" => {
            "the first instability is periodic but not centred (e.g. wrinkles across the width, \
             or a mixed mode), not a longitudinal wrinkle"
        }
        _ => "not \"longitudinal\": the first instability is not a longitudinal wrinkle",
    };
    format!("phase \"{phase}\": {why}")
}

/// Split samples into those entering the longitudinal fits (phase exactly
/// `"longitudinal"` and a finite, positive `1/eps`) and the excluded ones.
pub fn partition(samples: &[SampleRecord]) -> (Vec<&SampleRecord>, Vec<Exclusion>) {
    let mut used = Vec::new();
    let mut excluded = Vec::new();
    for s in samples {
        let reason = if s.phase != "longitudinal" {
            Some(phase_reason(&s.phase))
        } else if !(s.inv_eps.is_finite() && s.inv_eps > 0.0) {
            Some(format!("1/eps = {} is not finite and positive", s.inv_eps))
        } else {
            None
        };
        match reason {
            Some(reason) => excluded.push(Exclusion {
                job_id: s.job_id.clone(),
                phase: s.phase.clone(),
                reason,
            }),
            None => used.push(s),
        }
    }
    (used, excluded)
}

/// The lower bounds of the scan (see the module documentation).
pub fn lower_bounds(inv_eps: &[f64], min_points: usize, max_lower_bounds: usize) -> Vec<f64> {
    let mut v: Vec<f64> = inv_eps
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let mut candidates = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && v[j + 1] == v[i] {
            j += 1;
        }
        // samples strictly above v[i]
        if n - (j + 1) >= min_points.max(1) {
            candidates.push(v[i]);
        }
        i = j + 1;
    }
    let mut out = vec![0.0];
    let k = candidates.len();
    if k <= max_lower_bounds {
        out.extend(candidates);
    } else if max_lower_bounds == 1 {
        out.push(candidates[0]);
    } else if max_lower_bounds > 1 {
        let mut last = usize::MAX;
        for j in 0..max_lower_bounds {
            let r = (j as f64 * (k - 1) as f64 / (max_lower_bounds - 1) as f64).round() as usize;
            if r != last {
                out.push(candidates[r]);
                last = r;
            }
        }
    }
    out
}

/// One fit of the scan. `None` fields are `null` in JSON: the fit is
/// degenerate (see `note`) or the bootstrap gave no interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanRow {
    /// `alpha_c`, `lambda`, `sigma_c` or `sigma_res`.
    pub quantity: &'static str,
    /// `gamma`, `delta`, `gamma_prime` or `gamma_prime_res`.
    pub exponent_name: &'static str,
    /// Samples with `1/eps > lower_bound` enter.
    pub lower_bound: f64,
    /// Fitted exponent.
    pub exponent: Option<f64>,
    /// Least-squares standard error of the exponent.
    pub stderr: Option<f64>,
    /// Bootstrap percentile 95 % interval of the exponent, resampling
    /// samples.
    pub ci95_low: Option<f64>,
    pub ci95_high: Option<f64>,
    /// The same, resampling whole ribbons (block bootstrap: a ribbon's
    /// samples share mesh, material and calibration, so their errors are
    /// correlated; with few ribbons this interval is wide, as it should be).
    pub block_ci95_low: Option<f64>,
    pub block_ci95_high: Option<f64>,
    /// Prefactor `A` of `y = A eps^p`.
    pub prefactor: Option<f64>,
    /// Bootstrap percentile 95 % interval of the prefactor.
    pub prefactor_ci95_low: Option<f64>,
    pub prefactor_ci95_high: Option<f64>,
    /// Standard error of `ln A`.
    pub ln_prefactor_stderr: Option<f64>,
    /// Residual standard deviation of `ln y`.
    pub residual_std: Option<f64>,
    /// Points in the fit.
    pub n: usize,
    /// Samples the points come from (fewer than `n` for the residual
    /// stress, which has a point per buckled confinement).
    pub samples: usize,
    /// Ribbons `(h/W, W, L)` the points come from.
    pub ribbons: usize,
    /// Samples in range whose value could not be logged (dropped).
    pub dropped: usize,
    /// Samples in range without this measurement.
    pub missing: usize,
    /// Valid bootstrap resamples (samples; ribbons).
    pub bootstrap_valid: usize,
    pub block_bootstrap_valid: usize,
    /// `"ok"`, or what is degenerate / was dropped.
    pub note: String,
}

impl ScanRow {
    /// Valid fit with an interval.
    pub fn interval(&self) -> Option<(f64, f64)> {
        self.ci95_low.zip(self.ci95_high)
    }
}

/// The whole scan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scan {
    /// The lower bounds, ascending (the first is 0).
    pub lower_bounds: Vec<f64>,
    /// Rows, quantity-major in [`Quantity::ALL`] order, then by lower bound.
    pub rows: Vec<ScanRow>,
    /// Valid bootstrap exponents `(resample, exponent)` per quantity (in
    /// [`Quantity::ALL`] order) and lower bound: the simultaneous band of
    /// [`nt_boundary`] pairs fits from the same resample. Not in the JSON.
    #[serde(skip)]
    pub exponent_draws: Vec<Vec<Vec<(u32, f64)>>>,
}

impl Scan {
    /// The row of `q` at lower bound index `k`.
    pub fn row(&self, q: Quantity, k: usize) -> Option<&ScanRow> {
        let qi = Quantity::ALL.iter().position(|&x| x == q)?;
        self.rows.get(qi * self.lower_bounds.len() + k)
    }

    /// The rows of `q`, by lower bound.
    pub fn rows_of(&self, q: Quantity) -> &[ScanRow] {
        let qi = Quantity::ALL.iter().position(|&x| x == q).unwrap_or(0);
        let m = self.lower_bounds.len();
        &self.rows[qi * m..(qi + 1) * m]
    }
}

/// Fit every quantity at every lower bound. `used` are the longitudinal
/// samples (see [`partition`]).
pub fn run_scan(used: &[&SampleRecord], opts: &ReportOptions) -> Scan {
    let inv: Vec<f64> = used.iter().map(|s| s.inv_eps).collect();
    let mut lbs = lower_bounds(&inv, opts.min_points, opts.max_lower_bounds);
    // The bounds asked for, whether or not the scan would have chosen them.
    for &x in &opts.lower_bounds {
        if !lbs.contains(&x) {
            lbs.push(x);
        }
    }
    lbs.sort_by(f64::total_cmp);
    // Samples by decreasing 1/eps: every lower bound selects a prefix.
    let mut order: Vec<usize> = (0..used.len()).collect();
    order.sort_by(|&a, &b| used[b].inv_eps.total_cmp(&used[a].inv_eps));
    let sorted: Vec<&SampleRecord> = order.iter().map(|&i| used[i]).collect();
    // Prefix end (in samples) of each lower bound, in scan order.
    let sample_ends: Vec<usize> = lbs
        .iter()
        .map(|&lb| sorted.iter().take_while(|s| s.inv_eps > lb).count())
        .collect();
    let (series, counts): (Vec<BootSeries>, Vec<Counts>) = Quantity::ALL
        .iter()
        .map(|&q| series_of(q, &sorted, &sample_ends, opts.alpha_0))
        .unzip();
    let draws = joint_bootstrap(&Resampled::Items(sorted.len()), &series, &opts.bootstrap);
    let (blocks, n_blocks) = ribbon_blocks(&sorted);
    let block_draws = joint_bootstrap(
        &Resampled::Blocks {
            blocks: &blocks,
            n_blocks,
        },
        &series,
        &opts.bootstrap,
    );

    let mut rows = Vec::with_capacity(Quantity::ALL.len() * lbs.len());
    for (qi, &q) in Quantity::ALL.iter().enumerate() {
        for (k, &lb) in lbs.iter().enumerate() {
            let n = series[qi].ends[k];
            let at = Prefix {
                lower_bound: lb,
                n,
                samples: distinct(&series[qi].rank[..n]),
                ribbons: distinct_blocks(&series[qi].rank[..n], &blocks),
                dropped: counts[qi].dropped[k],
                missing: counts[qi].missing[k],
            };
            let mut row = scan_row(q, &at, &series[qi], &draws[qi][k], opts);
            if row.exponent.is_some() {
                let block = &block_draws[qi][k];
                row.block_bootstrap_valid = block.len();
                (row.block_ci95_low, row.block_ci95_high) =
                    slope_interval(block, opts.bootstrap.resamples).unzip();
            }
            rows.push(row);
        }
    }
    let exponent_draws = draws
        .iter()
        .map(|per_q| {
            per_q
                .iter()
                .map(|d| d.iter().map(|d| (d.resample, d.slope)).collect())
                .collect()
        })
        .collect();
    Scan {
        lower_bounds: lbs,
        rows,
        exponent_draws,
    }
}

/// Samples of a quantity left out at each lower bound of the scan.
struct Counts {
    /// With a value that cannot be logged.
    dropped: Vec<usize>,
    /// Without the measurement.
    missing: Vec<usize>,
}

/// One quantity's logged points over the samples sorted by decreasing
/// `1/eps`, with the prefix end of each lower bound, and what each prefix
/// left out.
fn series_of(
    q: Quantity,
    sorted: &[&SampleRecord],
    sample_ends: &[usize],
    alpha_0: f64,
) -> (BootSeries, Counts) {
    let mut series = BootSeries {
        rank: Vec::new(),
        lx: Vec::new(),
        ly: Vec::new(),
        ends: Vec::new(),
    };
    let mut dropped_at = Vec::with_capacity(sorted.len());
    let mut missing_at = Vec::with_capacity(sorted.len());
    let (mut dropped, mut missing) = (0, 0);
    let mut point_end = Vec::with_capacity(sorted.len() + 1);
    point_end.push(0);
    for (r, s) in sorted.iter().enumerate() {
        let ys = q.values(s, alpha_0);
        missing += usize::from(ys.is_empty());
        for y in ys {
            if y.is_finite() && y > 0.0 {
                series.rank.push(r);
                series.lx.push((1.0 / s.inv_eps).ln());
                series.ly.push(y.ln());
            } else {
                dropped += 1;
            }
        }
        dropped_at.push(dropped);
        missing_at.push(missing);
        point_end.push(series.lx.len());
    }
    series.ends = sample_ends.iter().map(|&e| point_end[e]).collect();
    let at = |v: &Vec<usize>, e: usize| if e == 0 { 0 } else { v[e - 1] };
    let counts = Counts {
        dropped: sample_ends.iter().map(|&e| at(&dropped_at, e)).collect(),
        missing: sample_ends.iter().map(|&e| at(&missing_at, e)).collect(),
    };
    (series, counts)
}

/// One lower bound of one quantity: its points (a prefix) and what it left out.
#[derive(Clone, Copy)]
struct Prefix {
    lower_bound: f64,
    n: usize,
    samples: usize,
    ribbons: usize,
    dropped: usize,
    missing: usize,
}

/// The scan row of `q` at one lower bound: the fit of its prefix of `p`,
/// with `draws` for the interval, or why there is none.
fn scan_row(
    q: Quantity,
    at: &Prefix,
    p: &BootSeries,
    draws: &[Draw],
    opts: &ReportOptions,
) -> ScanRow {
    let Prefix {
        lower_bound: lb,
        n: e,
        samples,
        ribbons,
        dropped,
        missing,
    } = *at;
    let mut notes = Vec::new();
    if missing > 0 {
        notes.push(format!(
            "{missing} sample(s) in range without this measurement"
        ));
    }
    let mut row = ScanRow {
        quantity: q.name(),
        exponent_name: q.exponent_name(),
        lower_bound: lb,
        exponent: None,
        stderr: None,
        ci95_low: None,
        ci95_high: None,
        block_ci95_low: None,
        block_ci95_high: None,
        prefactor: None,
        prefactor_ci95_low: None,
        prefactor_ci95_high: None,
        ln_prefactor_stderr: None,
        residual_std: None,
        n: e,
        samples,
        ribbons,
        dropped,
        missing,
        bootstrap_valid: 0,
        block_bootstrap_valid: 0,
        note: String::new(),
    };
    let result = if e == 0 {
        Err(FitFailure {
            kind: FailureKind::Empty,
            n: 0,
            dropped,
        })
    } else if e < opts.min_points.max(3) {
        Err(FitFailure {
            kind: FailureKind::TooFewPoints {
                needed: opts.min_points.max(3),
            },
            n: e,
            dropped,
        })
    } else {
        ols_line(&p.lx[..e], &p.ly[..e]).map_err(|kind| FitFailure {
            kind,
            n: e,
            dropped,
        })
    };
    match result {
        Err(f) => notes.insert(0, format!("no fit: {f}")),
        Ok(line) => {
            let fit = assemble_fit(line, e, dropped, draws, opts.bootstrap.resamples);
            row.exponent = Some(fit.exponent);
            row.stderr = Some(fit.exponent_stderr);
            row.ci95_low = fit.exponent_ci95.map(|c| c.0);
            row.ci95_high = fit.exponent_ci95.map(|c| c.1);
            row.prefactor = Some(fit.prefactor).filter(|v| v.is_finite());
            row.prefactor_ci95_low = fit.prefactor_ci95.map(|c| c.0);
            row.prefactor_ci95_high = fit.prefactor_ci95.map(|c| c.1);
            row.ln_prefactor_stderr = Some(fit.ln_prefactor_stderr);
            row.residual_std = Some(fit.residual_std);
            row.bootstrap_valid = fit.bootstrap.valid;
            if dropped > 0 {
                notes.push(format!(
                    "{dropped} sample(s) dropped: value not positive or not finite, cannot be logged"
                ));
            }
            if let Some(n) = fit.bootstrap.note {
                notes.push(n);
            }
        }
    }
    row.note = if notes.is_empty() {
        "ok".to_string()
    } else {
        notes.join("; ")
    };
    row
}

/// The ribbon `(h/W, W, L)` of each sample, as block indices (in order of
/// first appearance), and the number of ribbons.
fn ribbon_blocks(sorted: &[&SampleRecord]) -> (Vec<usize>, usize) {
    let (keys, blocks) = super::ribbons_of(sorted);
    (blocks, keys.len())
}

/// Distinct values of an ascending index list.
fn distinct(ranks: &[usize]) -> usize {
    ranks.windows(2).filter(|w| w[0] != w[1]).count() + usize::from(!ranks.is_empty())
}

/// Distinct blocks of the samples `ranks`.
fn distinct_blocks(ranks: &[usize], blocks: &[usize]) -> usize {
    let mut seen: Vec<usize> = ranks.iter().map(|&r| blocks[r]).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.len()
}
