//! End-to-end tests of `ribbon run` on tiny real sweeps: completion, rerun,
//! crash safety under SIGKILL, failing jobs, readers during a run.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rusqlite::Connection;

mod common;
use common::{ribbon, run, write_sweep, SMALL};

/// Like SMALL, plus a job whose Newton solves may take one iteration only
/// (none converges in one: it fails at its first equilibrium, the same way
/// every time).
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

/// Slower jobs so that kills land mid-job: a stress confinement every 2
/// puts 19 equilibria on the helicoid (a checkpoint every 5).
const CRASH: &str = r#"campaign = "crash"
[fixed]
nodes = 800
alpha_max = 40
alpha_step = 2
stress_alphas = [2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30, 32, 34, 36, 38]
[grid]
h_over_w = 0.02
width = 0.0254
tension = { values = [0.002, 0.003, 0.004, 0.005] }
"#;

/// The SIGKILL campaign: `jobs` jobs of many light steps (400 nodes, a
/// stress confinement at every integer `alpha` below 40: a checkpoint every
/// 5 steps comes within a fraction of a second of a start), half of them at
/// `h/W = 0.02` and `1/eps` 5 to 25 (stable below `alpha = 40` on this
/// mesh), half at 0.01 and `1/eps` 80 to 240 (they wrinkle, and follow the
/// wrinkled branch in steps of `alpha_step` 0.25).
fn kill_sweep(jobs: usize) -> String {
    let list = |n: usize, first: f64, step: f64| {
        let t: Vec<String> = (0..n)
            .map(|k| format!("{}", first + step * k as f64))
            .collect();
        t.join(", ")
    };
    format!(
        "campaign = \"kills\"\n[fixed]\nnodes = 400\nalpha_max = 40\nalpha_step = 0.25\nstress_alphas = [{}]\n\
         [[ribbon]]\nh_over_w = 0.02\nwidth = 0.0254\ntension = [{}]\n\
         [[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = [{}]\n",
        list(39, 1.0, 1.0),
        list(jobs.div_ceil(2), 0.002, 0.002),
        list(jobs / 2, 0.008, 0.004)
    )
}

/// A count from the environment (`RIBBON_KILLS`, `RIBBON_KILL_JOBS`), else `default`.
fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn db(path: &Path) -> Connection {
    ribbon::store::open_read_only(path).unwrap()
}

fn count(conn: &Connection, sql: &str) -> i64 {
    conn.query_row(sql, [], |r| r.get(0)).unwrap()
}

/// Every done job has one result, and its steps are exactly 0..n-1 with
/// n = the result's `step_count`; no job has steps beyond its count.
fn check_steps(conn: &Connection) {
    let mut stmt = conn
        .prepare(
            "SELECT j.id, CAST(json_extract(r.result_json, '$.step_count') AS INTEGER),
                    (SELECT count(*) FROM samples s WHERE s.job_id = j.id),
                    (SELECT min(step) FROM samples s WHERE s.job_id = j.id),
                    (SELECT max(step) FROM samples s WHERE s.job_id = j.id)
               FROM jobs j JOIN results r ON r.job_id = j.id WHERE j.state = 'done'",
        )
        .unwrap();
    let rows: Vec<(String, i64, i64, i64, i64)> = stmt
        .query_map([], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
        })
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert!(!rows.is_empty());
    for (id, n, rows, min, max) in rows {
        assert!(n > 0, "{id}: no steps");
        assert_eq!((rows, min, max), (n, 0, n - 1), "{id}: steps not 0..{n}");
    }
}

/// The results that must not depend on how the run went, by job.
type Key = (
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
    Option<f64>,
    String,
    i64,
    i64,
);

fn results(conn: &Connection) -> BTreeMap<String, Key> {
    let mut stmt = conn
        .prepare(
            "SELECT job_id, alpha_c, alpha_c_amplitude, lambda_over_l, r_wr_over_w,
                    sigma_c_over_t, phase, nodes, solves FROM results ORDER BY job_id",
        )
        .unwrap();
    stmt.query_map([], |r| {
        Ok((
            r.get(0)?,
            (
                r.get(1)?,
                r.get(2)?,
                r.get(3)?,
                r.get(4)?,
                r.get(5)?,
                r.get(6)?,
                r.get(7)?,
                r.get(8)?,
            ),
        ))
    })
    .unwrap()
    .map(Result::unwrap)
    .collect()
}

