//! The lags read against an accuracy: from which `1/eps` on each dynamic
//! group's onset is the reference's within `--lag-tolerance`, and, across
//! the twist rates of one dynamic method, how fast the lag falls with the
//! rate and which rate would bring it within the tolerance.
//!
//! # The rate law
//!
//! A ribbon twisted at a finite rate passes its threshold before the
//! wrinkles have grown to the amplitude that defines the onset: the slower
//! the twist, the smaller the overshoot. Between the two slowest rates of a
//! family (same method, time step and damping) each sample matched at both
//! gives an exponent `p = ln(lag_fast / lag_slow) / ln(omega_fast /
//! omega_slow)`, where both lags are positive and the faster one is larger
//! (a faster twist can also excite other modes: where the lag does not grow
//! with the rate the sample gives no exponent). With the median `p`, a
//! sample of lag `l` at `omega_slow` is within the tolerance `tol` at
//! `omega_slow (tol / l)^(1/p)`; the rate a whole range needs is the
//! smallest of those. It is an extrapolation below the slowest rate run,
//! stated as one.

use serde::Serialize;

use super::{GroupReport, Methods};
use crate::experiment::params::Method;
use crate::report::scaling::fit::median;

/// Where one group's onset is the reference's within the tolerance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    pub label: String,
    /// The largest `|lag|` over the matched samples.
    pub max_abs_lag: f64,
    /// The smallest `1/eps` from which every matched sample has
    /// `|lag| <= tolerance` (`None`: not even the most bendable one).
    pub within_from_inv_eps: Option<f64>,
    /// Whether every matched sample is within.
    pub all_within: bool,
}

/// The agreement of `g` (`None` without matched samples).
pub fn agreement(g: &GroupReport, tolerance: f64) -> Option<Agreement> {
    if g.lag.is_empty() {
        return None;
    }
    let mut from = None;
    for r in g.lag.iter().rev() {
        if r.lag.abs() > tolerance {
            break;
        }
        from = Some(r.inv_eps);
    }
    Some(Agreement {
        label: g.label.clone(),
        max_abs_lag: g.lag.iter().map(|r| r.lag.abs()).fold(0.0, f64::max),
        within_from_inv_eps: from,
        all_within: g.lag.iter().all(|r| r.lag.abs() <= tolerance),
    })
}

/// One sample matched at the two slowest rates of a family.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RatePair {
    pub inv_eps: f64,
    pub lag_slow: f64,
    pub lag_fast: f64,
    /// `ln(lag_fast / lag_slow) / ln(omega_fast / omega_slow)`, where both
    /// lags are positive and `lag_fast > lag_slow`.
    pub exponent: Option<f64>,
}

/// How the lag of one dynamic family falls with the twist rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateScaling {
    pub method: Method,
    pub time_step: Option<f64>,
    pub damping: Option<f64>,
    /// The two slowest rates with matched samples, rad per `t0`.
    pub omega_slow: f64,
    pub omega_fast: f64,
    pub pairs: Vec<RatePair>,
    /// Median of the pairs' exponents.
    pub median_exponent: Option<f64>,
    /// The rate that would bring every sample above each lower bound (0 for
    /// all) within the tolerance, by the median exponent: `(bound, rate)`;
    /// the rate is `omega_slow` itself where it already is.
    pub needed_rate: Vec<(f64, Option<f64>)>,
}

/// The rate scaling of every family of dynamic groups with at least two
/// rates, at each of `bounds` (0 included).
pub fn rate_scaling(m: &Methods, tolerance: f64, bounds: &[f64]) -> Vec<RateScaling> {
    let mut families: Vec<Vec<&GroupReport>> = Vec::new();
    for g in m.groups.iter().filter(|g| g.protocol.twist_rate.is_some()) {
        let same = |f: &Vec<&GroupReport>| {
            let p = f[0].protocol;
            (p.method, p.time_step, p.damping)
                == (g.protocol.method, g.protocol.time_step, g.protocol.damping)
        };
        match families.iter_mut().find(|f| same(f)) {
            Some(f) => f.push(g),
            None => families.push(vec![g]),
        }
    }
    families
        .into_iter()
        .filter_map(|mut f| {
            f.retain(|g| !g.lag.is_empty());
            f.sort_by(|a, b| rate(a).total_cmp(&rate(b)));
            (f.len() >= 2).then(|| family_scaling(f[0], f[1], tolerance, bounds))
        })
        .collect()
}

fn family_scaling(
    slow: &GroupReport,
    fast: &GroupReport,
    tolerance: f64,
    bounds: &[f64],
) -> RateScaling {
    let (ws, wf) = (rate(slow), rate(fast));
    let pairs: Vec<RatePair> = slow
        .lag
        .iter()
        .filter_map(|s| {
            let key = s.match_key();
            let f = fast.lag.iter().find(|f| f.match_key() == key)?;
            let exponent =
                (s.lag > 0.0 && f.lag > s.lag).then(|| (f.lag / s.lag).ln() / (wf / ws).ln());
            Some(RatePair {
                inv_eps: s.inv_eps,
                lag_slow: s.lag,
                lag_fast: f.lag,
                exponent,
            })
        })
        .collect();
    let median_exponent = median(&mut pairs.iter().filter_map(|p| p.exponent).collect::<Vec<_>>());
    let needed_rate = bounds
        .iter()
        .map(|&b| {
            let rate = median_exponent.and_then(|p| {
                slow.lag
                    .iter()
                    .filter(|r| r.inv_eps > b)
                    .map(|r| needed(ws, r.lag, tolerance, p))
                    .try_fold(f64::INFINITY, |m, w| Some(m.min(w?)))
                    .filter(|w| w.is_finite())
            });
            (b, rate)
        })
        .collect();
    RateScaling {
        method: slow.protocol.method,
        time_step: slow.protocol.time_step,
        damping: slow.protocol.damping,
        omega_slow: ws,
        omega_fast: wf,
        pairs,
        median_exponent,
        needed_rate,
    }
}

/// The rate at which a lag `lag` at `omega` falls to `tolerance` if it goes
/// as `omega^p`; `omega` itself where it is already within, `None` for a
/// negative lag beyond the tolerance (an early onset the law says nothing of).
fn needed(omega: f64, lag: f64, tolerance: f64, p: f64) -> Option<f64> {
    if lag.abs() <= tolerance {
        Some(omega)
    } else if lag > 0.0 {
        Some(omega * (tolerance / lag).powf(1.0 / p))
    } else {
        None
    }
}

fn rate(g: &GroupReport) -> f64 {
    g.protocol.twist_rate.expect("a dynamic group has a rate")
}
