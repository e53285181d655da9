//! `ribbon run SWEEP`: enqueue a sweep (idempotently) and run its jobs until
//! none is left to claim. Ctrl-C or SIGTERM stops claiming, gives the
//! running jobs back to the queue and exits within moments; a second Ctrl-C
//! exits at once. Running the same command again resumes.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use super::campaign::{check_max_attempts, enqueue_sweep};
use super::{human_duration, DbArg, InputError};
use crate::queue::{self, DEFAULT_MAX_ATTEMPTS};
use crate::runner::{self, ProgressMode, RunOptions};
use crate::store;

/// Arguments of `ribbon run`.
#[derive(Debug, Clone, clap::Args)]
#[command(
    after_help = "Examples:\n  ribbon run sweeps/demo.toml\n  ribbon run sweeps/paper.toml --db paper.sqlite --workers 2\n  ribbon run sweeps/demo.toml --retry-failed"
)]
pub struct RunArgs {
    /// Sweep file (TOML; see SWEEPS.md).
    pub sweep: PathBuf,
    #[command(flatten)]
    pub db: DbArg,
    /// Worker threads, one sample each [default: available cores].
    #[arg(long, value_name = "N")]
    pub workers: Option<usize>,
    /// Requeue the campaign's failed jobs (with a fresh attempt budget) first.
    #[arg(long)]
    pub retry_failed: bool,
    /// Runs each new job gets when its worker process dies (expired lease)
    /// before it is marked failed; a simulation error fails it at once.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_ATTEMPTS)]
    pub max_attempts: u32,
    /// Lease of a claimed job in seconds (renewed every sixth of it); a
    /// killed run's jobs are reclaimed once it expires. For tests.
    #[arg(long, value_name = "S", default_value_t = 60.0, hide = true)]
    pub lease_seconds: f64,
}

/// Run `ribbon run`. The sweep is checked before the database is opened.
pub fn run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    check_max_attempts(args.max_attempts)?;
    if args.workers == Some(0) {
        return Err(InputError("--workers must be at least 1".into()).into());
    }
    if !(args.lease_seconds.is_finite() && args.lease_seconds >= 0.3) {
        return Err(InputError("--lease-seconds must be at least 0.3".into()).into());
    }
    let e = enqueue_sweep(
        &args.sweep,
        &args.db.db,
        args.max_attempts,
        args.retry_failed,
    )?;
    let retried_note = e.retried_note();
    let (sweep, conn, report) = (e.sweep, e.conn, e.report);
    let before = queue::status(&conn, Some(&sweep.campaign))?.counts;
    let workers = args.workers.unwrap_or_else(runner::default_workers);
    eprintln!(
        "campaign `{}` in {}: {} jobs ({} new{}), {} done, {} failed, {} to run on {} worker{}",
        sweep.campaign,
        args.db.db.display(),
        report.jobs,
        report.inserted,
        retried_note,
        before.done,
        before.failed,
        before.queued + before.running,
        workers,
        if workers == 1 { "" } else { "s" }
    );

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                eprintln!("second interrupt: exiting now (running jobs are requeued when their leases expire)");
                std::process::exit(130);
            }
            eprintln!("interrupt: stopping; giving the running jobs back to the queue (Ctrl-C again to exit at once)");
        })?;
    }
    let opts = RunOptions {
        workers,
        lease: Duration::from_secs_f64(args.lease_seconds),
        progress: ProgressMode::auto(),
        simulate: runner::simulate_sample,
    };
    let summary = runner::run(conn, &sweep.campaign, &opts, stop).map_err(|e| {
        anyhow::Error::new(e).context(format!(
            "campaign `{}` in {}",
            sweep.campaign,
            args.db.db.display()
        ))
    })?;

    let conn = store::open(&args.db.db)?;
    let after = queue::status(&conn, Some(&sweep.campaign))?.counts;
    eprintln!(
        "{}: {} done, {} failed{}{} in {}; campaign `{}`: {} done, {} failed, {} queued, {} running",
        if summary.interrupted {
            "interrupted"
        } else {
            "finished"
        },
        summary.done,
        summary.failed,
        if summary.given_back > 0 {
            format!(", {} running jobs given back", summary.given_back)
        } else {
            String::new()
        },
        if summary.resumed > 0 {
            format!(
                ", {} resumed from checkpoints ({} steps not recomputed)",
                summary.resumed, summary.steps_restored
            )
        } else {
            String::new()
        },
        human_duration(summary.wall_s),
        sweep.campaign,
        after.done,
        after.failed,
        after.queued,
        after.running,
    );
    if summary.interrupted {
        eprintln!("run the same command again to resume");
        return Ok(ExitCode::from(130));
    }
    if after.running > 0 {
        eprintln!(
            "{} jobs are held by another `ribbon run` (or by a killed one, until its leases expire): run again to pick them up",
            after.running
        );
    }
    if after.failed > 0 {
        eprintln!(
            "{} jobs failed: `ribbon status --db {}` shows why; `--retry-failed` requeues them",
            after.failed,
            args.db.db.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
