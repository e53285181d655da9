//! `ribbon report --study stability`: where each method stops working, from
//! a campaign such as `sweeps/stability.toml` (issue 6, item 3).
//!
//! Every job of the campaign is read, whatever its state: a failed job is
//! data here, with its failure class (the first word of `jobs.last_error`:
//! `diverged`, `nan`, `stalled`, `factorization_failed`; `other` for
//! anything else). The jobs are sorted into five studies by their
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

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::style::RGBColor;
use rusqlite::{Connection, OptionalExtension};
use serde::Serialize;

use super::figures::{ensure_font, render, FigureFile, Layer, Marker, Panel, PALETTE, SHAPES};
use super::load::LoadError;
use super::ReportError;
use crate::experiment::params::{Method, SampleParams};
use crate::experiment::result::ProbeResult;
use crate::solver::FailureClass;

/// One job as the study sees it.
#[derive(Debug, Clone)]
pub struct StudyJob {
    /// Canonical job id.
    pub job_id: String,
    /// `queued`, `running`, `done` or `failed`.
    pub state: String,
    /// The job's parameters.
    pub params: SampleParams,
    /// `jobs.last_error`.
    pub last_error: Option<String>,
    /// `results.result_json` of a done job.
    pub result: Option<serde_json::Value>,
    /// Stored steps (equilibria or sampled states, also of a failed job).
    pub steps: usize,
    /// Largest Newton iteration count of a stored step.
    pub newton_max: Option<u64>,
    /// Newton iterations over the stored steps.
    pub newton_total: Option<u64>,
    /// Regularised iterations over the stored steps.
    pub regularized_total: Option<u64>,
    /// `min_eigenvalue` of the first stored step (the untwisted state).
    pub lambda_min_0: Option<f64>,
}

impl StudyJob {
    /// The failure class of a failed job: the first word of its error.
    pub fn failure_class(&self) -> Option<String> {
        if self.state != "failed" {
            return None;
        }
        Some(failure_class_of(self.last_error.as_deref().unwrap_or("")))
    }

    fn probe(&self) -> Option<ProbeResult> {
        let v = self.result.as_ref()?.get("probe")?;
        serde_json::from_value(v.clone()).ok()
    }

    fn num(&self, key: &str) -> Option<f64> {
        self.result.as_ref()?.get(key)?.as_f64()
    }

    fn done(&self) -> bool {
        self.state == "done"
    }
}

/// The class word of an error message (`other` when it names none).
pub fn failure_class_of(error: &str) -> String {
    let word = error.split(':').next().unwrap_or("").trim();
    let classes = [
        FailureClass::Diverged,
        FailureClass::Nan,
        FailureClass::Stalled,
        FailureClass::FactorizationFailed,
    ];
    if classes.iter().any(|c| c.as_str() == word) {
        word.to_string()
    } else {
        "other".to_string()
    }
}

