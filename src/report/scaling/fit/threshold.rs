//! The threshold law `alpha_c = alpha_0 + A eps^gamma` with `alpha_0` free:
//! variable projection over `gamma` (the linear parameters profiled out),
//! asymptotic standard errors and a seeded Poisson bootstrap.

use rayon::prelude::*;
use serde::Serialize;

use super::{
    interval_gate, percentile_interval, poisson1, resample_rng, BootstrapOptions, BootstrapSummary,
    FailureKind, FitFailure, X_SPREAD_TOL,
};

/// Search range of the exponent in the threshold fit.
pub const THRESHOLD_GAMMA_BOUNDS: (f64, f64) = (0.02, 3.0);

/// `alpha_c = alpha_0 + A eps^gamma` with `alpha_0` free.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThresholdFit {
    /// Fitted threshold `alpha_0`.
    pub alpha_0: f64,
    /// Asymptotic standard error of `alpha_0` (Gauss–Newton covariance);
    /// `None` if that covariance is singular.
    pub alpha_0_stderr: Option<f64>,
    /// Bootstrap percentile 95 % interval of `alpha_0`.
    pub alpha_0_ci95: Option<(f64, f64)>,
    /// Amplitude `A`.
    pub amplitude: f64,
    /// Exponent `gamma`.
    pub gamma: f64,
    /// Asymptotic standard error of `gamma`; `None` if singular.
    pub gamma_stderr: Option<f64>,
    /// Bootstrap percentile 95 % interval of `gamma`.
    pub gamma_ci95: Option<(f64, f64)>,
    /// Residual standard deviation of `alpha_c` (`sqrt(SSR / (n - 3))`).
    pub residual_std: f64,
    /// Smallest `alpha_c` in the data (the threshold must lie below it).
    pub min_alpha_c: f64,
    /// Points used.
    pub n: usize,
    /// Points dropped (non-finite values, or `eps <= 0`).
    pub dropped: usize,
    /// How the bootstrap went.
    pub bootstrap: BootstrapSummary,
}

/// Weighted data of the threshold fit.
pub(crate) struct ThresholdData<'a> {
    pub(crate) ln_eps: &'a [f64],
    pub(crate) y: &'a [f64],
    pub(crate) w: Option<&'a [f64]>,
}