/// Every stored step's physics (not its wall time), by job and step.
fn samples(conn: &Connection) -> Vec<(String, i64, f64, f64, f64, i64)> {
    let mut stmt = conn
        .prepare(
            "SELECT job_id, step, alpha, energy_total, sigma0_over_t, newton_iterations
               FROM samples ORDER BY job_id, step",
        )
        .unwrap();
    stmt.query_map([], |r| {
        Ok((
            r.get(0)?,
            r.get(1)?,
            r.get(2)?,
            r.get(3)?,
            r.get(4)?,
            r.get(5)?,
        ))
    })
    .unwrap()
    .map(Result::unwrap)
    .collect()
}

/// The stored steps a resumed job must not compute again: for every job
/// with a checkpoint, its steps up to the checkpoint's, with their wall
/// times (a recomputed step would get a new one), by (job, step).
fn checkpointed_steps(conn: &Connection) -> BTreeMap<(String, i64), f64> {
    let mut stmt = conn
        .prepare(
            "SELECT s.job_id, s.step, s.wall_s FROM samples s
               JOIN checkpoints c ON c.job_id = s.job_id AND s.step <= c.step",
        )
        .unwrap();
    stmt.query_map([], |r| Ok(((r.get(0)?, r.get(1)?), r.get(2)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// Every step in `pinned` is still stored with the same wall time: it was
/// restored from a checkpoint, not computed again.
fn assert_not_recomputed(conn: &Connection, pinned: &BTreeMap<(String, i64), f64>) {
    for ((job, step), wall_s) in pinned {
        let now: f64 = conn
            .query_row(
                "SELECT wall_s FROM samples WHERE job_id = ?1 AND step = ?2",
                rusqlite::params![job, step],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(
            now.to_bits(),
            wall_s.to_bits(),
            "job {job} step {step} was computed again after its checkpoint"
        );
    }
}

#[test]
fn a_run_finishes_every_job_and_a_rerun_adds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "small.toml", SMALL);
    let sweep = sweep.to_str().unwrap();
    let out = run(
        &["run", sweep, "--db", "r.sqlite", "--workers", "2"],
        dir.path(),
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(
        out.stderr.contains("finished: 4 done, 0 failed"),
        "{}",
        out.stderr
    );
    // Not a terminal: one line per finished job.
    assert_eq!(out.stderr.matches("\ndone   ").count(), 4, "{}", out.stderr);

    let conn = db(&dir.path().join("r.sqlite"));
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        4
    );
    assert_eq!(count(&conn, "SELECT count(*) FROM results_view"), 4);
    assert_eq!(
        count(&conn, "SELECT count(DISTINCT job_id) FROM results_view"),
        4
    );
    assert_eq!(
        count(&conn, "SELECT count(*) FROM stress_points WHERE alpha = 30"),
        4
    );
    assert!(count(&conn, "SELECT count(*) FROM profiles") > 0);
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM results WHERE json_extract(result_json, '$.steps') IS NOT NULL"
        ),
        0
    );
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM results_view WHERE phase = 'stable'"
        ),
        3,
        "only h/W = 0.01, T = 0.016 buckles below alpha = 40 (a global mode near 30)"
    );
    check_steps(&conn);
    let before = (results(&conn), samples(&conn));
    let attempts = count(&conn, "SELECT count(*) FROM attempts");
    assert_eq!(attempts, 4);
    drop(conn);

    let t = Instant::now();
    let again = run(&["run", sweep, "--db", "r.sqlite"], dir.path());
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert!(again.stderr.contains("0 new"), "{}", again.stderr);
    assert!(again.stderr.contains("0 to run"), "{}", again.stderr);
    assert!(
        again.stderr.contains("finished: 0 done, 0 failed"),
        "{}",
        again.stderr
    );
    assert!(t.elapsed() < Duration::from_secs(5));
    let conn = db(&dir.path().join("r.sqlite"));
    assert_eq!(count(&conn, "SELECT count(*) FROM attempts"), attempts);
    assert_eq!((results(&conn), samples(&conn)), before);
}

