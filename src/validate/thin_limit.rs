//! Check 5: the thin limit, `alpha_c -> 24` as `eps -> 0`.
//!
//! At fixed geometry (the reference `W`, `L` and material), the onset is
//! measured for a series of thinner ribbons, `h/W` from 0.005 down to 0.001
//! with the tension following, `T = 0.4 h/W` (so `eps = 2.5 h/W`, from
//! 0.0125 to 0.0025). The tension must follow the thickness: the helicoid
//! also buckles transversally, at `alpha_tr ~ 1.1 (h/W) / T^1.5` on the
//! 18:1 ribbon, so at a fixed tension a thin enough ribbon buckles across
//! its width before it wrinkles; `T ~ h/W` keeps every sample longitudinal.
//! Only the onset is computed (`Observe::Onset`).
//!
//! Why these choices (measured, see the issue notes):
//!
//! * **Extrapolation form.** The near-threshold expansion
//!   `alpha_c = alpha_0 + a eps^(1/2) + b eps` (linear least squares). Over
//!   a decade of `eps` the second term is not negligible: on the continuum
//!   reference ([`crate::lsa`]) the local exponent of `alpha_c - 24` falls
//!   from 0.57 at `eps = 0.0125` to 0.52 at `eps = 2.5e-4`, so a pure power
//!   law with a free exponent (reported beside it) puts `alpha_0` near 22.8
//!   even on exact data; the expansion gives 23.9.
//! * **Mesh.** Structured lattice with constant-strain triangles, the
//!   discretisation that converges fast (order ~2.5 in the spacing, within
//!   0.1 % of the continuum at 24 000 nodes); random meshes with springs
//!   converge slowly and from below (`validate convergence`), which would
//!   bias the intercept low. Each sample's node count grows with
//!   `(lambda_ref / lambda)^2`, the wavelength predicted by the
//!   linear-stability analysis, so every sample has the same nodes per
//!   wavelength as the thickest on `--nodes`.
//! * Each onset is also given beside the continuum value of the infinite
//!   strip ([`crate::lsa`]), whose own thin limit (extended down to
//!   `eps = 1.6e-5`) is reported too.
//!
//! The check passes when every sample is longitudinal and the finite-element
//! series extrapolates to `|alpha_0 - 24| <= 1`.

use serde_json::json;

use super::CheckReport;
use crate::experiment::run_sample;
use crate::experiment::{Observe, SampleParams};
use crate::lsa::{self, LsaSettings, StripSpec};
use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// Thickness ratios of the series.
pub const THICKNESS: [f64; 5] = [0.005, 0.0035, 0.0025, 0.00175, 0.001];
/// Thickness ratios of the continuum series (below the mesh's reach too).
pub const CONTINUUM_THICKNESS: [f64; 8] =
    [0.005, 0.0035, 0.0025, 0.00175, 0.001, 1e-4, 2.5e-5, 6.25e-6];
/// `T / (h/W)` along the series.
pub const TENSION_PER_THICKNESS: f64 = 0.4;
/// Largest admissible `|alpha_0 - 24|`.
pub const TOLERANCE: f64 = 1.0;

/// The sample of the series at thickness ratio `t` on a mesh of `nodes` nodes.
pub fn series_params(t: f64, nodes: usize) -> SampleParams {
    SampleParams {
        h_over_w: t,
        tension: TENSION_PER_THICKNESS * t,
        nodes,
        mesh: MeshKind::Structured,
        stretch: StretchModel::Cst,
        alpha_step: 2.0,
        alpha_max: 60.0,
        stress_alphas: vec![],
        observe: Observe::Onset,
        ..Default::default()
    }
}

/// The continuum onset of the infinite strip for the sample `p`.
pub fn continuum(p: &SampleParams) -> Result<lsa::LsaOnset, String> {
    let spec = StripSpec {
        h_over_w: p.h_over_w,
        tension: p.tension,
        poisson: p.poisson,
        aspect: p.aspect(),
    };
    lsa::onset(&spec, &LsaSettings::default()).map_err(|e| e.to_string())
}

