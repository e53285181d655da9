//! The analysis of the accuracy study: samples and variants from the jobs'
//! parameters, the quantities, the Richardson reference, the errors and the
//! Pareto fronts.

use serde::Serialize;

use super::{
    JobRecord, JobResult, MIN_SERIES_POINTS, ORDER_RANGE, PARETO_RULE, QUANTITY_RULE,
    REFERENCE_RULE, SAFETY_FACTOR, SCHEMA,
};
use crate::lsa::{self, LsaSettings, StripSpec};
use crate::report::load::class_name;
use crate::report::plot::{fmt_num, FigureFile};

// ---------------------------------------------------------------------------
// Samples and variants.

/// The physical parameters of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleKey {
    pub h_over_w: f64,
    pub width: f64,
    pub length: f64,
    pub tension: f64,
    pub youngs_modulus: f64,
    pub poisson: f64,
}

fn num_param(p: &serde_json::Value, key: &str) -> Result<f64, String> {
    p.get(key)
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| format!("params_json has no number `{key}`"))
}

fn str_param(p: &serde_json::Value, key: &str, default: &str) -> String {
    p.get(key)
        .and_then(serde_json::Value::as_str)
        .unwrap_or(default)
        .to_string()
}

impl SampleKey {
    pub fn from_params(p: &serde_json::Value) -> Result<Self, String> {
        Ok(SampleKey {
            h_over_w: num_param(p, "h_over_w")?,
            width: num_param(p, "width")?,
            length: num_param(p, "length")?,
            tension: num_param(p, "tension")?,
            youngs_modulus: num_param(p, "youngs_modulus")?,
            poisson: num_param(p, "poisson")?,
        })
    }

    /// `h/W 0.005, T 0.002`, with `W`, `L`, `E`, `nu` when `full`.
    pub fn label(&self, full: bool) -> String {
        let mut s = format!(
            "h/W {}, T {}",
            fmt_num(self.h_over_w),
            fmt_num(self.tension)
        );
        if full {
            s.push_str(&format!(
                " (W {} cm, L {} cm, E {} GPa, nu {:.4})",
                fmt_num(self.width * 100.0),
                fmt_num(self.length * 100.0),
                fmt_num(self.youngs_modulus / 1e9),
                self.poisson
            ));
        }
        s
    }

    pub fn inv_eps(&self) -> f64 {
        crate::units::inv_eps(self.h_over_w, self.tension)
    }
}

/// How a job discretised and solved its sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantKey {
    /// `random` or `structured`.
    pub mesh: String,
    /// `springs` or `cst`.
    pub stretch: String,
    /// `quasistatic`, `implicit` or `explicit`.
    pub method: String,
    /// Dynamic methods: `time_step` in `t0` (`None`: the method's default).
    pub time_step: Option<f64>,
    /// Dynamic methods: `twist_rate` in rad per `t0` (`None`: the default).
    pub twist_rate: Option<f64>,
    /// The node count was chosen automatically (`target_error` given).
    pub auto: bool,
}

impl VariantKey {
    pub fn from_params(p: &serde_json::Value) -> Self {
        let method = str_param(p, "method", "quasistatic");
        let dynamic = method != "quasistatic";
        let opt = |k: &str| {
            if dynamic {
                p.get(k).and_then(serde_json::Value::as_f64)
            } else {
                None
            }
        };
        VariantKey {
            mesh: str_param(p, "mesh", "random"),
            stretch: str_param(p, "stretch", "springs"),
            time_step: opt("time_step"),
            twist_rate: opt("twist_rate"),
            method,
            auto: target_error(p).is_some(),
        }
    }

    pub fn is_quasistatic(&self) -> bool {
        self.method == "quasistatic"
    }

    /// The same variant with a fixed node count.
    pub fn fixed(&self) -> VariantKey {
        VariantKey {
            auto: false,
            ..self.clone()
        }
    }

    /// `structured cst quasistatic`, `random springs explicit dt 0.3 ω 0.001 auto`.
    pub fn label(&self) -> String {
        let mut s = format!("{} {} {}", self.mesh, self.stretch, self.method);
        if let Some(dt) = self.time_step {
            s.push_str(&format!(" dt {}", fmt_num(dt)));
        }
        if let Some(w) = self.twist_rate {
            s.push_str(&format!(" ω {}", fmt_num(w)));
        }
        if self.auto {
            s.push_str(" auto");
        }
        s
    }

