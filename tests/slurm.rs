//! `ribbon slurm`: shards run by hand and merged (no SLURM needed), and the
//! end-to-end test on a real cluster (`scripts/slurm-local.sh start`; run by
//! `.ci/run`): submit split into several arrays, wait, merge, compare with a
//! local `ribbon run`, merge again, `scancel` a task, `--resubmit-failed`.
//!
//! The cluster test is skipped, with a message, when `sbatch` is not on
//! PATH or the cluster does not answer, unless `RIBBON_REQUIRE_SLURM` is set
//! (then it fails). `SLURM_CONF` defaults to the file slurm-local.sh writes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use rusqlite::Connection;
use serde_json::Value;

mod common;
use common::{on_path, ribbon, run, write_sweep, Out, SMALL};

/// Six jobs of about 3 s each on one core of ours (0.9 s at 1 400 nodes
/// with these stress confinements; one stress point alone takes 0.3 s), so
/// that the task cancelled 0.3 s after it is seen running is still mid-job
/// on a machine twice as fast.
const E2E: &str = r#"campaign = "e2e"
[fixed]
nodes = 3000
alpha_max = 40
alpha_step = 2
stress_alphas = [2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38]
observe = "onset"
[grid]
h_over_w = 0.02
width = 0.0254
tension = { values = [0.002, 0.003, 0.004, 0.005, 0.006, 0.007] }
"#;

/// Every row of the tables that hold a job's results, as text, sorted;
/// wall times, hosts, timestamps and attempts left out.
fn snapshot(db: &Path) -> BTreeMap<String, Vec<String>> {
    let conn = ribbon::store::open_read_only(db).unwrap();
    let queries = [
        ("jobs", "SELECT id, params_json, state FROM jobs"),
        (
            "results",
            "SELECT job_id, inv_eps, alpha_c, alpha_c_amplitude, lambda_over_l, lambda_over_l_onset,
                    r_wr_over_w, sigma_c_over_t, phase, nodes, solves,
                    json_remove(result_json, '$.wall_s', '$.timings') FROM results",
        ),
        (
            "samples",
            "SELECT job_id, step, eta, alpha, energy_stretch, energy_bend, energy_total,
                    min_eigenvalue, amplitude_over_w, contraction, sigma0_over_t, newton_iterations,
                    branch, stable, gradient_norm, regularized_iterations, extension FROM samples",
        ),
        ("profiles", "SELECT * FROM profiles"),
        ("stress_points", "SELECT * FROM stress_points"),
        ("checkpoints", "SELECT job_id FROM checkpoints"),
    ];
    queries
        .iter()
        .map(|(name, sql)| (name.to_string(), rows(&conn, sql)))
        .collect()
}

fn rows(conn: &Connection, sql: &str) -> Vec<String> {
    let mut stmt = conn.prepare(sql).unwrap();
    let n = stmt.column_count();
    let mut out: Vec<String> = stmt
        .query_map([], |r| {
            let cells: Vec<String> = (0..n)
                .map(|i| match r.get_ref(i).unwrap() {
                    rusqlite::types::ValueRef::Text(t) => String::from_utf8_lossy(t).into_owned(),
                    v => format!("{v:?}"),
                })
                .collect();
            Ok(cells.join("|"))
        })
        .unwrap()
        .map(Result::unwrap)
        .collect();
    out.sort();
    out
}

fn count(db: &Path, sql: &str) -> i64 {
    let conn = ribbon::store::open_read_only(db).unwrap();
    conn.query_row(sql, [], |r| r.get(0)).unwrap()
}

/// Same job ids and results as the local run.
fn assert_same_results(merged: &Path, local: &Path) {
    let (a, b) = (snapshot(merged), snapshot(local));
    for (table, rows) in &a {
        assert_eq!(rows, &b[table], "table {table} differs from the local run");
    }
    assert!(!a["results"].is_empty());
}

fn ok(out: &Out, what: &str) {
    assert_eq!(out.code, 0, "{what}: {}{}", out.stdout, out.stderr);
}

