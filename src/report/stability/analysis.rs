//! The analysis of the stability study: each job's row, the references, and
//! the five studies.

use std::collections::BTreeMap;

use serde::Serialize;

use super::StudyJob;
use crate::experiment::params::{Method, SampleParams};
use crate::experiment::result::ProbeResult;
use crate::report::load::class_name;

impl StudyJob {
    /// The failure class of a failed job (`other` when the failure was not
    /// the method's).
    pub fn failure_class(&self) -> Option<String> {
        (self.state == "failed").then(|| class_name(self.failure_class).to_string())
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
    s.explicit = explicit_rows(jobs);
    s.implicit = implicit_rows(jobs);
    s.newton = newton_rows(jobs);
    s.thin = thin_rows(jobs);
    s.angles = angles_rows(jobs);
    s
}

/// Every probe, by `h/W`, jitter and size.
fn explicit_rows(jobs: &[StudyJob]) -> Vec<StudyRow> {
    let mut rows: Vec<StudyRow> = jobs
        .iter()
        .filter(|j| j.params.probe.is_some())
        .map(|j| row("explicit", j))
        .collect();
    rows.sort_by(|a, b| {
        (a.h_over_w, a.mesh_jitter.unwrap_or(0.0), a.nodes)
            .partial_cmp(&(b.h_over_w, b.mesh_jitter.unwrap_or(0.0), b.nodes))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    rows
}

/// Implicit jobs against the quasi-static onset of the same mesh and ribbon.
fn implicit_rows(jobs: &[StudyJob]) -> Vec<StudyRow> {
    let mut rows = Vec::new();
    for j in jobs.iter().filter(|j| j.params.method == Method::Implicit) {
        let reference = reference_onset(jobs, &base_key(&j.params));
        rows.push(with_reference(row("implicit", j), reference));
    }
    rows.sort_by(|a, b| {
        (a.nodes, a.h_over_w, a.time_step.unwrap_or(0.0))
            .partial_cmp(&(b.nodes, b.h_over_w, b.time_step.unwrap_or(0.0)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    rows
}

/// Quasi-static jobs of one mesh and ribbon at two or more `alpha_step`s.
fn newton_rows(jobs: &[StudyJob]) -> Vec<StudyRow> {
    let mut rows = Vec::new();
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
            rows.push(with_reference(row("newton", j), reference));
        }
    }
    rows.sort_by(|a, b| {
        (a.h_over_w, !a.line_search, a.alpha_step)
            .partial_cmp(&(b.h_over_w, !b.line_search, b.alpha_step))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    rows
}

/// Quasi-static jobs of one mesh and `alpha_step` at three or more `h/W`, at one tension or at one bendability, with the condition estimate from the probe of the same mesh.
fn thin_rows(jobs: &[StudyJob]) -> Vec<StudyRow> {
    let mut rows = Vec::new();
    let probes: Vec<&StudyJob> = jobs.iter().filter(|j| j.params.probe.is_some()).collect();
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
            format!("1/eps = {}{off}", crate::report::text::sig(p.inv_eps(), 6)),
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
            rows.push(r);
        }
    }
    rows.sort_by(|a, b| {
        (&a.series, a.nodes)
            .cmp(&(&b.series, b.nodes))
            .then(b.h_over_w.total_cmp(&a.h_over_w))
    });
    rows
}

/// Jittered quasi-static jobs against the unjittered one.
fn angles_rows(jobs: &[StudyJob]) -> Vec<StudyRow> {
    let mut rows = Vec::new();
    for j in jobs.iter().filter(|j| {
        is_plain_quasistatic(&j.params) && j.params.mesh_jitter.is_some() && j.params.line_search
    }) {
        let key = base_key(&SampleParams {
            mesh_jitter: None,
            ..j.params.clone()
        });
        rows.push(with_reference(
            row("angles", j),
            reference_onset(jobs, &key),
        ));
    }
    rows.sort_by(|a, b| {
        (a.nodes, a.h_over_w, a.mesh_jitter.unwrap_or(0.0))
            .partial_cmp(&(b.nodes, b.h_over_w, b.mesh_jitter.unwrap_or(0.0)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    rows
}
