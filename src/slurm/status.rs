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

/// The task keys (`ARRAYJOB_TASK`) of shard file names; names that are not
/// a SLURM task's (a shard run by hand) have none.
fn task_keys<S: AsRef<str>>(names: impl IntoIterator<Item = S>) -> HashSet<String> {
    names
        .into_iter()
        .filter_map(|n| parse_shard_name(n.as_ref()).map(|(a, t)| task_key(&a, t)))
        .collect()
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
    let mut tasks = task_rows(conn, campaign)?;
    let merge_rows = merge_rows(conn, campaign)?;
    let merged = merged_shards(conn)?;
    let (unmerged, partial) = shard_files(&dir);
    let unmerged_keys = task_keys(&unmerged);
    let partial_keys = task_keys(partial.iter().map(|n| n.trim_end_matches(".partial")));
    st.unmerged_shards = unmerged;
    st.partial_shards = partial;

    let need_slurm =
        tasks.iter().any(|t| t.done < t.jobs) || merge_rows.iter().any(|m| m.1.is_some());
    let queue = if need_slurm {
        squeue()
            .map_err(|e| st.squeue_error = Some(format!("{e:#}")))
            .ok()
    } else {
        Some(HashMap::new())
    };
    let ended = ended_arrays(&tasks, queue.as_ref(), &unmerged_keys);
    let acct = if ended.is_empty() {
        None
    } else {
        sacct(&ended)
    };
    st.sacct = acct.is_some();
    let seen = Seen {
        queue: queue.as_ref(),
        acct: acct.as_ref(),
        unmerged: &unmerged_keys,
        partial: &partial_keys,
        merged: &merged,
    };
    for t in &mut tasks {
        judge(t, &seen);
        *st.counts.entry(t.state.clone()).or_default() += 1;
    }
    st.tasks = tasks;
    st.merge_jobs = merge_rows
        .into_iter()
        .map(|(submission, job_id)| MergeJob {
            submission,
            state: merge_job_state(job_id.as_deref(), queue.as_ref()),
            job_id,
        })
        .collect();
    Ok(st)
}

/// The campaign's tasks with their job counts from the database; state and
/// note are left for [`judge`].
fn task_rows(conn: &Connection, campaign: Option<&str>) -> rusqlite::Result<Vec<TaskStatus>> {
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
    let rows = stmt.query_map([campaign], |r| {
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
    })?;
    rows.collect()
}

/// The campaign's submissions and their merge job ids.
fn merge_rows(
    conn: &Connection,
    campaign: Option<&str>,
) -> rusqlite::Result<Vec<(i64, Option<String>)>> {
    let mut stmt = conn.prepare(
        "SELECT s.id, s.merge_job_id FROM slurm_submissions s
          WHERE ?1 IS NULL OR s.campaign_id = (SELECT id FROM campaigns WHERE name = ?1)
          ORDER BY s.id",
    )?;
    let rows = stmt.query_map([campaign], |r| Ok((r.get(0)?, r.get(1)?)))?;
    rows.collect()
}

/// Merged shards of SLURM tasks, by task key: whether the task was
/// interrupted (SIGTERM) before it finished.
fn merged_shards(conn: &Connection) -> rusqlite::Result<HashMap<String, bool>> {
    let mut stmt = conn.prepare(
        "SELECT array_job_id, array_task_id, interrupted FROM shards
          WHERE array_job_id IS NOT NULL AND array_task_id IS NOT NULL",
    )?;
    let rows = stmt.query_map([], |r| {
        Ok((task_key(&r.get::<_, String>(0)?, r.get(1)?), r.get(2)?))
    })?;
    rows.collect()
}

/// The array job ids, sorted and once each, of the tasks that ended
/// without finishing (not done, not in squeue, no shard waiting): the
/// only ones worth asking sacct about.
fn ended_arrays(
    tasks: &[TaskStatus],
    queue: Option<&HashMap<String, String>>,
    unmerged: &HashSet<String>,
) -> Vec<String> {
    let mut ids: Vec<String> = tasks
        .iter()
        .filter(|t| t.done < t.jobs)
        .filter(|t| {
            let k = task_key(&t.array_job_id, t.array_task_id);
            queue.is_some_and(|q| !q.contains_key(&k)) && !unmerged.contains(&k)
        })
        .map(|t| t.array_job_id.clone())
        .collect();
    ids.sort();
    ids.dedup();
    ids
}