const QUERY: &str = "
SELECT j.id, j.state, j.params_json, j.last_error,
       CASE WHEN j.state = 'done' THEN r.result_json END,
       (SELECT count(*) FROM samples s WHERE s.job_id = j.id),
       (SELECT max(s.newton_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT sum(s.newton_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT sum(s.regularized_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT s.min_eigenvalue FROM samples s WHERE s.job_id = j.id ORDER BY s.step LIMIT 1)
  FROM jobs j
  LEFT JOIN results r ON r.job_id = j.id
 WHERE (?1 IS NULL OR j.seq IN (SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1))
 ORDER BY j.seq";

/// Every job of `campaign` (or of the database), in enqueue order, in all
/// states. Jobs whose parameters this `ribbon` cannot read are skipped.
pub fn load_jobs(conn: &Connection, campaign: Option<&str>) -> Result<Vec<StudyJob>, LoadError> {
    let campaign_id: Option<i64> = match campaign {
        None => None,
        Some(name) => Some(
            conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?
            .ok_or_else(|| LoadError::UnknownCampaign(name.to_string()))?,
        ),
    };
    let mut stmt = conn.prepare(QUERY)?;
    let mut rows = stmt.query([campaign_id])?;
    let mut out = Vec::new();
    while let Some(r) = rows.next()? {
        let params_json: String = r.get(2)?;
        let Ok(params) = serde_json::from_str::<SampleParams>(&params_json) else {
            continue;
        };
        let result: Option<String> = r.get(4)?;
        let u = |i: usize| -> rusqlite::Result<Option<u64>> {
            Ok(r.get::<_, Option<i64>>(i)?.map(|v| v.max(0) as u64))
        };
        out.push(StudyJob {
            job_id: r.get(0)?,
            state: r.get(1)?,
            params,
            last_error: r.get(3)?,
            result: result.and_then(|s| serde_json::from_str(&s).ok()),
            steps: r.get::<_, i64>(5)?.max(0) as usize,
            newton_max: u(6)?,
            newton_total: u(7)?,
            regularized_total: u(8)?,
            lambda_min_0: r.get(9)?,
        });
    }
    Ok(out)
}

/// One job in one study: a row of the tables and of `stability.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyRow {
    /// `explicit`, `implicit`, `newton`, `thin` or `angles`.
    pub study: &'static str,
    pub job_id: String,
    pub state: String,
    /// Failure class of a failed job.
    pub failure_class: Option<String>,
    /// `jobs.last_error` of a failed job.
    pub error: Option<String>,
    /// `quasistatic`, `implicit`, `explicit`, or `probe:explicit_step`.
    pub method: String,
    /// Nodes reached (target nodes if not done).
    pub nodes: usize,
    /// Mesh spacing, units of `W` (probes).
    pub spacing: Option<f64>,
    pub h_over_w: f64,
    pub tension: f64,
    pub inv_eps: f64,
    /// Time step asked for (dynamic jobs).
    pub time_step: Option<f64>,
    /// Mean time step taken (final time / steps; dynamic jobs).
    pub mean_time_step: Option<f64>,
    pub alpha_step: f64,
    pub line_search: bool,
    pub mesh_jitter: Option<f64>,
    /// Smallest triangle angle of the mesh, degrees.
    pub min_angle_deg: Option<f64>,
    /// Onset: the stability `alpha_c` (quasi-static) or the amplitude
    /// onset (dynamic).
    pub alpha_c: Option<f64>,
    /// The reference onset of the job's study.
    pub alpha_c_reference: Option<f64>,
    /// `alpha_c / alpha_c_reference - 1`.
    pub alpha_c_rel_error: Option<f64>,
    /// Measured largest stable explicit step (probes), units of `t0`.
    pub dt_measured: Option<f64>,
    /// The stiffest element's estimate, units of `t0`.
    pub dt_estimate: Option<f64>,
    /// `dt_measured / dt_estimate`.
    pub dt_ratio: Option<f64>,
    /// Stored steps.
    pub steps: usize,
    /// Time steps taken (dynamic jobs).
    pub time_steps: Option<u64>,
    /// Largest Newton iteration count of a stored step (quasi-static).
    pub newton_max: Option<u64>,
    /// Newton iterations in all (stored steps; dynamic: every time step).
    pub newton_total: Option<u64>,
    /// Newton iterations per equilibrium (quasi-static) or per time step (implicit).
    pub newton_per_step: Option<f64>,
    /// Regularised-Hessian iterations over the stored steps.
    pub regularized: Option<u64>,
    /// `lambda_min` of `H v = lambda M v` at the first step.
    pub lambda_min_0: Option<f64>,
    /// `(2 / dt_c)^2` of the explicit probe of the same mesh and `h/W`.
    pub lambda_max: Option<f64>,
    /// `lambda_max / lambda_min_0`.
    pub condition: Option<f64>,
    pub wall_s: Option<f64>,
    /// The series of the job in its study's chart (the thin limit: `T = ...`
    /// or `1/eps = ...`, and whether the line search was off).
    pub series: Option<String>,
}

fn method_name(p: &SampleParams) -> String {
    match p.probe {
        Some(k) => format!("probe:{}", k.as_str()),
        None => p.method.as_str().to_string(),
    }
}

fn row(study: &'static str, j: &StudyJob) -> StudyRow {
    let p = &j.params;
    let probe = j.probe();
    let dynamics = j.result.as_ref().and_then(|r| r.get("dynamics"));
    let dnum = |k: &str| dynamics.and_then(|d| d.get(k)).and_then(|v| v.as_f64());
    let time_steps = dnum("time_steps").map(|v| v as u64);
    let mean_time_step = match (dnum("final_time"), time_steps) {
        (Some(t), Some(n)) if n > 0 => Some(t / n as f64),
        _ => None,
    };
    let dynamic = !p.method.is_quasistatic();
    let alpha_c = if dynamic {
        j.num("alpha_c_amplitude")
    } else {
        j.num("alpha_c")
    };
    let newton_total = if dynamic {
        dnum("newton_iterations")
            .map(|v| v as u64)
            .or(j.newton_total)
    } else {
        j.newton_total
    };
    let newton_per_step = if dynamic {
        match (newton_total, time_steps) {
            (Some(n), Some(s)) if s > 0 && p.method == Method::Implicit => {
                Some(n as f64 / s as f64)
            }
            _ => None,
        }
    } else {
        match (j.newton_total, j.steps) {
            (Some(n), s) if s > 0 => Some(n as f64 / s as f64),
            _ => None,
        }
    };
    StudyRow {
        study,
        job_id: j.job_id.clone(),
        state: j.state.clone(),
        failure_class: j.failure_class(),
        error: if j.state == "failed" {
            j.last_error.clone()
        } else {
            None
        },
        method: method_name(p),
        nodes: j.num("nodes").map_or(p.nodes, |v| v as usize),
        spacing: probe.map(|x| x.spacing),
        h_over_w: p.h_over_w,
        tension: p.tension,
        inv_eps: p.inv_eps(),
        time_step: if dynamic {
            dnum("time_step").or(p.time_step)
        } else {
            None
        },
        mean_time_step,
        alpha_step: p.alpha_step,
        line_search: p.line_search,
        mesh_jitter: p.mesh_jitter,
        min_angle_deg: j.num("min_angle_deg"),
        alpha_c,
        alpha_c_reference: None,
        alpha_c_rel_error: None,
        dt_measured: probe.map(|x| x.measured_step),
        dt_estimate: probe.map(|x| x.estimate),
        dt_ratio: probe.map(|x| x.measured_step / x.estimate),
        steps: j.steps,
        time_steps,
        newton_max: if dynamic { None } else { j.newton_max },
        newton_total,
        newton_per_step,
        regularized: j.regularized_total,
        lambda_min_0: if dynamic { None } else { j.lambda_min_0 },
        lambda_max: None,
        condition: None,
        wall_s: j.num("wall_s"),
        series: None,
    }
}

/// The mesh and ribbon of a job, without what the studies vary: two jobs
/// with the same key differ only in numerics (`alpha_step`, the method, the
/// line search, the time step, the probe).
fn base_key(p: &SampleParams) -> String {
    let q = SampleParams {
        alpha_step: 1.0,
        line_search: true,
        probe: None,
        probe_alpha: None,
        observe: Default::default(),
        alpha_max: 1.0,
        stress_alphas: Vec::new(),
        newton_max_iterations: None,
        ..p.clone()
    }
    .with_method(Method::Quasistatic);
    serde_json::to_string(&q).unwrap_or_default()
}

/// [`base_key`] without `h/W` and the mesh jitter.
fn mesh_key(p: &SampleParams) -> String {
    base_key(&SampleParams {
        h_over_w: 0.5,
        mesh_jitter: None,
        ..p.clone()
    })
}

fn is_plain_quasistatic(p: &SampleParams) -> bool {
    p.probe.is_none() && p.method.is_quasistatic() && p.newton_max_iterations.is_none()
}

/// The quasi-static onset of reference among `jobs` for key `key` (line
/// search on, no jitter, done, the smallest `alpha_step`).
fn reference_onset(jobs: &[StudyJob], key: &str) -> Option<f64> {
    jobs.iter()
        .filter(|j| {
            let p = &j.params;
            j.done()
                && is_plain_quasistatic(p)
                && p.line_search
                && p.mesh_jitter.is_none_or(|x| x == 0.0)
                && base_key(&SampleParams {
                    mesh_jitter: None,
                    ..p.clone()
                }) == key
        })
        .filter_map(|j| Some((j.params.alpha_step, j.num("alpha_c")?)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|x| x.1)
}

fn with_reference(mut r: StudyRow, reference: Option<f64>) -> StudyRow {
    r.alpha_c_reference = reference;
    r.alpha_c_rel_error = match (r.alpha_c, reference) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b - 1.0),
        _ => None,
    };
    r
}

/// The five studies' tables.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StabilityStudy {
    /// Jobs read, per state.
    pub jobs_by_state: BTreeMap<String, usize>,
    /// Failed jobs, per class.
    pub failures_by_class: BTreeMap<String, usize>,
    pub explicit: Vec<StudyRow>,
    pub implicit: Vec<StudyRow>,
    pub newton: Vec<StudyRow>,
    pub thin: Vec<StudyRow>,
    pub angles: Vec<StudyRow>,
}

