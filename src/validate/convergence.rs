//! Check 6: mesh convergence of the onset.
//!
//! One longitudinal sample (`h/W = 0.005`, `T = 0.002`, `1/eps = 80`) on
//! meshes of `N, 2N, 4N, 8N` nodes (spacing shrinking by `sqrt(2)` each
//! time): `alpha_c` and the onset wavelength `lambda_lon / L` (the critical
//! mode's centreline wavelength; only the onset is computed). From the three
//! finest meshes, the observed order `p = ln(d_1 / d_2) / ln(r)` (`d` the
//! successive differences, `r = sqrt(2)` the spacing ratio) and the
//! Richardson extrapolation `f_inf = f_3 + d_2 / (r^p - 1)`. Passes when the
//! successive differences of `alpha_c` shrink (each smaller than the one
//! before) and every sample is longitudinal. Random meshes are not nested,
//! so a difference also carries mesh noise; the wavelength is reported, not
//! judged, as its differences sit at the level of that noise.
//!
//! The check runs two discretisations, the published one (random mesh,
//! springs) and a structured lattice with constant-strain triangles, and
//! gives every onset's error against the continuum onset of the infinite
//! strip ([`crate::lsa`]): measured, the random springs converge slowly and
//! from below (-3.7 % at 24 000 nodes), the structured CST fast (-0.07 %).

use serde_json::json;

use super::CheckReport;
use crate::experiment::run_sample;
use crate::experiment::{Observe, SampleParams};

/// The sample on a mesh of `nodes` nodes.
pub fn params(nodes: usize) -> SampleParams {
    SampleParams {
        h_over_w: 0.005,
        tension: 0.002,
        nodes,
        alpha_step: 2.0,
        alpha_max: 60.0,
        stress_alphas: vec![],
        observe: Observe::Onset,
        ..Default::default()
    }
}

/// Observed order and Richardson extrapolation from three values on meshes
/// refined by the spacing ratio `r`; `None` when the differences do not shrink
/// or change sign (no asymptotic range).
pub fn richardson(f: [f64; 3], r: f64) -> Option<(f64, f64)> {
    let (d1, d2) = (f[1] - f[0], f[2] - f[1]);
    if d1 == 0.0 || d2 == 0.0 || d1.signum() != d2.signum() || d2.abs() >= d1.abs() {
        return None;
    }
    let p = (d1 / d2).ln() / r.ln();
    Some((p, f[2] + d2 / (r.powf(p) - 1.0)))
}

/// One discretisation refined `N, 2N, 4N, 8N`: its JSON figures, and
/// whether the `alpha_c` differences shrink with every sample longitudinal.
fn series(
    label: &str,
    base: &SampleParams,
    nodes: usize,
    continuum: &crate::lsa::LsaOnset,
) -> Result<(serde_json::Value, bool), String> {
    let sizes: Vec<usize> = (0..4).map(|k| nodes << k).collect();
    let mut rows = Vec::new();
    let (mut alpha, mut lambda) = (Vec::new(), Vec::new());
    let mut all_longitudinal = true;
    for &n in &sizes {
        let p = SampleParams {
            nodes: n,
            ..base.clone()
        };
        let res = run_sample(&p, |_| {}).map_err(|e| format!("{label}, {n} nodes: {e}"))?;
        all_longitudinal &= res.phase.as_str() == "longitudinal";
        let ac = res
            .alpha_c
            .ok_or_else(|| format!("{label}, {n} nodes: no onset below alpha_max"))?;
        alpha.push(ac);
        lambda.push(res.lambda_over_l_onset.unwrap_or(f64::NAN));
        rows.push(json!({
            "nodes": res.nodes,
            "alpha_c": ac,
            "alpha_c_error": ac / continuum.alpha_c - 1.0,
            "lambda_over_l_onset": res.lambda_over_l_onset,
            "lambda_error": res.lambda_over_l_onset.map(|l| l / continuum.lambda_over_l - 1.0),
            "phase": res.phase.as_str(),
            "wall_s": res.wall_s,
        }));
    }
    let diffs = |v: &[f64]| -> Vec<f64> { v.windows(2).map(|w| w[1] - w[0]).collect() };
    let (da, dl) = (diffs(&alpha), diffs(&lambda));
    let shrinking = da.windows(2).all(|w| w[1].abs() < w[0].abs());
    let r = std::f64::consts::SQRT_2;
    let rich = |v: &[f64]| richardson([v[1], v[2], v[3]], r);
    let (ra, rl) = (rich(&alpha), rich(&lambda));
    Ok((
        json!({
            "mesh": label,
            "samples": rows,
            "alpha_c_differences": da,
            "lambda_differences": dl,
            "alpha_c_order": ra.map(|x| x.0),
            "alpha_c_richardson": ra.map(|x| x.1),
            "lambda_order": rl.map(|x| x.0),
            "lambda_richardson": rl.map(|x| x.1),
            "pass": shrinking && all_longitudinal,
        }),
        shrinking && all_longitudinal,
    ))
}

/// Run the check with the coarsest meshes at `nodes` nodes: the default
/// discretisation (random mesh, springs: the published model) and the
/// structured lattice with constant-strain triangles, each against the
/// continuum onset of the infinite strip ([`crate::lsa`]).
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let base = params(nodes);
    let continuum = super::thin_limit::continuum(&base)?;
    let (random, pass_random) = series("random springs", &base, nodes, &continuum)?;
    let structured_cst = SampleParams {
        mesh: crate::mesh::MeshKind::Structured,
        stretch: crate::mechanics::StretchModel::Cst,
        ..base.clone()
    };
    let (structured, pass_structured) =
        series("structured cst", &structured_cst, nodes, &continuum)?;
    Ok(CheckReport {
        name: "convergence".into(),
        pass: pass_random && pass_structured,
        criteria: "for both discretisations, successive differences of alpha_c shrink under refinement (spacing / sqrt(2) per level); every sample longitudinal".into(),
        figures: json!({
            "continuum": {"alpha_c": continuum.alpha_c, "lambda_over_l": continuum.lambda_over_l},
            "series": [random, structured],
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::richardson;

    #[test]
    fn richardson_recovers_a_planted_second_order_error() {
        // f(h) = 3 + 0.5 h^2 on h = 1, 1/sqrt 2, 1/2.
        let f = [1.0f64, 0.5, 0.25].map(|h2| 3.0 + 0.5 * h2);
        let (p, lim) = richardson(f, std::f64::consts::SQRT_2).unwrap();
        assert!((p - 2.0).abs() < 1e-12, "order {p}");
        assert!((lim - 3.0).abs() < 1e-12, "limit {lim}");
        assert!(richardson([1.0, 2.0, 1.5], 2.0).is_none());
    }
}
