//! The durable job queue on top of the store: enqueue, claim, lease,
//! heartbeat, fenced writes, complete, fail, retry.
//!
//! A job is `queued`, `running` (claimed, holding a lease), `done` or
//! `failed`. [`claim`] runs inside `BEGIN IMMEDIATE`, so two workers (threads
//! or processes) can never claim the same job. A lease is a random token plus
//! an expiry; [`heartbeat`] renews it. Every worker write ([`write_steps`],
//! [`write_checkpoint`], [`prepare_resume`], [`discard_checkpoint`],
//! [`complete`], [`fail`], [`release`], [`heartbeat`]) first checks, inside its own transaction, that the job is
//! still `running` under the caller's token, and otherwise fails with
//! [`QueueError::LeaseLost`] having changed nothing. A lease that expired is
//! still honoured until another claimer reclaims the job: the token, not the
//! clock, is the fence.
//!
//! Reclaiming an expired lease spends an attempt unless the attempt stored
//! a checkpoint (it made progress, and the count starts again): [`claim`]
//! first ends every expired lease (attempt outcome `lease_expired`),
//! requeueing the job or, when its attempts are spent, marking it `failed`
//! with "lease expired N times in a row without progress". That is the only retry: [`fail`] (a simulation error or panic,
//! deterministic) marks the job `failed` at once, and [`release`] (a lease
//! given back on a stop) requeues it without spending an attempt.
//!
//! Each fenced function can be called on a plain connection (it then runs in
//! its own `BEGIN IMMEDIATE` transaction) or inside a transaction the caller
//! opened to batch many writes (it then runs in a savepoint, so a lost lease
//! rolls back only that one write).

mod status;

use std::collections::HashSet;
use std::time::Duration;

use rusqlite::{params, Connection, OptionalExtension};

pub use status::{status, CampaignCounts, FailedJob, RunningJob, StateCounts, StatusReport};

use crate::experiment::SampleParams;
use crate::store::{self, Checkpoint, ProfileRow, ResultRow, StepRow, StoreError};
use crate::sweep::{params_json, Sweep};

/// Default number of attempts a job gets before it is marked failed.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;

/// A queue operation that could not be done.
#[derive(Debug, thiserror::Error)]
pub enum QueueError {
    /// The caller's lease on the job is no longer valid (it expired and the
    /// job was reclaimed, or the job finished or failed): nothing was written.
    #[error("lease on job {job_id} lost: the job was reclaimed or ended by another worker")]
    LeaseLost {
        /// The job.
        job_id: String,
    },
    /// A campaign name that is not in the store.
    #[error("no campaign named `{0}` in the database")]
    UnknownCampaign(String),
    /// A parameter value the store cannot hold.
    #[error("job {job_id}: {message}")]
    BadJob {
        /// The job.
        job_id: String,
        /// What is wrong.
        message: String,
    },
    /// A store error.
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl From<rusqlite::Error> for QueueError {
    fn from(e: rusqlite::Error) -> Self {
        QueueError::Store(StoreError::Sqlite(e))
    }
}

/// Who is working on a job: recorded with each attempt, never part of the id.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// `ribbon` version.
    pub version: String,
    /// Git commit of the build, if known (compile-time `RIBBON_GIT_COMMIT`).
    pub git_commit: Option<String>,
    /// Host name.
    pub host: String,
    /// Process id.
    pub pid: u32,
}

impl Provenance {
    /// The running process: crate version, `RIBBON_GIT_COMMIT` if it was set
    /// at build time, host name from `/etc/hostname` (or
    /// `/proc/sys/kernel/hostname`, else `unknown`), and pid.
    pub fn current() -> Self {
        let host = ["/etc/hostname", "/proc/sys/kernel/hostname"]
            .iter()
            .filter_map(|p| std::fs::read_to_string(p).ok())
            .map(|s| s.trim().to_string())
            .find(|s| !s.is_empty())
            .unwrap_or_else(|| "unknown".to_string());
        Provenance {
            version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: option_env!("RIBBON_GIT_COMMIT").map(str::to_string),
            host,
            pid: std::process::id(),
        }
    }
}