impl StabilityStudy {
    /// Every row of every study.
    pub fn rows(&self) -> impl Iterator<Item = &StudyRow> {
        self.explicit
            .iter()
            .chain(&self.implicit)
            .chain(&self.newton)
            .chain(&self.thin)
            .chain(&self.angles)
    }
}

/// Sort `jobs` into the studies (see the module doc).
pub fn analyse(jobs: &[StudyJob]) -> StabilityStudy {
    let mut s = StabilityStudy::default();
    for j in jobs {
        *s.jobs_by_state.entry(j.state.clone()).or_insert(0) += 1;
        if let Some(c) = j.failure_class() {
            *s.failures_by_class.entry(c).or_insert(0) += 1;
        }
    }
    // explicit: every probe
    let probes: Vec<&StudyJob> = jobs.iter().filter(|j| j.params.probe.is_some()).collect();
    s.explicit = probes.iter().map(|j| row("explicit", j)).collect();
    s.explicit.sort_by(|a, b| {
        (a.h_over_w, a.mesh_jitter.unwrap_or(0.0), a.nodes)
            .partial_cmp(&(b.h_over_w, b.mesh_jitter.unwrap_or(0.0), b.nodes))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    // implicit: against the quasi-static onset of the same mesh and ribbon
    for j in jobs.iter().filter(|j| j.params.method == Method::Implicit) {
        let reference = reference_onset(jobs, &base_key(&j.params));
        s.implicit
            .push(with_reference(row("implicit", j), reference));
    }
    s.implicit.sort_by(|a, b| {
        (a.nodes, a.h_over_w, a.time_step.unwrap_or(0.0))
            .partial_cmp(&(b.nodes, b.h_over_w, b.time_step.unwrap_or(0.0)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    // newton: one mesh and ribbon at two or more alpha_steps
    let mut groups: BTreeMap<String, Vec<&StudyJob>> = BTreeMap::new();
    for j in jobs.iter().filter(|j| {
        j.params.probe.is_none()
            && j.params.method.is_quasistatic()
            && j.params.mesh_jitter.is_none()
    }) {
        groups.entry(base_key(&j.params)).or_default().push(j);
    }
    for (key, g) in &groups {
        let mut steps: Vec<f64> = g.iter().map(|j| j.params.alpha_step).collect();
        steps.sort_by(f64::total_cmp);
        steps.dedup();
        if steps.len() < 2 {
            continue;
        }
        let reference = reference_onset(jobs, key);
        for j in g {
            s.newton.push(with_reference(row("newton", j), reference));
        }
    }
    s.newton.sort_by(|a, b| {
        (a.h_over_w, !a.line_search, a.alpha_step)
            .partial_cmp(&(b.h_over_w, !b.line_search, b.alpha_step))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    // thin: one mesh and alpha_step at three or more h/W, either at one
    // tension or at one bendability 1/eps, line search on or off
    let mut thin: BTreeMap<String, Vec<&StudyJob>> = BTreeMap::new();
    for j in jobs
        .iter()
        .filter(|j| is_plain_quasistatic(&j.params) && j.params.mesh_jitter.is_none())
    {
        let p = &j.params;
        let mesh = mesh_key(&SampleParams {
            tension: 0.5,
            ..p.clone()
        });
        let off = if p.line_search {
            ""
        } else {
            ", no line search"
        };
        for series in [
            format!("T = {}{off}", p.tension),
            format!("1/eps = {}{off}", crate::cli::sig(p.inv_eps(), 6)),
        ] {
            let key = format!("{mesh}|{}|{series}", p.alpha_step);
            thin.entry(key).or_default().push(j);
        }
    }
    for (key, g) in &thin {
        let mut h: Vec<f64> = g.iter().map(|j| j.params.h_over_w).collect();
        h.sort_by(f64::total_cmp);
        h.dedup();
        if h.len() < 3 || h.len() != g.len() {
            continue;
        }
        let series = key.rsplit('|').next().unwrap_or_default().to_string();
        for j in g {
            let mut r = row("thin", j);
            r.series = Some(series.clone());
            let key = base_key(&j.params);
            let probe = probes
                .iter()
                .filter(|q| q.done() && q.params.probe_alpha.unwrap_or(0.0) == 0.0)
                .filter(|q| base_key(&q.params) == key)
                .find_map(|q| q.probe());
            r.lambda_max = probe.map(|x| (2.0 / x.measured_step).powi(2));
            r.condition = match (r.lambda_max, r.lambda_min_0) {
                (Some(a), Some(b)) if b > 0.0 => Some(a / b),
                _ => None,
            };
            s.thin.push(r);
        }
    }
    s.thin.sort_by(|a, b| {
        (&a.series, a.nodes)
            .cmp(&(&b.series, b.nodes))
            .then(b.h_over_w.total_cmp(&a.h_over_w))
    });
    // angles: jittered quasi-static jobs, against the unjittered one
    for j in jobs.iter().filter(|j| {
        is_plain_quasistatic(&j.params) && j.params.mesh_jitter.is_some() && j.params.line_search
    }) {
        let key = base_key(&SampleParams {
            mesh_jitter: None,
            ..j.params.clone()
        });
        s.angles.push(with_reference(
            row("angles", j),
            reference_onset(jobs, &key),
        ));
    }
    s.angles.sort_by(|a, b| {
        (a.nodes, a.h_over_w, a.mesh_jitter.unwrap_or(0.0))
            .partial_cmp(&(b.nodes, b.h_over_w, b.mesh_jitter.unwrap_or(0.0)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    s
}

// ---------------------------------------------------------------------------
// Figures.

fn marker(k: usize, filled: bool) -> Marker {
    Marker {
        shape: SHAPES[k % SHAPES.len()],
        color: PALETTE[k % PALETTE.len()],
        filled,
        size: 6,
    }
}

fn points(label: impl Into<String>, m: Marker, pts: Vec<(f64, f64)>) -> Option<Layer> {
    (!pts.is_empty()).then(|| Layer::Points {
        label: Some(label.into()),
        marker: m,
        pts,
    })
}

/// One series in colour `k`: its line (dashed or not) and its labelled
/// markers (filled or open).
fn series(
    k: usize,
    label: impl Into<String>,
    dashed: bool,
    filled: bool,
    pts: Vec<(f64, f64)>,
) -> impl Iterator<Item = Layer> {
    line(PALETTE[k % PALETTE.len()], dashed, pts.clone())
        .into_iter()
        .chain(points(label, marker(k, filled), pts))
}

/// `rows` split by `(nodes, h/W)`, the pairs in [`series_keys`] order.
fn groups<'a>(rows: &[&'a StudyRow]) -> Vec<((usize, f64), Vec<&'a StudyRow>)> {
    series_keys(rows)
        .into_iter()
        .map(|(n, h)| {
            let g = rows
                .iter()
                .copied()
                .filter(|r| r.nodes == n && r.h_over_w == h)
                .collect();
            ((n, h), g)
        })
        .collect()
}

fn line(color: RGBColor, dashed: bool, pts: Vec<(f64, f64)>) -> Option<Layer> {
    (pts.len() >= 2).then_some(Layer::Line {
        label: None,
        color,
        width: 2,
        dashed,
        pts,
    })
}

/// Failed rows drawn as open grey-edged markers at `(x, y)` with their class above.
fn failures(
    rows: &[&StudyRow],
    k: usize,
    at: impl Fn(&StudyRow) -> Option<(f64, f64)>,
) -> Vec<Layer> {
    let mut out = Vec::new();
    let mut pts = Vec::new();
    for r in rows.iter().filter(|r| r.state == "failed") {
        if let Some(p) = at(r) {
            pts.push(p);
            out.push(Layer::Text {
                at: p,
                text: r.failure_class.clone().unwrap_or_default(),
            });
        }
    }
    if let Some(l) = (!pts.is_empty()).then(|| Layer::Points {
        label: None,
        marker: Marker {
            size: 8,
            ..marker(k, false)
        },
        pts,
    }) {
        out.insert(0, l);
    }
    out
}

fn sorted(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn fmt_h(h: f64) -> String {
    format!("h/W = {h}")
}

fn distinct(vals: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = vals.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn explicit_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Explicit (Verlet): largest stable step",
        "mesh spacing (units of W)",
        "time step dt (units of t₀)",
        true,
        true,
    );
    a.empty_note = "no explicit-step probes in the campaign".into();
    let plain: Vec<&StudyRow> = s
        .explicit
        .iter()
        .filter(|r| r.mesh_jitter.is_none())
        .collect();
    let mut b = Panel::new(
        "Measured limit / stiffest-element estimate",
        "mesh spacing (units of W)",
        "dt measured / dt estimate",
        true,
        false,
    );
    b.empty_note = a.empty_note.clone();
    for (k, h) in distinct(plain.iter().map(|r| r.h_over_w))
        .into_iter()
        .enumerate()
    {
        let rows: Vec<&&StudyRow> = plain.iter().filter(|r| r.h_over_w == h).collect();
        let meas = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_measured?)))
                .collect(),
        );
        let est = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_estimate?)))
                .collect(),
        );
        let ratio = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_ratio?)))
                .collect(),
        );
        a.layers.extend(series(
            k,
            format!("measured, {}", fmt_h(h)),
            false,
            true,
            meas,
        ));
        a.layers.extend(series(
            k,
            format!("estimate, {}", fmt_h(h)),
            true,
            false,
            est,
        ));
        b.layers.extend(series(k, fmt_h(h), false, true, ratio));
    }
    vec![a, b]
}

