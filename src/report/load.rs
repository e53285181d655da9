//! Every query the reports make of the store, each returning the rows its
//! study reads (the reports never run SQL elsewhere):
//!
//! * [`load_samples`]: every finished sample as a [`SampleRecord`], with its
//!   stress points and its onset [`Protocol`], for the scaling report (a
//!   dynamic sample's `alpha_c` is its amplitude onset, its only one);
//! * [`accuracy_jobs`]: every job with its `results` row, for the accuracy
//!   study;
//! * [`stability_jobs`]: every job with its step counts, for the stability
//!   study.
//!
//! For [`load_samples`], "finished" means what `results_view` means: a `results` row whose job is
//! `done`. The query reads `jobs` and `results` directly rather than the view
//! (the view's per-row `campaigns` sub-select is not needed here), left-joins
//! `stress_points` and orders by `(jobs.seq, alpha)`, so each sample's rows
//! are consecutive and the samples come out in enqueue order.

use std::path::Path;

use rusqlite::{Connection, OptionalExtension};

use serde::Serialize;

use super::methods::Protocol;
use super::{SampleRecord, StressPoint};
use crate::experiment::params::{Method, SampleParams};
use crate::solver::FailureClass;
use crate::store::{self, StoreError};

/// Why the samples could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A campaign name that is not in the database.
    #[error("no campaign named `{0}` in the database")]
    UnknownCampaign(String),
    /// The store could not be opened or read.
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl From<rusqlite::Error> for LoadError {
    fn from(e: rusqlite::Error) -> Self {
        LoadError::Store(StoreError::Sqlite(e))
    }
}

const SAMPLES_QUERY: &str = "
SELECT j.seq, j.id, j.h_over_w, j.width, j.length, j.tension,
       r.inv_eps,
       -- a dynamic sample computes no eigenvalues: its onset is the amplitude one
       CASE WHEN json_extract(j.params_json, '$.method') IN ('implicit', 'explicit')
            THEN r.alpha_c_amplitude ELSE r.alpha_c END,
       -- a continuum sample's only wavelength is its critical mode's
       CASE WHEN json_extract(j.params_json, '$.method') = 'continuum'
            THEN r.lambda_over_l_onset ELSE r.lambda_over_l END,
       r.sigma_c_over_t, r.phase,
       s.alpha, s.sigma0_over_t, s.buckled,
       json_extract(j.params_json, '$.poisson'),
       r.alpha_c_amplitude,
       json_extract(j.params_json, '$.method'),
       json_extract(j.params_json, '$.twist_rate'),
       json_extract(j.params_json, '$.time_step'),
       json_extract(j.params_json, '$.damping'),
       s.onset_ratio
  FROM results r
  JOIN jobs j ON j.id = r.job_id
  LEFT JOIN stress_points s ON s.job_id = r.job_id
 WHERE j.state = 'done'
   AND json_extract(r.result_json, '$.probe') IS NULL
   AND (?1 IS NULL OR j.seq IN (SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1))
 ORDER BY j.seq, s.alpha";

/// The id of `campaign` (`None` for the whole database); an unknown name is
/// [`LoadError::UnknownCampaign`].
pub(crate) fn campaign_id(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Option<i64>, LoadError> {
    match campaign {
        None => Ok(None),
        Some(name) => Ok(Some(
            conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?
            .ok_or_else(|| LoadError::UnknownCampaign(name.to_string()))?,
        )),
    }
}

/// The classes `jobs.failure_class` can hold.
const FAILURE_CLASSES: [FailureClass; 4] = [
    FailureClass::Diverged,
    FailureClass::Nan,
    FailureClass::Stalled,
    FailureClass::FactorizationFailed,
];

/// `jobs.failure_class` read back as the solver's enum (`NULL`: the failure
/// was not the method's). A word the enum does not know is a corrupt store.
fn failure_class(word: Option<String>) -> Result<Option<FailureClass>, LoadError> {
    let Some(word) = word else {
        return Ok(None);
    };
    FAILURE_CLASSES
        .into_iter()
        .find(|c| c.as_str() == word)
        .map(Some)
        .ok_or_else(|| {
            LoadError::Store(StoreError::Corrupt(format!(
                "jobs.failure_class `{word}` is not a failure class"
            )))
        })
}

/// How a failed job is counted and shown: its class word, `other` when the
/// failure was not the method's.
pub(crate) fn class_name(class: Option<FailureClass>) -> &'static str {
    class.map_or("other", |c| c.as_str())
}

/// The protocol of a [`SAMPLES_QUERY`] row (columns 16 to 19: the method
/// and the dynamic parameters of `params_json`). No method is the default,
/// quasi-static; a word [`Method`] does not know is a corrupt store.
fn protocol(r: &rusqlite::Row<'_>) -> Result<Protocol, LoadError> {
    let method = match r.get::<_, Option<String>>(16)? {
        None => Method::default(),
        Some(word) => word.parse().map_err(|e| {
            LoadError::Store(StoreError::Corrupt(format!("params_json method: {e}")))
        })?,
    };
    Ok(Protocol::of(method, r.get(17)?, r.get(18)?, r.get(19)?))
}