/// A claimed job: what the worker needs to run it and to fence its writes.
#[derive(Debug, Clone, PartialEq)]
pub struct Lease {
    /// The job id.
    pub job_id: String,
    /// The lease token fencing this worker's writes.
    pub token: String,
    /// This attempt's number (from 1, over the job's history).
    pub attempt: u32,
    /// Lease expiry (unix seconds); renew with [`heartbeat`].
    pub expires_at: f64,
    /// The job's parameters.
    pub params: SampleParams,
}

/// Options of [`enqueue`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnqueueOptions {
    /// Attempts allowed for newly added jobs.
    pub max_attempts: u32,
}

impl Default for EnqueueOptions {
    fn default() -> Self {
        EnqueueOptions {
            max_attempts: DEFAULT_MAX_ATTEMPTS,
        }
    }
}

/// What [`enqueue`] did.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct EnqueueReport {
    /// The campaign.
    pub campaign: String,
    /// Jobs in the sweep.
    pub jobs: usize,
    /// Jobs new to the store.
    pub inserted: usize,
    /// Jobs already in the store (from this or another campaign).
    pub existing: usize,
    /// Of the campaign's jobs, how many are already done.
    pub done: usize,
    /// Jobs that were linked to the campaign before but are no longer in its
    /// sweep (unlinked from the campaign; the jobs and their results stay).
    pub unlinked: usize,
}

/// Run `f` inside a write transaction: `BEGIN IMMEDIATE` on a connection in
/// autocommit mode, a savepoint inside a caller's transaction.
fn write_tx<T>(
    conn: &Connection,
    f: impl FnOnce(&Connection) -> Result<T, QueueError>,
) -> Result<T, QueueError> {
    let nested = !conn.is_autocommit();
    conn.execute_batch(if nested {
        "SAVEPOINT ribbon_queue"
    } else {
        "BEGIN IMMEDIATE"
    })?;
    match f(conn) {
        Ok(v) => {
            let end = if nested {
                "RELEASE ribbon_queue"
            } else {
                "COMMIT"
            };
            if let Err(e) = conn.execute_batch(end) {
                let _ = conn.execute_batch(if nested {
                    "ROLLBACK TO ribbon_queue; RELEASE ribbon_queue"
                } else {
                    "ROLLBACK"
                });
                return Err(e.into());
            }
            Ok(v)
        }
        Err(e) => {
            let _ = conn.execute_batch(if nested {
                "ROLLBACK TO ribbon_queue; RELEASE ribbon_queue"
            } else {
                "ROLLBACK"
            });
            Err(e)
        }
    }
}

/// Check the fence: the job is running under `token`.
fn check_lease(conn: &Connection, job_id: &str, token: &str) -> Result<(), QueueError> {
    let ok: Option<i64> = conn
        .query_row(
            "SELECT 1 FROM jobs WHERE id = ?1 AND state = 'running' AND lease_token = ?2",
            params![job_id, token],
            |r| r.get(0),
        )
        .optional()?;
    match ok {
        Some(_) => Ok(()),
        None => Err(QueueError::LeaseLost {
            job_id: job_id.to_string(),
        }),
    }
}

fn fenced<T>(
    conn: &Connection,
    job_id: &str,
    token: &str,
    f: impl FnOnce(&Connection) -> Result<T, QueueError>,
) -> Result<T, QueueError> {
    write_tx(conn, |c| {
        check_lease(c, job_id, token)?;
        f(c)
    })
}

fn campaign_id(conn: &Connection, name: &str) -> Result<i64, QueueError> {
    conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
        r.get(0)
    })
    .optional()?
    .ok_or_else(|| QueueError::UnknownCampaign(name.to_string()))
}