fn implicit_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Implicit (backward Euler): onset error",
        "time step dt (units of t₀)",
        "α_c(amplitude) / α_c(quasi-static) − 1  (%)",
        true,
        false,
    );
    a.empty_note = "no implicit jobs with a quasi-static reference".into();
    let mut b = Panel::new(
        "Implicit: Newton iterations per time step",
        "time step dt (units of t₀)",
        "Newton iterations / time step",
        true,
        false,
    );
    b.empty_note = "no implicit jobs".into();
    let rows: Vec<&StudyRow> = s.implicit.iter().collect();
    for (k, ((n, h), g)) in groups(&rows).into_iter().enumerate() {
        let label = format!("{n} nodes, {}", fmt_h(h));
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.time_step?, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        let it = sorted(
            g.iter()
                .filter_map(|r| Some((r.time_step?, r.newton_per_step?)))
                .collect(),
        );
        a.layers.extend(series(k, label.clone(), false, true, err));
        b.layers.extend(series(k, label, false, true, it));
        a.layers
            .extend(failures(&g, k, |r| Some((r.time_step?, 0.0))));
        // a finished run that never crossed the threshold: no onset
        let none: Vec<(f64, f64)> = g
            .iter()
            .filter(|r| r.state == "done" && r.alpha_c.is_none())
            .filter_map(|r| Some((r.time_step?, 0.0)))
            .collect();
        for p in &none {
            a.layers.push(Layer::Text {
                at: *p,
                text: "no onset".into(),
            });
        }
    }
    vec![a, b]
}

