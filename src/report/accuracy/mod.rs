//! The accuracy study (`ribbon report --study accuracy`): how far each mesh
//! size, mesh kind, stretch model and method lands from a converged answer,
//! and at what cost, so that users can choose a discretisation by its error
//! and its wall time.
//!
//! # Input
//!
//! Every job of the database or of one campaign ([`load_jobs`], read-only):
//! its parameters (`jobs.params_json`, read as JSON so that parameters this
//! code does not know, such as `target_error`, are kept), `jobs.state`,
//! `jobs.last_error`, and for a done job its `results` row. Jobs are grouped
//! into *samples* by the physical parameters (`h_over_w`, `width`,
//! `length`, `tension`, `youngs_modulus`, `poisson`), and within a sample
//! into *variants* by `mesh`, `stretch`, `method`, for the dynamic methods
//! `time_step` and `twist_rate` (as written in the job's parameters; a job
//! without them used the method's default), and whether the node count was
//! chosen automatically (the parameters hold `target_error`) or fixed.
//!
//! # Quantities
//!
//! * `alpha_c`. Quasi-static jobs: `results.alpha_c`, the stability
//!   criterion (lowest eigenvalue of the Hessian crossing zero, refined to
//!   `onset_tolerance`; `experiment::onset`). Dynamic jobs (`implicit`,
//!   `explicit`) compute no eigenvalues (`experiment::dynamic` leaves
//!   `alpha_c` NULL): their onset is `results.alpha_c_amplitude`, the first
//!   crossing of the amplitude threshold, interpolated in log amplitude.
//!   That is the onset such a run can measure and the one the published
//!   dynamic simulations reported; it is compared with the quasi-static
//!   reference because both estimate the same onset.
//! * `lambda` (`lambda_lon / L`). Quasi-static jobs:
//!   `results.lambda_over_l_onset`, the wavelength of the critical mode at
//!   onset, for longitudinal jobs only (another first mode has no wrinkle
//!   wavelength). Dynamic jobs: `lambda_over_l_onset` (the wavelength of the
//!   deflection of the recorded onset state) if present, else
//!   `lambda_over_l` (the first wrinkled state with 5x the threshold
//!   amplitude). Each job records which source it used.
//!
//! # Reference
//!
//! Per sample and quantity, the Richardson extrapolation of the finest
//! quasi-static runs ([`choose_reference`]). A candidate series is the
//! quasi-static, fixed-size jobs of one (mesh, stretch) pair with at least
//! three distinct node counts `N` (the count reached, `results.nodes`;
//! jobs with the same `N` are averaged). The mesh spacing is taken as
//! `h ~ N^(-1/2)`. On the three finest points [`three_grid`] solves the
//! three-grid equation for the observed order `p` (unequal refinement
//! ratios, bisection), requires monotone convergence and
//! `p` in [`ORDER_RANGE`], and gives the extrapolated value `f_inf` and
//! Roache's grid convergence index on the finest point,
//! `GCI = 1.25 |(f1 - f2)/f1| / (r21^p - 1)`. The reference series is the one
//! that reaches the finest grid (among several there, the valid one with the
//! smallest GCI); when it is not in its asymptotic range its finest run
//! stands in, flagged, with its last change; with no series of three sizes
//! the sample has no errors for that quantity and the tables say why. Beside it, as an
//! independent check, the continuum onset of the infinite strip
//! (`crate::lsa`) and its relative difference from the reference (the
//! continuum has no clamps and no finite length, so a small difference is
//! expected).
//!
//! The relative error of a job is `|f - f_ref| / |f_ref|`. The jobs of the
//! chosen series are in the tables too; their errors are small by
//! construction, and they are still honest costs of reaching that accuracy.
//!
//! # Pareto front
//!
//! Per sample and quantity, over the done jobs with an error: a point is on
//! the front when no other point is at most as expensive (wall time) and at
//! most as wrong, and strictly better in one of the two ([`pareto_front`]).
//!
//! # Output
//!
//! `accuracy.json` (everything), `accuracy.csv` (one row per job),
//! `accuracy_sample<k>.png` / `.svg` (error against wall time, log–log, per
//! sample), an HTML section ([`html_section`]) and a text table
//! ([`render_text`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