/// Add a sweep's jobs to the store (idempotent: jobs already there, from this
/// or any other campaign, are reused as they are, done ones included) and make
/// them exactly the campaign's job set. One transaction.
pub fn enqueue(
    conn: &Connection,
    sweep: &Sweep,
    opts: &EnqueueOptions,
) -> Result<EnqueueReport, QueueError> {
    let max_attempts = opts.max_attempts.max(1);
    write_tx(conn, |c| {
        let now = store::now();
        c.execute(
            "INSERT INTO campaigns (name, description, sweep_path, sweep_toml, created_at, updated_at)
             VALUES (?1, ?2, ?3, ?4, ?5, ?5)
             ON CONFLICT (name) DO UPDATE SET description = excluded.description,
                 sweep_path = excluded.sweep_path, sweep_toml = excluded.sweep_toml,
                 updated_at = excluded.updated_at",
            params![
                sweep.campaign,
                sweep.description,
                sweep.path.display().to_string(),
                sweep.source,
                now
            ],
        )?;
        let cid = campaign_id(c, &sweep.campaign)?;
        let mut old: HashSet<String> = {
            let mut stmt = c.prepare(
                "SELECT j.id FROM campaign_jobs cj JOIN jobs j ON j.seq = cj.job_seq
                  WHERE cj.campaign_id = ?1",
            )?;
            let rows = stmt.query_map([cid], |r| r.get::<_, String>(0))?;
            rows.collect::<Result<_, _>>()?
        };
        let mut insert_job = c.prepare_cached(
            "INSERT OR IGNORE INTO jobs (id, params_json, state, h_over_w, width, length, tension,
                 inv_eps, youngs_modulus, poisson, nodes, mesh, stretch, seed, max_attempts,
                 created_at, updated_at)
             VALUES (?1, ?2, 'queued', ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?15)",
        )?;
        let mut link = c.prepare_cached(
            "INSERT OR IGNORE INTO campaign_jobs (campaign_id, job_seq)
             SELECT ?1, seq FROM jobs WHERE id = ?2",
        )?;
        let mut inserted = 0;
        for job in &sweep.jobs {
            let p = &job.params;
            let seed = i64::try_from(p.seed).map_err(|_| QueueError::BadJob {
                job_id: job.id.clone(),
                message: format!("seed {} does not fit in a signed 64-bit integer", p.seed),
            })?;
            inserted += insert_job.execute(params![
                job.id,
                params_json(p),
                p.h_over_w,
                p.width,
                p.length,
                p.tension,
                p.inv_eps(),
                p.youngs_modulus,
                p.poisson,
                p.nodes as i64,
                p.mesh.to_string(),
                p.stretch.to_string(),
                seed,
                max_attempts,
                now
            ])?;
            link.execute(params![cid, job.id])?;
            old.remove(&job.id);
        }
        let mut unlink = c.prepare_cached(
            "DELETE FROM campaign_jobs WHERE campaign_id = ?1
                AND job_seq = (SELECT seq FROM jobs WHERE id = ?2)",
        )?;
        for id in &old {
            unlink.execute(params![cid, id])?;
        }
        let done: i64 = c.query_row(
            "SELECT count(*) FROM campaign_jobs cj JOIN jobs j ON j.seq = cj.job_seq
              WHERE cj.campaign_id = ?1 AND j.state = 'done'",
            [cid],
            |r| r.get(0),
        )?;
        Ok(EnqueueReport {
            campaign: sweep.campaign.clone(),
            jobs: sweep.jobs.len(),
            inserted,
            existing: sweep.jobs.len() - inserted,
            done: done as usize,
            unlinked: old.len(),
        })
    })
}

fn end_open_attempt(
    conn: &Connection,
    job_id: &str,
    outcome: &str,
    error: Option<&str>,
    now: f64,
) -> Result<(), QueueError> {
    conn.execute(
        "UPDATE attempts SET ended_at = ?3, outcome = ?2, error = ?4
          WHERE job_id = ?1 AND ended_at IS NULL",
        params![job_id, outcome, now, error],
    )?;
    Ok(())
}

