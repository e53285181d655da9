//! `ribbon slurm task`: run one array task's jobs into its own shard.
//!
//! The task reads its jobs from the assignment file (never the campaign
//! database), creates a fresh shard database with [`store::open`], enqueues
//! them there with [`queue::enqueue`] (same ids, checked against the
//! parameters' hash), writes the `shard_info` row, and runs them with the
//! ordinary [`runner`]. SIGTERM (what SLURM sends at the time limit and on
//! `scancel`, before SIGKILL) stops the runner as Ctrl-C stops `ribbon run`:
//! the running jobs are given back, the shard is marked `interrupted` and
//! still finalised, so the jobs it finished are merged and the others stay
//! queued in the campaign for `ribbon slurm submit --resubmit-failed`. A
//! task killed outright leaves only its `.partial` file (or nothing, on
//! node-local scratch).
//!
//! Finalising: the WAL is checkpointed into the file and the journal mode
//! set back to DELETE (one self-contained file), the file is copied from
//! scratch to `shards/NAME.partial` and renamed to `shards/NAME` (atomic on
//! one filesystem), and the folder is synced.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context};
use rusqlite::params;

use super::{host, now, remove_db_files, shard_name, ArrayAssignment, AssignedJob};
use crate::queue::{self, EnqueueOptions};
use crate::runner::{self, ProgressMode, RunOptions, RunSummary};
use crate::store;
use crate::sweep::{self, Job, Sweep};

/// What a task is to do.
#[derive(Debug, Clone)]
pub struct TaskOptions {
    /// The assignment file.
    pub assignment: PathBuf,
    /// `SLURM_ARRAY_TASK_ID`: which task of the array.
    pub task_index: usize,
    /// Worker threads.
    pub workers: usize,
    /// Lease of a claimed job inside the shard.
    pub lease: Duration,
    /// The simulation (tests may put a stub here).
    pub simulate: runner::Simulate,
}

/// What a task did.
#[derive(Debug, Clone)]
pub struct TaskOutcome {
    /// The shard, at its final name.
    pub shard: PathBuf,
    /// Jobs in the shard.
    pub jobs: usize,
    /// The runner's summary.
    pub summary: RunSummary,
}

/// SLURM variables of the running task (None outside SLURM).
struct SlurmEnv {
    job_id: Option<String>,
    array_job_id: Option<String>,
    array_task_id: Option<u32>,
}

impl SlurmEnv {
    fn current() -> Self {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        SlurmEnv {
            job_id: var("SLURM_JOB_ID"),
            array_job_id: var("SLURM_ARRAY_JOB_ID"),
            array_task_id: var("SLURM_ARRAY_TASK_ID").and_then(|v| v.parse().ok()),
        }
    }
}

/// Node-local scratch: `$SLURM_TMPDIR`, else `$TMPDIR`, if it is a folder.
fn scratch_dir() -> Option<PathBuf> {
    ["SLURM_TMPDIR", "TMPDIR"]
        .iter()
        .filter_map(std::env::var_os)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .find(|p| p.is_dir())
}

fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let mut s = p.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// Run the task; `stop` is raised by SIGTERM / Ctrl-C (see `cli::slurm`).
pub fn run_task(opts: &TaskOptions, stop: Arc<AtomicBool>) -> anyhow::Result<TaskOutcome> {
    let a = ArrayAssignment::read(&opts.assignment)?;
    let jobs = task_jobs(opts, &a)?;
    let env = SlurmEnv::current();
    let global = a.first_task + opts.task_index;
    let name = shard_name(
        env.array_job_id.as_deref(),
        env.array_task_id,
        a.submission,
        global,
    );
    let paths = ShardPaths::new(&a.campaign_dir, &name)?;
    let work = &paths.work;
    remove_db_files(work);
    eprintln!(
        "ribbon slurm task: campaign `{}`, submission {}, task {global} ({} jobs) into {}",
        a.campaign,
        a.submission,
        jobs.len(),
        work.display()
    );
    let sub_sweep = shard_sweep(opts, &a, jobs, global);
    let conn = create_shard(work, &sub_sweep, &a, global, &env)?;
    let run_opts = RunOptions {
        workers: opts.workers.max(1),
        lease: opts.lease,
        progress: ProgressMode::auto(),
        simulate: opts.simulate,
    };
    let summary = runner::run(conn, &a.campaign, &run_opts, stop.clone())?;
    let interrupted = summary.interrupted || stop.load(Ordering::SeqCst);
    seal_shard(work, interrupted)?;
    paths.publish()?;
    eprintln!(
        "ribbon slurm task: {} done, {} failed{} -> {}",
        summary.done,
        summary.failed,
        if interrupted {
            ", interrupted (the other jobs stay queued)"
        } else {
            ""
        },
        paths.final_path.display()
    );
    Ok(TaskOutcome {
        shard: paths.final_path,
        jobs: jobs.len(),
        summary,
    })
}

