//! The campaign runner: a pool of worker threads running samples, one writer
//! thread owning the database connection, progress and signals.
//!
//! # Shape
//!
//! - **Workers** are plain `std::thread`s, one per `--workers`. A simulation
//!   is pure, CPU-bound, single-threaded computation, so an async runtime
//!   would only wrap it in `spawn_blocking`; plain threads plus channels are
//!   the whole need. Each worker runs its samples inside its own one-thread
//!   rayon pool, so the element assembly of two workers does not fight over
//!   the cores.
//! - **One writer thread** owns the only write connection. Workers send it
//!   messages (`Msg`) over one channel: claim requests, finished steps
//!   (with their stress profiles), checkpoints, completions, failures. The writer takes
//!   whatever has arrived (up to [`MAX_BATCH`] messages), applies it in one
//!   `BEGIN IMMEDIATE` transaction with the queue's fenced calls (each in its
//!   own savepoint, so a [`QueueError::LeaseLost`] of one job rolls back that
//!   one write only and leaves the other jobs alone), commits, and only then
//!   answers the claims. It also renews every lease it handed out (heartbeat
//!   every `lease / 6`, 10 s for the default 60 s lease): while this process
//!   is alive its running jobs keep their leases; when it dies (SIGKILL,
//!   power cut), the renewals stop and the leases expire, and the next
//!   `ribbon run` reclaims the jobs (spending an attempt).
//! - A job whose lease is lost (reclaimed by another process after an expiry)
//!   is cancelled: its worker aborts at the next step and its further
//!   messages are dropped.
//!
//! # Failures
//!
//! A simulation that returns `Err` is recorded with [`queue::fail`] and its
//! message (which names the step, `alpha` and `eta` where Newton failed),
//! and its failure class from [`SampleError::class`] with
//! [`store::record_failure_class`] (`jobs.failure_class`); a
//! simulation that panics is caught (`catch_unwind`) and recorded the same
//! way as `panic: MESSAGE`. Either way the job is marked `failed` at once:
//! a sample is deterministic (same parameters, same result), so running it
//! again would fail again. Only a crashed process's jobs (expired leases)
//! are retried, spending an attempt each. `--retry-failed` requeues failed
//! jobs by hand. The other workers go on either way.
//!
//! # Resume
//!
//! The simulation hands its observer (the worker's `JobObserver`, a
//! [`SampleObserver`]) a checkpoint (a [`SampleProgress`]) at a step
//! boundary every 5 stored steps, or after 60 s
//! ([`CHECKPOINT_EVERY_STEPS`], [`CHECKPOINT_EVERY_S`]). The worker encodes
//! it ([`checkpoint::encode`]) and sends it to the writer behind the
//! steps it covers; the writer stores it with [`queue::write_checkpoint`],
//! fenced like every other write. When a job is claimed again (after a
//! kill, whose lease expired, or a stop, which gave it back),
//! [`queue::prepare_resume`] returns its checkpoint and deletes the steps
//! stored after it; the writer decodes it ([`checkpoint::decode`]) and
//! the worker continues the sample from there with [`run_sample_from`],
//! rewriting only the steps after the checkpoint. The sample is
//! deterministic and the progress holds all its state, so the result equals
//! an uninterrupted run's; the steps before the checkpoint are the first
//! run's rows, untouched (their `wall_s` included). A checkpoint that cannot
//! be used (another format or `ribbon` version, another job's parameters,
//! unreadable) is dropped with a note on stderr, and the job starts from
//! zero ([`queue::discard_checkpoint`] deletes its steps too).
//!
//! [`CHECKPOINT_EVERY_STEPS`]: crate::experiment::CHECKPOINT_EVERY_STEPS
//! [`CHECKPOINT_EVERY_S`]: crate::experiment::CHECKPOINT_EVERY_S
//!
//! # Stopping
//!
//! When the stop flag is raised (Ctrl-C or SIGTERM, see `cli::run`), workers
//! stop claiming and abort their sample at its next step; the writer applies
//! what has arrived (so the latest checkpoint of each running job is stored,
//! and at most 5 steps of work are lost), then **gives back** the leases of
//! the jobs still running ([`queue::release`]: requeued at once, the attempt
//! closed as `interrupted` and not counted against `max_attempts`, the
//! checkpoint kept), commits and returns. The simulation threads are not
//! waited for.