#[test]
fn a_failing_job_is_recorded_failed_while_the_others_finish() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "fails.toml", WITH_FAILURE);
    let sweep = sweep.to_str().unwrap();
    let out = run(
        &[
            "run",
            sweep,
            "--db",
            "f.sqlite",
            "--workers",
            "2",
            "--max-attempts",
            "2",
        ],
        dir.path(),
    );
    assert_eq!(
        out.code, 1,
        "failed jobs make the exit status 1: {}",
        out.stderr
    );
    assert!(
        out.stderr.contains("finished: 2 done, 1 failed"),
        "{}",
        out.stderr
    );
    assert!(
        !out.stderr.contains("\nretry "),
        "a simulation error is deterministic: no retry: {}",
        out.stderr
    );
    let conn = db(&dir.path().join("f.sqlite"));
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        2
    );
    let (reason, tension, attempts): (String, f64, i64) = conn
        .query_row(
            "SELECT last_error, tension, attempts FROM jobs WHERE state = 'failed'",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
        )
        .unwrap();
    assert_eq!(tension, 0.05);
    assert_eq!(attempts, 1, "failed at once, with attempts to spare");
    assert!(
        reason.contains("equilibrium failed at step 0") && reason.contains("alpha = "),
        "{reason}"
    );
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM attempts WHERE outcome = 'failed'"
        ),
        1
    );
    check_steps(&conn);
    // `ribbon status` names the failure.
    let st = run(&["status", "--db", "f.sqlite"], dir.path());
    assert_eq!(st.code, 0, "{}", st.stderr);
    assert!(
        st.stdout.contains("equilibrium failed at step 0"),
        "{}",
        st.stdout
    );
    drop(conn);

    // --retry-failed gives it a fresh budget; it fails again the same way.
    let again = run(
        &["run", sweep, "--db", "f.sqlite", "--retry-failed"],
        dir.path(),
    );
    assert_eq!(again.code, 1, "{}", again.stderr);
    assert!(
        again.stderr.contains("1 failed requeued"),
        "{}",
        again.stderr
    );
    assert!(
        again.stderr.contains("finished: 0 done, 1 failed"),
        "{}",
        again.stderr
    );
}

/// Run `ribbon run` (default `--max-attempts`) to the end, rerunning while
/// a killed run's leases are still held; returns how many runs it took.
fn run_to_end(sweep: &str, db: &str, dir: &Path) -> usize {
    for i in 1..=60 {
        let out = run(
            &[
                "run",
                sweep,
                "--db",
                db,
                "--workers",
                "2",
                "--lease-seconds",
                "1",
            ],
            dir,
        );
        assert_eq!(out.code, 0, "{}", out.stderr);
        let conn = ribbon::store::open_read_only(&dir.join(db)).unwrap();
        if count(&conn, "SELECT count(*) FROM jobs WHERE state != 'done'") == 0 {
            return i;
        }
        std::thread::sleep(Duration::from_millis(300));
    }
    panic!("the campaign did not finish");
}

