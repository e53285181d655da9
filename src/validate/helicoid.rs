//! Check 4: below `alpha = 24` the ribbon is a helicoid and
//! `<sigma_yy(x)>_y / T = 1 + (alpha/2) ((x/W)^2 - 1/12)` across the width.
//! Solved on the reference ribbon (h/W = 0.01, T = 0.005) at alpha = 12 and
//! 20 for both stretching models; `max_abs_error` is the largest over bins
//! and confinements of `|<sigma_yy/T - f(x)>_bin|`, each triangle compared
//! with the analytic profile `f` at its own centroid (so the check measures
//! the model, not how triangle centroids sample a curved profile in a bin).

use serde_json::json;

use super::CheckReport;
use crate::experiment::observables::{binned, bins_for, helicoid_stress_over_t};
use crate::experiment::setup::{calibrated_ribbon, newton_settings, sample_mesh};
use crate::experiment::SampleParams;
use crate::mechanics::StretchModel;
use crate::solver::newton::{minimize, NewtonWorkspace};
use crate::units;

/// Largest admissible deviation.
pub const TOLERANCE: f64 = 0.03;

/// Solve the ribbon at the confinements and compare the profiles.
pub fn profile_errors(
    p: &SampleParams,
    alphas: &[f64],
) -> Result<Vec<(f64, f64, Vec<f64>)>, String> {
    let mesh = sample_mesh(p).map_err(|e| e.to_string())?;
    let (mut ribbon, _) = calibrated_ribbon(p, mesh).map_err(|e| e.to_string())?;
    let settings = newton_settings(&ribbon);
    let mut ws = NewtonWorkspace::new(&ribbon.model, faer::Par::Seq).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    let l = ribbon.length();
    let mut q = ribbon.helicoid();
    for &alpha in alphas {
        let theta = units::theta_for_alpha(alpha, p.tension, 1.0, l);
        q = ribbon.rotate_by(&q, theta - ribbon.theta);
        ribbon.set_twist(theta);
        let report = minimize(&ribbon.model, &mut q, &settings, &mut ws);
        if !report.converged() {
            return Err(format!(
                "Newton did not converge at alpha = {alpha}: {:?}",
                report.termination
            ));
        }
        let tension = p.tension;
        let prof = binned(
            &ribbon,
            &q,
            bins_for(ribbon.mesh.width, ribbon.mesh.spacing),
            |c, s| s / tension - helicoid_stress_over_t(alpha, c[0]),
        );
        let errors = prof.sigma_yy;
        let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        out.push((alpha, max, errors));
    }
    Ok(out)
}

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let mut figures = serde_json::Map::new();
    let mut worst = 0.0f64;
    for stretch in [StretchModel::Springs, StretchModel::Cst] {
        let p = SampleParams {
            nodes,
            stretch,
            ..Default::default()
        };
        let results = profile_errors(&p, &[12.0, 20.0])?;
        let model_max = results.iter().fold(0.0f64, |m, r| m.max(r.1));
        worst = worst.max(model_max);
        figures.insert(
            stretch.to_string(),
            json!({
                "max_abs_error": model_max,
                "by_alpha": results.iter().map(|(a, m, e)| json!({ "alpha": a, "max_abs_error": m, "bin_errors": e })).collect::<Vec<_>>(),
            }),
        );
    }
    figures.insert("max_abs_error".into(), json!(worst));
    Ok(CheckReport {
        name: "helicoid".into(),
        pass: worst < TOLERANCE,
        criteria: format!("|<sigma_yy(x)>_y/T - (1 + alpha/2 (x^2 - 1/12))| < {TOLERANCE} in every bin, alpha = 12 and 20, both stretch models"),
        figures: serde_json::Value::Object(figures),
    })
}