/// End every expired lease: requeue the job, or mark it failed when its
/// attempts are spent. Returns how many leases were ended. [`claim`] does
/// this first; call it directly to clean up without claiming.
///
/// An expired attempt that stored a checkpoint (one written under its
/// lease) made progress: it is not counted against `max_attempts`, and the
/// count starts again from zero, so a job killed again and again still
/// finishes as long as its runs move it forward. One that stored none is
/// counted, so a job whose worker dies `max_attempts` times in a row before
/// reaching a checkpoint (a crash loop) is marked failed.
pub fn reap_expired(conn: &Connection) -> Result<usize, QueueError> {
    write_tx(conn, |c| reap_in(c, store::now()))
}

fn reap_in(c: &Connection, now: f64) -> Result<usize, QueueError> {
    let expired: Vec<(String, Option<String>, u32, u32)> = {
        let mut stmt = c.prepare_cached(
            "SELECT id, lease_token, attempts, max_attempts FROM jobs
              WHERE state = 'running' AND lease_expires_at < ?1",
        )?;
        let rows = stmt.query_map([now], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?;
        rows.collect::<Result<_, _>>()?
    };
    for (id, token, attempts, max_attempts) in &expired {
        let checkpointed: Option<u32> = c
            .query_row(
                "SELECT step FROM checkpoints WHERE job_id = ?1 AND lease_token = ?2",
                params![id, token],
                |r| r.get(0),
            )
            .optional()?;
        if let Some(step) = checkpointed {
            let why = format!(
                "lease expired after a checkpoint at step {step} (progress: not counted against max_attempts)"
            );
            end_open_attempt(c, id, "lease_expired", Some(&why), now)?;
            c.execute(
                "UPDATE jobs SET state = 'queued', attempts = 0,
                     lease_token = NULL, lease_expires_at = NULL, last_error = ?2, updated_at = ?3
                  WHERE id = ?1",
                params![id, why, now],
            )?;
            continue;
        }
        let why = "lease expired before a new checkpoint (counted)";
        end_open_attempt(c, id, "lease_expired", Some(why), now)?;
        if attempts >= max_attempts {
            c.execute(
                "UPDATE jobs SET state = 'failed', lease_token = NULL, lease_expires_at = NULL,
                     last_error = ?2, updated_at = ?3 WHERE id = ?1",
                params![id, crash_loop_reason(*attempts), now],
            )?;
        } else {
            c.execute(
                "UPDATE jobs SET state = 'queued', lease_token = NULL, lease_expires_at = NULL,
                     last_error = ?2, updated_at = ?3 WHERE id = ?1",
                params![
                    id,
                    format!("{why}: attempt {attempts} of {max_attempts}"),
                    now
                ],
            )?;
        }
    }
    Ok(expired.len())
}

/// Why a job whose worker kept dying is marked failed.
fn crash_loop_reason(attempts: u32) -> String {
    let times = if attempts == 1 { "time" } else { "times" };
    format!(
        "lease expired {attempts} {times} in a row without progress: each run of it died (killed, out of memory, or crashed) before storing a new checkpoint; `ribbon run --retry-failed` requeues it"
    )
}

fn new_token() -> String {
    format!("{:032x}", rand::random::<u128>())
}

/// Claim the oldest queued job (of `campaign`, or of any campaign), after
/// reclaiming expired leases, with a lease of `lease` from now. `None` when
/// nothing is queued.
pub fn claim(
    conn: &Connection,
    campaign: Option<&str>,
    prov: &Provenance,
    lease: Duration,
) -> Result<Option<Lease>, QueueError> {
    write_tx(conn, |c| {
        let now = store::now();
        reap_in(c, now)?;
        let cid = campaign.map(|name| campaign_id(c, name)).transpose()?;
        let found: Option<(String, String)> = c
            .query_row(
                "SELECT id, params_json FROM jobs j
                  WHERE state = 'queued' AND (?1 IS NULL OR EXISTS (
                        SELECT 1 FROM campaign_jobs cj WHERE cj.campaign_id = ?1 AND cj.job_seq = j.seq))
                  ORDER BY seq LIMIT 1",
                [cid],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()?;
        let Some((job_id, json)) = found else {
            return Ok(None);
        };
        let params: SampleParams = serde_json::from_str(&json)
            .map_err(|e| StoreError::Corrupt(format!("params_json of job {job_id}: {e}")))?;
        let token = new_token();
        let expires_at = now + lease.as_secs_f64();
        c.execute(
            "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_token = ?2,
                 lease_expires_at = ?3, updated_at = ?4 WHERE id = ?1",
            params![job_id, token, expires_at, now],
        )?;
        let attempt: u32 = c.query_row(
            "SELECT COALESCE(MAX(attempt), 0) + 1 FROM attempts WHERE job_id = ?1",
            [&job_id],
            |r| r.get(0),
        )?;
        c.execute(
            "INSERT INTO attempts (job_id, attempt, version, git_commit, host, pid, started_at)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![
                job_id,
                attempt,
                prov.version,
                prov.git_commit,
                prov.host,
                prov.pid,
                now
            ],
        )?;
        Ok(Some(Lease {
            job_id,
            token,
            attempt,
            expires_at,
            params,
        }))
    })
}

/// Renew a lease to `lease` from now; returns the new expiry.
pub fn heartbeat(
    conn: &Connection,
    job_id: &str,
    token: &str,
    lease: Duration,
) -> Result<f64, QueueError> {
    fenced(conn, job_id, token, |c| {
        let expires_at = store::now() + lease.as_secs_f64();
        c.execute(
            "UPDATE jobs SET lease_expires_at = ?2 WHERE id = ?1",
            params![job_id, expires_at],
        )?;
        Ok(expires_at)
    })
}

/// Store finished twist steps and their stress profiles. Idempotent per
/// `(job, step)` (and `(job, step, bin)`): rewriting a step replaces it.
pub fn write_steps(
    conn: &Connection,
    job_id: &str,
    token: &str,
    steps: &[StepRow],
    profiles: &[ProfileRow],
) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        store::insert_steps(c, job_id, steps)?;
        store::insert_profiles(c, job_id, profiles)?;
        Ok(())
    })
}