impl ThresholdData<'_> {
    /// The profile sum of squares `S(gamma)` (as in [`Self::profile`]) and
    /// its first two derivatives in `gamma`, from one pass over the data.
    pub(crate) fn profile_derivs(&self, gamma: f64) -> (f64, f64, f64) {
        let mut a = [0.0f64; 12];
        // s0 sz sy szz szy syy sz1 sz2 szz1 szz2 szy1 szy2
        for (i, (&le, &y)) in self.ln_eps.iter().zip(self.y).enumerate() {
            let w = self.w.map_or(1.0, |w| w[i]);
            if w == 0.0 {
                continue;
            }
            let z = (gamma * le).exp();
            let (wz, wzz) = (w * z, w * z * z);
            a[0] += w;
            a[1] += wz;
            a[2] += w * y;
            a[3] += wzz;
            a[4] += wz * y;
            a[5] += w * y * y;
            a[6] += wz * le;
            a[7] += wz * le * le;
            a[8] += 2.0 * wzz * le;
            a[9] += 4.0 * wzz * le * le;
            a[10] += wz * y * le;
            a[11] += wz * y * le * le;
        }
        let [s0, sz, sy, szz, szy, syy, sz1, sz2, szz1, szz2, szy1, szy2] = a;
        let vzz = szz - sz * sz / s0;
        let vzz1 = szz1 - 2.0 * sz * sz1 / s0;
        let vzz2 = szz2 - 2.0 * (sz1 * sz1 + sz * sz2) / s0;
        let vzy = szy - sz * sy / s0;
        let vzy1 = szy1 - sz1 * sy / s0;
        let vzy2 = szy2 - sz2 * sy / s0;
        let vyy = syy - sy * sy / s0;
        let s = vyy - vzy * vzy / vzz;
        let d1 = -2.0 * vzy * vzy1 / vzz + vzy * vzy * vzz1 / (vzz * vzz);
        let d2 = -2.0 * (vzy1 * vzy1 + vzy * vzy2) / vzz
            + 4.0 * vzy * vzy1 * vzz1 / (vzz * vzz)
            + vzy * vzy * vzz2 / (vzz * vzz)
            - 2.0 * vzy * vzy * vzz1 * vzz1 / (vzz * vzz * vzz);
        (s, d1, d2)
    }

    /// Newton's method on the profile from `g0`, kept inside `[lo, hi]`;
    /// `None` when it does not converge to a local minimum there (the
    /// caller then falls back to Brent's method).
    pub(crate) fn newton_gamma(&self, g0: f64, lo: f64, hi: f64) -> Option<f64> {
        let mut g = g0;
        let (mut s, mut d1, mut d2) = self.profile_derivs(g);
        for _ in 0..30 {
            if !(d2.is_finite() && d2 > 0.0 && d1.is_finite()) {
                return None;
            }
            let step = -d1 / d2;
            if step.abs() < 1e-8 {
                return (g > lo && g < hi).then_some(g);
            }
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..12 {
                let gn = (g + t * step).clamp(lo, hi);
                let (sn, d1n, d2n) = self.profile_derivs(gn);
                // accept any step that does not raise S beyond rounding
                if sn.is_finite() && sn <= s * (1.0 + 1e-12) {
                    g = gn;
                    (s, d1, d2) = (sn, d1n, d2n);
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                return None;
            }
        }
        None
    }

    /// For fixed `gamma`: weighted least squares of `y = a0 + A z`,
    /// `z = eps^gamma`. Returns `(ssr, a0, A)`.
    pub(crate) fn profile(&self, gamma: f64) -> (f64, f64, f64) {
        let (mut s0, mut sz, mut sy, mut szz, mut szy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, (&le, &y)) in self.ln_eps.iter().zip(self.y).enumerate() {
            let w = self.w.map_or(1.0, |w| w[i]);
            if w == 0.0 {
                continue;
            }
            let z = (gamma * le).exp();
            s0 += w;
            sz += w * z;
            sy += w * y;
            szz += w * z * z;
            szy += w * z * y;
            syy += w * y * y;
        }
        let vzz = szz - sz * sz / s0;
        let vzy = szy - sz * sy / s0;
        let vyy = syy - sy * sy / s0;
        if vzz.is_nan() || vzz <= 1e-300 {
            return (vyy.max(0.0), sy / s0, 0.0);
        }
        let a = vzy / vzz;
        let a0 = (sy - a * sz) / s0;
        ((vyy - a * vzy).max(0.0), a0, a)
    }
}