    fn order_key(&self) -> (u8, String, String, u64, u64, bool) {
        let rank = match self.method.as_str() {
            "quasistatic" => 0,
            "implicit" => 1,
            "explicit" => 2,
            _ => 3,
        };
        (
            rank,
            self.mesh.clone(),
            self.stretch.clone(),
            self.time_step.map_or(0, f64::to_bits),
            self.twist_rate.map_or(0, f64::to_bits),
            self.auto,
        )
    }
}

/// `target_error` of an automatically sized job.
pub fn target_error(p: &serde_json::Value) -> Option<f64> {
    p.get("target_error").and_then(serde_json::Value::as_f64)
}

// ---------------------------------------------------------------------------
// Quantities.

/// The two quantities of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyQuantity {
    AlphaC,
    Lambda,
}

impl StudyQuantity {
    pub const ALL: [StudyQuantity; 2] = [StudyQuantity::AlphaC, StudyQuantity::Lambda];

    pub fn name(self) -> &'static str {
        match self {
            StudyQuantity::AlphaC => "alpha_c",
            StudyQuantity::Lambda => "lambda",
        }
    }

    /// The symbol drawn on figures.
    pub fn symbol(self) -> &'static str {
        match self {
            StudyQuantity::AlphaC => "α_c",
            StudyQuantity::Lambda => "λ/L",
        }
    }

    /// The value of a job and the `results` column it came from (module doc).
    pub fn value(self, quasistatic: bool, r: &JobResult) -> Option<(f64, &'static str)> {
        let pick =
            |v: Option<f64>, src: &'static str| v.filter(|x| x.is_finite()).map(|x| (x, src));
        // lambda_lon is a wrinkle's wavelength: a job whose first
        // instability is another mode (a global loop on a too coarse mesh,
        // a transverse bow) has none to compare.
        if self == StudyQuantity::Lambda && r.phase != "longitudinal" {
            return None;
        }
        match (self, quasistatic) {
            (StudyQuantity::AlphaC, true) => pick(r.alpha_c, "alpha_c"),
            (StudyQuantity::AlphaC, false) => pick(r.alpha_c_amplitude, "alpha_c_amplitude"),
            (StudyQuantity::Lambda, true) => pick(r.lambda_over_l_onset, "lambda_over_l_onset"),
            (StudyQuantity::Lambda, false) => pick(r.lambda_over_l_onset, "lambda_over_l_onset")
                .or_else(|| pick(r.lambda_over_l, "lambda_over_l")),
        }
    }

    fn index(self) -> usize {
        match self {
            StudyQuantity::AlphaC => 0,
            StudyQuantity::Lambda => 1,
        }
    }
}

// ---------------------------------------------------------------------------
// Richardson extrapolation.

/// A three-grid Richardson extrapolation (index 1 is the finest grid).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Richardson {
    /// Node counts, finest first.
    pub nodes: [f64; 3],
    /// Values, finest first.
    pub values: [f64; 3],
    /// Refinement ratios `h2/h1` and `h3/h2` (`h ~ N^(-1/2)`).
    pub r21: f64,
    pub r32: f64,
    /// Observed order of convergence.
    pub order: f64,
    /// Extrapolated value `f_inf`.
    pub extrapolated: f64,
    /// Roache's GCI on the finest grid (relative, safety factor 1.25).
    pub gci: f64,
    /// `gci |f1|`: the uncertainty of the finest value in its own units,
    /// the band `f_inf` is expected in.
    pub uncertainty: f64,
}

