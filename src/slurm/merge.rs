//! `ribbon slurm merge`: fold finished shards into the campaign database.
//!
//! Each `shards/task-*.sqlite` is attached in turn and merged in one
//! `BEGIN IMMEDIATE` transaction:
//!
//! - a shard whose SHA-256 is already in `shards` was merged before: nothing
//!   changes (it is moved to `shards/merged/` if it is still in `shards/`);
//! - the jobs `done` in the shard and not `done` in the campaign get the
//!   shard's rows of every per-job result table (`samples`, `profiles`,
//!   `stress_points`, `results`; the columns are read from the schema, so a
//!   later migration's columns come along), after any stale rows of an
//!   unfinished local attempt are dropped; their attempts are appended
//!   (renumbered after the campaign's own), and they are marked `done`.
//!   A job already done in the campaign is left as it is (the first result
//!   wins: the job id keys the merge, results are a function of it);
//! - the jobs `failed` in the shard (a simulation error, deterministic) and
//!   `queued` or `failed` in the campaign get the steps they stored before
//!   failing and their attempts, and are marked `failed` with the shard's
//!   reason (`ribbon slurm submit --retry-failed` requeues them);
//! - the jobs neither done nor failed in the shard (the task was stopped)
//!   stay as they are, queued, for `--resubmit-failed`;
//! - one `shards` row (file, hash, size, SLURM job/array ids from the
//!   shard's `shard_info`, counts, `merged_at`) and one `shard_jobs` row per
//!   job newly done record where each result came from.
//!
//! After the commit the file is moved to `shards/merged/`. A `.partial`
//! file (a task still running, or killed) is left where it is, with a
//! message, as is any file that cannot be read as a shard.

use std::collections::HashSet;
use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;
use sha2::{Digest, Sha256};

use super::{now, CampaignDir};
use crate::store::{self, SCHEMA_VERSION};

/// Per-job tables copied from a shard for each job it finished.
pub const RESULT_TABLES: &[&str] = &["samples", "profiles", "stress_points", "results"];

/// What one shard's merge did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ShardMerge {
    /// File name.
    pub file: String,
    /// Jobs in the shard.
    pub jobs: u64,
    /// Done in the shard.
    pub done: u64,
    /// Newly done in the campaign.
    pub merged: u64,
    /// Failed in the shard (and recorded as failed in the campaign).
    pub failed: u64,
    /// Neither done nor failed (the task was stopped).
    pub unfinished: u64,
    /// The shard had been merged before (nothing changed).
    pub already: bool,
}

/// What [`merge`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MergeReport {
    /// Shards merged (or found merged before), in file-name order.
    pub shards: Vec<ShardMerge>,
    /// Files left in `shards/` with why (partial, unreadable).
    pub left: Vec<(String, String)>,
    /// Of those, how many could not be merged (an error, not a partial file).
    pub errors: usize,
}

impl MergeReport {
    /// Jobs newly done in the campaign.
    pub fn merged_jobs(&self) -> u64 {
        self.shards.iter().map(|s| s.merged).sum()
    }
}

/// SHA-256 (hex) and size of a file.
pub fn file_digest(path: &Path) -> std::io::Result<(String, u64)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut size = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        size += n as u64;
        h.update(&buf[..n]);
    }
    let hex: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    Ok((hex, size))
}

/// Merge every finished shard of the database at `db` (see the module
/// docs). `on_shard` is called after each, for progress lines.
pub fn merge(db: &Path, mut on_shard: impl FnMut(&ShardMerge)) -> anyhow::Result<MergeReport> {
    let dir = CampaignDir::of_db(db);
    let conn = store::open(db)?;
    tune_for_merge(&conn)?;
    let mut report = MergeReport::default();
    let shards = dir.shards();
    let Ok(entries) = std::fs::read_dir(&shards) else {
        return Ok(report);
    };
    let mut files: Vec<(String, PathBuf)> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .collect();
    files.sort();
    for (name, path) in files {
        if name.ends_with(".sqlite.partial") {
            report.left.push((
                name,
                "partial: its task is still running, or was killed before it finished (left where it is)"
                    .into(),
            ));
            continue;
        }
        if !name.ends_with(".sqlite") {
            continue;
        }
        match merge_shard(&conn, &path, &name) {
            Ok(m) => {
                move_to_merged(&dir, &path, &name)?;
                on_shard(&m);
                report.shards.push(m);
            }
            Err(e) => {
                report.errors += 1;
                report.left.push((name, format!("not merged: {e:#}")));
            }
        }
    }
    Ok(report)
}