#[test]
fn shards_run_by_hand_merge_like_a_local_run() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_sweep(p, "s.toml", SMALL);
    // Two jobs per task, two tasks per array: two arrays, no SLURM needed
    // for a dry run given --max-array-size.
    let out = run(
        &[
            "slurm",
            "submit",
            "s.toml",
            "--db",
            "c.sqlite",
            "--dry-run",
            "--max-array-size",
            "1",
            "--jobs-per-task",
            "2",
            "--time",
            "00:10:00",
        ],
        p,
    );
    ok(&out, "dry run");
    assert!(out.stdout.contains("#SBATCH --array=0-0"), "{}", out.stdout);
    assert!(out
        .stdout
        .contains("--dependency=afterany:<array-0>:<array-1>"));
    assert!(out.stdout.contains("#SBATCH --time=00:10:00"));
    let sub = p.join("c.sqlite.slurm/sub-0001");
    for f in [
        "array-0.json",
        "array-0.sbatch",
        "array-1.json",
        "array-1.sbatch",
        "merge.sbatch",
    ] {
        assert!(sub.join(f).is_file(), "{f} missing");
    }
    // A dry run records no submission.
    assert_eq!(
        count(&p.join("c.sqlite"), "SELECT count(*) FROM slurm_tasks"),
        0
    );

    for k in 0..2 {
        let a = sub.join(format!("array-{k}.json"));
        let out = ribbon()
            .args([
                "slurm",
                "task",
                "--assignment",
                a.to_str().unwrap(),
                "--task-index",
                "0",
            ])
            .current_dir(p)
            .env_remove("SLURM_ARRAY_JOB_ID")
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("SLURM_JOB_ID")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let shards = p.join("c.sqlite.slurm/shards");
    assert!(shards.join("task-s0001-0.sqlite").is_file());
    assert!(shards.join("task-s0001-1.sqlite").is_file());
    // A task index out of range is refused.
    let a0 = sub.join("array-0.json");
    let bad = run(
        &[
            "slurm",
            "task",
            "--assignment",
            a0.to_str().unwrap(),
            "--task-index",
            "5",
        ],
        p,
    );
    assert_ne!(bad.code, 0);
    assert!(bad.stderr.contains("out of range"), "{}", bad.stderr);
    // A partial shard is left alone, with a message.
    std::fs::write(shards.join("task-77_0.sqlite.partial"), b"half").unwrap();

    let out = run(&["slurm", "merge", "--db", "c.sqlite"], p);
    ok(&out, "merge");
    assert!(
        out.stdout.contains("merged 2 shards (4 jobs newly done"),
        "{}",
        out.stdout
    );
    assert!(
        out.stderr.contains("task-77_0.sqlite.partial: partial"),
        "{}",
        out.stderr
    );
    assert!(shards.join("task-77_0.sqlite.partial").is_file());
    assert!(shards.join("merged/task-s0001-0.sqlite").is_file());

    // Merging again, even a shard put back, changes nothing.
    let before = snapshot(&p.join("c.sqlite"));
    let attempts = count(&p.join("c.sqlite"), "SELECT count(*) FROM attempts");
    std::fs::copy(
        shards.join("merged/task-s0001-0.sqlite"),
        shards.join("task-s0001-0.sqlite"),
    )
    .unwrap();
    let out = run(&["slurm", "merge", "--db", "c.sqlite"], p);
    ok(&out, "merge again");
    assert!(
        out.stderr.contains("merged before; nothing changed"),
        "{}",
        out.stderr
    );
    assert_eq!(snapshot(&p.join("c.sqlite")), before);
    assert_eq!(
        count(&p.join("c.sqlite"), "SELECT count(*) FROM attempts"),
        attempts
    );
    assert_eq!(count(&p.join("c.sqlite"), "SELECT count(*) FROM shards"), 2);
    assert_eq!(
        count(&p.join("c.sqlite"), "SELECT count(*) FROM shard_jobs"),
        4
    );

    let out = run(
        &["run", "s.toml", "--db", "local.sqlite", "--workers", "2"],
        p,
    );
    ok(&out, "local run");
    assert_same_results(&p.join("c.sqlite"), &p.join("local.sqlite"));
    // `ribbon status` sees a finished campaign.
    let out = run(&["status", "--db", "c.sqlite", "--json"], p);
    let v: Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(v["counts"]["done"], 4);
}