pub mod cost;
mod progress;

use std::collections::HashMap;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use rusqlite::Connection;

use progress::Progress;
pub use progress::{
    dynamic_alpha_end, expected_equilibria, ProgressMode, EQUILIBRIA_FULL, EQUILIBRIA_ONSET,
};

use crate::experiment::SampleParams;
use crate::experiment::{run_sample_from, SampleProgress, SampleResult};
use crate::experiment::{SampleError, SampleObserver, StepRecord};
use crate::queue::{self, Lease, Provenance, QueueError};
use crate::solver::FailureClass;
use crate::store::checkpoint;
use crate::store::{self, Checkpoint, ProfileRow, ResultRow, StepRow, StressRow};

/// Default lease of a claimed job.
pub const DEFAULT_LEASE: Duration = Duration::from_secs(60);

/// Most messages the writer applies in one transaction.
pub const MAX_BATCH: usize = 1024;

/// The simulation a worker runs: [`run_sample_from`] in production; tests
/// may put a function that panics here. Its arguments: the parameters, the
/// progress to resume from (if any), the observer of its steps and
/// checkpoints.
pub type Simulate = fn(
    &SampleParams,
    Option<SampleProgress>,
    &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError>;

/// [`run_sample_from`] as a [`Simulate`].
pub fn simulate_sample(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    observer: &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError> {
    run_sample_from(p, resume, observer)
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (at least 1).
    pub workers: usize,
    /// Lease of a claimed job; renewed every `lease / 6`.
    pub lease: Duration,
    /// Progress display.
    pub progress: ProgressMode,
    /// The simulation.
    pub simulate: Simulate,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            workers: default_workers(),
            lease: DEFAULT_LEASE,
            progress: ProgressMode::Quiet,
            simulate: simulate_sample,
        }
    }
}

/// Available cores (1 if unknown).
pub fn default_workers() -> usize {
    thread::available_parallelism().map_or(1, |n| n.get())
}

/// What a run did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// Jobs completed by this run.
    pub done: usize,
    /// Jobs this run marked `failed`: their simulation returned an error or
    /// panicked. That is deterministic, so they are not retried in this run
    /// (`ribbon run --retry-failed` requeues them); only jobs of a crashed
    /// process (expired leases) are retried, by whichever run reclaims them.
    pub failed: usize,
    /// Jobs whose lease this run lost (reclaimed by another process).
    pub lost: usize,
    /// Running jobs given back to the queue on a stop.
    pub given_back: usize,
    /// Claimed jobs that resumed from a checkpoint.
    pub resumed: usize,
    /// Steps those jobs did not compute again (restored from their
    /// checkpoints).
    pub steps_restored: usize,
    /// Checkpoints written.
    pub checkpoints: usize,
    /// Whether the run was stopped by the stop flag.
    pub interrupted: bool,
    /// Wall time of the run in seconds.
    pub wall_s: f64,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The database failed (not a lost lease: those are per job).
    #[error(transparent)]
    Queue(#[from] QueueError),
    /// A write failed while jobs were running (a full disk, an I/O error):
    /// what failed, and what became of the running jobs.
    #[error("writing the database failed: {cause}; {aftermath}")]
    Write {
        /// The failed write's error.
        cause: String,
        /// The running jobs: given back, or still held and why.
        aftermath: String,
    },
    /// A thread could not be started.
    #[error("starting a thread: {0}")]
    Spawn(std::io::Error),
}

impl From<rusqlite::Error> for RunError {
    fn from(e: rusqlite::Error) -> Self {
        RunError::Queue(e.into())
    }
}

/// A message from a worker to the writer.
enum Msg {
    Claim {
        worker: usize,
        reply: Sender<Option<Claimed>>,
    },
    Step {
        job_id: String,
        token: String,
        step: StepRow,
        profile: Vec<ProfileRow>,
    },
    Checkpoint {
        job_id: String,
        token: String,
        checkpoint: Checkpoint,
    },
    Complete {
        job_id: String,
        token: String,
        result: Box<ResultRow>,
        stress: Vec<StressRow>,
        line: String,
    },
    Fail {
        job_id: String,
        token: String,
        reason: String,
        /// The method's failure class (`None`: not the method's, or a panic).
        class: Option<FailureClass>,
    },
    Exit,
}