/// Distinct `(nodes, h/W)` pairs of `rows`, in order.
fn series_keys(rows: &[&StudyRow]) -> Vec<(usize, f64)> {
    let mut keys: Vec<(usize, f64)> = rows.iter().map(|r| (r.nodes, r.h_over_w)).collect();
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    keys.dedup();
    keys
}

fn newton_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Newton: iterations per equilibrium",
        "twist step Δα",
        "Newton iterations (largest of a step)",
        true,
        false,
    );
    a.empty_note = "no quasi-static series over alpha_step".into();
    let mut b = Panel::new(
        "Newton: onset against the reference",
        "twist step Δα",
        "α_c / α_c(ref) − 1  (%)",
        true,
        false,
    );
    b.empty_note = a.empty_note.clone();
    let mut k = 0;
    for ls in [true, false] {
        let g: Vec<&StudyRow> = s.newton.iter().filter(|r| r.line_search == ls).collect();
        if g.is_empty() {
            continue;
        }
        let label = if ls {
            "line search on"
        } else {
            "line search off (full steps)"
        };
        let it = sorted(
            g.iter()
                .filter(|r| r.state == "done")
                .filter_map(|r| Some((r.alpha_step, r.newton_max? as f64)))
                .collect(),
        );
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.alpha_step, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        a.layers.extend(series(k, label, false, true, it));
        a.layers.extend(failures(&g, k, |r| {
            Some((r.alpha_step, r.newton_max.unwrap_or(0) as f64))
        }));
        b.layers.extend(series(k, label, false, true, err));
        b.layers
            .extend(failures(&g, k, |r| Some((r.alpha_step, 0.0))));
        k += 1;
    }
    vec![a, b]
}

fn thin_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Thin limit: Newton work",
        "thickness ratio h/W",
        "iterations over the sample",
        true,
        false,
    );
    a.empty_note = "no quasi-static series over h/W".into();
    let mut b = Panel::new(
        "Thin limit: conditioning (untwisted)",
        "thickness ratio h/W",
        "λ_max / λ_min of H v = λ M v",
        true,
        true,
    );
    b.empty_note = "no explicit probe on the thin-limit mesh (λ_max comes from it)".into();
    let mut names: Vec<&String> = s.thin.iter().filter_map(|r| r.series.as_ref()).collect();
    names.sort();
    names.dedup();
    for (k, name) in names.into_iter().enumerate() {
        let rows: Vec<&StudyRow> = s
            .thin
            .iter()
            .filter(|r| r.series.as_ref() == Some(name))
            .collect();
        let color = PALETTE[k % PALETTE.len()];
        let total = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.newton_total? as f64)))
                .collect(),
        );
        let reg = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.regularized? as f64)))
                .collect(),
        );
        a.layers.extend(line(color, false, total.clone()));
        a.layers
            .extend(points(format!("Newton, {name}"), marker(k, true), total));
        a.layers.extend(line(color, true, reg.clone()));
        a.layers.extend(points(
            format!("regularised, {name}"),
            marker(k, false),
            reg,
        ));
        a.layers.extend(failures(&rows, k, |r| {
            Some((r.h_over_w, r.newton_total.unwrap_or(0) as f64))
        }));
        for r in rows
            .iter()
            .filter(|r| r.state == "done" && r.alpha_c.is_none())
        {
            if let Some(n) = r.newton_total {
                a.layers.push(Layer::Text {
                    at: (r.h_over_w, n as f64),
                    text: "unstable at α = 0".into(),
                });
            }
        }
        let cond = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.condition?)))
                .collect(),
        );
        b.layers.extend(line(color, false, cond.clone()));
        b.layers.extend(points(name.clone(), marker(k, true), cond));
    }
    vec![a, b]
}

