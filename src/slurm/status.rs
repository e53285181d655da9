//! `ribbon slurm status`: the state of each array task.
//!
//! The database is the source of truth: a task whose jobs are all `done` is
//! done (they were merged from its shard, or run some other way). For the
//! others, in order: listed by `squeue` (its state: pending, running, ...);
//! its shard is in `shards/` waiting for a merge (`finished`); otherwise it
//! ended without finishing its jobs: `failed`, with what is known (the
//! `sacct` state such as TIMEOUT or CANCELLED where accounting exists, a
//! `.partial` file left behind, how many of its jobs a merged shard left
//! unfinished or failed). When `squeue` cannot be asked, such tasks are
//! `unknown`. Pending, running, finished and unknown tasks are *live*: their
//! jobs are not resubmitted by `--resubmit-failed`.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use rusqlite::{Connection, OptionalExtension};
use serde::Serialize;

use super::{parse_shard_name, sacct, squeue, task_key, CampaignDir};

/// One array task.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TaskStatus {
    /// Submission number.
    pub submission: i64,
    /// Submission-wide task index.
    pub task: i64,
    /// SLURM array job id.
    pub array_job_id: String,
    /// SLURM array task id.
    pub array_task_id: u32,
    /// Jobs given to the task.
    pub jobs: u64,
    /// Of those, done in the database.
    pub done: u64,
    /// Of those, failed in the database.
    pub failed: u64,
    /// `done`, `pending`, `running` (or another squeue state, lower case),
    /// `finished` (shard not merged yet), `failed`, `unknown`.
    pub state: String,
    /// What else is known (sacct state, partial shard, ...).
    pub note: String,
    /// Still in SLURM's hands or waiting for a merge.
    pub live: bool,
}

/// A submission's merge job.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MergeJob {
    /// Submission number.
    pub submission: i64,
    /// SLURM job id, if it was submitted.
    pub job_id: Option<String>,
    /// Its squeue state (lower case), or `ended`.
    pub state: String,
}

/// Every task of the campaign's submissions.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct SlurmStatus {
    /// The tasks, by submission and index.
    pub tasks: Vec<TaskStatus>,
    /// Tasks per state.
    pub counts: BTreeMap<String, u64>,
    /// The merge jobs.
    pub merge_jobs: Vec<MergeJob>,
    /// Why squeue could not be asked, if it could not.
    pub squeue_error: Option<String>,
    /// Whether sacct answered (false: accounting disabled or no sacct).
    pub sacct: bool,
    /// Shards in `shards/` waiting for a merge.
    pub unmerged_shards: Vec<String>,
    /// `.partial` files in `shards/`.
    pub partial_shards: Vec<String>,
}

/// Whether the database has the SLURM tables (schema 3 or later).
pub fn has_slurm_tables(conn: &Connection) -> rusqlite::Result<bool> {
    conn.query_row(
        "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'slurm_tasks'",
        [],
        |_| Ok(()),
    )
    .optional()
    .map(|o| o.is_some())
}

/// Files in `shards/`: finished ones (by task key) and partial ones.
fn shard_files(dir: &CampaignDir) -> (Vec<String>, Vec<String>) {
    let mut done = Vec::new();
    let mut partial = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir.shards()) {
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".sqlite.partial") {
                partial.push(name);
            } else if name.ends_with(".sqlite") {
                done.push(name);
            }
        }
    }
    done.sort();
    partial.sort();
    (done, partial)
}