/// A claim handed to a worker: the lease, its cancel flag, and the
/// progress to resume from.
struct Claimed {
    lease: Lease,
    cancel: Arc<AtomicBool>,
    resume: Option<SampleProgress>,
}

/// Panic payload a worker uses to abort a sample from its step callback.
struct Cancelled;

/// Map a step of the simulation onto its rows. `amplitude_over_w` is in
/// units of `W` (the record has it in `h`); `extension` is the record's
/// end-to-end extension `u / L` and `contraction` its negative (kept from
/// schema 1, which had only that column). Profile bins without a value
/// (NaN: no triangle in the bin on a coarse mesh) are left out. The
/// `dynamic` branch (time-integrated samples) is stored as NULL: schema 2
/// allows only the quasi-static branches in `samples.branch` (a CHECK
/// constraint), and the job's `method` parameter says what its steps are.
pub fn step_rows(p: &SampleParams, rec: &StepRecord) -> (StepRow, Vec<ProfileRow>) {
    let step = rec.step as u32;
    let row = StepRow {
        step,
        eta: rec.eta,
        alpha: rec.alpha,
        energy_stretch: rec.energy_stretch,
        energy_bend: rec.energy_bend,
        energy_total: rec.energy_total,
        min_eigenvalue: rec.min_eigenvalue,
        amplitude_over_w: Some(rec.amplitude * p.h_over_w),
        contraction: Some(-rec.extension),
        sigma0_over_t: Some(rec.sigma0_over_t),
        newton_iterations: rec.newton_iterations as u32,
        wall_s: rec.wall_s,
        branch: (rec.branch != "dynamic").then(|| rec.branch.to_string()),
        stable: rec.stable,
        gradient_norm: Some(rec.gradient_norm),
        regularized_iterations: Some(rec.regularized_iterations as u32),
        extension: Some(rec.extension),
    };
    let profile = rec
        .profile
        .x
        .iter()
        .zip(&rec.profile.sigma_yy)
        .enumerate()
        .filter(|(_, (x, s))| x.is_finite() && s.is_finite())
        .map(|(bin, (&x, &s))| ProfileRow {
            step,
            bin: bin as u32,
            x_over_w: x,
            sigma_yy_over_t: s,
        })
        .collect();
    (row, profile)
}

/// Map a finished sample onto its result row and stress points.
/// `result_json` is the whole [`SampleResult`] without its steps (they are
/// in `samples`), plus `step_count`, the number of steps stored.
pub fn result_rows(res: &SampleResult) -> (ResultRow, Vec<StressRow>) {
    let mut json = serde_json::to_value(res).unwrap_or(serde_json::Value::Null);
    if let Some(obj) = json.as_object_mut() {
        obj.remove("steps");
        obj.insert("step_count".into(), res.steps.len().into());
    }
    let row = ResultRow {
        inv_eps: res.inv_eps,
        alpha_c: res.alpha_c,
        alpha_c_amplitude: res.alpha_c_amplitude,
        lambda_over_l: res.lambda_over_l,
        lambda_over_l_onset: res.lambda_over_l_onset,
        r_wr_over_w: res.r_wr_over_w,
        sigma_c_over_t: res.sigma_c_over_t,
        phase: res.phase.as_str().to_string(),
        nodes: res.nodes,
        solves: res.solves as u64,
        wall_s: res.wall_s,
        result_json: json.to_string(),
    };
    let stress = res
        .stress
        .iter()
        .map(|s| StressRow {
            alpha: s.alpha,
            sigma0_over_t: s.sigma0_over_t,
            buckled: s.buckled,
            onset_ratio: s.onset_ratio,
        })
        .collect();
    (row, stress)
}

/// Why a stopped run gives its running jobs back (the attempt's `error`).
const GIVE_BACK_REASON: &str = "run stopped (Ctrl-C, SIGTERM or a runner error): lease given back";