/// Why a series gives no extrapolation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RichardsonError {
    #[error("{0} distinct node counts ({MIN_SERIES_POINTS} needed)")]
    TooFewPoints(usize),
    #[error("non-finite or non-positive value or node count")]
    NonFinite,
    #[error("the two finest values are equal: no observed order")]
    NoChange,
    #[error("not monotone: f2 - f1 = {e21:.4e}, f3 - f2 = {e32:.4e} (oscillating convergence)")]
    NotMonotone { e21: f64, e32: f64 },
    #[error("observed order {} outside {}..{}", match .order { Some(p) => format!("{p:.2}"), None => .bound.to_string() }, ORDER_RANGE.0, ORDER_RANGE.1)]
    OrderOutOfRange {
        /// The order, if it was found in `0.001..50`.
        order: Option<f64>,
        /// Otherwise which end it lies beyond (`"< 0.001"`, `"> 50"`).
        bound: &'static str,
    },
}

/// `ln(exp(x) - 1)` for `x > 0`, without overflow.
fn ln_expm1(x: f64) -> f64 {
    if x > 30.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp_m1().ln()
    }
}

/// `ln((f3 - f2)/(f2 - f1))` predicted by `f = f_inf + C h^p`:
/// `ln(r21^p (r32^p - 1) / (r21^p - 1))`, increasing in `p`.
fn log_ratio(p: f64, a: f64, b: f64) -> f64 {
    p * a + ln_expm1(p * b) - ln_expm1(p * a)
}

/// The three-grid Richardson extrapolation on the three finest of `points`
/// (`(N, f)`, node counts distinct; any order), with `h ~ N^(-1/2)`.
///
/// Solves `(f3 - f2)/(f2 - f1) = r21^p (r32^p - 1)/(r21^p - 1)` for `p` by
/// bisection (the right-hand side increases with `p`, so the root is
/// unique); exact for `f = f_inf + C h^p` with any ratios. Refuses
/// oscillating series and orders outside [`ORDER_RANGE`].
pub fn three_grid(points: &[(f64, f64)]) -> Result<Richardson, RichardsonError> {
    if points.len() < MIN_SERIES_POINTS {
        return Err(RichardsonError::TooFewPoints(points.len()));
    }
    if points
        .iter()
        .any(|&(n, f)| !(n.is_finite() && n > 0.0 && f.is_finite()))
    {
        return Err(RichardsonError::NonFinite);
    }
    let mut pts = points.to_vec();
    pts.sort_by(|x, y| y.0.total_cmp(&x.0));
    pts.dedup_by(|x, y| x.0 == y.0);
    if pts.len() < MIN_SERIES_POINTS {
        return Err(RichardsonError::TooFewPoints(pts.len()));
    }
    let [(n1, f1), (n2, f2), (n3, f3)] = [pts[0], pts[1], pts[2]];
    if f1 == 0.0 {
        return Err(RichardsonError::NonFinite);
    }
    let r21 = (n1 / n2).sqrt();
    let r32 = (n2 / n3).sqrt();
    let (e21, e32) = (f2 - f1, f3 - f2);
    if e21 == 0.0 {
        return Err(RichardsonError::NoChange);
    }
    let ratio = e32 / e21;
    if ratio <= 0.0 {
        return Err(RichardsonError::NotMonotone { e21, e32 });
    }
    let target = ratio.ln();
    let (a, b) = (r21.ln(), r32.ln());
    let g = |p: f64| log_ratio(p, a, b) - target;
    let (mut lo, mut hi) = (1e-3, 50.0);
    if g(lo) > 0.0 {
        return Err(RichardsonError::OrderOutOfRange {
            order: None,
            bound: "< 0.001",
        });
    }
    if g(hi) < 0.0 {
        return Err(RichardsonError::OrderOutOfRange {
            order: None,
            bound: "> 50",
        });
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-14 * hi {
            break;
        }
    }
    let p = 0.5 * (lo + hi);
    if !(ORDER_RANGE.0..=ORDER_RANGE.1).contains(&p) {
        return Err(RichardsonError::OrderOutOfRange {
            order: Some(p),
            bound: "",
        });
    }
    let denom = (p * a).exp_m1();
    let extrapolated = f1 + (f1 - f2) / denom;
    let gci = SAFETY_FACTOR * ((f1 - f2) / f1).abs() / denom;
    Ok(Richardson {
        nodes: [n1, n2, n3],
        values: [f1, f2, f3],
        r21,
        r32,
        order: p,
        extrapolated,
        gci,
        uncertainty: gci * f1.abs(),
    })
}