#[test]
fn submit_refuses_bad_flags() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_sweep(p, "s.toml", SMALL);
    for (flags, msg) in [
        (&["--time", "soon"][..], "--time"),
        (&["--cpus-per-task", "0"][..], "--cpus-per-task"),
        (&["--jobs-per-task", "0"][..], "--jobs-per-task"),
        (&["--max-array-size", "0"][..], "--max-array-size"),
    ] {
        let mut args = vec!["slurm", "submit", "s.toml", "--db", "c.sqlite", "--dry-run"];
        args.extend_from_slice(flags);
        let out = run(&args, p);
        assert_eq!(out.code, 2, "{flags:?}: {}", out.stderr);
        assert!(out.stderr.contains(msg), "{}", out.stderr);
    }
    assert!(!p.join("c.sqlite").exists());
}

// ---------------------------------------------------------------- cluster

fn slurm_conf() -> Option<PathBuf> {
    if std::env::var_os("SLURM_CONF").is_some() {
        return None;
    }
    let dir = std::env::var_os("RIBBON_SLURM_DIR")
        .map_or_else(|| PathBuf::from("/tmp/ribbon-slurm"), PathBuf::from);
    let conf = dir.join("slurm.conf");
    conf.is_file().then_some(conf)
}

/// A command with `SLURM_CONF` set to the local cluster's when unset.
fn with_conf(mut cmd: Command) -> Command {
    if let Some(conf) = slurm_conf() {
        cmd.env("SLURM_CONF", conf);
    }
    cmd
}