/// [`queue::release`] with [`GIVE_BACK_REASON`]: `Ok(false)` when the lease
/// was no longer held (another process reclaimed the job), which is not an
/// error for a stopping run.
fn give_back(conn: &Connection, job_id: &str, token: &str) -> Result<bool, QueueError> {
    match queue::release(conn, job_id, token, GIVE_BACK_REASON) {
        Ok(()) => Ok(true),
        Err(QueueError::LeaseLost { .. }) => Ok(false),
        Err(e) => Err(e),
    }
}

/// How long a run whose write failed keeps trying to give its running
/// jobs back (a full disk may free up, a lock may clear).
const GIVE_BACK_PATIENCE: Duration = Duration::from_secs(5);

/// Give every job in `active` back, each in its own transaction, retrying
/// the ones whose give-back fails for up to `patience`. Returns how many
/// were given back and, for those that could not be, the error.
fn give_back_all(
    conn: &Connection,
    active: &mut HashMap<String, ActiveJob>,
    patience: Duration,
) -> (usize, Option<(usize, String)>) {
    let deadline = Instant::now() + patience;
    if !conn.is_autocommit() {
        let _ = conn.execute_batch("ROLLBACK");
    }
    for a in active.values() {
        a.cancel.store(true, Ordering::SeqCst);
    }
    let mut given = 0;
    let mut wait = Duration::from_millis(50);
    loop {
        let mut last = None;
        active.retain(|job_id, a| match give_back(conn, job_id, &a.token) {
            Ok(true) => {
                given += 1;
                false
            }
            Ok(false) => false,
            Err(e) => {
                last = Some(cause_of(&e));
                true
            }
        });
        match last {
            None => return (given, None),
            Some(e) if Instant::now() + wait > deadline => return (given, Some((active.len(), e))),
            Some(_) => {
                free_wal_space(conn);
                thread::sleep(wait);
                wait = (wait * 2).min(Duration::from_secs(1));
            }
        }
    }
}

/// Checkpoint the WAL into the database and truncate it: on a full disk
/// this returns the WAL's blocks (the failed transaction's frames among
/// them) to the file system, so the small write of a give-back fits. Best
/// effort: a reader elsewhere may keep the checkpoint from finishing.
fn free_wal_space(conn: &Connection) {
    let _ = conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()));
}

/// The message of a failed write, without the `database:` prefix.
fn cause_of(e: &QueueError) -> String {
    match e {
        QueueError::Store(crate::store::StoreError::Sqlite(e)) => crate::store::sqlite_message(e),
        e => e.to_string(),
    }
}

/// What became of the running jobs after a failed write, for the error.
fn aftermath(given: usize, held: Option<(usize, String)>, lease: Duration) -> String {
    let jobs = |n: usize| if n == 1 { "job" } else { "jobs" };
    let mut out = String::new();
    if given > 0 {
        let (them, their) = if given == 1 {
            ("it", "its checkpoint")
        } else {
            ("them", "their checkpoints")
        };
        out = format!(
            "{given} running {} given back to the queue (the next run resumes {them} from {their})",
            jobs(given)
        );
    }
    if let Some((n, e)) = held {
        if !out.is_empty() {
            out.push_str("; ");
        }
        out.push_str(&format!(
            "{n} running {} could not be given back ({e}): held until their leases expire (within {:.0} s), then the next run reclaims them and resumes them from their checkpoints",
            jobs(n),
            lease.as_secs_f64()
        ));
    }
    if out.is_empty() {
        out = "no job was running".into();
    }
    out
}

/// Jobs of a campaign that this run may still do (queued or running).
fn open_jobs(conn: &Connection, campaign: &str) -> Result<u64, QueueError> {
    let s = queue::status(conn, Some(campaign))?;
    Ok(s.counts.queued + s.counts.running)
}

