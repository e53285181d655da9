//! `ribbon report --study stability`: where each method stops working, from
//! a campaign such as `sweeps/stability.toml` (issue 6, item 3).
//!
//! Every job of the campaign is read, whatever its state: a failed job is
//! data here, with its failure class (`jobs.failure_class`, written by the
//! runner from the solver's enum: `diverged`, `nan`, `stalled`,
//! `factorization_failed`; `other` for a failure that is not the method's). The jobs are sorted into five studies by their
//! parameters, a job entering every study it fits:
//!
//! * `explicit`: probe jobs (`probe = "explicit_step"`), the measured
//!   largest stable explicit step against the mesh spacing, one series per
//!   `h/W`, beside the stiffest element's estimate.
//! * `implicit`: implicit jobs against their time step; the error of their
//!   amplitude onset against the stability onset `alpha_c` of the
//!   quasi-static job on the same mesh and ribbon (the reference).
//! * `newton`: quasi-static jobs of one mesh and ribbon at several
//!   `alpha_step`s, with and without the line search: outcome, Newton
//!   iterations, and `alpha_c` against the reference (line search on, the
//!   smallest step).
//! * `thin`: quasi-static jobs (line search on) of one mesh at three or
//!   more `h/W`: outcome, regularised iterations, and a condition estimate
//!   `lambda_max / lambda_min` of `H v = lambda M v` in the untwisted
//!   state, `lambda_min` from the job's first step and `lambda_max =
//!   (2 / dt_c)^2` from the explicit probe of the same mesh and `h/W`
//!   (velocity Verlet is stable exactly below `dt_c = 2 / omega_max`).
//! * `angles`: quasi-static jobs with a `mesh_jitter`, against the mesh's
//!   minimum angle; `alpha_c` against the unjittered (`mesh_jitter = 0`)
//!   job of the same mesh and ribbon; jittered probes give the explicit
//!   limit against the minimum angle.
//!
//! Output: `stability.json` (the tables), `stability.csv` (one row per job
//! and study), the figures as PNG and SVG, and `report.html` with the
//! study's section ([`html_section`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

mod analysis;
mod figures;
mod tables;

pub use analysis::*;
pub use figures::write_figures;
pub use tables::{csv, html_section, tables, Table};

use crate::report::html::write_page;
pub use crate::report::load::StudyJob;
use crate::report::plot::FigureFile;
use crate::report::ReportError;

/// What [`write_study`] wrote.
#[derive(Debug, Clone, Serialize)]
pub struct StudyFiles {
    pub json: PathBuf,
    pub csv: PathBuf,
    pub html: PathBuf,
    pub figures: Vec<FigureFile>,
}

#[derive(Serialize)]
struct StudyJson<'a> {
    schema: &'static str,
    #[serde(flatten)]
    study: &'a StabilityStudy,
    figures: Vec<&'a str>,
}

/// Write `stability.json`, `stability.csv`, the figures and `report.html`
/// (titled `title`) into `out_dir` (created if needed).
pub fn write_study(
    s: &StabilityStudy,
    out_dir: &Path,
    title: &str,
) -> Result<StudyFiles, ReportError> {
    std::fs::create_dir_all(out_dir).map_err(|e| ReportError::io(out_dir, e))?;
    let figures = write_figures(s, out_dir)?;
    let json = out_dir.join("stability.json");
    let text = serde_json::to_string_pretty(&StudyJson {
        schema: "ribbon.report.stability/1",
        study: s,
        figures: figures.iter().map(|f| f.name.as_str()).collect(),
    })?;
    std::fs::write(&json, text).map_err(|e| ReportError::io(&json, e))?;
    let csv_path = out_dir.join("stability.csv");
    std::fs::write(&csv_path, csv(s)).map_err(|e| ReportError::io(&csv_path, e))?;
    let section = html_section(s, &figures)?;
    let html = write_page(out_dir, title, &section)?;
    Ok(StudyFiles {
        json,
        csv: csv_path,
        html,
        figures,
    })
}

#[cfg(test)]
mod tests;
