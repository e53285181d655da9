//! Benchmark of the report stage on a store: fill a database with N
//! synthetic finished samples (default 10 000; numbers from
//! `report::synthetic`, rows inserted directly with SQL), then time loading
//! them and `write_report` with the default options.
//!
//! ```sh
//! cargo run --release --example bench_report -- [N] [DIR]
//! ```
//!
//! The database and report stay in DIR (default: a temporary folder), so
//! `ribbon report --db DIR/bench.sqlite --out DIR/report2` can be timed too.

use std::path::PathBuf;
use std::time::Instant;

use rusqlite::params;

use ribbon::report::load::load_samples_from;
use ribbon::report::{synthetic_campaign, write_report, ReportOptions, SyntheticLaws};
use ribbon::store;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let n: usize = args
        .next()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(10_000);
    let dir: PathBuf = match args.next() {
        Some(d) => PathBuf::from(d),
        None => std::env::temp_dir().join(format!("ribbon-bench-report-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir)?;
    let db = dir.join("bench.sqlite");
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
    }

    let t = Instant::now();
    let samples = synthetic_campaign(9, n, &SyntheticLaws::default());
    let mut conn = store::open(&db)?;
    let tx = conn.transaction()?;
    let now = store::now();
    tx.execute(
        "INSERT INTO campaigns (name, description, created_at, updated_at)
         VALUES ('bench', 'synthetic samples for bench_report', ?1, ?1)",
        [now],
    )?;
    let cid = tx.last_insert_rowid();
    {
        let mut job = tx.prepare(
            "INSERT INTO jobs (id, params_json, state, h_over_w, width, length, tension, inv_eps,
                 youngs_modulus, poisson, nodes, mesh, stretch, seed, created_at, updated_at)
             VALUES (?1, '{}', 'done', ?2, ?3, ?4, ?5, ?6, 3.4e9, 0.3333333333333333, 2000,
                 'random', 'springs', 1, ?7, ?7)",
        )?;
        let mut link =
            tx.prepare("INSERT INTO campaign_jobs (campaign_id, job_seq) VALUES (?1, ?2)")?;
        let mut result = tx.prepare(
            "INSERT INTO results (job_id, inv_eps, alpha_c, lambda_over_l, sigma_c_over_t, phase,
                 nodes, solves, wall_s, result_json, created_at)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, 2000, 100, 1.0, '{}', ?7)",
        )?;
        let mut stress = tx.prepare(
            "INSERT INTO stress_points (job_id, alpha, sigma0_over_t, buckled) VALUES (?1, ?2, ?3, ?4)",
        )?;
        for s in &samples {
            job.execute(params![
                s.job_id, s.h_over_w, s.width, s.length, s.tension, s.inv_eps, now
            ])?;
            link.execute(params![cid, tx.last_insert_rowid()])?;
            result.execute(params![
                s.job_id,
                s.inv_eps,
                s.alpha_c,
                s.lambda_over_l,
                s.sigma_c_over_t,
                s.phase,
                now
            ])?;
            for p in &s.stress {
                stress.execute(params![s.job_id, p.alpha, p.sigma0_over_t, p.buckled])?;
            }
        }
    }
    tx.commit()?;
    conn.execute_batch("PRAGMA wal_checkpoint(TRUNCATE)")?;
    drop(conn);
    let fill_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let all = load_samples_from(&db, None)?;
    let load_all_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let loaded = load_samples_from(&db, Some("bench"))?;
    let load_s = t.elapsed().as_secs_f64();
    assert_eq!(all.len(), n);
    assert_eq!(loaded, samples, "the store round trip changed the samples");

    let opts = ReportOptions::default();
    let out = dir.join("report");
    let t = Instant::now();
    let s = write_report(&loaded, &out, &opts)?;
    let report_s = t.elapsed().as_secs_f64();

    println!(
        "database {} ({n} samples) filled in {fill_s:.2} s",
        db.display()
    );
    println!(
        "load: {load_all_s:.3} s (whole store), {load_s:.3} s (--campaign bench); {} stress points",
        loaded.iter().map(|s| s.stress.len()).sum::<usize>()
    );
    println!(
        "write_report: {report_s:.2} s ({} resamples; scan {:.2} s, alpha_0-free fits {:.2} s, figures {:.2} s, html {:.2} s); {} rayon threads",
        opts.bootstrap.resamples,
        s.timings.scan,
        s.timings.threshold_fits,
        s.timings.figures,
        s.timings.html,
        rayon::current_num_threads()
    );
    println!(
        "load + report: {:.2} s (target 10 s); report in {}",
        load_s + report_s,
        out.display()
    );
    Ok(())
}