/// One candidate series of a reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Its variant's label.
    pub variant: String,
    /// Distinct node counts, ascending, with the (mean) value at each.
    pub nodes: Vec<u64>,
    pub values: Vec<f64>,
    /// The extrapolation, or why there is none.
    pub richardson: Option<Richardson>,
    pub error: Option<String>,
}

/// Build a candidate from `(N, f)` points of one series (equal `N` averaged).
pub fn candidate(variant: &str, points: &[(u64, f64)]) -> Candidate {
    let mut pts = points.to_vec();
    pts.sort_by_key(|p| p.0);
    let mut nodes: Vec<u64> = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    let mut counts: Vec<f64> = Vec::new();
    for (n, f) in pts {
        if nodes.last() == Some(&n) {
            *values.last_mut().expect("pushed with nodes") += f;
            *counts.last_mut().expect("pushed with nodes") += 1.0;
        } else {
            nodes.push(n);
            values.push(f);
            counts.push(1.0);
        }
    }
    for (v, c) in values.iter_mut().zip(&counts) {
        *v /= c;
    }
    let xy: Vec<(f64, f64)> = nodes
        .iter()
        .map(|&n| n as f64)
        .zip(values.clone())
        .collect();
    let r = three_grid(&xy);
    Candidate {
        variant: variant.to_string(),
        nodes,
        values,
        error: r.as_ref().err().map(ToString::to_string),
        richardson: r.ok(),
    }
}

/// The reference of one sample and quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reference {
    pub quantity: StudyQuantity,
    /// `f_ref` (the chosen extrapolation), if any.
    pub value: Option<f64>,
    /// The chosen candidate's variant.
    pub variant: Option<String>,
    /// Index of the chosen candidate in `candidates`.
    pub chosen: Option<usize>,
    /// Why this one, or why none.
    pub reason: String,
    pub candidates: Vec<Candidate>,
    /// The continuum value of the infinite strip (`crate::lsa`).
    pub continuum: Option<f64>,
    /// `(continuum - f_ref) / |f_ref|`.
    pub continuum_rel_diff: Option<f64>,
    /// When no series is in its asymptotic range: the reference is the
    /// finest run, and this is its change from the next-finest (a lower
    /// bound on its own error, not a GCI).
    pub finest_run_change: Option<f64>,
}

impl Reference {
    pub fn richardson(&self) -> Option<&Richardson> {
        self.chosen
            .and_then(|k| self.candidates.get(k))
            .and_then(|c| c.richardson.as_ref())
    }
}

