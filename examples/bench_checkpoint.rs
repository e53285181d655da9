//! Checkpoint benchmark: prints its figures, asserts nothing.
//!
//! `cargo run --release --example bench_checkpoint -- [NODES] [DB_PATH]`
//! (default 11250 nodes, the reference mesh). Runs the reference sample up
//! to its first checkpoint (after `CHECKPOINT_EVERY_STEPS` helicoid steps),
//! stops it there, and measures that checkpoint: its size, the time to
//! encode it, to decode it, and to store it with the fenced
//! `queue::write_checkpoint` in a fresh database, against the mean time of
//! a step. Later checkpoints hold more steps and, in the onset stage, up to
//! four state vectors (8 bytes per unknown each) instead of three.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ribbon::experiment::{run_sample_from, SampleProgress, CHECKPOINT_EVERY_STEPS};
use ribbon::experiment::{SampleObserver, StepRecord};
use ribbon::queue::{self, EnqueueOptions, Provenance};
use ribbon::store::{self, checkpoint, Checkpoint};
use ribbon::sweep;

/// Panic payload that stops the sample at its first checkpoint.
struct Stop;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let nodes: usize = args.next().map_or(Ok(11_250), |s| s.parse())?;
    let path = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "bench_checkpoint.sqlite".into()),
    );
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", path.display()));
    }
    let text = format!(
        "campaign = \"bench\"\n[fixed]\nnodes = {nodes}\n[grid]\n\
         h_over_w = 0.01\nwidth = 0.0254\ntension = 0.005\n"
    );
    let sw = sweep::parse(Path::new("bench.toml"), &text)?;
    let p = sw.jobs[0].params.clone();

    let start = Instant::now();
    /// Keeps the steps' wall times and stops the sample at its first
    /// checkpoint, keeping it.
    #[derive(Default)]
    struct UntilCheckpoint {
        walls: Vec<f64>,
        first: Option<SampleProgress>,
    }
    impl SampleObserver for UntilCheckpoint {
        fn step(&mut self, rec: &StepRecord) {
            self.walls.push(rec.wall_s);
        }
        fn checkpoint(&mut self, pr: &SampleProgress) {
            self.first = Some(pr.clone());
            std::panic::resume_unwind(Box::new(Stop));
        }
    }
    let mut observer = UntilCheckpoint::default();
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        run_sample_from(&p, None, &mut observer)
    }));
    let UntilCheckpoint { walls, first } = observer;
    if !matches!(&outcome, Err(payload) if payload.is::<Stop>()) {
        anyhow::bail!("the sample ended before its first checkpoint");
    }
    let progress = first.expect("stopped at a checkpoint");
    let mean_step = walls.iter().sum::<f64>() / walls.len() as f64;
    println!(
        "{nodes}-node sample: first checkpoint after {} steps ({} stage) in {:.1} s; mean step {:.2} s",
        walls.len(),
        progress.stage(),
        start.elapsed().as_secs_f64(),
        mean_step
    );
    assert_eq!(walls.len(), CHECKPOINT_EVERY_STEPS);

    let reps = 20;
    let t = Instant::now();
    let mut bytes = Vec::new();
    for _ in 0..reps {
        bytes = checkpoint::encode(&progress, &p);
    }
    let encode = t.elapsed().as_secs_f64() / f64::from(reps);
    let t = Instant::now();
    for _ in 0..reps {
        checkpoint::decode::<SampleProgress>(&bytes, &p)?;
    }
    let decode = t.elapsed().as_secs_f64() / f64::from(reps);

    let conn = store::open(&path)?;
    queue::enqueue(&conn, &sw, &EnqueueOptions::default())?;
    let lease = queue::claim(
        &conn,
        None,
        &Provenance::current(),
        Duration::from_secs(600),
    )?
    .expect("the job");
    let cp = Checkpoint {
        step: progress.last_step().unwrap_or(0) as u32,
        alpha: progress.alpha(),
        state: bytes.clone(),
    };
    let t = Instant::now();
    for _ in 0..reps {
        queue::write_checkpoint(&conn, &lease.job_id, &lease.token, &cp)?;
    }
    let write = t.elapsed().as_secs_f64() / f64::from(reps);
    println!(
        "checkpoint: {:.2} MB; encode {:.1} ms, decode {:.1} ms, fenced write {:.1} ms ({:.2} % of a step each time)",
        bytes.len() as f64 / 1e6,
        encode * 1e3,
        decode * 1e3,
        write * 1e3,
        100.0 * (encode + write) / mean_step
    );
    Ok(())
}
