//! `ribbon slurm submit|task|merge|status`: a campaign as SLURM job arrays,
//! one shard database per task, merged back (see [`crate::slurm`]).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::campaign::enqueue_sweep;
use super::{table, DbArg, InputError};
use crate::queue::{self, DEFAULT_MAX_ATTEMPTS};
use crate::runner;
use crate::slurm::{merge, status, submit, task};
use crate::store;

/// Arguments of `ribbon slurm`.
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmArgs {
    /// The step.
    #[command(subcommand)]
    pub command: SlurmCommand,
}

/// `ribbon slurm` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum SlurmCommand {
    /// Enqueue a sweep, assign its pending jobs to array tasks, sbatch the arrays and a merge job.
    Submit(SubmitArgs),
    /// Run one array task's jobs into its shard (what the array scripts run).
    Task(TaskArgs),
    /// Merge the finished shards into the campaign database (what the merge job runs).
    Merge(MergeArgs),
    /// Pending / running / done / failed per array task.
    Status(SlurmStatusArgs),
}

/// Arguments of `ribbon slurm submit`.
#[derive(Debug, Clone, clap::Args)]
#[command(
    after_help = "Examples:\n  ribbon slurm submit sweeps/paper.toml --db paper.sqlite --partition compute --time 04:00:00\n  ribbon slurm submit sweeps/paper.toml --db paper.sqlite --dry-run\n  ribbon slurm submit sweeps/paper.toml --db paper.sqlite --resubmit-failed"
)]
pub struct SubmitArgs {
    /// Sweep file (TOML; see SWEEPS.md).
    pub sweep: PathBuf,
    #[command(flatten)]
    pub db: DbArg,
    /// SLURM partition (default: the cluster's default partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit of each array task (and of the merge job): HH:MM:SS, D-HH:MM:SS, MM.
    #[arg(long, value_name = "HH:MM:SS")]
    pub time: Option<String>,
    /// CPUs of each array task; the task runs that many jobs at once.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Most tasks per array [default: MaxArraySize from `scontrol show config`]; more tasks are split into several arrays.
    #[arg(long, value_name = "N")]
    pub max_array_size: Option<usize>,
    /// Most tasks of one array running at once (`--array=...%N`).
    #[arg(long, value_name = "N")]
    pub concurrent: Option<usize>,
    /// Jobs per array task (each task is one shard).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub jobs_per_task: usize,
    /// Write the scripts and print them; submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Also resubmit the jobs of tasks that ended without finishing them (failed, timed out, cancelled).
    #[arg(long)]
    pub resubmit_failed: bool,
    /// Requeue the campaign's failed jobs (simulation errors) first, so they are submitted again.
    #[arg(long)]
    pub retry_failed: bool,
}

/// Arguments of `ribbon slurm task`.
#[derive(Debug, Clone, clap::Args)]
pub struct TaskArgs {
    /// The array's assignment file (`DB.slurm/sub-NNNN/array-K.json`).
    #[arg(long, value_name = "FILE")]
    pub assignment: PathBuf,
    /// Which task of the array (`$SLURM_ARRAY_TASK_ID`).
    #[arg(long, value_name = "I")]
    pub task_index: usize,
    /// Worker threads (`$SLURM_CPUS_PER_TASK`).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub workers: usize,
}

/// Arguments of `ribbon slurm merge`.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// Print machine-readable JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `ribbon slurm status`.
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmStatusArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// Only this campaign's submissions.
    #[arg(long, value_name = "NAME")]
    pub campaign: Option<String>,
    /// List every task (default: the tasks not done, when there are more than 20).
    #[arg(long)]
    pub all: bool,
    /// Print machine-readable JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run `ribbon slurm ...`.
pub fn run(args: &SlurmArgs) -> anyhow::Result<ExitCode> {
    match &args.command {
        SlurmCommand::Submit(a) => run_submit(a),
        SlurmCommand::Task(a) => run_task(a),
        SlurmCommand::Merge(a) => run_merge(a),
        SlurmCommand::Status(a) => run_status(a),
    }
}