/// The jobs of task `opts.task_index`, each checked against its parameters'
/// hash (an assignment edited by hand would store results under wrong ids).
fn task_jobs<'a>(opts: &TaskOptions, a: &'a ArrayAssignment) -> anyhow::Result<&'a [AssignedJob]> {
    let Some(jobs) = a.tasks.get(opts.task_index) else {
        bail!(
            "task index {} is out of range: the assignment {} has {} tasks",
            opts.task_index,
            opts.assignment.display(),
            a.tasks.len()
        );
    };
    for j in jobs {
        let id = sweep::job_id(&j.params);
        if id != j.id {
            bail!(
                "assignment {}: job {} has parameters whose id is {id}",
                opts.assignment.display(),
                j.id
            );
        }
    }
    Ok(jobs)
}

/// Where a task's shard lives: written at `work` (node-local scratch, or
/// `partial` itself), copied to `partial`, renamed to `final_path`.
struct ShardPaths {
    /// The campaign's `shards/` folder (created).
    shards: PathBuf,
    /// `shards/NAME`: the only name a merge reads.
    final_path: PathBuf,
    /// `shards/NAME.partial`.
    partial: PathBuf,
    /// The database the runner writes.
    work: PathBuf,
}

impl ShardPaths {
    /// The paths of shard `name` of the campaign folder `campaign_dir`,
    /// creating its `shards/`.
    fn new(campaign_dir: &Path, name: &str) -> anyhow::Result<Self> {
        let shards = campaign_dir.join("shards");
        std::fs::create_dir_all(&shards)
            .with_context(|| format!("creating {}", shards.display()))?;
        let final_path = shards.join(name);
        let partial = with_suffix(&final_path, ".partial");
        let work = match scratch_dir() {
            Some(d) => d.join(format!("ribbon-{}-{}", std::process::id(), name)),
            None => partial.clone(),
        };
        Ok(ShardPaths {
            shards,
            final_path,
            partial,
            work,
        })
    }

    /// Copy the sealed shard from scratch to `.partial`, rename it to its
    /// final name (atomic on one filesystem), sync the folder, and clear
    /// the scratch copy.
    fn publish(&self) -> anyhow::Result<()> {
        let (work, partial, final_path) = (&self.work, &self.partial, &self.final_path);
        if work != partial {
            remove_db_files(partial);
            std::fs::copy(work, partial)
                .with_context(|| format!("copying {} to {}", work.display(), partial.display()))?;
            File::open(partial)?.sync_all()?;
        }
        std::fs::rename(partial, final_path).with_context(|| {
            format!("renaming {} to {}", partial.display(), final_path.display())
        })?;
        if let Ok(d) = File::open(&self.shards) {
            let _ = d.sync_all();
        }
        if work != partial {
            remove_db_files(work);
        }
        Ok(())
    }
}

/// The task's jobs as the sweep of its shard: the campaign's name, the
/// assignment as its file.
fn shard_sweep(
    opts: &TaskOptions,
    a: &ArrayAssignment,
    jobs: &[AssignedJob],
    global: usize,
) -> Sweep {
    Sweep {
        path: opts.assignment.clone(),
        campaign: a.campaign.clone(),
        description: Some(format!(
            "shard of submission {} task {global}",
            a.submission
        )),
        source: String::new(),
        jobs: jobs
            .iter()
            .map(|j| Job {
                id: j.id.clone(),
                params: j.params.clone(),
            })
            .collect(),
    }
}

/// A fresh shard database at `work` with the task's jobs enqueued
/// (`sub_sweep`) and its `shard_info` row.
fn create_shard(
    work: &Path,
    sub_sweep: &Sweep,
    a: &ArrayAssignment,
    global: usize,
    env: &SlurmEnv,
) -> anyhow::Result<rusqlite::Connection> {
    let conn = store::open(work)?;
    queue::enqueue(&conn, sub_sweep, &EnqueueOptions::default())?;
    conn.execute(
        "INSERT INTO shard_info (id, campaign, submission_id, task, slurm_job_id, array_job_id,
             array_task_id, host, started_at)
         VALUES (1, ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
        params![
            a.campaign,
            a.submission,
            global as i64,
            env.job_id,
            env.array_job_id,
            env.array_task_id,
            host(),
            now()
        ],
    )?;
    Ok(conn)
}

/// Record the end in `shard_info` and make the shard one self-contained
/// file: WAL checkpointed into it, journal mode back to DELETE.
fn seal_shard(work: &Path, interrupted: bool) -> anyhow::Result<()> {
    let conn = store::open(work)?;
    conn.execute(
        "UPDATE shard_info SET finished_at = ?1, interrupted = ?2 WHERE id = 1",
        params![now(), interrupted],
    )?;
    conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
    let mode: String = conn.query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("delete") {
        bail!("could not take shard {} out of WAL mode", work.display());
    }
    Ok(())
}