/// The state of every task of `campaign` (all campaigns when `None`) in
/// the database at `db` (open on `conn`, read-only is enough). Asks
/// `squeue` only when some task is not done, and `sacct` only when some
/// task ended without finishing.
pub fn slurm_status(
    conn: &Connection,
    db: &Path,
    campaign: Option<&str>,
) -> anyhow::Result<SlurmStatus> {
    let dir = CampaignDir::of_db(db);
    let mut st = SlurmStatus::default();
    if !has_slurm_tables(conn)? {
        return Ok(st);
    }
    let mut stmt = conn.prepare(
        "SELECT t.submission_id, t.task, t.array_job_id, t.array_task_id, t.jobs,
                (SELECT count(*) FROM slurm_task_jobs tj JOIN jobs j ON j.id = tj.job_id
                  WHERE tj.submission_id = t.submission_id AND tj.task = t.task AND j.state = 'done'),
                (SELECT count(*) FROM slurm_task_jobs tj JOIN jobs j ON j.id = tj.job_id
                  WHERE tj.submission_id = t.submission_id AND tj.task = t.task AND j.state = 'failed')
           FROM slurm_tasks t JOIN slurm_submissions s ON s.id = t.submission_id
          WHERE ?1 IS NULL OR s.campaign_id = (SELECT id FROM campaigns WHERE name = ?1)
          ORDER BY t.submission_id, t.task",
    )?;
    let mut tasks: Vec<TaskStatus> = stmt
        .query_map([campaign], |r| {
            Ok(TaskStatus {
                submission: r.get(0)?,
                task: r.get(1)?,
                array_job_id: r.get(2)?,
                array_task_id: r.get(3)?,
                jobs: r.get::<_, i64>(4)? as u64,
                done: r.get::<_, i64>(5)? as u64,
                failed: r.get::<_, i64>(6)? as u64,
                state: String::new(),
                note: String::new(),
                live: false,
            })
        })?
        .collect::<Result<_, _>>()?;
    let merge_rows: Vec<(i64, Option<String>)> = {
        let mut stmt = conn.prepare(
            "SELECT s.id, s.merge_job_id FROM slurm_submissions s
              WHERE ?1 IS NULL OR s.campaign_id = (SELECT id FROM campaigns WHERE name = ?1)
              ORDER BY s.id",
        )?;
        let rows = stmt.query_map([campaign], |r| Ok((r.get(0)?, r.get(1)?)))?;
        rows.collect::<Result<_, _>>()?
    };
    let merged: HashMap<String, (i64, i64, bool)> = {
        let mut stmt = conn.prepare(
            "SELECT array_job_id, array_task_id, jobs, jobs_done, interrupted FROM shards
              WHERE array_job_id IS NOT NULL AND array_task_id IS NOT NULL",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok((
                task_key(&r.get::<_, String>(0)?, r.get(1)?),
                (r.get(2)?, r.get(3)?, r.get(4)?),
            ))
        })?;
        rows.collect::<Result<_, _>>()?
    };
    let (unmerged, partial) = shard_files(&dir);
    let key_of = |name: &str| parse_shard_name(name).map(|(a, t)| task_key(&a, t));
    let unmerged_keys: HashSet<String> = unmerged.iter().filter_map(|n| key_of(n)).collect();
    let partial_keys: HashSet<String> = partial
        .iter()
        .filter_map(|n| key_of(n.trim_end_matches(".partial")))
        .collect();
    st.unmerged_shards = unmerged;
    st.partial_shards = partial;

    let need_slurm =
        tasks.iter().any(|t| t.done < t.jobs) || merge_rows.iter().any(|m| m.1.is_some());
    let queue = if need_slurm {
        match squeue() {
            Ok(q) => Some(q),
            Err(e) => {
                st.squeue_error = Some(format!("{e:#}"));
                None
            }
        }
    } else {
        Some(HashMap::new())
    };
    // sacct only for tasks that ended without finishing.
    let ended: Vec<String> = {
        let mut ids: Vec<String> = tasks
            .iter()
            .filter(|t| t.done < t.jobs)
            .filter(|t| {
                let k = task_key(&t.array_job_id, t.array_task_id);
                queue.as_ref().is_some_and(|q| !q.contains_key(&k)) && !unmerged_keys.contains(&k)
            })
            .map(|t| t.array_job_id.clone())
            .collect();
        ids.sort();
        ids.dedup();
        ids
    };
    let acct = if ended.is_empty() {
        None
    } else {
        sacct(&ended)
    };
    st.sacct = acct.is_some();

    for t in &mut tasks {
        let k = task_key(&t.array_job_id, t.array_task_id);
        let mut notes = Vec::new();
        if t.failed > 0 {
            notes.push(format!(
                "{} jobs failed (simulation error; --retry-failed requeues them)",
                t.failed
            ));
        }
        if t.done == t.jobs {
            t.state = "done".into();
        } else if let Some(s) = queue.as_ref().and_then(|q| q.get(&k)) {
            t.state = s.to_lowercase();
            t.live = true;
        } else if unmerged_keys.contains(&k) {
            t.state = "finished".into();
            notes.push("shard waiting for `ribbon slurm merge`".into());
            t.live = true;
        } else if queue.is_none() {
            t.state = "unknown".into();
            notes.push("squeue could not be asked".into());
            t.live = true;
        } else if t.done + t.failed == t.jobs {
            // Every job ended; some failed in the simulation.
            t.state = "failed".into();
        } else {
            t.state = "failed".into();
            if let Some(s) = acct.as_ref().and_then(|a| a.get(&k)) {
                notes.insert(0, format!("sacct: {s}"));
            }
            if partial_keys.contains(&k) {
                notes.push("killed: its .partial shard is left in shards/".into());
            }
            match merged.get(&k) {
                Some((_, _, true)) => notes.push(format!(
                    "stopped (SIGTERM: time limit or scancel); {} of {} jobs not done",
                    t.jobs - t.done - t.failed,
                    t.jobs
                )),
                Some(_) => notes.push(format!(
                    "shard merged; {} of {} jobs not done",
                    t.jobs - t.done - t.failed,
                    t.jobs
                )),
                None if !partial_keys.contains(&k) => notes.push("ended without a shard".into()),
                None => {}
            }
        }
        t.note = notes.join("; ");
        *st.counts.entry(t.state.clone()).or_default() += 1;
    }
    st.tasks = tasks;
    st.merge_jobs = merge_rows
        .into_iter()
        .map(|(submission, job_id)| {
            let state = match (&job_id, &queue) {
                (None, _) => "not submitted".to_string(),
                (Some(id), Some(q)) => q
                    .get(id)
                    .map_or_else(|| "ended".to_string(), |s| s.to_lowercase()),
                (Some(_), None) => "unknown".to_string(),
            };
            MergeJob {
                submission,
                job_id,
                state,
            }
        })
        .collect();
    Ok(st)
}
