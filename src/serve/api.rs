//! The dashboard's JSON API (documented in docs/dashboard.md). Every
//! endpoint answers JSON; a bad request is 400 and an unknown campaign 404,
//! both as `{"error": "..."}` naming what was wrong and what is accepted.

use std::collections::HashMap;
use std::sync::Arc;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use rusqlite::types::ValueRef;
use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;
use serde_json::{json, Map, Value};

use super::AppState;
use crate::experiment::SampleParams;
use crate::queue::{self, StateCounts};
use crate::runner::expected_equilibria;
use crate::store::JobState;

/// Most jobs one `/api/jobs` answer lists.
pub const MAX_LIMIT: u64 = 10_000;
/// Jobs listed when `limit` is not given.
pub const DEFAULT_LIMIT: u64 = 500;

/// A request the API refuses, or a failure while answering it.
#[derive(Debug)]
pub struct ApiError {
    /// 400, 404 or 500.
    pub status: StatusCode,
    /// What went wrong.
    pub message: String,
}

impl ApiError {
    /// 400: the request is malformed.
    pub fn bad_request(message: impl Into<String>) -> Self {
        ApiError {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
        }
    }

    /// 404: no such campaign or file.
    pub fn not_found(message: impl Into<String>) -> Self {
        ApiError {
            status: StatusCode::NOT_FOUND,
            message: message.into(),
        }
    }

    /// 500: the database could not be read.
    pub fn internal(message: impl Into<String>) -> Self {
        ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: message.into(),
        }
    }
}

impl From<rusqlite::Error> for ApiError {
    fn from(e: rusqlite::Error) -> Self {
        ApiError::internal(format!("database: {e}"))
    }
}

impl From<queue::QueueError> for ApiError {
    fn from(e: queue::QueueError) -> Self {
        match e {
            queue::QueueError::UnknownCampaign(_) => ApiError::not_found(e.to_string()),
            e => ApiError::internal(e.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, Json(json!({ "error": self.message }))).into_response()
    }
}

/// The query string as a map, refusing keys the endpoint does not know.
pub type RawQuery = Result<Query<HashMap<String, String>>, QueryRejection>;

/// Check a query string against the keys an endpoint accepts.
pub fn query(q: RawQuery, allowed: &[&str]) -> Result<HashMap<String, String>, ApiError> {
    let Query(map) = q.map_err(|e| ApiError::bad_request(format!("malformed query: {e}")))?;
    if let Some(k) = map.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(ApiError::bad_request(format!(
            "unknown query parameter `{k}`; expected {}",
            if allowed.is_empty() {
                "none".to_string()
            } else {
                format!("one of {}", allowed.join(", "))
            }
        )));
    }
    Ok(map)
}

/// The id of campaign `name`, or 404.
pub fn campaign_id(conn: &Connection, name: &str) -> Result<i64, ApiError> {
    conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
        r.get(0)
    })
    .optional()?
    .ok_or_else(|| ApiError::not_found(format!("no campaign named `{name}` in the database")))
}

/// One campaign on the overview: counts, throughput and ETA, as
/// `ribbon status --campaign NAME --json` has them.
#[derive(Debug, Serialize)]
struct CampaignSummary {
    name: String,
    description: Option<String>,
    counts: StateCounts,
    throughput_samples: usize,
    jobs_per_hour: Option<f64>,
    mean_job_s: Option<f64>,
    eta_s: Option<f64>,
}

/// `GET /api/campaigns`: every campaign, and the database as a whole.
pub async fn campaigns(
    State(st): State<Arc<AppState>>,
    q: RawQuery,
) -> Result<Json<Value>, ApiError> {
    query(q, &[])?;
    let path = st.db.path().display().to_string();
    st.db
        .read(move |conn| {
            let all = queue::status(conn, None)?;
            let mut stmt = conn.prepare("SELECT name, description FROM campaigns ORDER BY name")?;
            let names: Vec<(String, Option<String>)> = stmt
                .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?
                .collect::<Result<_, _>>()?;
            let mut out = Vec::new();
            for (name, description) in names {
                let s = queue::status(conn, Some(&name))?;
                out.push(CampaignSummary {
                    name,
                    description,
                    counts: s.counts,
                    throughput_samples: s.throughput_samples,
                    jobs_per_hour: s.jobs_per_hour,
                    mean_job_s: s.mean_job_s,
                    eta_s: s.eta_s,
                });
            }
            Ok(Json(json!({
                "db": path,
                "now": all.now,
                "counts": all.counts,
                "jobs_per_hour": all.jobs_per_hour,
                "eta_s": all.eta_s,
                "campaigns": out,
            })))
        })
        .await
}