/// Pick the reference among `candidates`: the series that reaches the
/// finest grid (the "finest quasi-static runs"), and among several
/// that reach it the valid one with the smallest GCI. A coarser series is
/// never preferred for a small GCI: a discretisation that converges to a
/// different limit (springs, whose Poisson ratio is fixed) can look
/// converged and still be wrong. If the finest series is not in its
/// asymptotic range, its finest run stands in (see below).
pub fn choose_reference(quantity: StudyQuantity, candidates: Vec<Candidate>) -> Reference {
    let finest = candidates
        .iter()
        .filter(|c| c.nodes.len() >= 3)
        .filter_map(|c| c.nodes.last().copied())
        .max();
    let best = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| finest.is_some() && c.nodes.last().copied() == finest)
        .filter_map(|(k, c)| c.richardson.as_ref().map(|r| (k, r)))
        .min_by(|x, y| x.1.gci.total_cmp(&y.1.gci))
        .map(|(k, _)| k);
    let reason = match best {
        Some(k) => {
            let r = candidates[k].richardson.as_ref().expect("chosen is valid");
            format!(
                "{}: p = {:.2}, GCI {:.2} % on {} nodes (the series that reaches the finest grid, of {} candidates)",
                candidates[k].variant,
                r.order,
                100.0 * r.gci,
                r.nodes[0],
                candidates.len(),
            )
        }
        None if candidates.is_empty() => "no quasi-static fixed-size series with a value".into(),
        None => format!(
            "no valid series on the finest grid: {}",
            candidates
                .iter()
                .filter(|c| finest.is_none() || c.nodes.last().copied() == finest)
                .map(|c| format!("{}: {}", c.variant, c.error.as_deref().unwrap_or("?")))
                .collect::<Vec<_>>()
                .join("; ")
        ),
    };
    let mut reference = Reference {
        quantity,
        value: best.and_then(|k| candidates[k].richardson.as_ref().map(|r| r.extrapolated)),
        variant: best.map(|k| candidates[k].variant.clone()),
        chosen: best,
        reason,
        candidates,
        continuum: None,
        continuum_rel_diff: None,
        finest_run_change: None,
    };
    if best.is_none() {
        // No series is in its asymptotic range: the best estimate left is
        // the finest run there is (of a series with at least three sizes,
        // so its trend is on the chart), with its last change as the
        // honest, optimistic, uncertainty.
        let finest_series = reference
            .candidates
            .iter()
            .enumerate()
            .filter(|(_, c)| c.nodes.len() >= 3)
            .max_by_key(|(_, c)| *c.nodes.last().expect("three sizes"));
        if let Some((k, c)) = finest_series {
            let n = c.values.len();
            let (f1, f2) = (c.values[n - 1], c.values[n - 2]);
            reference.reason = format!(
                "{}; the finest run is the reference instead: {} on {} nodes, {:+.2} % from the next-finest ({} nodes), not extrapolated",
                reference.reason,
                c.variant,
                c.nodes[n - 1],
                100.0 * (f1 - f2) / f1.abs(),
                c.nodes[n - 2]
            );
            reference.value = Some(f1);
            reference.variant = Some(c.variant.clone());
            reference.chosen = Some(k);
            reference.finest_run_change = Some((f1 - f2).abs());
        }
    }
    reference
}

/// Which of `points` (`(cost, error)`) are on the Pareto front: no other
/// point has cost <= and error <= with one of them strictly smaller.
/// Non-finite points are never on it and dominate nothing.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            ok(p)
                && !points.iter().enumerate().any(|(j, q)| {
                    j != i && ok(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1)
                })
        })
        .collect()
}

// ---------------------------------------------------------------------------
// The study.

/// Options of [`analyse`].
#[derive(Debug, Clone, Copy)]
pub struct AccuracyOptions {
    /// Compute the continuum check (`crate::lsa`, ~0.2 s per sample).
    pub continuum: bool,
}

impl Default for AccuracyOptions {
    fn default() -> Self {
        AccuracyOptions { continuum: true }
    }
}

/// One quantity of one job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobValue {
    pub value: Option<f64>,
    /// The `results` column it came from.
    pub source: Option<&'static str>,
    /// `|f - f_ref| / |f_ref|`.
    pub rel_error: Option<f64>,
    pub on_front: bool,
}

/// One job of a sample, as the tables show it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobEntry {
    pub job_id: String,
    pub state: String,
    /// `jobs.failure_class` of a failed job (`other`: not the method's).
    pub failure_class: Option<String>,
    pub last_error: Option<String>,
    pub variant: String,
    /// Index into the sample's `variants`.
    pub variant_index: usize,
    pub target_error: Option<f64>,
    /// `nodes` asked for (the parameter).
    pub nodes_requested: Option<u64>,
    /// `nodes` reached (done jobs).
    pub nodes: Option<u64>,
    pub wall_s: Option<f64>,
    pub phase: Option<String>,
    pub alpha_c: JobValue,
    pub lambda: JobValue,
}

impl JobEntry {
    pub fn value(&self, q: StudyQuantity) -> &JobValue {
        match q {
            StudyQuantity::AlphaC => &self.alpha_c,
            StudyQuantity::Lambda => &self.lambda,
        }
    }

    fn value_mut(&mut self, q: StudyQuantity) -> &mut JobValue {
        match q {
            StudyQuantity::AlphaC => &mut self.alpha_c,
            StudyQuantity::Lambda => &mut self.lambda,
        }
    }
}

/// A variant of a sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantInfo {
    pub label: String,
    pub key: VariantKey,
    /// Colour and shape index (shared by the fixed and auto forms, and the
    /// same in every sample).
    pub style: usize,
    pub jobs: usize,
    pub done: usize,
    pub failed: usize,
}

