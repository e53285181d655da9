//! `ribbon slurm merge` benchmark: prints its figures, asserts nothing
//! beyond the merged counts.
//!
//! `cargo run --release --example bench_merge -- [DIR] [SHARDS] [JOBS_PER_SHARD]`
//! (default: a temporary folder, 200 shards of 50 jobs). A real small
//! campaign (10 coarse samples, 400-node meshes, alpha up to 60 in steps of
//! 2) is run first with the ordinary runner; its jobs are then replicated
//! under new seeds (new job ids, the same rows) into SHARDS shard databases
//! of JOBS_PER_SHARD jobs each, made like `ribbon slurm task` makes them,
//! and a campaign database holding all those jobs as queued. The figure is
//! the wall time of [`ribbon::slurm::merge::merge`] over all the shards.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use ribbon::queue::{self, EnqueueOptions};
use ribbon::runner::{self, RunOptions};
use ribbon::slurm::{self, merge, CampaignDir};
use ribbon::store;
use ribbon::sweep::{self, Job, Sweep};

const SEED_SWEEP: &str = r#"campaign = "bench-seed"
[fixed]
nodes = 400
alpha_max = 60
alpha_step = 2
stress_alphas = [30, 40, 50, 60]
[grid]
h_over_w = { values = [0.01, 0.02] }
width = 0.0254
tension = { logspace = [0.002, 0.02, 5] }
"#;

/// Tables copied per job from the seed campaign into the shards.
const JOB_TABLES: &[&str] = &[
    "samples",
    "profiles",
    "stress_points",
    "results",
    "attempts",
];

fn columns(conn: &rusqlite::Connection, table: &str) -> anyhow::Result<Vec<String>> {
    let mut stmt = conn.prepare(&format!("PRAGMA main.table_info({table})"))?;
    let cols = stmt
        .query_map([], |r| r.get::<_, String>(1))?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(cols)
}

