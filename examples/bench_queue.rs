//! Queue and store benchmark: prints its figures, asserts nothing.
//!
//! `cargo run --release --example bench_queue -- [DB_PATH] [JOBS]` (or
//! `scripts/bench_queue.sh`). Measures, on a fresh database:
//! - enqueue of a JOBS-job sweep (default 100 000),
//! - `queue::status` on that database,
//! - claim + complete per job (each its own transaction, as a worker does),
//! - sample rows written per second, one transaction per step and batched.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ribbon::queue::{self, EnqueueOptions, Provenance};
use ribbon::store::{self, ResultRow, StepRow};
use ribbon::sweep;

fn step(i: u32) -> StepRow {
    StepRow {
        step: i,
        eta: 1e-3 * f64::from(i),
        alpha: 2.0 * f64::from(i),
        energy_stretch: 1.0,
        energy_bend: 0.1,
        energy_total: 1.1,
        min_eigenvalue: Some(0.5),
        amplitude_over_w: Some(0.0),
        contraction: Some(1e-4),
        sigma0_over_t: Some(1.0),
        newton_iterations: 4,
        wall_s: 0.2,
        branch: Some("helicoid".into()),
        stable: Some(true),
        gradient_norm: Some(1e-10),
        regularized_iterations: Some(0),
        extension: Some(-1e-4),
    }
}

fn result() -> ResultRow {
    ResultRow {
        inv_eps: 50.0,
        alpha_c: Some(30.0),
        alpha_c_amplitude: Some(31.0),
        lambda_over_l: Some(0.05),
        lambda_over_l_onset: Some(0.05),
        r_wr_over_w: Some(0.2),
        sigma_c_over_t: Some(-0.4),
        phase: "longitudinal".into(),
        nodes: 2000,
        solves: 100,
        wall_s: 10.0,
        result_json: "{}".into(),
    }
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().unwrap_or_else(|| "bench_queue.sqlite".into()));
    let jobs: usize = args.next().map_or(Ok(100_000), |s| s.parse())?;
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", path.display()));
    }
    let conn = store::open(&path)?;

    // A sweep of `jobs` jobs: 100 thicknesses x jobs/100 tensions.
    let per = (jobs / 100).max(1);
    let text = format!(
        "campaign = \"bench\"\n[fixed]\nnodes = 2000\nalpha_max = 60\n[grid]\n\
         h_over_w = {{ linspace = [0.005, 0.02, 100] }}\nwidth = 0.0254\n\
         tension = {{ logspace = [1e-4, 0.03, {per}] }}\n"
    );
    let t = Instant::now();
    let sw = sweep::parse(Path::new("bench.toml"), &text)?;
    let expand = t.elapsed();
    let t = Instant::now();
    let rep = queue::enqueue(&conn, &sw, &EnqueueOptions::default())?;
    let enq = t.elapsed();
    println!(
        "sweep expansion: {} jobs in {:.3} s; enqueue: {:.3} s ({:.1} us/job)",
        rep.jobs,
        expand.as_secs_f64(),
        enq.as_secs_f64(),
        enq.as_secs_f64() * 1e6 / rep.jobs as f64
    );
    let t = Instant::now();
    let again = queue::enqueue(&conn, &sw, &EnqueueOptions::default())?;
    println!(
        "re-enqueue (idempotent, {} new): {:.3} s",
        again.inserted,
        t.elapsed().as_secs_f64()
    );

    let ro = store::open_read_only(&path)?;
    let t = Instant::now();
    let st = queue::status(&ro, None)?;
    println!(
        "status on {} jobs: {:.1} ms",
        st.counts.total,
        t.elapsed().as_secs_f64() * 1e3
    );

    let prov = Provenance::current();
    let lease = Duration::from_secs(600);
    let n = 2000.min(rep.jobs);
    let t = Instant::now();
    for _ in 0..n {
        let l = queue::claim(&conn, None, &prov, lease)?.expect("a queued job");
        queue::complete(&conn, &l.job_id, &l.token, &result(), &[])?;
    }
    let per_job = t.elapsed().as_secs_f64() * 1e3 / n as f64;
    println!("claim + complete: {per_job:.3} ms per job ({n} jobs, queue of {jobs})");

    let l = queue::claim(&conn, None, &prov, lease)?.expect("a queued job");
    let steps = 2000u32;
    let t = Instant::now();
    for i in 0..steps {
        queue::write_steps(&conn, &l.job_id, &l.token, &[step(i)], &[])?;
    }
    let single = f64::from(steps) / t.elapsed().as_secs_f64();
    let rows: Vec<StepRow> = (0..steps).map(step).collect();
    let t = Instant::now();
    for chunk in rows.chunks(100) {
        queue::write_steps(&conn, &l.job_id, &l.token, chunk, &[])?;
    }
    let batched = f64::from(steps) / t.elapsed().as_secs_f64();
    println!(
        "sample rows: {single:.0} rows/s one transaction per step, {batched:.0} rows/s in batches of 100"
    );
    let t = Instant::now();
    let st = queue::status(&ro, None)?;
    println!(
        "status after the run ({} done): {:.1} ms",
        st.counts.done,
        t.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}