mod analysis;
mod figures;
mod keys;
mod reference;
mod text;

pub use analysis::*;
pub use keys::*;
pub use reference::*;
pub use text::{csv_text, html_section, render_text};

pub use crate::report::load::{JobRecord, JobResult};
use crate::report::plot::{ensure_font, render, FigureFile};
use crate::report::ReportError;
use figures::sample_panels;

/// Schema name of `accuracy.json`.
pub const SCHEMA: &str = "ribbon.report.accuracy/1";
/// Roache's safety factor for a three-grid study.
pub const SAFETY_FACTOR: f64 = 1.25;
/// Observed orders accepted for a reference.
pub const ORDER_RANGE: (f64, f64) = (0.5, 6.0);
/// Distinct node counts a candidate series needs.
pub const MIN_SERIES_POINTS: usize = 3;

/// The rules, as written into `accuracy.json` and the HTML section.
pub const QUANTITY_RULE: &str = "alpha_c: quasi-static jobs use results.alpha_c (stability \
criterion); dynamic jobs (implicit, explicit) compute no eigenvalues and use \
results.alpha_c_amplitude (amplitude criterion). lambda: results.lambda_over_l_onset (critical \
mode; for dynamic jobs the onset state's deflection), for dynamic jobs without it \
results.lambda_over_l (wrinkled state).";
pub const REFERENCE_RULE: &str = "Per sample and quantity: candidate series are the \
quasi-static, fixed-size jobs of one (mesh, stretch) with at least 3 distinct node counts N \
(reached; equal N averaged); mesh spacing h ~ N^(-1/2). On the three finest points the observed \
order p is solved from the three-grid equation with unequal ratios (bisection); monotone \
convergence and 0.5 <= p <= 6 are required; f_inf = f1 + (f1 - f2)/(r21^p - 1), \
GCI = 1.25 |(f1 - f2)/f1| / (r21^p - 1). The reference is the series that reaches the finest grid \
(several there: the valid one with the smallest GCI); outside its asymptotic range, its finest \
run, flagged; relative error = |f - f_ref| / |f_ref|.";
pub const PARETO_RULE: &str = "Per sample and quantity, over done jobs with an error: a job is on \
the front when no other job has wall time <= and error <=, with one of them strictly smaller.";

/// What [`write_study`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyFiles {
    pub json: PathBuf,
    pub csv: PathBuf,
    pub figures: Vec<FigureFile>,
}

/// Write `accuracy.json`, `accuracy.csv` and the figures into `out_dir`
/// (created if needed); records the figures in `study`.
pub fn write_study(
    study: &mut AccuracyStudy,
    out_dir: &Path,
) -> Result<AccuracyFiles, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    ensure_font()?;
    let mut figs = Vec::new();
    for (k, s) in study.samples.iter_mut().enumerate() {
        let name = format!("accuracy_sample{}", k + 1);
        let (panels, notes) = sample_panels(s);
        let (png, svg) = render(out_dir, &name, &panels)?;
        figs.push(FigureFile {
            name: name.clone(),
            title: format!("Accuracy against cost: {}", s.label),
            caption: format!(
                "Relative error of each finished job against its wall time (log–log), left \
                 α_c, right λ/L, one colour and marker per variant (mesh, stretch, method); \
                 open markers: node count chosen automatically, labelled with the target \
                 error; black steps: the Pareto front (the smallest error reached within a \
                 given wall time). Failed jobs are not drawn. {notes}"
            ),
            png,
            svg,
        });
        s.figure = Some(name);
    }
    study.figures = figs.clone();
    let json = out_dir.join("accuracy.json");
    let text = serde_json::to_string_pretty(&study)?;
    std::fs::write(&json, text).map_err(|e| ReportError::io(&json, e))?;
    let csv = out_dir.join("accuracy.csv");
    std::fs::write(&csv, csv_text(study)).map_err(|e| ReportError::io(&csv, e))?;
    Ok(AccuracyFiles {
        json,
        csv,
        figures: figs,
    })
}

#[cfg(test)]
mod tests;