/// SIGKILL at random moments, under the default `--max-attempts`, then
/// resume: every job done once, none failed, results and steps equal to an
/// uninterrupted run's, nothing before a checkpoint computed again. An
/// attempt killed after storing a checkpoint is not counted, so a job killed
/// often still finishes. `RIBBON_KILLS` (default 4) and `RIBBON_KILL_JOBS`
/// (default 4) size it; `scripts/kill_campaign.sh` runs 20 kills of 30 jobs
/// and keeps the databases (`RIBBON_KILL_DIR`).
#[test]
fn sigkill_at_random_moments_then_resume_equals_an_uninterrupted_run() {
    let target = env_count("RIBBON_KILLS", 4);
    let jobs = env_count("RIBBON_KILL_JOBS", 4);
    let tmp = tempfile::tempdir().unwrap();
    let dir = std::env::var_os("RIBBON_KILL_DIR").map_or(tmp.path().to_path_buf(), Into::into);
    std::fs::create_dir_all(&dir).unwrap();
    let dir = dir.as_path();
    let sweep = write_sweep(dir, "kills.toml", &kill_sweep(jobs));
    let sweep = sweep.to_str().unwrap();

    let t = Instant::now();
    run_to_end(sweep, "ref.sqlite", dir);
    let reference_s = t.elapsed().as_secs_f64();
    let reference = db(&dir.join("ref.sqlite"));
    let expected = (results(&reference), samples(&reference));
    assert_eq!(expected.0.len(), jobs);

    // Kill at a random moment of a window sized so that `target` kills
    // take about twice the uninterrupted run: most land mid-job.
    let window = (2.0 * reference_s / target as f64).max(0.3);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20261214);
    let (mut kills, mut trials) = (0, 0);
    let mut pinned = BTreeMap::new();
    while kills < target && trials < 5 * target {
        trials += 1;
        let mut child = ribbon()
            .args([
                "run",
                sweep,
                "--db",
                "crash.sqlite",
                "--workers",
                "2",
                "--lease-seconds",
                "1",
            ])
            .current_dir(dir)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let at = rng.random_range(0.1..window);
        std::thread::sleep(Duration::from_secs_f64(at));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        // A killed run leaves no `done` job without its result or with gaps,
        // and fails none.
        let conn = db(&dir.join("crash.sqlite"));
        let done = count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'");
        assert_eq!(
            count(&conn, "SELECT count(*) FROM results"),
            done,
            "trial {trials}"
        );
        assert_eq!(
            count(&conn, "SELECT count(*) FROM jobs WHERE state = 'failed'"),
            0
        );
        if done > 0 {
            check_steps(&conn);
        }
        // What the killed run checkpointed must survive every later resume.
        for (k, v) in checkpointed_steps(&conn) {
            pinned.entry(k).or_insert(v);
        }
        if done == jobs as i64 {
            break;
        }
        // Sometimes resume right away (the killed leases are still held), sometimes later.
        if rng.random_bool(0.5) {
            std::thread::sleep(Duration::from_millis(1200));
        }
    }
    let runs = run_to_end(sweep, "crash.sqlite", dir);

    let conn = db(&dir.join("crash.sqlite"));
    let expired = count(
        &conn,
        "SELECT count(*) FROM attempts WHERE outcome = 'lease_expired'",
    );
    let uncounted = count(
        &conn,
        "SELECT count(*) FROM attempts WHERE outcome = 'lease_expired' AND error LIKE '%not counted%'",
    );
    eprintln!(
        "{kills} SIGKILLs in {trials} runs (kill window 0.1-{window:.1} s, an uninterrupted run takes {reference_s:.1} s), then {runs} runs to the end; \
         {expired} attempts ended by an expired lease, {uncounted} of them after a checkpoint (not counted); {} steps were checkpointed when killed; \
         {} of {jobs} jobs done, {} failed",
        pinned.len(),
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'failed'"),
    );
    assert!(kills >= target.min(2), "only {kills} kills landed mid-run");
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        jobs as i64
    );
    assert_eq!(count(&conn, "SELECT count(*) FROM results"), jobs as i64);
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM attempts WHERE outcome = 'done'"
        ),
        jobs as i64,
        "every job done exactly once"
    );
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM attempts WHERE ended_at IS NULL"
        ),
        0
    );
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM (SELECT job_id, step FROM samples GROUP BY 1, 2 HAVING count(*) > 1)"
        ),
        0
    );
    check_steps(&conn);
    assert_eq!((results(&conn), samples(&conn)), expected);
    assert!(
        count(&conn, "SELECT count(*) FROM attempts") > jobs as i64,
        "no attempt was interrupted"
    );
    assert_not_recomputed(&conn, &pinned);
    assert_eq!(count(&conn, "SELECT count(*) FROM checkpoints"), 0);
}

/// One implicit-dynamics job (800 nodes, amplitude onset near 31, about
/// 12 s): SIGKILLed once it has stored a checkpoint, then run again.
const DYNAMIC: &str = "campaign = \"dynamic\"\n[fixed]\nmethod = \"implicit\"\nnodes = 800\n\
alpha_step = 4\nalpha_max = 40\nstress_alphas = [20, 36]\ntwist_rate = 2e-3\ntime_step = 20\n\
[[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = [0.005]\n";