fn run_submit(a: &SubmitArgs) -> anyhow::Result<ExitCode> {
    if a.cpus_per_task == 0 {
        return Err(InputError("--cpus-per-task must be at least 1".into()).into());
    }
    if a.jobs_per_task == 0 {
        return Err(InputError("--jobs-per-task must be at least 1".into()).into());
    }
    if a.max_array_size == Some(0) {
        return Err(InputError("--max-array-size must be at least 1".into()).into());
    }
    if a.concurrent == Some(0) {
        return Err(InputError("--concurrent must be at least 1".into()).into());
    }
    if let Some(t) = &a.time {
        if !submit::check_time(t) {
            return Err(InputError(format!(
                "--time {t}: expected a SLURM time limit such as 04:00:00, 1-12:00:00 or 90 (minutes)"
            ))
            .into());
        }
    }
    let e = enqueue_sweep(&a.sweep, &a.db.db, DEFAULT_MAX_ATTEMPTS, a.retry_failed)?;
    let ribbon = match std::env::var_os("RIBBON_BIN") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => std::env::current_exe()?,
    };
    let counts = queue::status(&e.conn, Some(&e.sweep.campaign))?.counts;
    eprintln!(
        "campaign `{}` in {}: {} jobs ({} new{}), {} done, {} failed, {} queued",
        e.sweep.campaign,
        a.db.db.display(),
        e.report.jobs,
        e.report.inserted,
        e.retried_note(),
        counts.done,
        counts.failed,
        counts.queued
    );
    let opts = submit::SubmitOptions {
        db: a.db.db.clone(),
        campaign: e.sweep.campaign.clone(),
        partition: a.partition.clone(),
        time: a.time.clone(),
        cpus_per_task: a.cpus_per_task,
        max_array_size: a.max_array_size,
        concurrent: a.concurrent,
        jobs_per_task: a.jobs_per_task,
        dry_run: a.dry_run,
        resubmit_failed: a.resubmit_failed,
        ribbon,
    };
    let r = submit::submit(&e.conn, &opts)?;
    if r.jobs == 0 {
        let mut why = String::from("nothing to submit");
        if r.in_ended_tasks > 0 {
            why.push_str(&format!(
                ": {} queued jobs belong to earlier tasks (`ribbon slurm status --db {}`; `--resubmit-failed` resubmits those of tasks that ended)",
                r.in_ended_tasks,
                a.db.db.display()
            ));
        } else if r.held_by_live_tasks > 0 {
            why.push_str(&format!(
                ": {} queued jobs are held by tasks still pending, running or waiting for a merge",
                r.held_by_live_tasks
            ));
        } else if counts.failed > 0 && !a.retry_failed {
            why.push_str(&format!(
                ": {} failed jobs (`--retry-failed` requeues them)",
                counts.failed
            ));
        }
        eprintln!("{why}");
        return Ok(ExitCode::SUCCESS);
    }
    if a.dry_run {
        for arr in &r.arrays {
            println!("# {}", arr.script.display());
            println!("{}", std::fs::read_to_string(&arr.script)?);
        }
        println!("# {}", r.merge_script.display());
        println!("{}", std::fs::read_to_string(&r.merge_script)?);
        println!("# commands (not run: --dry-run):");
        for c in &r.commands {
            println!("{c}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let tasks: usize = r.arrays.iter().map(|x| x.tasks).sum();
    let ids: Vec<&str> = r
        .arrays
        .iter()
        .filter_map(|x| x.job_id.as_deref())
        .collect();
    println!(
        "submission {}: {} jobs in {tasks} tasks, {} array{} ({}); merge job {}{}",
        r.submission,
        r.jobs,
        r.arrays.len(),
        if r.arrays.len() == 1 { "" } else { "s" },
        ids.join(", "),
        r.merge_job_id.as_deref().unwrap_or("-"),
        if r.held_by_live_tasks > 0 {
            format!("; {} jobs left to live tasks", r.held_by_live_tasks)
        } else {
            String::new()
        }
    );
    println!("scripts in {}", r.dir.display());
    Ok(ExitCode::SUCCESS)
}

fn run_task(a: &TaskArgs) -> anyhow::Result<ExitCode> {
    if a.workers == 0 {
        return Err(InputError("--workers must be at least 1".into()).into());
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "signal: stopping; the running jobs stay queued, the shard keeps what is done"
            );
        })?;
    }
    let opts = task::TaskOptions {
        assignment: a.assignment.clone(),
        task_index: a.task_index,
        workers: a.workers,
        lease: runner::DEFAULT_LEASE,
        simulate: runner::simulate_sample,
    };
    let out = task::run_task(&opts, stop)?;
    if out.summary.interrupted {
        return Ok(ExitCode::from(130));
    }
    if out.summary.failed > 0 {
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn run_merge(a: &MergeArgs) -> anyhow::Result<ExitCode> {
    let started = std::time::Instant::now();
    let json = a.json;
    let report = merge::merge(&a.db.db, |m| {
        if !json {
            if m.already {
                eprintln!("{}: merged before; nothing changed", m.file);
            } else {
                eprintln!(
                    "{}: {} jobs, {} newly done{}{}",
                    m.file,
                    m.jobs,
                    m.merged,
                    if m.failed > 0 {
                        format!(", {} failed", m.failed)
                    } else {
                        String::new()
                    },
                    if m.unfinished > 0 {
                        format!(", {} not finished (left queued)", m.unfinished)
                    } else {
                        String::new()
                    }
                );
            }
        }
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for (file, why) in &report.left {
            eprintln!("{file}: {why}");
        }
        let fresh = report.shards.iter().filter(|s| !s.already).count();
        println!(
            "merged {fresh} shards ({} jobs newly done, {} shards merged before) in {:.2} s; {} files left in shards/",
            report.merged_jobs(),
            report.shards.len() - fresh,
            started.elapsed().as_secs_f64(),
            report.left.len()
        );
    }
    if report.errors > 0 {
        eprintln!("{} shards could not be merged (see above)", report.errors);
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn run_status(a: &SlurmStatusArgs) -> anyhow::Result<ExitCode> {
    let conn = store::open_read_only(&a.db.db)?;
    let st = status::slurm_status(&conn, &a.db.db, a.campaign.as_deref())?;
    let q = queue::status(&conn, a.campaign.as_deref())?;
    if a.json {
        let v = serde_json::json!({ "jobs": q.counts, "slurm": st });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let c = &q.counts;
    println!(
        "database {}: {} jobs, {} done, {} failed, {} queued, {} running (local)",
        a.db.db.display(),
        c.total,
        c.done,
        c.failed,
        c.queued,
        c.running
    );
    if st.tasks.is_empty() {
        println!(
            "no SLURM submissions (`ribbon slurm submit SWEEP --db {}`)",
            a.db.db.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let counts: Vec<String> = st.counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("array tasks: {} ({})", st.tasks.len(), counts.join(", "));
    for m in &st.merge_jobs {
        println!(
            "submission {}: merge job {} {}",
            m.submission,
            m.job_id.as_deref().unwrap_or("-"),
            m.state
        );
    }
    if let Some(e) = &st.squeue_error {
        println!("squeue failed: {e}");
    }
    if !st.sacct && st.tasks.iter().any(|t| t.state == "failed") {
        println!(
            "sacct gave nothing (accounting disabled?): ended tasks are judged by their shards"
        );
    }
    let show_all = a.all || st.tasks.len() <= 20;
    let rows: Vec<Vec<String>> = st
        .tasks
        .iter()
        .filter(|t| show_all || t.state != "done")
        .map(|t| {
            vec![
                t.submission.to_string(),
                format!("{}_{}", t.array_job_id, t.array_task_id),
                t.jobs.to_string(),
                t.done.to_string(),
                t.state.clone(),
                t.note.clone(),
            ]
        })
        .collect();
    if !rows.is_empty() {
        println!();
        print!(
            "{}",
            table(
                &["sub", "task", "jobs", "done", "state", "note"],
                &rows,
                &[true, false, true, true, false, false]
            )
        );
    }
    if !st.unmerged_shards.is_empty() {
        println!(
            "\n{} shards waiting for `ribbon slurm merge --db {}`",
            st.unmerged_shards.len(),
            a.db.db.display()
        );
    }
    let failed = st.counts.get("failed").copied().unwrap_or(0);
    if failed > 0 {
        println!(
            "{failed} tasks failed: `ribbon slurm submit SWEEP --db {} --resubmit-failed` resubmits their unfinished jobs",
            a.db.db.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