/// `GET /api/status[?campaign=NAME]`: exactly what `ribbon status --json` prints.
pub async fn status(
    State(st): State<Arc<AppState>>,
    q: RawQuery,
) -> Result<Json<queue::StatusReport>, ApiError> {
    let q = query(q, &["campaign"])?;
    let campaign = q.get("campaign").cloned();
    st.db
        .read(move |conn| Ok(Json(queue::status(conn, campaign.as_deref())?)))
        .await
}

/// A running job's worker and where it is.
#[derive(Debug, Serialize)]
struct RunningInfo {
    worker: Option<String>,
    host: Option<String>,
    pid: Option<u32>,
    attempt: Option<u32>,
    started_at: Option<f64>,
    lease_expires_at: Option<f64>,
    lease_expired: bool,
    step: Option<u32>,
    alpha: Option<f64>,
    branch: Option<String>,
    expected_steps: Option<u64>,
    progress: Option<f64>,
}

/// One job of `/api/jobs`.
#[derive(Debug, Serialize)]
struct JobInfo {
    id: String,
    state: String,
    campaigns: Vec<String>,
    h_over_w: f64,
    width: f64,
    length: f64,
    tension: f64,
    inv_eps: f64,
    nodes: i64,
    mesh: String,
    stretch: String,
    attempts: u32,
    max_attempts: u32,
    last_error: Option<String>,
    failure_class: Option<String>,
    updated_at: f64,
    running: Option<RunningInfo>,
}

const JOBS: &str = "
SELECT j.id, j.state, j.h_over_w, j.width, j.length, j.tension, j.inv_eps, j.nodes, j.mesh,
       j.stretch, j.attempts, j.max_attempts, j.last_error, j.updated_at, j.params_json,
       (SELECT group_concat(c.name, ',') FROM campaign_jobs cj
          JOIN campaigns c ON c.id = cj.campaign_id WHERE cj.job_seq = j.seq),
       a.host, a.pid, a.attempt, a.started_at, j.lease_expires_at, s.step, s.alpha, s.branch,
       j.failure_class
  FROM jobs j
  LEFT JOIN attempts a ON j.state = 'running' AND a.job_id = j.id AND a.attempt =
       (SELECT max(attempt) FROM attempts WHERE job_id = j.id AND ended_at IS NULL)
  LEFT JOIN samples s ON j.state = 'running' AND s.job_id = j.id AND s.step =
       (SELECT max(step) FROM samples WHERE job_id = j.id)
 WHERE (?1 IS NULL OR j.state = ?1)
   AND (?2 IS NULL OR j.seq IN (SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?2))
 ORDER BY CASE WHEN ?1 = 'failed' THEN -j.updated_at ELSE j.seq END
 LIMIT ?3";

fn job_from_row(r: &rusqlite::Row<'_>, now: f64) -> rusqlite::Result<JobInfo> {
    let state: String = r.get(1)?;
    let last_error: Option<String> = r.get(12)?;
    let params: Option<SampleParams> = serde_json::from_str(&r.get::<_, String>(14)?).ok();
    let running = (state == "running").then(|| -> rusqlite::Result<RunningInfo> {
        let host: Option<String> = r.get(16)?;
        let pid: Option<u32> = r.get(17)?;
        let step: Option<u32> = r.get(21)?;
        let expected = params.as_ref().map(expected_equilibria);
        let lease: Option<f64> = r.get(20)?;
        Ok(RunningInfo {
            worker: host.as_ref().zip(pid).map(|(h, p)| format!("{h}:{p}")),
            host,
            pid,
            attempt: r.get(18)?,
            started_at: r.get(19)?,
            lease_expires_at: lease,
            lease_expired: lease.is_some_and(|t| t < now),
            step,
            alpha: r.get(22)?,
            branch: r.get(23)?,
            expected_steps: expected,
            progress: step
                .zip(expected)
                .map(|(s, e)| ((s as f64 + 1.0) / e.max(1) as f64).min(1.0)),
        })
    });
    Ok(JobInfo {
        id: r.get(0)?,
        campaigns: r
            .get::<_, Option<String>>(15)?
            .map(|s| s.split(',').map(str::to_string).collect())
            .unwrap_or_default(),
        h_over_w: r.get(2)?,
        width: r.get(3)?,
        length: r.get(4)?,
        tension: r.get(5)?,
        inv_eps: r.get(6)?,
        nodes: r.get(7)?,
        mesh: r.get(8)?,
        stretch: r.get(9)?,
        attempts: r.get(10)?,
        max_attempts: r.get(11)?,
        // The stored class (`jobs.failure_class`, migration 0005); `other`
        // for a failure that is not the method's (a panic, a lost lease).
        failure_class: (state == "failed")
            .then(|| r.get::<_, Option<String>>(24))
            .transpose()?
            .map(|c| c.unwrap_or_else(|| "other".into())),
        last_error,
        updated_at: r.get(13)?,
        running: running.transpose()?,
        state,
    })
}