/// A dynamic job killed mid-trajectory continues from its checkpoint: the
/// steps before it are not computed again and the result and every step
/// equal an uninterrupted run's.
#[test]
fn a_killed_dynamic_job_resumes_from_its_checkpoint_to_the_uninterrupted_result() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let sweep = write_sweep(dir, "dynamic.toml", DYNAMIC);
    let sweep = sweep.to_str().unwrap();
    run_to_end(sweep, "ref.sqlite", dir);
    let reference = db(&dir.join("ref.sqlite"));
    let expected = (results(&reference), samples(&reference));
    assert!(expected.0.values().all(|k| k.1.is_some()), "it wrinkles");

    let mut child = ribbon()
        .args(["run", sweep, "--db", "crash.sqlite", "--lease-seconds", "1"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let crash = dir.join("crash.sqlite");
    let checkpointed = |path: &Path| {
        path.exists()
            && ribbon::store::open_read_only(path)
                .map(|c| count(&c, "SELECT count(*) FROM checkpoints") > 0)
                .unwrap_or(false)
    };
    while !checkpointed(&crash) {
        assert!(child.try_wait().unwrap().is_none(), "finished unkilled");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let pinned = checkpointed_steps(&db(&crash));
    assert!(!pinned.is_empty());

    run_to_end(sweep, "crash.sqlite", dir);
    let conn = db(&crash);
    check_steps(&conn);
    assert_eq!((results(&conn), samples(&conn)), expected);
    assert_not_recomputed(&conn, &pinned);
}

#[test]
fn readers_polling_during_a_run_never_see_a_locked_database() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "crash.toml", CRASH);
    let sweep = sweep.to_str().unwrap();
    let enq = run(&["enqueue", sweep, "--db", "p.sqlite"], dir.path());
    assert_eq!(enq.code, 0, "{}", enq.stderr);
    let mut child = ribbon()
        .args(["run", sweep, "--db", "p.sqlite", "--workers", "2"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut polls = 0;
    let mut seen_rows = Vec::new();
    while child.try_wait().unwrap().is_none() {
        let st = run(&["status", "--db", "p.sqlite", "--json"], dir.path());
        assert_eq!(st.code, 0, "{}", st.stderr);
        assert!(!st.stderr.contains("locked"), "{}", st.stderr);
        serde_json::from_str::<serde_json::Value>(&st.stdout).unwrap();
        let q = run(
            &[
                "sql",
                "--db",
                "p.sqlite",
                "--format",
                "csv",
                "select count(*) from samples",
            ],
            dir.path(),
        );
        assert_eq!(q.code, 0, "{}", q.stderr);
        assert!(!q.stderr.contains("locked"), "{}", q.stderr);
        seen_rows.push(q.stdout.lines().nth(1).unwrap_or("").to_string());
        polls += 1;
    }
    assert!(child.wait().unwrap().success());
    assert!(polls >= 3, "only {polls} polls during the run");
    let conn = db(&dir.path().join("p.sqlite"));
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        4
    );
    check_steps(&conn);
    let distinct: std::collections::BTreeSet<_> = seen_rows.iter().collect();
    assert!(
        distinct.len() >= 2,
        "readers saw the run progress: {seen_rows:?}"
    );
}

/// Wait (up to a minute) until a running job holds a checkpoint written
/// under its current lease.
fn wait_for_a_checkpoint(path: &Path) {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(60) {
        if let Ok(conn) = ribbon::store::open_read_only(path) {
            let n = count(
                &conn,
                "SELECT count(*) FROM checkpoints c JOIN jobs j ON j.id = c.job_id
                  WHERE j.state = 'running' AND j.lease_token = c.lease_token",
            );
            if n > 0 {
                return;
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("no checkpoint within a minute");
}

#[test]
fn sigint_and_sigterm_give_the_running_jobs_back_and_a_rerun_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "crash.toml", CRASH);
    let sweep = sweep.to_str().unwrap();
    let mut pinned = BTreeMap::new();
    for signal in ["-INT", "-TERM"] {
        let child = ribbon()
            .args(["run", sweep, "--db", "s.sqlite", "--workers", "2"])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Stop once this run has checkpointed a job (every 5 steps; when the
        // machine is busy that takes longer than any fixed wait).
        wait_for_a_checkpoint(&dir.path().join("s.sqlite"));
        let t = Instant::now();
        let sent = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let out = child.wait_with_output().unwrap();
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "took {:?}",
            t.elapsed()
        );
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(130), "{signal}: {stderr}");
        assert!(stderr.contains("interrupted: "), "{stderr}");
        assert!(stderr.contains("running jobs given back"), "{stderr}");
        let conn = db(&dir.path().join("s.sqlite"));
        assert_eq!(
            count(&conn, "SELECT count(*) FROM jobs WHERE state = 'running'"),
            0
        );
        assert_eq!(
            count(
                &conn,
                "SELECT count(*) FROM jobs WHERE state = 'queued' AND attempts > 0"
            ),
            0,
            "an interrupted attempt is not spent"
        );
        assert!(
            count(
                &conn,
                "SELECT count(*) FROM attempts WHERE outcome = 'interrupted' AND ended_at IS NOT NULL"
            ) > 0,
            "{signal}: the given-back attempts are closed as interrupted"
        );
        assert_eq!(
            count(
                &conn,
                "SELECT count(*) FROM attempts WHERE ended_at IS NULL"
            ),
            0
        );
        // Given back with their checkpoints: the next run resumes from them.
        for (k, v) in checkpointed_steps(&conn) {
            pinned.entry(k).or_insert(v);
        }
    }
    assert!(
        !pinned.is_empty(),
        "the stopped runs left no checkpoint (one every 5 steps)"
    );
    // Resumes at once (no lease to wait for), from the checkpoints, and finishes.
    let out = run(&["run", sweep, "--db", "s.sqlite"], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(
        out.stderr.contains("resumed from checkpoints"),
        "{}",
        out.stderr
    );
    let conn = db(&dir.path().join("s.sqlite"));
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        4
    );
    assert_eq!(
        count(
            &conn,
            "SELECT count(*) FROM attempts WHERE outcome = 'done'"
        ),
        4
    );
    check_steps(&conn);
    assert_not_recomputed(&conn, &pinned);
}