/// A merge inserts each job's rows at a random place of the big tables (job
/// ids are hashes): with SQLite's default 2 MB page cache almost every page
/// is read back from disk and written to the WAL many times over, so the
/// merge connection gets a large cache, in-memory temp tables and a larger
/// WAL before each checkpoint. Commits stay one per shard.
fn tune_for_merge(conn: &Connection) -> rusqlite::Result<()> {
    conn.pragma_update(None, "cache_size", -(MERGE_CACHE_KIB as i64))?;
    conn.pragma_update(None, "temp_store", "MEMORY")?;
    conn.query_row("PRAGMA wal_autocheckpoint = 16384", [], |_| Ok(()))?;
    Ok(())
}

/// Page cache of the merge connection, in KiB (well under the memory a
/// one-CPU merge job gets on a typical cluster).
pub const MERGE_CACHE_KIB: u64 = 128 * 1024;

fn move_to_merged(dir: &CampaignDir, path: &Path, name: &str) -> anyhow::Result<()> {
    let merged = dir.merged();
    std::fs::create_dir_all(&merged).with_context(|| format!("creating {}", merged.display()))?;
    let mut dest = merged.join(name);
    let mut n = 1;
    while dest.exists() {
        dest = merged.join(format!("{name}.{n}"));
        n += 1;
    }
    match std::fs::rename(path, &dest) {
        Ok(()) => Ok(()),
        // Another merge moved it first.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => {
            Err(e).with_context(|| format!("moving {} to {}", path.display(), dest.display()))
        }
    }
}

/// Columns of `table` in the main database, in order, that the shard's
/// table has too (a shard of an older ribbon may lack a later migration's).
fn shared_columns(conn: &Connection, table: &str) -> anyhow::Result<Vec<String>> {
    let theirs: HashSet<String> = table_columns(conn, "shard", table)?.into_iter().collect();
    Ok(table_columns(conn, "main", table)?
        .into_iter()
        .filter(|c| theirs.contains(c))
        .collect())
}

/// Columns of `schema.table`, in order.
fn table_columns(conn: &Connection, schema: &str, table: &str) -> anyhow::Result<Vec<String>> {
    let mut stmt = conn.prepare(&format!("PRAGMA {schema}.table_info({table})"))?;
    let cols = stmt
        .query_map([], |r| r.get::<_, String>(1))?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(cols)
}

/// Attach, merge in one transaction, detach.
fn merge_shard(conn: &Connection, path: &Path, name: &str) -> anyhow::Result<ShardMerge> {
    let (sha, size) = file_digest(path).with_context(|| format!("reading {}", path.display()))?;
    conn.execute(
        "ATTACH DATABASE ?1 AS shard",
        [path.to_string_lossy().as_ref()],
    )?;
    let r = (|| {
        let version: i64 = conn.query_row("PRAGMA shard.user_version", [], |r| r.get(0))?;
        if version != SCHEMA_VERSION as i64 {
            bail!("it has schema version {version}, this ribbon merges version {SCHEMA_VERSION}");
        }
        conn.execute_batch("BEGIN IMMEDIATE")?;
        match merge_attached(conn, name, &sha, size) {
            Ok(m) => {
                conn.execute_batch("COMMIT")?;
                Ok(m)
            }
            Err(e) => {
                let _ = conn.execute_batch("ROLLBACK");
                Err(e)
            }
        }
    })();
    conn.execute_batch("DETACH DATABASE shard")?;
    r
}

/// The shard's `shard_info` row: which task wrote it, where and when.
#[derive(Default)]
struct Info {
    campaign: String,
    submission: Option<i64>,
    task: Option<i64>,
    slurm_job_id: Option<String>,
    array_job_id: Option<String>,
    array_task_id: Option<i64>,
    host: Option<String>,
    started_at: Option<f64>,
    finished_at: Option<f64>,
    interrupted: bool,
}