fn angles_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Poor angles: onset error",
        "smallest triangle angle (degrees)",
        "α_c / α_c(unjittered) − 1  (%)",
        false,
        false,
    );
    a.empty_note = "no jittered quasi-static jobs".into();
    let mut b = Panel::new(
        "Poor angles: explicit limit",
        "smallest triangle angle (degrees)",
        "largest stable dt (units of t₀)",
        false,
        true,
    );
    b.empty_note = "no jittered explicit-step probes".into();
    let rows: Vec<&StudyRow> = s.angles.iter().collect();
    for (k, ((n, h), g)) in groups(&rows).into_iter().enumerate() {
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        a.layers.extend(series(
            k,
            format!("{n} nodes, {}", fmt_h(h)),
            false,
            true,
            err,
        ));
        a.layers.extend(failures(&g, k, |r| {
            Some((r.min_angle_deg.unwrap_or(f64::NAN), 0.0))
        }));
    }
    let probes: Vec<&StudyRow> = s
        .explicit
        .iter()
        .filter(|r| r.mesh_jitter.is_some())
        .collect();
    for (k, (n, h)) in series_keys(&probes).into_iter().enumerate() {
        let g: Vec<&&StudyRow> = probes
            .iter()
            .filter(|r| r.nodes == n && r.h_over_w == h)
            .collect();
        let meas = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, r.dt_measured?)))
                .collect(),
        );
        let est = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, r.dt_estimate?)))
                .collect(),
        );
        b.layers
            .extend(series(k, format!("measured, {n} nodes"), false, true, meas));
        b.layers
            .extend(series(k, format!("estimate, {n} nodes"), true, false, est));
    }
    vec![a, b]
}