/// What is known of the tasks besides the database, by task key.
struct Seen<'a> {
    /// squeue's states (None: squeue could not be asked).
    queue: Option<&'a HashMap<String, String>>,
    /// sacct's states (None: not asked, or no accounting).
    acct: Option<&'a HashMap<String, String>>,
    /// Finished shards waiting for a merge.
    unmerged: &'a HashSet<String>,
    /// `.partial` shards left in `shards/`.
    partial: &'a HashSet<String>,
    /// Merged shards: whether their task was interrupted.
    merged: &'a HashMap<String, bool>,
}

/// Set a task's state, note and liveness (see the module docs for the
/// order of the rules).
fn judge(t: &mut TaskStatus, seen: &Seen) {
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
    } else if let Some(s) = seen.queue.and_then(|q| q.get(&k)) {
        t.state = s.to_lowercase();
        t.live = true;
    } else if seen.unmerged.contains(&k) {
        t.state = "finished".into();
        notes.push("shard waiting for `ribbon slurm merge`".into());
        t.live = true;
    } else if seen.queue.is_none() {
        t.state = "unknown".into();
        notes.push("squeue could not be asked".into());
        t.live = true;
    } else if t.done + t.failed == t.jobs {
        // Every job ended; some failed in the simulation.
        t.state = "failed".into();
    } else {
        t.state = "failed".into();
        ended_notes(t, &k, seen, &mut notes);
    }
    t.note = notes.join("; ");
}

/// Why a task that ended with jobs unfinished did: sacct's state first,
/// then what its shard files tell.
fn ended_notes(t: &TaskStatus, k: &str, seen: &Seen, notes: &mut Vec<String>) {
    if let Some(s) = seen.acct.and_then(|a| a.get(k)) {
        notes.insert(0, format!("sacct: {s}"));
    }
    let partial = seen.partial.contains(k);
    if partial {
        notes.push("killed: its .partial shard is left in shards/".into());
    }
    let not_done = t.jobs - t.done - t.failed;
    match seen.merged.get(k) {
        Some(true) => notes.push(format!(
            "stopped (SIGTERM: time limit or scancel); {not_done} of {} jobs not done",
            t.jobs
        )),
        Some(false) => notes.push(format!(
            "shard merged; {not_done} of {} jobs not done",
            t.jobs
        )),
        None if !partial => notes.push("ended without a shard".into()),
        None => {}
    }
}