/// `GET /api/jobs[?state=S][&campaign=NAME][&limit=N]`: jobs in enqueue
/// order (failed ones latest first), running ones with their worker, step,
/// `alpha`, branch and progress.
pub async fn jobs(State(st): State<Arc<AppState>>, q: RawQuery) -> Result<Json<Value>, ApiError> {
    let q = query(q, &["state", "campaign", "limit"])?;
    let state = match q.get("state").map(String::as_str) {
        None | Some("") => None,
        Some(s) => Some(s.parse::<JobState>().map(|_| s.to_string()).map_err(|_| {
            ApiError::bad_request(format!(
                "state: expected one of queued, running, done, failed; got `{s}`"
            ))
        })?),
    };
    let limit = match q.get("limit") {
        None => DEFAULT_LIMIT,
        Some(s) => s
            .parse::<u64>()
            .ok()
            .filter(|n| (1..=MAX_LIMIT).contains(n))
            .ok_or_else(|| {
                ApiError::bad_request(format!(
                    "limit: expected an integer in 1..={MAX_LIMIT}; got `{s}`"
                ))
            })?,
    };
    let campaign = q.get("campaign").cloned();
    st.db
        .read(move |conn| {
            conn.execute_batch("SAVEPOINT api_jobs")?;
            let out = list_jobs(conn, state.as_deref(), campaign.as_deref(), limit);
            conn.execute_batch("RELEASE api_jobs")?;
            out
        })
        .await
}

fn list_jobs(
    conn: &Connection,
    state: Option<&str>,
    campaign: Option<&str>,
    limit: u64,
) -> Result<Json<Value>, ApiError> {
    let cid = campaign.map(|c| campaign_id(conn, c)).transpose()?;
    let now = crate::store::now();
    let total: i64 = conn.query_row(
        "SELECT count(*) FROM jobs j WHERE (?1 IS NULL OR j.state = ?1)
            AND (?2 IS NULL OR j.seq IN (SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?2))",
        params![state, cid],
        |r| r.get(0),
    )?;
    let mut stmt = conn.prepare(JOBS)?;
    let jobs: Vec<JobInfo> = stmt
        .query_map(params![state, cid, limit as i64], |r| job_from_row(r, now))?
        .collect::<Result<_, _>>()?;
    Ok(Json(json!({
        "state": state,
        "campaign": campaign,
        "total": total,
        "limit": limit,
        "jobs": jobs,
    })))
}

/// One SQLite value as JSON: numbers as numbers (non-finite reals as null),
/// text as strings, blobs as null.
fn cell(v: ValueRef<'_>) -> Value {
    match v {
        ValueRef::Null | ValueRef::Blob(_) => Value::Null,
        ValueRef::Integer(i) => i.into(),
        ValueRef::Real(x) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
        ValueRef::Text(t) => String::from_utf8_lossy(t).into_owned().into(),
    }
}

/// `GET /api/results[?campaign=NAME]`: the rows of `results_view` (every
/// column, as `ribbon sql --format json` gives them), in enqueue order.
pub async fn results(
    State(st): State<Arc<AppState>>,
    q: RawQuery,
) -> Result<Json<Value>, ApiError> {
    let q = query(q, &["campaign"])?;
    let campaign = q.get("campaign").cloned();
    st.db
        .read(move |conn| {
            let cid = campaign
                .as_deref()
                .map(|c| campaign_id(conn, c))
                .transpose()?;
            let mut stmt = conn.prepare(
                "SELECT v.* FROM results_view v JOIN jobs j ON j.id = v.job_id
                  WHERE ?1 IS NULL
                     OR j.seq IN (SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?1)
                  ORDER BY j.seq",
            )?;
            let columns: Vec<String> = stmt.column_names().map(str::to_string).collect();
            let mut rows = stmt.query([cid])?;
            let mut out = Vec::new();
            while let Some(r) = rows.next()? {
                let mut m = Map::new();
                for (i, c) in columns.iter().enumerate() {
                    m.insert(c.clone(), cell(r.get_ref(i)?));
                }
                out.push(Value::Object(m));
            }
            Ok(Json(
                json!({ "campaign": campaign, "columns": columns, "rows": out }),
            ))
        })
        .await
}

/// `GET /api/figures?campaign=NAME`: the campaign's report figures (drawn
/// now if new samples landed and the last drawing is old enough).
pub async fn figures(
    State(st): State<Arc<AppState>>,
    q: RawQuery,
) -> Result<Json<Value>, ApiError> {
    let q = query(q, &["campaign"])?;
    let name = q
        .get("campaign")
        .cloned()
        .ok_or_else(|| ApiError::bad_request("campaign: required (a campaign name)"))?;
    let listing = st.figures.current(&st.db, &name).await?;
    Ok(Json(serde_json::to_value(listing).map_err(|e| {
        ApiError::internal(format!("figures: {e}"))
    })?))
}