/// Every finished sample of `campaign` (or of the whole database), in
/// enqueue order, each with its stress points by confinement.
///
/// An unknown campaign is [`LoadError::UnknownCampaign`]; a known campaign
/// without finished samples gives an empty vector.
pub fn load_samples(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Vec<SampleRecord>, LoadError> {
    let campaign_id = campaign_id(conn, campaign)?;
    let mut stmt = conn.prepare(SAMPLES_QUERY)?;
    let mut rows = stmt.query([campaign_id])?;
    let mut out: Vec<SampleRecord> = Vec::new();
    let mut last_seq: Option<i64> = None;
    while let Some(r) = rows.next()? {
        let seq: i64 = r.get(0)?;
        if last_seq != Some(seq) {
            last_seq = Some(seq);
            out.push(SampleRecord {
                job_id: r.get(1)?,
                h_over_w: r.get(2)?,
                width: r.get(3)?,
                length: r.get(4)?,
                tension: r.get(5)?,
                poisson: r.get(14)?,
                inv_eps: r.get(6)?,
                alpha_c: r.get(7)?,
                alpha_c_amplitude: r.get(15)?,
                protocol: protocol(r)?,
                lambda_over_l: r.get(8)?,
                sigma_c_over_t: r.get(9)?,
                phase: r.get(10)?,
                stress: Vec::new(),
            });
        }
        let alpha: Option<f64> = r.get(11)?;
        if let Some(alpha) = alpha {
            let sample = out.last_mut().expect("a sample was pushed for this seq");
            sample.stress.push(StressPoint {
                alpha,
                sigma0_over_t: r.get(12)?,
                buckled: r.get::<_, i64>(13)? != 0,
                onset_ratio: r.get(20)?,
            });
        }
    }
    Ok(out)
}

/// Open `path` read-only and [`load_samples`] from it.
pub fn load_samples_from(
    path: &Path,
    campaign: Option<&str>,
) -> Result<Vec<SampleRecord>, LoadError> {
    let conn = store::open_read_only(path)?;
    load_samples(&conn, campaign)
}

/// A job's `results` row (what the study reads of it).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct JobResult {
    pub alpha_c: Option<f64>,
    pub alpha_c_amplitude: Option<f64>,
    pub lambda_over_l_onset: Option<f64>,
    pub lambda_over_l: Option<f64>,
    /// Node count the mesh reached.
    pub nodes: u64,
    pub wall_s: f64,
    pub phase: String,
}

/// One job of the database.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    pub job_id: String,
    /// Enqueue order.
    pub seq: i64,
    /// `queued`, `running`, `done` or `failed`.
    pub state: String,
    pub last_error: Option<String>,
    /// `jobs.failure_class`: how the method failed, for a failed job.
    pub failure_class: Option<FailureClass>,
    /// `jobs.params_json`, parsed.
    pub params: serde_json::Value,
    /// The `results` row of a done job.
    pub result: Option<JobResult>,
}

const ACCURACY_QUERY: &str = "
SELECT j.seq, j.id, j.params_json, j.state, j.last_error,
       r.alpha_c, r.alpha_c_amplitude, r.lambda_over_l_onset, r.lambda_over_l,
       r.nodes, r.wall_s, r.phase, j.failure_class
  FROM jobs j
  LEFT JOIN results r ON r.job_id = j.id AND j.state = 'done'
 WHERE (?1 IS NULL OR j.seq IN (SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1))
 ORDER BY j.seq";

/// Every job of `campaign` (or of the whole database), in enqueue order.
pub fn accuracy_jobs(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Vec<JobRecord>, LoadError> {
    let id = campaign_id(conn, campaign)?;
    let mut stmt = conn.prepare(ACCURACY_QUERY)?;
    let mut rows = stmt.query([id])?;
    let mut out = Vec::new();
    while let Some(r) = rows.next()? {
        let params_text: String = r.get(2)?;
        let nodes: Option<i64> = r.get(9)?;
        let result = match nodes {
            Some(nodes) => Some(JobResult {
                alpha_c: r.get(5)?,
                alpha_c_amplitude: r.get(6)?,
                lambda_over_l_onset: r.get(7)?,
                lambda_over_l: r.get(8)?,
                nodes: nodes.max(0) as u64,
                wall_s: r.get(10)?,
                phase: r.get(11)?,
            }),
            None => None,
        };
        out.push(JobRecord {
            seq: r.get(0)?,
            job_id: r.get(1)?,
            // a row whose JSON does not parse is reported as unreadable
            params: serde_json::from_str(&params_text).unwrap_or(serde_json::Value::Null),
            state: r.get(3)?,
            last_error: r.get(4)?,
            failure_class: failure_class(r.get(12)?)?,
            result,
        });
    }
    Ok(out)
}

/// Open `path` read-only and [`accuracy_jobs`] from it.
pub fn accuracy_jobs_from(
    path: &Path,
    campaign: Option<&str>,
) -> Result<Vec<JobRecord>, LoadError> {
    let conn = store::open_read_only(path)?;
    accuracy_jobs(&conn, campaign)
}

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
    /// `jobs.failure_class`: how the method failed, for a failed job.
    pub failure_class: Option<FailureClass>,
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

const STABILITY_QUERY: &str = "
SELECT j.id, j.state, j.params_json, j.last_error,
       CASE WHEN j.state = 'done' THEN r.result_json END,
       (SELECT count(*) FROM samples s WHERE s.job_id = j.id),
       (SELECT max(s.newton_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT sum(s.newton_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT sum(s.regularized_iterations) FROM samples s WHERE s.job_id = j.id),
       (SELECT s.min_eigenvalue FROM samples s WHERE s.job_id = j.id ORDER BY s.step LIMIT 1),
       j.failure_class
  FROM jobs j
  LEFT JOIN results r ON r.job_id = j.id
 WHERE (?1 IS NULL OR j.seq IN (SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1))
 ORDER BY j.seq";

/// Every job of `campaign` (or of the database), in enqueue order, in all
/// states. Jobs whose parameters this `ribbon` cannot read are skipped.
pub fn stability_jobs(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Vec<StudyJob>, LoadError> {
    let campaign_id = campaign_id(conn, campaign)?;
    let mut stmt = conn.prepare(STABILITY_QUERY)?;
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
            failure_class: failure_class(r.get(10)?)?,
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