/// The merge of the attached shard, inside the caller's transaction (see
/// the module docs for what each step does and why).
fn merge_attached(
    conn: &Connection,
    name: &str,
    sha: &str,
    size: u64,
) -> anyhow::Result<ShardMerge> {
    let mut m = shard_counts(conn, name)?;
    let before: Option<i64> = conn
        .query_row("SELECT id FROM main.shards WHERE sha256 = ?1", [sha], |r| {
            r.get(0)
        })
        .optional()?;
    if before.is_some() {
        m.already = true;
        return Ok(m);
    }
    let info = shard_info(conn)?;
    let now = now();
    stage_jobs(conn)?;
    m.merged = count(conn, "SELECT count(*) FROM temp.merge_done")?;
    let missing = count(
        conn,
        "SELECT count(*) FROM shard.jobs s WHERE NOT EXISTS (SELECT 1 FROM main.jobs m WHERE m.id = s.id)",
    )?;
    if missing > 0 {
        bail!(
            "{missing} of its jobs are not in this database: it belongs to another campaign database"
        );
    }
    let shard_id = record_shard(conn, &m, sha, size, &info, now)?;
    copy_results(conn)?;
    copy_attempts(conn, name, now)?;
    mark_jobs(conn, shard_id, now)?;
    Ok(m)
}

/// A `count(*)` query.
fn count(conn: &Connection, sql: &str) -> rusqlite::Result<u64> {
    conn.query_row(sql, [], |r| r.get::<_, i64>(0))
        .map(|n| n as u64)
}

/// The shard's jobs by state; `merged` is filled in later.
fn shard_counts(conn: &Connection, name: &str) -> rusqlite::Result<ShardMerge> {
    let jobs = count(conn, "SELECT count(*) FROM shard.jobs")?;
    let done = count(conn, "SELECT count(*) FROM shard.jobs WHERE state = 'done'")?;
    let failed = count(
        conn,
        "SELECT count(*) FROM shard.jobs WHERE state = 'failed'",
    )?;
    Ok(ShardMerge {
        file: name.to_string(),
        jobs,
        done,
        merged: 0,
        failed,
        unfinished: jobs - done - failed,
        already: false,
    })
}

/// The shard's `shard_info`; an error for a database `ribbon slurm task`
/// did not write.
fn shard_info(conn: &Connection) -> anyhow::Result<Info> {
    conn.query_row(
        "SELECT campaign, submission_id, task, slurm_job_id, array_job_id, array_task_id,
                host, started_at, finished_at, interrupted FROM shard.shard_info WHERE id = 1",
        [],
        |r| {
            Ok(Info {
                campaign: r.get(0)?,
                submission: r.get(1)?,
                task: r.get(2)?,
                slurm_job_id: r.get(3)?,
                array_job_id: r.get(4)?,
                array_task_id: r.get(5)?,
                host: r.get(6)?,
                started_at: r.get(7)?,
                finished_at: r.get(8)?,
                interrupted: r.get(9)?,
            })
        },
    )
    .optional()?
    .context("it has no shard_info row: not a shard written by `ribbon slurm task`")
}

/// Fill `temp.merge_done` and `temp.merge_failed`: the jobs this shard
/// finishes or fails, with the attempt-number shift that puts their shard
/// attempts after the campaign's own.
fn stage_jobs(conn: &Connection) -> rusqlite::Result<()> {
    conn.execute_batch(
        "CREATE TEMP TABLE IF NOT EXISTS merge_done (id TEXT PRIMARY KEY, shift INTEGER NOT NULL,
             attempts INTEGER NOT NULL) STRICT;
         CREATE TEMP TABLE IF NOT EXISTS merge_failed (id TEXT PRIMARY KEY, shift INTEGER NOT NULL,
             attempts INTEGER NOT NULL, error TEXT) STRICT;
         DELETE FROM temp.merge_done;
         DELETE FROM temp.merge_failed;
         INSERT INTO temp.merge_done (id, shift, attempts)
         SELECT s.id, COALESCE((SELECT max(a.attempt) FROM main.attempts a WHERE a.job_id = s.id), 0),
                s.attempts
           FROM shard.jobs s JOIN main.jobs m ON m.id = s.id
          WHERE s.state = 'done' AND m.state <> 'done';
         INSERT INTO temp.merge_failed (id, shift, attempts, error)
         SELECT s.id, COALESCE((SELECT max(a.attempt) FROM main.attempts a WHERE a.job_id = s.id), 0),
                s.attempts, s.last_error
           FROM shard.jobs s JOIN main.jobs m ON m.id = s.id
          WHERE s.state = 'failed' AND m.state IN ('queued', 'failed');",
    )
}