fn count(conn: &rusqlite::Connection, sql: &str) -> anyhow::Result<i64> {
    Ok(conn.query_row(sql, [], |r| r.get(0))?)
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let tmp = tempfile::tempdir()?;
    let dir = args
        .next()
        .map_or_else(|| tmp.path().to_path_buf(), PathBuf::from);
    let shards: usize = args.next().map_or(Ok(200), |s| s.parse())?;
    let per_shard: usize = args.next().map_or(Ok(50), |s| s.parse())?;
    std::fs::create_dir_all(&dir)?;

    // 1. A real small campaign.
    let seed_db = dir.join("seed.sqlite");
    slurm::remove_db_files(&seed_db);
    let seed_sweep = sweep::parse(Path::new("bench-seed.toml"), SEED_SWEEP)?;
    let t = Instant::now();
    {
        let conn = store::open(&seed_db)?;
        queue::enqueue(&conn, &seed_sweep, &EnqueueOptions::default())?;
        let s = runner::run(
            conn,
            &seed_sweep.campaign,
            &RunOptions::default(),
            Arc::new(AtomicBool::new(false)),
        )?;
        anyhow::ensure!(s.done == seed_sweep.jobs.len(), "seed campaign: {s:?}");
    }
    let seed_conn = store::open_read_only(&seed_db)?;
    println!(
        "seed campaign: {} real jobs in {:.1} s ({} samples, {} profile rows, {} stress points)",
        seed_sweep.jobs.len(),
        t.elapsed().as_secs_f64(),
        count(&seed_conn, "SELECT count(*) FROM samples")?,
        count(&seed_conn, "SELECT count(*) FROM profiles")?,
        count(&seed_conn, "SELECT count(*) FROM stress_points")?,
    );
    drop(seed_conn);

    // 2. The replicated jobs: new seeds, so new ids; template = a real job.
    let n = shards * per_shard;
    let jobs: Vec<(Job, String)> = (0..n)
        .map(|i| {
            let template = &seed_sweep.jobs[i % seed_sweep.jobs.len()];
            let mut params = template.params.clone();
            params.seed = 1_000_000 + i as u64;
            let job = Job {
                id: sweep::job_id(&params),
                params,
            };
            (job, template.id.clone())
        })
        .collect();
    let db = dir.join("campaign.sqlite");
    slurm::remove_db_files(&db);
    let cdir = CampaignDir::of_db(&db);
    let _ = std::fs::remove_dir_all(&cdir.root);
    let shard_dir = cdir.shards();
    std::fs::create_dir_all(&shard_dir)?;
    let t = Instant::now();
    {
        let conn = store::open(&db)?;
        let all = Sweep {
            path: "bench.toml".into(),
            campaign: "bench".into(),
            description: None,
            source: String::new(),
            jobs: jobs.iter().map(|(j, _)| j.clone()).collect(),
        };
        queue::enqueue(&conn, &all, &EnqueueOptions::default())?;
    }

    // 3. The shards, made as `ribbon slurm task` makes them, with the rows
    //    of each job's template.
    let mut bytes = 0u64;
    for s in 0..shards {
        let part = &jobs[s * per_shard..(s + 1) * per_shard];
        let path = shard_dir.join(slurm::shard_name(Some("1000"), Some(s as u32), 1, s));
        slurm::remove_db_files(&path);
        let conn = store::open(&path)?;
        let sub = Sweep {
            path: "bench.toml".into(),
            campaign: "bench".into(),
            description: None,
            source: String::new(),
            jobs: part.iter().map(|(j, _)| j.clone()).collect(),
        };
        queue::enqueue(&conn, &sub, &EnqueueOptions::default())?;
        conn.execute(
            "INSERT INTO shard_info (id, campaign, submission_id, task, slurm_job_id, array_job_id,
                 array_task_id, host, started_at, finished_at)
             VALUES (1, 'bench', 1, ?1, ?2, '1000', ?1, 'bench', 0, 1)",
            rusqlite::params![s as i64, (2000 + s).to_string()],
        )?;
        conn.execute(
            "ATTACH DATABASE ?1 AS seed",
            [seed_db.to_string_lossy().as_ref()],
        )?;
        conn.execute_batch("BEGIN")?;
        for table in JOB_TABLES {
            let cols = columns(&conn, table)?;
            let select: Vec<&str> = cols
                .iter()
                .map(|c| if c == "job_id" { "?1" } else { c.as_str() })
                .collect();
            let mut stmt = conn.prepare(&format!(
                "INSERT INTO main.{table} ({}) SELECT {} FROM seed.{table} WHERE job_id = ?2",
                cols.join(", "),
                select.join(", ")
            ))?;
            for (job, template) in part {
                stmt.execute([&job.id, template])?;
            }
        }
        conn.execute(
            "UPDATE jobs SET state = 'done', attempts = 1, lease_token = NULL, lease_expires_at = NULL",
            [],
        )?;
        conn.execute_batch("COMMIT; DETACH DATABASE seed;")?;
        conn.query_row("PRAGMA journal_mode = DELETE", [], |_| Ok(()))?;
        drop(conn);
        bytes += std::fs::metadata(&path)?.len();
    }
    println!(
        "made {shards} shards of {per_shard} jobs ({n} jobs, {:.1} MB) and the campaign database in {:.1} s",
        bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );

    // 4. The merge.
    let t = Instant::now();
    let report = merge::merge(&db, |_| {})?;
    let wall = t.elapsed().as_secs_f64();
    let conn = store::open_read_only(&db)?;
    let done = count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'")?;
    let samples = count(&conn, "SELECT count(*) FROM samples")?;
    let profiles = count(&conn, "SELECT count(*) FROM profiles")?;
    anyhow::ensure!(
        report.shards.len() == shards && done == n as i64,
        "merge: {report:?}"
    );
    println!(
        "merge: {shards} shards, {done} jobs ({samples} samples, {profiles} profile rows) in {wall:.2} s: {:.1} shards/s, {:.0} jobs/s, {:.1} MB/s",
        shards as f64 / wall,
        done as f64 / wall,
        bytes as f64 / 1e6 / wall
    );
    drop(conn);

    // 5. Merging the same shards again (put back) changes nothing.
    for entry in std::fs::read_dir(cdir.merged())? {
        let e = entry?;
        std::fs::rename(e.path(), shard_dir.join(e.file_name()))?;
    }
    let t = Instant::now();
    let again = merge::merge(&db, |_| {})?;
    anyhow::ensure!(
        again.shards.iter().all(|s| s.already),
        "re-merge changed something"
    );
    println!(
        "merge again (all {} shards already merged, hashes checked): {:.2} s",
        again.shards.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