/// Run the campaign's claimable jobs until none is left (or `stop` is
/// raised), on `opts.workers` threads, writing through `conn`. The
/// campaign must already be enqueued.
pub fn run(
    conn: Connection,
    campaign: &str,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary, RunError> {
    let start = Instant::now();
    let workers = opts.workers.max(1);
    let todo = open_jobs(&conn, campaign)?;
    let progress = Progress::new(opts.progress, workers, todo);
    let (tx, rx) = mpsc::channel::<Msg>();
    let mut handles = Vec::new();
    for w in 0..workers {
        let tx = tx.clone();
        let stop = stop.clone();
        let bar = progress.worker(w);
        let simulate = opts.simulate;
        let h = thread::Builder::new()
            .name(format!("ribbon-worker-{w}"))
            .spawn(move || worker(w, tx, stop, simulate, bar))
            .map_err(RunError::Spawn)?;
        handles.push(h);
    }
    drop(tx);
    let mut writer = Writer {
        conn,
        campaign: campaign.to_string(),
        prov: Provenance::current(),
        lease: opts.lease,
        active: HashMap::new(),
        summary: RunSummary::default(),
        progress,
    };
    let mut result = writer.serve(rx, workers, &stop);
    if let Err(e) = &result {
        // Hand the running jobs back rather than leave them to expire.
        stop.store(true, Ordering::SeqCst);
        let running = writer.active.len();
        let patience = opts.lease.min(GIVE_BACK_PATIENCE);
        let (given, held) = give_back_all(&writer.conn, &mut writer.active, patience);
        writer.summary.given_back += given;
        if running > 0 {
            result = Err(RunError::Write {
                cause: match e {
                    RunError::Queue(e) => cause_of(e),
                    e => e.to_string(),
                },
                aftermath: aftermath(given, held, opts.lease),
            });
        }
    }
    writer.progress.finish();
    let mut summary = writer.summary;
    summary.wall_s = start.elapsed().as_secs_f64();
    result?;
    if !summary.interrupted {
        for h in handles {
            let _ = h.join();
        }
    }
    Ok(summary)
}

/// What one transaction of the writer hands out once it commits: the
/// replies to claims, the lines to print, the jobs finished.
#[derive(Default)]
struct Handed {
    replies: Vec<(Sender<Option<Claimed>>, Option<Claimed>)>,
    lines: Vec<String>,
    finished: u64,
}

struct ActiveJob {
    token: String,
    worker: usize,
    cancel: Arc<AtomicBool>,
}

struct Writer {
    conn: Connection,
    campaign: String,
    prov: Provenance,
    lease: Duration,
    active: HashMap<String, ActiveJob>,
    summary: RunSummary,
    progress: Progress,
}

impl Writer {
    fn serve(
        &mut self,
        rx: Receiver<Msg>,
        workers: usize,
        stop: &AtomicBool,
    ) -> Result<(), RunError> {
        let heartbeat = (self.lease / 6).max(Duration::from_millis(50));
        let mut next_heartbeat = Instant::now() + heartbeat;
        let mut exited = 0;
        loop {
            let wait = next_heartbeat
                .saturating_duration_since(Instant::now())
                .min(Duration::from_millis(100));
            let mut batch = Vec::new();
            match rx.recv_timeout(wait) {
                Ok(m) => batch.push(m),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => exited = workers,
            }
            while batch.len() < MAX_BATCH {
                match rx.try_recv() {
                    Ok(m) => batch.push(m),
                    Err(_) => break,
                }
            }
            let stopping = stop.load(Ordering::SeqCst);
            let beat = Instant::now() >= next_heartbeat;
            if beat {
                next_heartbeat = Instant::now() + heartbeat;
            }
            if !batch.is_empty() || beat || stopping {
                exited += batch.iter().filter(|m| matches!(m, Msg::Exit)).count();
                self.apply(batch, beat, stopping)?;
            }
            if stopping {
                self.summary.interrupted = true;
                return Ok(());
            }
            if exited >= workers {
                return Ok(());
            }
        }
    }

    /// One transaction: the messages, then the heartbeats (if due), then,
    /// when stopping, the give-backs. Claims are answered after the commit.
    fn apply(&mut self, batch: Vec<Msg>, beat: bool, stopping: bool) -> Result<(), RunError> {
        self.conn.execute_batch("BEGIN IMMEDIATE")?;
        let mut out = Handed::default();
        let mut outcome = Ok(());
        for m in batch {
            if let Err(e) = self.handle(m, stopping, &mut out) {
                outcome = Err(e);
                break;
            }
        }
        if outcome.is_ok() && beat {
            outcome = self.heartbeats();
        }
        if outcome.is_ok() && stopping {
            let active: Vec<(String, ActiveJob)> = self.active.drain().collect();
            for (job_id, a) in active {
                a.cancel.store(true, Ordering::SeqCst);
                match give_back(&self.conn, &job_id, &a.token) {
                    Ok(true) => self.summary.given_back += 1,
                    Ok(false) => {}
                    Err(e) => {
                        outcome = Err(e.into());
                        break;
                    }
                }
            }
        }
        if let Err(e) = self.conn.execute_batch("COMMIT") {
            let _ = self.conn.execute_batch("ROLLBACK");
            return Err(e.into());
        }
        for (reply, claimed) in out.replies {
            let _ = reply.send(claimed);
        }
        for line in out.lines {
            self.progress.println(&line);
        }
        self.progress.inc(out.finished);
        outcome
    }

    /// Apply one message inside the open transaction; what it hands out
    /// (claim replies, progress lines) waits in `out` for the commit.
    fn handle(&mut self, m: Msg, stopping: bool, out: &mut Handed) -> Result<(), RunError> {
        match m {
            Msg::Exit => {}
            Msg::Claim { worker, reply } => {
                let claimed = if stopping {
                    None
                } else {
                    self.claim(worker, &mut out.lines)?
                };
                out.replies.push((reply, claimed));
            }
            Msg::Step {
                job_id,
                token,
                step,
                profile,
            } => {
                if self.holds(&job_id, &token) {
                    let r = queue::write_steps(
                        &self.conn,
                        &job_id,
                        &token,
                        std::slice::from_ref(&step),
                        &profile,
                    );
                    self.fenced(&job_id, r)?;
                }
            }
            Msg::Checkpoint {
                job_id,
                token,
                checkpoint,
            } => {
                if self.holds(&job_id, &token) {
                    let r = queue::write_checkpoint(&self.conn, &job_id, &token, &checkpoint);
                    if self.fenced(&job_id, r)?.is_some() {
                        self.summary.checkpoints += 1;
                    }
                }
            }
            Msg::Complete {
                job_id,
                token,
                result,
                stress,
                line,
            } => {
                if self.holds(&job_id, &token) {
                    let r = queue::complete(&self.conn, &job_id, &token, &result, &stress);
                    if self.fenced(&job_id, r)?.is_some() {
                        self.active.remove(&job_id);
                        self.summary.done += 1;
                        out.finished += 1;
                        out.lines.push(line);
                    }
                }
            }
            Msg::Fail {
                job_id,
                token,
                reason,
                class,
            } => {
                if self.holds(&job_id, &token) {
                    self.fail(&job_id, &token, &reason, class, out)?;
                }
            }
        }
        Ok(())
    }

    /// Claim the next job for `worker`, with its checkpoint if it has one.
    fn claim(
        &mut self,
        worker: usize,
        lines: &mut Vec<String>,
    ) -> Result<Option<Claimed>, RunError> {
        let Some(lease) = queue::claim(&self.conn, Some(&self.campaign), &self.prov, self.lease)?
        else {
            return Ok(None);
        };
        let resume = self.resume_of(&lease, lines)?;
        let cancel = Arc::new(AtomicBool::new(false));
        self.active.insert(
            lease.job_id.clone(),
            ActiveJob {
                token: lease.token.clone(),
                worker,
                cancel: cancel.clone(),
            },
        );
        Ok(Some(Claimed {
            lease,
            cancel,
            resume,
        }))
    }

    /// Record a failed job (fenced by its lease) with its failure class.
    fn fail(
        &mut self,
        job_id: &str,
        token: &str,
        reason: &str,
        class: Option<FailureClass>,
        out: &mut Handed,
    ) -> Result<(), RunError> {
        let r = queue::fail(&self.conn, job_id, token, reason);
        if self.fenced(job_id, r)?.is_some() {
            store::record_failure_class(&self.conn, job_id, class.map(|c| c.as_str()))
                .map_err(QueueError::from)?;
            self.active.remove(job_id);
            self.summary.failed += 1;
            out.finished += 1;
            out.lines
                .push(format!("failed {}: {reason}", short_id(job_id)));
        }
        Ok(())
    }

    /// The progress a freshly claimed job resumes from: its checkpoint,
    /// decoded, after [`queue::prepare_resume`] dropped the steps stored
    /// after it. A checkpoint that cannot be used is discarded, with all the
    /// job's steps, and the job starts from zero; both cases get a line.
    fn resume_of(
        &mut self,
        lease: &Lease,
        lines: &mut Vec<String>,
    ) -> Result<Option<SampleProgress>, RunError> {
        let short = short_id(&lease.job_id);
        let Some(cp) = queue::prepare_resume(&self.conn, &lease.job_id, &lease.token)? else {
            return Ok(None);
        };
        let refused = match checkpoint::decode::<SampleProgress>(&cp.state, &lease.params) {
            Ok(progress) if progress.last_step() == Some(cp.step as usize) => {
                let restored = progress.steps().len();
                self.summary.resumed += 1;
                self.summary.steps_restored += restored;
                lines.push(format!(
                    "resume {short} from its checkpoint at step {} (alpha = {:.4}, {} stage): {restored} steps not recomputed",
                    cp.step,
                    cp.alpha,
                    progress.stage()
                ));
                return Ok(Some(progress));
            }
            Ok(progress) => format!(
                "its row says step {} but it holds {} steps",
                cp.step,
                progress.steps().len()
            ),
            Err(e) => e.to_string(),
        };
        queue::discard_checkpoint(&self.conn, &lease.job_id, &lease.token)?;
        lines.push(format!(
            "note   {short}: checkpoint at step {} not used ({refused}); starting from zero",
            cp.step
        ));
        Ok(None)
    }

    fn holds(&self, job_id: &str, token: &str) -> bool {
        self.active.get(job_id).is_some_and(|a| a.token == token)
    }

    /// A fenced write's outcome: a lost lease cancels that job only.
    fn fenced<T>(&mut self, job_id: &str, r: Result<T, QueueError>) -> Result<Option<T>, RunError> {
        match r {
            Ok(v) => Ok(Some(v)),
            Err(QueueError::LeaseLost { .. }) => {
                self.lose(job_id);
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    }

    fn lose(&mut self, job_id: &str) {
        if let Some(a) = self.active.remove(job_id) {
            a.cancel.store(true, Ordering::SeqCst);
            self.summary.lost += 1;
            self.progress.println(&format!(
                "lost   {} (worker {}): its lease was reclaimed elsewhere",
                short_id(job_id),
                a.worker + 1
            ));
        }
    }

    fn heartbeats(&mut self) -> Result<(), RunError> {
        let jobs: Vec<(String, String)> = self
            .active
            .iter()
            .map(|(j, a)| (j.clone(), a.token.clone()))
            .collect();
        for (job_id, token) in jobs {
            let r = queue::heartbeat(&self.conn, &job_id, &token, self.lease);
            self.fenced(&job_id, r)?;
        }
        Ok(())
    }
}

/// The first 12 characters of a job id.
pub fn short_id(job_id: &str) -> &str {
    &job_id[..job_id.len().min(12)]
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

fn worker(
    w: usize,
    tx: Sender<Msg>,
    stop: Arc<AtomicBool>,
    simulate: Simulate,
    bar: progress::WorkerBar,
) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .thread_name(move |_| format!("ribbon-worker-{w}-rayon"))
        .build();
    loop {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let (rtx, rrx) = mpsc::channel();
        if tx
            .send(Msg::Claim {
                worker: w,
                reply: rtx,
            })
            .is_err()
        {
            break;
        }
        let Ok(Some(claimed)) = rrx.recv() else {
            break;
        };
        let msg = match &pool {
            Ok(pool) => pool.install(|| run_job(&claimed, &tx, &stop, simulate, &bar)),
            Err(_) => run_job(&claimed, &tx, &stop, simulate, &bar),
        };
        if let Some(m) = msg {
            if tx.send(m).is_err() {
                break;
            }
        }
        bar.idle();
    }
    bar.done();
    let _ = tx.send(Msg::Exit);
}

/// A worker's observer of its job: each step goes to the writer as rows
/// (and to the progress bar), each checkpoint as bytes; a cancel or a stop
/// unwinds out of the sample at its next step.
struct JobObserver<'a> {
    claimed: &'a Claimed,
    tx: &'a Sender<Msg>,
    stop: &'a AtomicBool,
    bar: &'a progress::WorkerBar,
    short: &'a str,
    /// Steps sent so far.
    sent: usize,
}

impl SampleObserver for JobObserver<'_> {
    fn step(&mut self, rec: &StepRecord) {
        if self.claimed.cancel.load(Ordering::SeqCst) || self.stop.load(Ordering::SeqCst) {
            resume_unwind(Box::new(Cancelled));
        }
        let lease = &self.claimed.lease;
        let (step, profile) = step_rows(&lease.params, rec);
        let _ = self.tx.send(Msg::Step {
            job_id: lease.job_id.clone(),
            token: lease.token.clone(),
            step,
            profile,
        });
        self.sent += 1;
        self.bar.step(self.short, rec.step, rec.alpha, rec.branch);
    }

    /// Encoded here, on the worker's thread: the writer only stores bytes.
    fn checkpoint(&mut self, pr: &SampleProgress) {
        let Some(step) = pr.last_step() else {
            return;
        };
        let lease = &self.claimed.lease;
        let _ = self.tx.send(Msg::Checkpoint {
            job_id: lease.job_id.clone(),
            token: lease.token.clone(),
            checkpoint: Checkpoint {
                step: step as u32,
                alpha: pr.alpha(),
                state: checkpoint::encode(pr, &lease.params),
            },
        });
    }
}

/// Run one claimed job; the message that ends it (none when cancelled).
fn run_job(
    claimed: &Claimed,
    tx: &Sender<Msg>,
    stop: &AtomicBool,
    simulate: Simulate,
    bar: &progress::WorkerBar,
) -> Option<Msg> {
    let lease = &claimed.lease;
    let p = &lease.params;
    let short = short_id(&lease.job_id);
    let started = Instant::now();
    let restored = claimed.resume.as_ref().map_or(0, |pr| pr.steps().len());
    bar.start(short, p, restored);
    let mut observer = JobObserver {
        claimed,
        tx,
        stop,
        bar,
        short,
        sent: 0,
    };
    let resume = claimed.resume.clone();
    let outcome = catch_unwind(AssertUnwindSafe(|| simulate(p, resume, &mut observer)));
    let sent = observer.sent;
    let fail = |reason: String, class: Option<FailureClass>| Msg::Fail {
        job_id: lease.job_id.clone(),
        token: lease.token.clone(),
        reason,
        class,
    };
    match outcome {
        Ok(Ok(res)) => {
            if res.steps.len() != restored + sent {
                return Some(fail(
                    format!(
                        "the simulation reported {} steps but called back {sent} times after {restored} restored",
                        res.steps.len()
                    ),
                    None,
                ));
            }
            let (result, stress) = result_rows(&res);
            let shown =
                |a: Option<f64>| a.map_or_else(|| "none".to_string(), |a| format!("{a:.4}"));
            // A dynamic job has only the amplitude onset; its rate says which.
            let onset = if p.method.is_dynamic() {
                format!(
                    "alpha_c_amplitude={} ({}, omega={:e})",
                    shown(res.alpha_c_amplitude),
                    p.method,
                    p.twist_rate_or_default()
                )
            } else {
                format!("alpha_c={}", shown(res.alpha_c))
            };
            let line = format!(
                "done   {short} h/W={} T={} 1/eps={:.4}: {onset} phase={} ({} steps, {:.1} s)",
                p.h_over_w,
                p.tension,
                res.inv_eps,
                res.phase.as_str(),
                res.steps.len(),
                started.elapsed().as_secs_f64()
            );
            Some(Msg::Complete {
                job_id: lease.job_id.clone(),
                token: lease.token.clone(),
                result: Box::new(result),
                stress,
                line,
            })
        }
        Ok(Err(e)) => Some(fail(e.to_string(), e.class())),
        Err(payload) if payload.is::<Cancelled>() => None,
        Err(payload) => Some(fail(format!("panic: {}", panic_message(&*payload)), None)),
    }
}

#[cfg(test)]
mod tests;