/// Brent's bounded minimisation of `f` on `[a, b]` (golden section with
/// parabolic steps), to absolute tolerance `tol` in the argument.
pub(crate) fn brent_min<F: FnMut(f64) -> f64>(mut f: F, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = 0.5 * (3.0 - 5f64.sqrt());
    let mut x = a + g * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let tol1 = tol + 1e-10 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - m).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if x < m { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x < m { b - x } else { a - x };
            d = g * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u < x {
                b = x;
            } else {
                a = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    x
}

/// Global search of `gamma` (grid, then Brent around the best node).
/// Returns `gamma` and whether it sits on the search bound.
fn search_gamma(data: &ThresholdData<'_>, lo: f64, hi: f64) -> (f64, bool) {
    const GRID: usize = 60;
    let h = (hi - lo) / GRID as f64;
    let mut best = (f64::INFINITY, 0usize);
    for k in 0..=GRID {
        let s = data.profile(lo + k as f64 * h).0;
        if s < best.0 {
            best = (s, k);
        }
    }
    let a = lo + (best.1.saturating_sub(1)) as f64 * h;
    let b = (lo + (best.1 + 1) as f64 * h).min(hi);
    let g = brent_min(|g| data.profile(g).0, a, b, 1e-7);
    let on_bound = g - lo < 1e-4 * (hi - lo) || hi - g < 1e-4 * (hi - lo);
    (g, on_bound)
}

/// Fit `alpha_c = alpha_0 + A eps^gamma` by least squares in `alpha_c`,
/// with `alpha_0` free.
///
/// Method (variable projection): for a fixed `gamma` the model is linear in
/// `(alpha_0, A)`, which are then solved in closed form; the remaining 1-D
/// profile of the residual sum of squares is minimised over `gamma` in
/// [`THRESHOLD_GAMMA_BOUNDS`] by a grid search followed by Brent's method.
/// This is the same optimum as profiling over `alpha_0`, but the 1-D search
/// is bounded on both sides and smooth. Residuals are taken in `alpha_c`
/// itself, not in `ln(alpha_c - alpha_0)`: the log-space sum of squares is
/// not comparable across `alpha_0` (it tends to zero as `alpha_0 -> -inf`).
///
/// Standard errors come from the Gauss–Newton covariance
/// `s^2 (J^T J)^-1` at the optimum; intervals of `alpha_0` and `gamma` from
/// the Poisson bootstrap (each resample re-optimised with Brent in a bracket
/// of +-8 standard errors around the full-data `gamma`: Newton's method on
/// the profile with analytic derivatives from the full-data `gamma`, then
/// Brent's method if Newton fails, then the full search when the optimum
/// lands on the bracket).
///
/// Needs at least 4 usable points (3 parameters). Points with `eps <= 0` or
/// non-finite values are dropped and counted.
pub fn fit_threshold_power_law(
    eps: &[f64],
    alpha_c: &[f64],
    boot: &BootstrapOptions,
) -> Result<ThresholdFit, FitFailure> {
    if eps.len() != alpha_c.len() {
        return Err(FitFailure {
            kind: FailureKind::LengthMismatch {
                x_len: eps.len(),
                y_len: alpha_c.len(),
            },
            n: 0,
            dropped: 0,
        });
    }
    let (ln_eps, y, dropped) = threshold_points(eps, alpha_c);
    let n = ln_eps.len();
    let fail = |kind| FitFailure { kind, n, dropped };
    if n == 0 {
        return Err(fail(FailureKind::Empty));
    }
    if n < 4 {
        return Err(fail(FailureKind::TooFewPoints { needed: 4 }));
    }
    let mx = ln_eps.iter().sum::<f64>() / n as f64;
    let sxx: f64 = ln_eps.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= X_SPREAD_TOL * X_SPREAD_TOL * n as f64 * (1.0 + mx * mx) {
        return Err(fail(FailureKind::AllXEqual { x: mx.exp() }));
    }
    let (lo, hi) = THRESHOLD_GAMMA_BOUNDS;
    let data = ThresholdData {
        ln_eps: &ln_eps,
        y: &y,
        w: None,
    };
    let (gamma, on_bound) = search_gamma(&data, lo, hi);
    let (ssr, alpha_0, amplitude) = data.profile(gamma);
    if on_bound {
        return Err(fail(FailureKind::BoundaryOptimum {
            parameter: "gamma".into(),
            value: gamma,
        }));
    }
    if amplitude.is_nan() || amplitude <= 0.0 {
        return Err(fail(FailureKind::NonPositiveAmplitude { amplitude }));
    }
    let s2 = ssr / (n - 3) as f64;
    let scale = 1.0 + y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if s2.sqrt() <= 1e-12 * scale {
        return Err(fail(FailureKind::ZeroResidualVariance { exponent: gamma }));
    }
    let (alpha_0_stderr, gamma_stderr) = gauss_newton_stderrs(&ln_eps, gamma, amplitude, s2);
    let half = gamma_stderr.map_or(hi - lo, |se| (8.0 * se).max(0.02));
    let (blo, bhi) = ((gamma - half).max(lo), (gamma + half).min(hi));
    let draws = bootstrap_threshold(&data, gamma, (blo, bhi), boot);
    let (alpha_0_ci95, gamma_ci95, note) = match interval_gate(draws.len(), boot.resamples) {
        Some(note) => (None, None, Some(note)),
        None => {
            let mut a: Vec<f64> = draws.iter().map(|d| d.0).collect();
            let mut g: Vec<f64> = draws.iter().map(|d| d.1).collect();
            (
                percentile_interval(&mut a),
                percentile_interval(&mut g),
                None,
            )
        }
    };
    Ok(ThresholdFit {
        alpha_0,
        alpha_0_stderr,
        alpha_0_ci95,
        amplitude,
        gamma,
        gamma_stderr,
        gamma_ci95,
        residual_std: s2.sqrt(),
        min_alpha_c: y.iter().copied().fold(f64::INFINITY, f64::min),
        n,
        dropped,
        bootstrap: BootstrapSummary {
            requested: boot.resamples,
            valid: draws.len(),
            note,
        },
    })
}

/// The usable points of a threshold fit (`eps > 0`, finite values) as
/// `(ln eps, alpha_c)`, and how many were dropped.
fn threshold_points(eps: &[f64], alpha_c: &[f64]) -> (Vec<f64>, Vec<f64>, usize) {
    let mut ln_eps = Vec::with_capacity(eps.len());
    let mut y = Vec::with_capacity(eps.len());
    let mut dropped = 0;
    for (&e, &a) in eps.iter().zip(alpha_c) {
        if e.is_finite() && e > 0.0 && a.is_finite() {
            ln_eps.push(e.ln());
            y.push(a);
        } else {
            dropped += 1;
        }
    }
    (ln_eps, y, dropped)
}

/// Asymptotic standard errors of `alpha_0` and `gamma` from the
/// Gauss–Newton covariance (`None` where it is singular).
fn gauss_newton_stderrs(
    ln_eps: &[f64],
    gamma: f64,
    amplitude: f64,
    s2: f64,
) -> (Option<f64>, Option<f64>) {
    // Gauss–Newton covariance, parameters (alpha_0, A, gamma).
    let mut jtj = nalgebra::Matrix3::<f64>::zeros();
    for &le in ln_eps {
        let z = (gamma * le).exp();
        let j = nalgebra::Vector3::new(1.0, z, amplitude * z * le);
        jtj += j * j.transpose();
    }
    match jtj.try_inverse() {
        Some(c) if c[(0, 0)] >= 0.0 && c[(2, 2)] >= 0.0 => (
            Some((s2 * c[(0, 0)]).sqrt()).filter(|v| v.is_finite()),
            Some((s2 * c[(2, 2)]).sqrt()).filter(|v| v.is_finite()),
        ),
        _ => (None, None),
    }
}

/// The `(alpha_0, gamma)` of every valid resample: Newton on the profile
/// from the full-data `gamma` within `bracket`, Brent's method if Newton
/// fails, the full search when the optimum lands on the bracket.
fn bootstrap_threshold(
    data: &ThresholdData<'_>,
    gamma: f64,
    (blo, bhi): (f64, f64),
    boot: &BootstrapOptions,
) -> Vec<(f64, f64)> {
    let (lo, hi) = THRESHOLD_GAMMA_BOUNDS;
    (0..boot.resamples)
        .into_par_iter()
        .filter_map(|b| {
            let mut rng = resample_rng(boot.seed ^ 0xa1fa_0000, b);
            let w: Vec<f64> = (0..data.y.len())
                .map(|_| poisson1(&mut rng) as f64)
                .collect();
            let d = ThresholdData {
                ln_eps: data.ln_eps,
                y: data.y,
                w: Some(&w),
            };
            let distinct = {
                let mut first = None;
                data.ln_eps
                    .iter()
                    .zip(&w)
                    .filter(|(_, &wi)| wi > 0.0)
                    .any(|(&x, _)| *first.get_or_insert(x) != x)
            };
            let total: f64 = w.iter().sum();
            if !distinct || total < 4.0 {
                return None;
            }
            let mut g = match d.newton_gamma(gamma, blo, bhi) {
                Some(g) => g,
                None => brent_min(|g| d.profile(g).0, blo, bhi, 1e-6),
            };
            let edge = 1e-4 * (bhi - blo);
            if (g - blo < edge && blo > lo) || (bhi - g < edge && bhi < hi) {
                g = search_gamma(&d, lo, hi).0;
            }
            let (_, a0, a) = d.profile(g);
            let edge_full = 1e-4 * (hi - lo);
            (a > 0.0 && a0.is_finite() && g - lo > edge_full && hi - g > edge_full)
                .then_some((a0, g))
        })
        .collect()
}