/// Store the job's latest resumable state (replacing the previous one).
pub fn write_checkpoint(
    conn: &Connection,
    job_id: &str,
    token: &str,
    checkpoint: &Checkpoint,
) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        store::upsert_checkpoint(c, job_id, token, checkpoint)?;
        Ok(())
    })
}

/// Prepare a (re)started job: return its latest checkpoint, if any, and
/// delete the steps and profiles stored after it (all of them when there is
/// none), so the resumed run rewrites them with no duplicates and no gaps.
pub fn prepare_resume(
    conn: &Connection,
    job_id: &str,
    token: &str,
) -> Result<Option<Checkpoint>, QueueError> {
    fenced(conn, job_id, token, |c| {
        let cp = store::read_checkpoint(c, job_id)?;
        let after: i64 = cp.as_ref().map_or(-1, |cp| i64::from(cp.step));
        c.execute(
            "DELETE FROM samples WHERE job_id = ?1 AND step > ?2",
            params![job_id, after],
        )?;
        c.execute(
            "DELETE FROM profiles WHERE job_id = ?1 AND step > ?2",
            params![job_id, after],
        )?;
        Ok(cp)
    })
}

/// Drop a running job's checkpoint and every step and profile stored for
/// it, so that it starts again from zero: the runner does this when a
/// checkpoint cannot be resumed (another format, `ribbon` version or job).
pub fn discard_checkpoint(conn: &Connection, job_id: &str, token: &str) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        c.execute("DELETE FROM checkpoints WHERE job_id = ?1", [job_id])?;
        c.execute("DELETE FROM samples WHERE job_id = ?1", [job_id])?;
        c.execute("DELETE FROM profiles WHERE job_id = ?1", [job_id])?;
        Ok(())
    })
}