/// `alpha_c = alpha_0 + a eps^(1/2) + b eps` by least squares: `(alpha_0,
/// a, b, rms residual)`, `None` with fewer than 4 points or a singular fit.
pub fn threshold_expansion_fit(eps: &[f64], alpha_c: &[f64]) -> Option<(f64, f64, f64, f64)> {
    let n = eps.len();
    if n < 4 || alpha_c.len() != n {
        return None;
    }
    let m = nalgebra::DMatrix::from_fn(n, 3, |i, j| eps[i].powf(0.5 * j as f64));
    let y = nalgebra::DVector::from_column_slice(alpha_c);
    let c = m.clone().svd(true, true).solve(&y, 1e-12).ok()?;
    let rms = ((&m * &c - &y).norm_squared() / n as f64).sqrt();
    Some((c[0], c[1], c[2], rms))
}

/// `alpha_c = alpha_0 + A eps^gamma` by least squares: `gamma` on a grid of
/// step `1e-3` over `[0.2, 1.5]`, `alpha_0` and `A` linear at each. Returns
/// `(alpha_0, A, gamma, rms residual)`, `None` with fewer than 3 points.
pub fn free_exponent_fit(eps: &[f64], alpha_c: &[f64]) -> Option<(f64, f64, f64, f64)> {
    let n = eps.len();
    if n < 3 || alpha_c.len() != n {
        return None;
    }
    let line = |g: f64| -> Option<(f64, f64, f64)> {
        let x: Vec<f64> = eps.iter().map(|e| e.powf(g)).collect();
        let (mx, my) = (
            x.iter().sum::<f64>() / n as f64,
            alpha_c.iter().sum::<f64>() / n as f64,
        );
        let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
        if sxx <= 0.0 {
            return None;
        }
        let sxy: f64 = x
            .iter()
            .zip(alpha_c)
            .map(|(v, y)| (v - mx) * (y - my))
            .sum();
        let slope = sxy / sxx;
        let icpt = my - slope * mx;
        let ssr: f64 = x
            .iter()
            .zip(alpha_c)
            .map(|(v, y)| (y - icpt - slope * v).powi(2))
            .sum();
        Some((icpt, slope, ssr))
    };
    (200..=1500)
        .filter_map(|k| {
            let g = k as f64 * 1e-3;
            line(g).map(|(a0, a, ssr)| (a0, a, g, ssr))
        })
        .min_by(|a, b| a.3.total_cmp(&b.3))
        .map(|(a0, a, g, ssr)| (a0, a, g, (ssr / n as f64).sqrt()))
}