fn slurm(name: &str, args: &[&str]) -> Out {
    let out = with_conf(Command::new(name)).args(args).output().unwrap();
    Out {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn rib(args: &[&str], dir: &Path) -> Out {
    let out = with_conf(ribbon())
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    Out {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Whether to run the cluster test (panics when it is required and impossible).
fn cluster_available() -> bool {
    let required = std::env::var_os("RIBBON_REQUIRE_SLURM").is_some_and(|v| !v.is_empty());
    if !on_path("sbatch") {
        assert!(
            !required,
            "RIBBON_REQUIRE_SLURM is set but sbatch is not on PATH"
        );
        eprintln!("skipped: sbatch is not on PATH (scripts/slurm-local.sh start brings up a cluster; RIBBON_REQUIRE_SLURM=1 makes this a failure)");
        return false;
    }
    let ping = slurm("sinfo", &["-h"]);
    if ping.code != 0 {
        assert!(
            !required,
            "RIBBON_REQUIRE_SLURM is set but sinfo fails: {}",
            ping.stderr
        );
        eprintln!(
            "skipped: sinfo fails, no cluster answers ({})",
            ping.stderr.trim()
        );
        return false;
    }
    true
}

fn array_ids(db: &Path) -> Vec<String> {
    let conn = ribbon::store::open_read_only(db).unwrap();
    let mut stmt = conn
        .prepare(
            "SELECT array_job_id FROM slurm_tasks UNION SELECT merge_job_id FROM slurm_submissions",
        )
        .unwrap();
    stmt.query_map([], |r| r.get::<_, String>(0))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// squeue lines `ID|STATE` of these jobs (array tasks expanded).
fn queued(ids: &[String]) -> Vec<(String, String)> {
    let out = slurm("squeue", &["-h", "-r", "-o", "%i|%T|%F"]);
    assert_eq!(out.code, 0, "squeue: {}", out.stderr);
    out.stdout
        .lines()
        .filter_map(|l| {
            let mut it = l.split('|');
            let (id, state, array) = (it.next()?, it.next()?, it.next()?);
            let base = id.split('_').next()?;
            (ids.iter().any(|i| i == base || i == array))
                .then(|| (id.to_string(), state.to_string()))
        })
        .collect()
}

fn wait_gone(ids: &[String], limit: Duration, t0: Instant) {
    let start = Instant::now();
    while !queued(ids).is_empty() {
        assert!(
            start.elapsed() < limit,
            "jobs {ids:?} still queued after {limit:?}: {:?}",
            queued(ids)
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    eprintln!("[{:6.1} s] jobs {ids:?} ended", t0.elapsed().as_secs_f64());
}

fn status_json(dir: &Path) -> Value {
    let out = rib(&["slurm", "status", "--db", "c.sqlite", "--json"], dir);
    ok(&out, "slurm status");
    serde_json::from_str(&out.stdout).unwrap()
}

#[test]
fn slurm_end_to_end() {
    if !cluster_available() {
        return;
    }
    let t0 = Instant::now();
    let log = |msg: &str| eprintln!("[{:6.1} s] {msg}", t0.elapsed().as_secs_f64());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_sweep(p, "e2e.toml", E2E);
    let db = p.join("c.sqlite");

    // Six jobs, one per task, at most four tasks per array: two arrays.
    let out = rib(
        &[
            "slurm",
            "submit",
            "e2e.toml",
            "--db",
            "c.sqlite",
            "--max-array-size",
            "4",
            "--time",
            "00:10:00",
        ],
        p,
    );
    ok(&out, "submit");
    log(out.stdout.trim());
    assert!(
        out.stdout.contains("6 jobs in 6 tasks, 2 arrays"),
        "{}",
        out.stdout
    );
    let ids = array_ids(&db);
    assert_eq!(ids.len(), 3, "two arrays and a merge job: {ids:?}");
    // Submitting again submits nothing.
    let again = rib(
        &[
            "slurm",
            "submit",
            "e2e.toml",
            "--db",
            "c.sqlite",
            "--max-array-size",
            "4",
        ],
        p,
    );
    ok(&again, "submit again");
    assert!(
        again.stderr.contains("nothing to submit"),
        "{}",
        again.stderr
    );

    // Cancel the first task seen running, mid-job.
    let start = Instant::now();
    let victim = loop {
        if let Some((id, _)) = queued(&ids)
            .into_iter()
            .find(|(id, s)| s == "RUNNING" && id.contains('_'))
        {
            break id;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no task started running"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    std::thread::sleep(Duration::from_millis(300));
    let out = slurm("scancel", &[&victim]);
    assert_eq!(out.code, 0, "scancel: {}", out.stderr);
    log(&format!("scancel {victim}"));
    let mid = rib(&["slurm", "status", "--db", "c.sqlite"], p);
    ok(&mid, "status while running");
    eprintln!("{}", mid.stdout);

    wait_gone(&ids, Duration::from_secs(300), t0);
    let st = status_json(p);
    let tasks = st["slurm"]["tasks"].as_array().unwrap();
    let victim_task = tasks
        .iter()
        .find(|t| {
            format!(
                "{}_{}",
                t["array_job_id"].as_str().unwrap(),
                t["array_task_id"]
            ) == victim
        })
        .unwrap();
    assert_eq!(victim_task["state"], "failed", "{victim_task}");
    assert_eq!(st["slurm"]["counts"]["done"], 5, "{st}");
    assert_eq!(st["slurm"]["counts"]["failed"], 1, "{st}");
    assert_eq!(st["jobs"]["done"], 5);
    assert_eq!(st["jobs"]["queued"], 1);
    let out = rib(&["slurm", "status", "--db", "c.sqlite"], p);
    log("status after the first submission:");
    eprintln!("{}", out.stdout);
    // The merge job ran: its log says so.
    let merge_logs: Vec<_> = std::fs::read_dir(p.join("c.sqlite.slurm/logs"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with("merge-"))
        .collect();
    assert_eq!(merge_logs.len(), 1);
    let merge_log = std::fs::read_to_string(merge_logs[0].path()).unwrap();
    assert!(merge_log.contains("5 jobs newly done"), "{merge_log}");

    // Merging again changes nothing.
    let before = snapshot(&db);
    let out = rib(&["slurm", "merge", "--db", "c.sqlite"], p);
    ok(&out, "merge again");
    assert!(out.stdout.contains("merged 0 shards"), "{}", out.stdout);
    assert_eq!(snapshot(&db), before);

    // Resubmit the cancelled task's job.
    let out = rib(
        &[
            "slurm",
            "submit",
            "e2e.toml",
            "--db",
            "c.sqlite",
            "--max-array-size",
            "4",
            "--resubmit-failed",
        ],
        p,
    );
    ok(&out, "resubmit");
    log(out.stdout.trim());
    assert!(
        out.stdout.contains("1 jobs in 1 tasks, 1 array"),
        "{}",
        out.stdout
    );
    let ids2: Vec<String> = array_ids(&db)
        .into_iter()
        .filter(|i| !ids.contains(i))
        .collect();
    assert_eq!(ids2.len(), 2);
    wait_gone(&ids2, Duration::from_secs(300), t0);
    let st = status_json(p);
    assert_eq!(st["jobs"]["done"], 6, "{st}");
    assert_eq!(st["slurm"]["counts"]["done"], 7, "{st}");
    assert!(st["slurm"]["counts"].get("failed").is_none(), "{st}");
    let out = rib(&["slurm", "status", "--db", "c.sqlite"], p);
    log("status after --resubmit-failed:");
    eprintln!("{}", out.stdout);

    // The merged database equals a local run of the same sweep.
    let local = rib(
        &["run", "e2e.toml", "--db", "local.sqlite", "--workers", "2"],
        p,
    );
    ok(&local, "local run");
    log("local run done");
    assert_same_results(&db, &p.join("local.sqlite"));
    assert_eq!(count(&db, "SELECT count(*) FROM shard_jobs"), 6);
    assert_eq!(
        count(&db, "SELECT count(DISTINCT s.array_job_id) FROM shard_jobs j JOIN shards s ON s.id = j.shard_id"),
        3
    );
    log("merged database equals the local run");
}

/// Two good jobs and one capped at one Newton iteration, which fails at its
/// first equilibrium
/// (as tests/runner.rs WITH_FAILURE).
const WITH_FAILURE: &str = r#"campaign = "fails"
[fixed]
nodes = 400
alpha_max = 40
alpha_step = 5
stress_alphas = [30]
[[ribbon]]
h_over_w = 0.02
width = 0.0254
tension = { values = [0.004, 0.016] }
[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.05
newton_max_iterations = 1
"#;

#[test]
fn merge_records_failed_jobs_and_keeps_done_ones() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    write_sweep(p, "f.toml", WITH_FAILURE);
    let out = run(
        &[
            "slurm",
            "submit",
            "f.toml",
            "--db",
            "c.sqlite",
            "--dry-run",
            "--max-array-size",
            "5",
            "--jobs-per-task",
            "3",
        ],
        p,
    );
    ok(&out, "dry run");
    let a = p.join("c.sqlite.slurm/sub-0001/array-0.json");
    let task = ribbon()
        .args([
            "slurm",
            "task",
            "--assignment",
            a.to_str().unwrap(),
            "--task-index",
            "0",
            "--workers",
            "2",
        ])
        .current_dir(p)
        .env_remove("SLURM_ARRAY_JOB_ID")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(task.status.code(), Some(1), "a failed job: exit 1");
    // A copy of the shard, to merge into a database where the jobs are
    // already done.
    let shard = p.join("c.sqlite.slurm/shards/task-s0001-0.sqlite");
    std::fs::copy(&shard, p.join("copy.sqlite")).unwrap();

    let out = run(&["slurm", "merge", "--db", "c.sqlite"], p);
    ok(&out, "merge");
    assert!(
        out.stderr.contains("3 jobs, 2 newly done, 1 failed"),
        "{}",
        out.stderr
    );
    let db = p.join("c.sqlite");
    assert_eq!(
        count(&db, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        2
    );
    assert_eq!(
        count(
            &db,
            "SELECT count(*) FROM jobs WHERE state = 'failed' AND last_error LIKE '%alpha%'"
        ),
        1
    );
    assert_eq!(
        count(
            &db,
            "SELECT count(*) FROM attempts WHERE outcome = 'failed'"
        ),
        1
    );
    assert_eq!(
        count(&db, "SELECT count(*) FROM attempts WHERE outcome = 'done'"),
        2
    );

    // `ribbon run` of the sweep on a fresh database, then the same shard:
    // the done jobs stay as the local run made them.
    let out = run(&["run", "f.toml", "--db", "local.sqlite"], p);
    assert_eq!(out.code, 1, "{}", out.stderr);
    let before = snapshot(&p.join("local.sqlite"));
    let attempts = count(&p.join("local.sqlite"), "SELECT count(*) FROM attempts");
    let shards = p.join("local.sqlite.slurm/shards");
    std::fs::create_dir_all(&shards).unwrap();
    std::fs::rename(p.join("copy.sqlite"), shards.join("task-s0001-0.sqlite")).unwrap();
    let out = run(&["slurm", "merge", "--db", "local.sqlite"], p);
    ok(&out, "merge into a done database");
    assert!(
        out.stderr.contains("3 jobs, 0 newly done"),
        "{}",
        out.stderr
    );
    assert_eq!(snapshot(&p.join("local.sqlite")), before);
    // Only the failed job's shard attempt is added (it was failed locally too).
    assert_eq!(
        count(&p.join("local.sqlite"), "SELECT count(*) FROM attempts"),
        attempts + 1
    );
    // And the merged database has the local run's results.
    assert_same_results(&db, &p.join("local.sqlite"));
}