/// Finish a job atomically: store its result and stress points, mark it
/// done, close its attempt and drop its checkpoint.
pub fn complete(
    conn: &Connection,
    job_id: &str,
    token: &str,
    result: &ResultRow,
    stress_points: &[store::StressRow],
) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        let now = store::now();
        store::insert_result(c, job_id, result, stress_points)?;
        c.execute(
            "UPDATE jobs SET state = 'done', lease_token = NULL, lease_expires_at = NULL,
                 last_error = NULL, updated_at = ?2 WHERE id = ?1",
            params![job_id, now],
        )?;
        end_open_attempt(c, job_id, "done", None, now)?;
        c.execute("DELETE FROM checkpoints WHERE job_id = ?1", [job_id])?;
        Ok(())
    })
}

/// Record a failed attempt and mark the job `failed` at once, with `reason`
/// as its `last_error`.
///
/// A sample is a deterministic function of its parameters: a simulation
/// that returns an error or panics would do so again on every retry, so
/// requeueing it would only burn `max_attempts` runs of the same failure.
/// Only a crashed worker (an expired lease, see [`reap_expired`]) spends an
/// attempt and is requeued. [`retry_failed`] requeues failed jobs by hand,
/// e.g. after a fix; the job's checkpoint is dropped here so such a retry
/// starts from zero rather than from a state computed by the failing code.
pub fn fail(conn: &Connection, job_id: &str, token: &str, reason: &str) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        let now = store::now();
        end_open_attempt(c, job_id, "failed", Some(reason), now)?;
        c.execute(
            "UPDATE jobs SET state = 'failed', lease_token = NULL, lease_expires_at = NULL,
                 last_error = ?2, updated_at = ?3 WHERE id = ?1",
            params![job_id, reason, now],
        )?;
        c.execute("DELETE FROM checkpoints WHERE job_id = ?1", [job_id])?;
        Ok(())
    })
}

/// Give a running job's lease back (Ctrl-C, SIGTERM, a runner error): the
/// job is `queued` again at once, its open attempt is closed with outcome
/// `interrupted` and error `reason`, and that attempt is not counted against
/// `max_attempts` (nothing about the job went wrong). Its steps and its
/// checkpoint stay, so the next claim resumes from the checkpoint. Fenced
/// by the token: [`QueueError::LeaseLost`], changing nothing, when the
/// lease is no longer held.
pub fn release(
    conn: &Connection,
    job_id: &str,
    token: &str,
    reason: &str,
) -> Result<(), QueueError> {
    fenced(conn, job_id, token, |c| {
        let now = store::now();
        end_open_attempt(c, job_id, "interrupted", Some(reason), now)?;
        c.execute(
            "UPDATE jobs SET state = 'queued', attempts = max(attempts - 1, 0), lease_token = NULL,
                 lease_expires_at = NULL, updated_at = ?2
              WHERE id = ?1",
            params![job_id, now],
        )?;
        Ok(())
    })
}

/// Requeue failed jobs (of `campaign`, or all) with a fresh attempt budget;
/// returns how many. Their `last_error` is kept until they next end.
pub fn retry_failed(conn: &Connection, campaign: Option<&str>) -> Result<usize, QueueError> {
    write_tx(conn, |c| {
        let cid = campaign.map(|name| campaign_id(c, name)).transpose()?;
        Ok(c.execute(
            "UPDATE jobs SET state = 'queued', attempts = 0, updated_at = ?2
              WHERE state = 'failed' AND (?1 IS NULL OR seq IN (
                    SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?1))",
            params![cid, store::now()],
        )?)
    })
}

#[cfg(test)]
mod tests;
