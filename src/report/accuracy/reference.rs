//! The reference of a sample: Richardson extrapolation of the finest
//! quasi-static series (three grids, observed order, GCI), the choice
//! between candidate series, and the Pareto front of error against cost.

use serde::Serialize;

use super::{StudyQuantity, MIN_SERIES_POINTS, ORDER_RANGE, SAFETY_FACTOR};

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