/// Draw the study's figures into `out_dir`.
pub fn write_figures(s: &StabilityStudy, out_dir: &Path) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let specs: [(&str, &str, String, Vec<Panel>); 5] = [
        (
            "stability_explicit",
            "Explicit integrator: largest stable time step",
            "Left: the largest stable velocity-Verlet step found by bisection (filled, solid) \
             and the stiffest element's bound min √(m/k) (open, dashed) against the mesh \
             spacing, one colour per h/W (the series coincide: the bending hinges are far \
             softer than stretching and do not move the limit). Right: their ratio. Probes \
             start from the untwisted equilibrium under tension, kicked at random, undamped; \
             probes whose equilibrium failed are in the table, not here."
                .into(),
            explicit_figure(s),
        ),
        (
            "stability_implicit",
            "Implicit integrator at large time steps",
            "Left: the amplitude onset of backward Euler against its time step, relative to \
             the stability onset α_c of the quasi-static job on the same mesh; open markers \
             are failed runs (class written above), “no onset” a run that never crossed the \
             threshold. Right: Newton iterations per time step."
                .into(),
            implicit_figure(s),
        ),
        (
            "stability_newton",
            "Newton with and without the line search",
            "Against the twist step Δα: left, the largest Newton iteration count of a step \
             (failed jobs open, at the largest count stored before the failure, with their \
             class); right, α_c relative to the line-search job with the smallest step."
                .into(),
            newton_figure(s),
        ),
        (
            "stability_thin",
            "The thin limit",
            "Left: Newton iterations and regularised-Hessian iterations over a sample against \
             h/W (failed jobs open, with their class). Right: λ_max / λ_min of H v = λ M v in \
             the untwisted state (λ_max = (2/dt_c)² from the explicit probe of the same mesh)."
                .into(),
            thin_figure(s),
        ),
        (
            "stability_angles",
            "Meshes with poor minimum angles",
            "Left: α_c of jittered meshes relative to the unjittered mesh, against the smallest \
             triangle angle (failed jobs open at 0, with their class). Right: the explicit \
             limit of jittered probes and its estimate."
                .into(),
            angles_figure(s),
        ),
    ];
    let mut out = Vec::new();
    for (name, title, caption, panels) in specs {
        let (png, svg) = render(out_dir, name, &panels)?;
        out.push(FigureFile {
            name: name.into(),
            title: title.into(),
            caption,
            png,
            svg,
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Tables.

fn opt(v: Option<f64>, digits: usize) -> String {
    super::html::num_or(v, digits, "-")
}

fn optu(v: Option<u64>) -> String {
    v.map_or("-".into(), |x| x.to_string())
}

fn outcome(r: &StudyRow) -> String {
    match (&r.failure_class, r.state.as_str()) {
        (Some(c), _) => format!("failed: {c}"),
        (None, s) => s.to_string(),
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:+.2} %", 100.0 * x))
}

/// A table: its title, header and rows, as printed and in the HTML page.
pub struct Table {
    pub title: &'static str,
    pub head: Vec<&'static str>,
    pub rows: Vec<Vec<String>>,
}

/// The study's tables.
pub fn tables(s: &StabilityStudy) -> Vec<Table> {
    vec![
        Table {
            title: "Explicit integrator: largest stable step (probes)",
            head: vec![
                "nodes",
                "h/W",
                "T",
                "jitter",
                "spacing/W",
                "min angle",
                "dt measured",
                "dt estimate",
                "ratio",
                "outcome",
            ],
            rows: s
                .explicit
                .iter()
                .map(|r| {
                    vec![
                        r.nodes.to_string(),
                        r.h_over_w.to_string(),
                        r.tension.to_string(),
                        opt(r.mesh_jitter, 2),
                        opt(r.spacing, 4),
                        opt(r.min_angle_deg, 1),
                        opt(r.dt_measured, 5),
                        opt(r.dt_estimate, 5),
                        opt(r.dt_ratio, 3),
                        outcome(r),
                    ]
                })
                .collect(),
        },
        Table {
            title: "Implicit integrator against its time step",
            head: vec![
                "nodes",
                "h/W",
                "dt",
                "mean dt",
                "time steps",
                "Newton/step",
                "alpha_c(amp)",
                "alpha_c(qs)",
                "error",
                "outcome",
            ],
            rows: s
                .implicit
                .iter()
                .map(|r| {
                    vec![
                        r.nodes.to_string(),
                        r.h_over_w.to_string(),
                        opt(r.time_step, 1),
                        opt(r.mean_time_step, 1),
                        optu(r.time_steps),
                        opt(r.newton_per_step, 2),
                        opt(r.alpha_c, 3),
                        opt(r.alpha_c_reference, 3),
                        pct(r.alpha_c_rel_error),
                        outcome(r),
                    ]
                })
                .collect(),
        },
        Table {
            title: "Newton with and without the line search against the twist step",
            head: vec![
                "nodes",
                "h/W",
                "line search",
                "alpha_step",
                "steps",
                "Newton max",
                "Newton/step",
                "regularised",
                "alpha_c",
                "error",
                "outcome",
            ],
            rows: s
                .newton
                .iter()
                .map(|r| {
                    vec![
                        r.nodes.to_string(),
                        r.h_over_w.to_string(),
                        if r.line_search { "on" } else { "off" }.into(),
                        r.alpha_step.to_string(),
                        r.steps.to_string(),
                        optu(r.newton_max),
                        opt(r.newton_per_step, 2),
                        optu(r.regularized),
                        opt(r.alpha_c, 3),
                        pct(r.alpha_c_rel_error),
                        outcome(r),
                    ]
                })
                .collect(),
        },
        Table {
            title: "The thin limit",
            head: vec![
                "series",
                "nodes",
                "h/W",
                "1/eps",
                "steps",
                "Newton",
                "Newton max",
                "regularised",
                "lambda_min(0)",
                "lambda_max",
                "condition",
                "alpha_c",
                "outcome",
            ],
            rows: s
                .thin
                .iter()
                .map(|r| {
                    vec![
                        r.series.clone().unwrap_or_default(),
                        r.nodes.to_string(),
                        r.h_over_w.to_string(),
                        opt(Some(r.inv_eps), 1),
                        r.steps.to_string(),
                        optu(r.newton_total),
                        optu(r.newton_max),
                        optu(r.regularized),
                        opt(r.lambda_min_0, 3),
                        opt(r.lambda_max, 3),
                        opt(r.condition, 3),
                        opt(r.alpha_c, 3),
                        outcome(r),
                    ]
                })
                .collect(),
        },
        Table {
            title: "Meshes with poor minimum angles",
            head: vec![
                "nodes",
                "h/W",
                "jitter",
                "min angle",
                "steps",
                "Newton max",
                "regularised",
                "alpha_c",
                "alpha_c(0)",
                "error",
                "outcome",
            ],
            rows: s
                .angles
                .iter()
                .map(|r| {
                    vec![
                        r.nodes.to_string(),
                        r.h_over_w.to_string(),
                        opt(r.mesh_jitter, 2),
                        opt(r.min_angle_deg, 1),
                        r.steps.to_string(),
                        optu(r.newton_max),
                        optu(r.regularized),
                        opt(r.alpha_c, 3),
                        opt(r.alpha_c_reference, 3),
                        pct(r.alpha_c_rel_error),
                        outcome(r),
                    ]
                })
                .collect(),
        },
    ]
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `stability.csv`: one row per job and study, every [`StudyRow`] field.
pub fn csv(s: &StabilityStudy) -> String {
    let mut out = String::new();
    let mut header: Option<Vec<String>> = None;
    for r in s.rows() {
        let v = serde_json::to_value(r).unwrap_or_default();
        let Some(obj) = v.as_object() else { continue };
        if header.is_none() {
            let h: Vec<String> = obj.keys().cloned().collect();
            out.push_str(&h.join(","));
            out.push('\n');
            header = Some(h);
        }
        let cells: Vec<String> = header
            .iter()
            .flatten()
            .map(|k| match &obj[k] {
                serde_json::Value::Null => String::new(),
                serde_json::Value::String(s) => csv_field(s),
                other => other.to_string(),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// The study's section of `report.html`: the tables and figures (PNG
/// embedded), ready to be appended to a page.
pub fn html_section(s: &StabilityStudy, figures: &[FigureFile]) -> Result<String, ReportError> {
    let mut h = String::new();
    h.push_str(
        "<section id=\"stability\"><h2>Stability study: where each method stops working</h2>\n",
    );
    let states: Vec<String> = s
        .jobs_by_state
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect();
    let classes: Vec<String> = s
        .failures_by_class
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect();
    let _ = writeln!(
        h,
        "<p>Jobs: {}. Failures by class: {}. A failed job is data here: its class is the first \
         word of its error.</p>",
        super::html::esc(&states.join(", ")),
        super::html::esc(&if classes.is_empty() {
            "none".to_string()
        } else {
            classes.join(", ")
        })
    );
    for t in tables(s) {
        let _ = write!(h, "<h3>{}</h3>\n<table><tr>", super::html::esc(t.title));
        for c in &t.head {
            let _ = write!(h, "<th>{}</th>", super::html::esc(c));
        }
        h.push_str("</tr>\n");
        for r in &t.rows {
            h.push_str("<tr>");
            for c in r {
                let _ = write!(h, "<td>{}</td>", super::html::esc(c));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    let failed: Vec<&StudyRow> = s.rows().filter(|r| r.state == "failed").collect();
    if !failed.is_empty() {
        h.push_str("<h3>Failures</h3>\n<table><tr><th>study</th><th>job</th><th>class</th><th>error</th></tr>\n");
        for r in failed {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"note\">{}</td></tr>",
                r.study,
                super::html::esc(&r.job_id[..r.job_id.len().min(12)]),
                super::html::esc(r.failure_class.as_deref().unwrap_or("")),
                super::html::esc(r.error.as_deref().unwrap_or(""))
            );
        }
        h.push_str("</table>\n");
    }
    for f in figures {
        h.push_str(&super::html::figure_html(f)?);
    }
    h.push_str("</section>\n");
    Ok(h)
}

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
    let html = super::html::write_page(out_dir, title, &section)?;
    Ok(StudyFiles {
        json,
        csv: csv_path,
        html,
        figures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(
        state: &str,
        p: SampleParams,
        result: Option<serde_json::Value>,
        err: Option<&str>,
    ) -> StudyJob {
        StudyJob {
            job_id: format!("{:032x}", rand_id(&p)),
            state: state.into(),
            params: p,
            last_error: err.map(str::to_string),
            result,
            steps: 10,
            newton_max: Some(4),
            newton_total: Some(30),
            regularized_total: Some(0),
            lambda_min_0: Some(1e-3),
        }
    }

    fn rand_id(p: &SampleParams) -> u128 {
        let s = serde_json::to_string(p).unwrap();
        s.bytes()
            .fold(7u128, |h, b| h.wrapping_mul(131).wrapping_add(b as u128))
    }

    #[test]
    fn classes_are_the_first_word_of_the_error() {
        assert_eq!(
            failure_class_of("stalled: equilibrium failed at step 3"),
            "stalled"
        );
        assert_eq!(
            failure_class_of("factorization_failed: stability"),
            "factorization_failed"
        );
        assert_eq!(failure_class_of("nan: explicit time step 4"), "nan");
        assert_eq!(failure_class_of("panic: index out of bounds"), "other");
        assert_eq!(failure_class_of(""), "other");
    }

    #[test]
    fn studies_find_their_references() {
        let base = SampleParams {
            nodes: 800,
            ..Default::default()
        };
        let qs = |step: f64, ls: bool| SampleParams {
            alpha_step: step,
            line_search: ls,
            ..base.clone()
        };
        let onset = |a: f64| Some(serde_json::json!({"alpha_c": a, "nodes": 790}));
        let implicit = |dt: f64| {
            SampleParams {
                time_step: Some(dt),
                ..base.clone()
            }
            .with_method(Method::Implicit)
        };
        let jobs = vec![
            job("done", qs(2.0, true), onset(30.0), None),
            job("done", qs(8.0, true), onset(30.3), None),
            job(
                "failed",
                qs(8.0, false),
                None,
                Some("stalled: equilibrium failed"),
            ),
            job(
                "done",
                implicit(100.0),
                Some(serde_json::json!({"alpha_c_amplitude": 33.0, "nodes": 790,
                    "dynamics": {"time_step": 100.0, "final_time": 1000.0, "time_steps": 20,
                                 "newton_iterations": 60}})),
                None,
            ),
        ];
        let s = analyse(&jobs);
        assert_eq!(s.newton.len(), 3);
        let r = s
            .newton
            .iter()
            .find(|r| r.alpha_step == 8.0 && r.line_search)
            .unwrap();
        assert_eq!(r.alpha_c_reference, Some(30.0));
        assert!((r.alpha_c_rel_error.unwrap() - 0.01).abs() < 1e-12);
        let f = s.newton.iter().find(|r| !r.line_search).unwrap();
        assert_eq!(f.failure_class.as_deref(), Some("stalled"));
        assert_eq!(s.failures_by_class.get("stalled"), Some(&1));
        assert_eq!(s.implicit.len(), 1);
        let i = &s.implicit[0];
        assert!((i.alpha_c_rel_error.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(i.mean_time_step, Some(50.0));
        assert_eq!(i.newton_per_step, Some(3.0));
        assert!(s.thin.is_empty() && s.angles.is_empty() && s.explicit.is_empty());
        let text = csv(&s);
        assert_eq!(text.lines().count(), 1 + 4);
        assert!(text.lines().next().unwrap().contains("failure_class"));
    }
}