/// Run the check; `nodes` is the mesh of the thickest sample.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let reference = continuum(&series_params(THICKNESS[0], nodes))?;
    let mut rows = Vec::new();
    let (mut eps_fe, mut alpha_fe) = (Vec::new(), Vec::new());
    let mut all_longitudinal = true;
    for &t in &THICKNESS {
        let mut p = series_params(t, nodes);
        let cont = continuum(&p)?;
        let scale = (reference.wavelength_over_w / cont.wavelength_over_w).powi(2);
        p.nodes = (nodes as f64 * scale).round() as usize;
        let res = run_sample(&p, |_| {}).map_err(|e| format!("h/W = {t}: {e}"))?;
        let eps = 1.0 / p.inv_eps();
        all_longitudinal &= res.phase.as_str() == "longitudinal";
        rows.push(json!({
            "h_over_w": t,
            "tension": p.tension,
            "eps": eps,
            "alpha_c": res.alpha_c,
            "alpha_c_continuum": cont.alpha_c,
            "relative_difference": res.alpha_c.map(|a| a / cont.alpha_c - 1.0),
            "phase": res.phase.as_str(),
            "lambda_over_l_onset": res.lambda_over_l_onset,
            "lambda_over_l_continuum": cont.lambda_over_l,
            "nodes": res.nodes,
            "solves": res.solves,
            "wall_s": res.wall_s,
        }));
        if let Some(ac) = res.alpha_c {
            eps_fe.push(eps);
            alpha_fe.push(ac);
        }
    }
    let expansion = threshold_expansion_fit(&eps_fe, &alpha_fe);
    let free = free_exponent_fit(&eps_fe, &alpha_fe);
    let mut continuum_rows = Vec::new();
    let (mut eps_c, mut alpha_c) = (Vec::new(), Vec::new());
    for &t in &CONTINUUM_THICKNESS {
        let p = series_params(t, nodes);
        let c = continuum(&p)?;
        eps_c.push(1.0 / p.inv_eps());
        alpha_c.push(c.alpha_c);
        continuum_rows.push(json!({
            "h_over_w": t, "eps": 1.0 / p.inv_eps(), "alpha_c": c.alpha_c,
            "lambda_over_l": c.lambda_over_l, "phase": c.phase,
        }));
    }
    let continuum_fit = threshold_expansion_fit(&eps_c, &alpha_c);
    let pass = all_longitudinal
        && alpha_fe.len() == THICKNESS.len()
        && expansion.is_some_and(|f| (f.0 - 24.0).abs() <= TOLERANCE);
    Ok(CheckReport {
        name: "thin-limit".into(),
        pass,
        criteria: format!(
            "every sample longitudinal; alpha_c = alpha_0 + a eps^(1/2) + b eps extrapolated to eps = 0 gives |alpha_0 - 24| <= {TOLERANCE}"
        ),
        figures: json!({
            "samples": rows,
            "alpha_0": expansion.map(|f| f.0),
            "a": expansion.map(|f| f.1),
            "b": expansion.map(|f| f.2),
            "rms_residual": expansion.map(|f| f.3),
            "free_exponent": free.map(|f| json!({
                "alpha_0": f.0, "amplitude": f.1, "gamma": f.2, "rms_residual": f.3,
            })),
            "continuum": {
                "samples": continuum_rows,
                "alpha_0": continuum_fit.map(|f| f.0),
                "a": continuum_fit.map(|f| f.1),
                "b": continuum_fit.map(|f| f.2),
            },
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::{free_exponent_fit, threshold_expansion_fit};

    #[test]
    fn the_threshold_expansion_recovers_its_coefficients() {
        let eps = [0.0125, 0.00875, 0.00625, 0.004375, 0.0025];
        let a: Vec<f64> = eps
            .iter()
            .map(|e: &f64| 24.0 + 90.0 * e.sqrt() + 150.0 * e)
            .collect();
        let (a0, sq, lin, rms) = threshold_expansion_fit(&eps, &a).unwrap();
        assert!((a0 - 24.0).abs() < 1e-8, "alpha_0 {a0}");
        assert!(
            (sq - 90.0).abs() < 1e-6 && (lin - 150.0).abs() < 1e-5,
            "{sq} {lin}"
        );
        assert!(rms < 1e-9);
        assert!(threshold_expansion_fit(&eps[..3], &a[..3]).is_none());
    }

    #[test]
    fn free_exponent_fit_recovers_a_planted_threshold_law() {
        let eps = [0.02, 0.0125, 0.008, 0.005, 0.003];
        let a: Vec<f64> = eps
            .iter()
            .map(|e: &f64| 24.0 + 90.0 * e.powf(0.6))
            .collect();
        let (a0, amp, g, rms) = free_exponent_fit(&eps, &a).unwrap();
        assert!((a0 - 24.0).abs() < 0.05, "alpha_0 {a0}");
        assert!((g - 0.6).abs() < 2e-3, "gamma {g}");
        assert!((amp / 90.0 - 1.0).abs() < 0.02, "A {amp}");
        assert!(rms < 1e-2);
        assert!(free_exponent_fit(&eps[..2], &a[..2]).is_none());
    }
}