/// A merge job's state: its squeue state (lower case), `ended` once squeue
/// no longer lists it, `not submitted`, or `unknown` without squeue.
fn merge_job_state(job_id: Option<&str>, queue: Option<&HashMap<String, String>>) -> String {
    match (job_id, queue) {
        (None, _) => "not submitted".to_string(),
        (Some(id), Some(q)) => q
            .get(id)
            .map_or_else(|| "ended".to_string(), |s| s.to_lowercase()),
        (Some(_), None) => "unknown".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(array_task_id: u32, jobs: u64, done: u64, failed: u64) -> TaskStatus {
        TaskStatus {
            submission: 1,
            task: i64::from(array_task_id),
            array_job_id: "7".into(),
            array_task_id,
            jobs,
            done,
            failed,
            state: String::new(),
            note: String::new(),
            live: false,
        }
    }

    fn keys(ks: &[&str]) -> HashSet<String> {
        ks.iter().map(|k| k.to_string()).collect()
    }

    /// `(state, note, live)` of `t` judged with what `seen` knows.
    fn judged(mut t: TaskStatus, seen: &Seen) -> (String, String, bool) {
        judge(&mut t, seen);
        (t.state, t.note, t.live)
    }

    fn expect(state: &str, note: &str, live: bool) -> (String, String, bool) {
        (state.to_string(), note.to_string(), live)
    }

    /// Runs `check` with squeue listing 7_1, sacct knowing 7_5, the shard
    /// of 7_2 waiting, 7_7 partial, 7_5 merged interrupted, 7_6 merged.
    fn with_seen(check: impl FnOnce(&Seen)) {
        let queue: HashMap<String, String> = [("7_1".into(), "RUNNING".into())].into();
        let acct: HashMap<String, String> = [("7_5".into(), "TIMEOUT".into())].into();
        let merged: HashMap<String, bool> = [("7_5".into(), true), ("7_6".into(), false)].into();
        let (unmerged, partial) = (keys(&["7_2"]), keys(&["7_7"]));
        check(&Seen {
            queue: Some(&queue),
            acct: Some(&acct),
            unmerged: &unmerged,
            partial: &partial,
            merged: &merged,
        });
    }

    const FAILED_NOTE: &str = "simulation error; --retry-failed requeues them";

    /// The rules of the module docs in order, with their notes.
    #[test]
    fn judge_follows_the_rules_in_order() {
        with_seen(|seen| {
            assert_eq!(judged(task(0, 2, 2, 0), seen), expect("done", "", false));
            assert_eq!(judged(task(1, 2, 0, 0), seen), expect("running", "", true));
            let note =
                format!("1 jobs failed ({FAILED_NOTE}); shard waiting for `ribbon slurm merge`");
            assert_eq!(
                judged(task(2, 2, 1, 1), seen),
                expect("finished", &note, true)
            );
            let note = format!("2 jobs failed ({FAILED_NOTE})");
            assert_eq!(
                judged(task(4, 3, 1, 2), seen),
                expect("failed", &note, false)
            );
        });
    }

    /// What is known of a task that ended with jobs unfinished.
    #[test]
    fn judge_notes_why_a_task_ended() {
        with_seen(|seen| {
            let note = format!(
                "sacct: TIMEOUT; 1 jobs failed ({FAILED_NOTE}); \
                 stopped (SIGTERM: time limit or scancel); 1 of 3 jobs not done"
            );
            assert_eq!(
                judged(task(5, 3, 1, 1), seen),
                expect("failed", &note, false)
            );
            let note = "shard merged; 2 of 2 jobs not done";
            assert_eq!(
                judged(task(6, 2, 0, 0), seen),
                expect("failed", note, false)
            );
            let note = "killed: its .partial shard is left in shards/";
            assert_eq!(
                judged(task(7, 1, 0, 0), seen),
                expect("failed", note, false)
            );
            let note = "ended without a shard";
            assert_eq!(
                judged(task(8, 1, 0, 0), seen),
                expect("failed", note, false)
            );
        });
    }

    /// Without squeue, a task not done is unknown, unless its shard waits.
    #[test]
    fn judge_without_squeue() {
        with_seen(|seen| {
            let blind = Seen {
                queue: None,
                ..*seen
            };
            let note = "squeue could not be asked";
            assert_eq!(
                judged(task(8, 1, 0, 0), &blind),
                expect("unknown", note, true)
            );
            let note = "shard waiting for `ribbon slurm merge`";
            assert_eq!(
                judged(task(2, 1, 0, 0), &blind),
                expect("finished", note, true)
            );
        });
    }

    #[test]
    fn merge_job_states() {
        let queue: HashMap<String, String> = [("9".into(), "PENDING".into())].into();
        assert_eq!(merge_job_state(None, Some(&queue)), "not submitted");
        assert_eq!(merge_job_state(Some("9"), Some(&queue)), "pending");
        assert_eq!(merge_job_state(Some("8"), Some(&queue)), "ended");
        assert_eq!(merge_job_state(Some("9"), None), "unknown");
    }

    #[test]
    fn sacct_is_asked_only_about_ended_arrays() {
        let queue: HashMap<String, String> = [("7_1".into(), "RUNNING".into())].into();
        let mut t9 = task(0, 1, 0, 0);
        t9.array_job_id = "9".into();
        let tasks = [
            task(0, 1, 1, 0), // done
            task(1, 1, 0, 0), // in squeue
            task(2, 1, 0, 0), // shard waiting
            task(3, 1, 0, 0), // ended
            task(4, 1, 0, 0), // ended, same array
            t9,
        ];
        assert_eq!(
            ended_arrays(&tasks, Some(&queue), &keys(&["7_2"])),
            ["7", "9"]
        );
        assert!(ended_arrays(&tasks, None, &keys(&[])).is_empty());
    }
}