/// The continuum onset of the sample's infinite strip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Continuum {
    pub alpha_c: Option<f64>,
    pub lambda_over_l: Option<f64>,
    pub phase: Option<String>,
    pub error: Option<String>,
}

/// One sample of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampleStudy {
    pub label: String,
    pub key: SampleKey,
    pub inv_eps: f64,
    pub variants: Vec<VariantInfo>,
    /// `alpha_c`, then `lambda`.
    pub references: Vec<Reference>,
    pub continuum: Option<Continuum>,
    pub jobs: Vec<JobEntry>,
    /// The figure's file stem, once drawn.
    pub figure: Option<String>,
}

impl SampleStudy {
    pub fn reference(&self, q: StudyQuantity) -> &Reference {
        &self.references[q.index()]
    }
}

/// A job left out (its parameters could not be read).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    pub job_id: String,
    pub reason: String,
}

/// The rules the study applied.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rules {
    pub quantities: &'static str,
    pub reference: &'static str,
    pub pareto: &'static str,
    pub safety_factor: f64,
    pub order_range: (f64, f64),
    pub min_series_points: usize,
}

/// The whole study (`accuracy.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyStudy {
    pub schema: &'static str,
    pub rules: Rules,
    pub n_jobs: usize,
    pub n_done: usize,
    pub n_failed: usize,
    /// Queued or running.
    pub n_pending: usize,
    pub samples: Vec<SampleStudy>,
    pub skipped: Vec<Skipped>,
    /// Every figure written (filled by [`write_study`]).
    pub figures: Vec<FigureFile>,
}

/// Group, choose the references, compute the errors and the fronts.
pub fn analyse(jobs: &[JobRecord], opts: &AccuracyOptions) -> AccuracyStudy {
    let mut skipped = Vec::new();
    // (key, jobs with their variant), in order of the samples' first job
    let mut groups: Vec<(SampleKey, Vec<(&JobRecord, VariantKey)>)> = Vec::new();
    for j in jobs {
        let key = match SampleKey::from_params(&j.params) {
            Ok(k) => k,
            Err(reason) => {
                skipped.push(Skipped {
                    job_id: j.job_id.clone(),
                    reason,
                });
                continue;
            }
        };
        let v = VariantKey::from_params(&j.params);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push((j, v)),
            None => groups.push((key, vec![(j, v)])),
        }
    }
    // one style per fixed variant, over all samples
    let mut styles: Vec<VariantKey> = groups
        .iter()
        .flat_map(|g| g.1.iter().map(|(_, v)| v.fixed()))
        .collect();
    styles.sort_by_key(VariantKey::order_key);
    styles.dedup();
    let full_labels = groups.iter().any(|g| {
        let k = &groups[0].0;
        (g.0.width, g.0.length, g.0.youngs_modulus, g.0.poisson)
            != (k.width, k.length, k.youngs_modulus, k.poisson)
    });
    let samples = groups
        .into_iter()
        .map(|(key, members)| sample_study(key, &members, &styles, full_labels, opts))
        .collect();
    let count = |s: &str| jobs.iter().filter(|j| j.state == s).count();
    AccuracyStudy {
        schema: SCHEMA,
        rules: Rules {
            quantities: QUANTITY_RULE,
            reference: REFERENCE_RULE,
            pareto: PARETO_RULE,
            safety_factor: SAFETY_FACTOR,
            order_range: ORDER_RANGE,
            min_series_points: MIN_SERIES_POINTS,
        },
        n_jobs: jobs.len(),
        n_done: count("done"),
        n_failed: count("failed"),
        n_pending: count("queued") + count("running"),
        samples,
        skipped,
        figures: Vec::new(),
    }
}