/// The `shards` row of this merge; returns its id.
fn record_shard(
    conn: &Connection,
    m: &ShardMerge,
    sha: &str,
    size: u64,
    info: &Info,
    now: f64,
) -> rusqlite::Result<i64> {
    conn.execute(
        "INSERT INTO main.shards (file, sha256, size, campaign, submission_id, task, slurm_job_id,
             array_job_id, array_task_id, host, interrupted, jobs, jobs_done, jobs_merged,
             jobs_failed, started_at, finished_at, merged_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18)",
        params![
            m.file,
            sha,
            size as i64,
            info.campaign,
            info.submission,
            info.task,
            info.slurm_job_id,
            info.array_job_id,
            info.array_task_id,
            info.host,
            info.interrupted,
            m.jobs as i64,
            m.done as i64,
            m.merged as i64,
            m.failed as i64,
            info.started_at,
            info.finished_at,
            now
        ],
    )?;
    Ok(conn.last_insert_rowid())
}

/// Stale rows of an unfinished local attempt dropped, then the shard's
/// rows copied: the whole result of a done job, the steps a failed job
/// stored before failing (as a local run keeps them).
fn copy_results(conn: &Connection) -> anyhow::Result<()> {
    for tmp in ["merge_done", "merge_failed"] {
        for table in RESULT_TABLES.iter().chain(&["checkpoints"]) {
            conn.execute(
                &format!("DELETE FROM main.{table} WHERE job_id IN (SELECT id FROM temp.{tmp})"),
                [],
            )?;
        }
        for table in RESULT_TABLES {
            let list = shared_columns(conn, table)?.join(", ");
            conn.execute(
                &format!(
                    "INSERT INTO main.{table} ({list}) SELECT {list} FROM shard.{table}
                      WHERE job_id IN (SELECT id FROM temp.{tmp})"
                ),
                [],
            )?;
        }
    }
    Ok(())
}

/// An unfinished campaign attempt (a local run holding the job) is closed;
/// the shard's attempts follow the campaign's own.
fn copy_attempts(conn: &Connection, name: &str, now: f64) -> rusqlite::Result<()> {
    conn.execute(
        "UPDATE main.attempts SET ended_at = ?1, outcome = 'interrupted',
                error = 'superseded by the result of shard ' || ?2
          WHERE ended_at IS NULL AND job_id IN (SELECT id FROM temp.merge_done)",
        params![now, name],
    )?;
    for tmp in ["merge_done", "merge_failed"] {
        conn.execute(
            &format!(
                "INSERT INTO main.attempts (job_id, attempt, version, git_commit, host, pid,
                     started_at, ended_at, outcome, error)
                 SELECT a.job_id, a.attempt + d.shift, a.version, a.git_commit, a.host, a.pid,
                        a.started_at, a.ended_at, a.outcome, a.error
                   FROM shard.attempts a JOIN temp.{tmp} d ON d.id = a.job_id"
            ),
            [],
        )?;
    }
    Ok(())
}

/// The staged jobs marked `done` or `failed` in the campaign, and each newly
/// done job's `shard_jobs` row pointing at shard `shard_id`.
fn mark_jobs(conn: &Connection, shard_id: i64, now: f64) -> rusqlite::Result<()> {
    conn.execute(
        "UPDATE main.jobs SET state = 'done', lease_token = NULL, lease_expires_at = NULL,
                last_error = NULL, updated_at = ?1,
                attempts = attempts + (SELECT d.attempts FROM temp.merge_done d WHERE d.id = jobs.id)
          WHERE id IN (SELECT id FROM temp.merge_done)",
        [now],
    )?;
    conn.execute(
        "UPDATE main.jobs SET state = 'failed', last_error = f.error, updated_at = ?1
           FROM temp.merge_failed f WHERE f.id = jobs.id",
        [now],
    )?;
    conn.execute(
        "INSERT INTO main.shard_jobs (job_id, shard_id) SELECT id, ?1 FROM temp.merge_done WHERE true
             ON CONFLICT (job_id) DO UPDATE SET shard_id = excluded.shard_id",
        [shard_id],
    )?;
    Ok(())
}