fn sample_study(
    key: SampleKey,
    members: &[(&JobRecord, VariantKey)],
    styles: &[VariantKey],
    full_labels: bool,
    opts: &AccuracyOptions,
) -> SampleStudy {
    let mut keys: Vec<VariantKey> = members.iter().map(|m| m.1.clone()).collect();
    keys.sort_by_key(VariantKey::order_key);
    keys.dedup();
    let variants: Vec<VariantInfo> = keys
        .iter()
        .map(|k| {
            let of = members.iter().filter(|m| &m.1 == k);
            VariantInfo {
                label: k.label(),
                key: k.clone(),
                style: styles.iter().position(|s| *s == k.fixed()).unwrap_or(0),
                jobs: of.clone().count(),
                done: of.clone().filter(|m| m.0.state == "done").count(),
                failed: of.filter(|m| m.0.state == "failed").count(),
            }
        })
        .collect();
    let mut entries: Vec<JobEntry> = members
        .iter()
        .map(|(j, v)| {
            let vi = keys.iter().position(|k| k == v).expect("variant listed");
            let qv = |q: StudyQuantity| {
                let val = j
                    .result
                    .as_ref()
                    .filter(|_| j.state == "done")
                    .and_then(|r| q.value(v.is_quasistatic(), r));
                JobValue {
                    value: val.map(|x| x.0),
                    source: val.map(|x| x.1),
                    rel_error: None,
                    on_front: false,
                }
            };
            JobEntry {
                job_id: j.job_id.clone(),
                state: j.state.clone(),
                failure_class: (j.state == "failed")
                    .then(|| class_name(j.failure_class).to_string()),
                last_error: j.last_error.clone(),
                variant: variants[vi].label.clone(),
                variant_index: vi,
                target_error: target_error(&j.params),
                nodes_requested: j.params.get("nodes").and_then(serde_json::Value::as_u64),
                nodes: j.result.as_ref().map(|r| r.nodes),
                wall_s: j.result.as_ref().map(|r| r.wall_s),
                phase: j.result.as_ref().map(|r| r.phase.clone()),
                alpha_c: qv(StudyQuantity::AlphaC),
                lambda: qv(StudyQuantity::Lambda),
            }
        })
        .collect();

    let continuum = opts.continuum.then(|| {
        let spec = StripSpec {
            h_over_w: key.h_over_w,
            tension: key.tension,
            poisson: key.poisson,
            aspect: key.length / key.width,
        };
        match lsa::onset(&spec, &LsaSettings::default()) {
            Ok(o) => Continuum {
                alpha_c: Some(o.alpha_c),
                lambda_over_l: Some(o.lambda_over_l),
                phase: Some(o.phase.to_string()),
                error: None,
            },
            Err(e) => Continuum {
                alpha_c: None,
                lambda_over_l: None,
                phase: None,
                error: Some(e.to_string()),
            },
        }
    });

    let mut references = Vec::new();
    for q in StudyQuantity::ALL {
        let candidates: Vec<Candidate> = keys
            .iter()
            .enumerate()
            .filter(|(_, k)| k.is_quasistatic() && !k.auto)
            .filter_map(|(vi, k)| {
                let pts: Vec<(u64, f64)> = entries
                    .iter()
                    .filter(|e| e.variant_index == vi)
                    .filter_map(|e| Some((e.nodes?, e.value(q).value?)))
                    .collect();
                (!pts.is_empty()).then(|| candidate(&k.label(), &pts))
            })
            .collect();
        let mut r = choose_reference(q, candidates);
        r.continuum = continuum.as_ref().and_then(|c| match q {
            StudyQuantity::AlphaC => c.alpha_c,
            StudyQuantity::Lambda => c.lambda_over_l,
        });
        if let (Some(c), Some(f)) = (r.continuum, r.value) {
            r.continuum_rel_diff = Some((c - f) / f.abs());
        }
        if let Some(f) = r.value {
            for e in entries.iter_mut() {
                let v = e.value_mut(q);
                v.rel_error = v.value.map(|x| (x - f).abs() / f.abs());
            }
            let pts: Vec<(usize, (f64, f64))> = entries
                .iter()
                .enumerate()
                .filter_map(|(i, e)| Some((i, (e.wall_s?, e.value(q).rel_error?))))
                .collect();
            let front = pareto_front(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
            for ((i, _), on) in pts.iter().zip(front) {
                entries[*i].value_mut(q).on_front = on;
            }
        }
        references.push(r);
    }
    SampleStudy {
        label: key.label(full_labels),
        inv_eps: key.inv_eps(),
        key,
        variants,
        references,
        continuum,
        jobs: entries,
        figure: None,
    }
}
