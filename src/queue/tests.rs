use std::path::{Path, PathBuf};
use std::sync::{Arc, Barrier};
use std::thread;

use super::*;
use crate::store::{self, JobState, StressRow};
use crate::sweep;

const LONG: Duration = Duration::from_secs(600);

fn db() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("q.sqlite");
    (dir, path)
}

fn sweep_of(campaign: &str, tensions: &[f64]) -> Sweep {
    let list: Vec<String> = tensions.iter().map(|t| t.to_string()).collect();
    let text = format!(
        "campaign = \"{campaign}\"\n[fixed]\nnodes = 400\nalpha_max = 60\n\
         [grid]\nh_over_w = 0.01\nwidth = 0.0254\ntension = [{}]\n",
        list.join(", ")
    );
    sweep::parse(Path::new("test.toml"), &text).unwrap()
}

fn prov() -> Provenance {
    Provenance::current()
}

fn step(i: u32) -> StepRow {
    StepRow {
        step: i,
        eta: 0.01 * f64::from(i),
        alpha: 2.0 * f64::from(i),
        energy_stretch: 1.0,
        energy_bend: 0.5,
        energy_total: 1.5,
        min_eigenvalue: Some(0.1),
        amplitude_over_w: None,
        contraction: Some(1e-3),
        sigma0_over_t: Some(1.0),
        newton_iterations: 4,
        wall_s: 0.01,
        branch: Some("helicoid".into()),
        stable: Some(true),
        gradient_norm: Some(1e-10),
        regularized_iterations: Some(0),
        extension: Some(-1e-3),
    }
}

fn result(inv_eps: f64) -> ResultRow {
    ResultRow {
        inv_eps,
        alpha_c: Some(30.0),
        alpha_c_amplitude: Some(31.0),
        lambda_over_l: Some(0.05),
        lambda_over_l_onset: Some(0.06),
        r_wr_over_w: Some(0.2),
        sigma_c_over_t: Some(-1.5),
        phase: "longitudinal".into(),
        nodes: 200,
        solves: 10,
        wall_s: 1.0,
        result_json: "{}".into(),
    }
}

fn count(conn: &Connection, sql: &str) -> i64 {
    conn.query_row(sql, [], |r| r.get(0)).unwrap()
}

fn state_of(conn: &Connection, id: &str) -> JobState {
    store::read_job(conn, id).unwrap().unwrap().state
}

#[test]
fn enqueue_is_idempotent() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001, 0.002, 0.003]);
    let r1 = enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    assert_eq!((r1.jobs, r1.inserted, r1.existing), (3, 3, 0));
    let r2 = enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    assert_eq!(
        (r2.jobs, r2.inserted, r2.existing, r2.unlinked),
        (3, 0, 3, 0)
    );
    assert_eq!(count(&conn, "SELECT count(*) FROM jobs"), 3);
    assert_eq!(count(&conn, "SELECT count(*) FROM campaign_jobs"), 3);
    assert_eq!(count(&conn, "SELECT count(*) FROM campaigns"), 1);
    let jobs = store::read_jobs(&conn, Some("a")).unwrap();
    let ids: Vec<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
    let expected: Vec<&str> = s.jobs.iter().map(|j| j.id.as_str()).collect();
    assert_eq!(ids, expected);
    assert_eq!(jobs[1].params::<SampleParams>().unwrap(), s.jobs[1].params);
    // Typed columns match the parameters.
    let inv: f64 = conn
        .query_row(
            "SELECT inv_eps FROM jobs WHERE id = ?1",
            [&s.jobs[0].id],
            |r| r.get(0),
        )
        .unwrap();
    assert!((inv - 10.0).abs() < 1e-9);
}

#[test]
fn overlapping_sweeps_share_jobs() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let a = sweep_of("a", &[0.001, 0.002]);
    enqueue(&conn, &a, &EnqueueOptions::default()).unwrap();
    let lease = claim(&conn, Some("a"), &prov(), LONG).unwrap().unwrap();
    assert_eq!(lease.job_id, a.jobs[0].id);
    complete(&conn, &lease.job_id, &lease.token, &result(10.0), &[]).unwrap();

    let b = sweep_of("b", &[0.001, 0.004]);
    let rb = enqueue(&conn, &b, &EnqueueOptions::default()).unwrap();
    assert_eq!((rb.inserted, rb.existing, rb.done), (1, 1, 1));
    assert_eq!(count(&conn, "SELECT count(*) FROM jobs"), 3);
    let campaigns: String = conn
        .query_row(
            "SELECT campaigns FROM results_view WHERE job_id = ?1",
            [&a.jobs[0].id],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(campaigns.split(',').count(), 2, "{campaigns}");
    // Campaign b's runner only sees b's undone job.
    let lb = claim(&conn, Some("b"), &prov(), LONG).unwrap().unwrap();
    assert_eq!(lb.job_id, b.jobs[1].id);
    assert!(claim(&conn, Some("b"), &prov(), LONG).unwrap().is_none());
    assert!(matches!(
        claim(&conn, Some("zzz"), &prov(), LONG),
        Err(QueueError::UnknownCampaign(_))
    ));
    // Shrinking a sweep unlinks, but keeps, the dropped job.
    let a2 = sweep_of("a", &[0.001]);
    let r = enqueue(&conn, &a2, &EnqueueOptions::default()).unwrap();
    assert_eq!(r.unlinked, 1);
    assert_eq!(count(&conn, "SELECT count(*) FROM jobs"), 3);
    assert_eq!(store::read_jobs(&conn, Some("a")).unwrap().len(), 1);
}

#[test]
fn claims_oldest_first_and_records_provenance() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.003, 0.001, 0.002]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let p = prov();
    for job in &s.jobs {
        let l = claim(&conn, None, &p, LONG).unwrap().unwrap();
        assert_eq!(l.job_id, job.id);
        assert_eq!(l.params, job.params);
        assert_eq!(l.attempt, 1);
        assert_eq!(l.token.len(), 32);
    }
    assert!(claim(&conn, None, &p, LONG).unwrap().is_none());
    let a = store::read_attempts(&conn, &s.jobs[0].id).unwrap();
    assert_eq!(a.len(), 1);
    assert_eq!(a[0].pid, std::process::id());
    assert_eq!(a[0].version, env!("CARGO_PKG_VERSION"));
    assert!(!a[0].host.is_empty());
    assert_eq!(a[0].outcome, None);
}

#[test]
fn concurrent_claimers_never_share_a_job() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let taus: Vec<f64> = (1..=60).map(|i| f64::from(i) * 1e-4).collect();
    let s = sweep_of("a", &taus);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    drop(conn);
    let barrier = Arc::new(Barrier::new(4));
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let path = path.clone();
            let barrier = barrier.clone();
            thread::spawn(move || {
                let conn = store::open(&path).unwrap();
                let p = prov();
                barrier.wait();
                let mut mine = Vec::new();
                while let Some(l) = claim(&conn, None, &p, LONG).unwrap() {
                    write_steps(&conn, &l.job_id, &l.token, &[step(0)], &[]).unwrap();
                    complete(&conn, &l.job_id, &l.token, &result(1.0), &[]).unwrap();
                    mine.push(l.job_id);
                }
                mine
            })
        })
        .collect();
    let mut all: Vec<String> = handles
        .into_iter()
        .flat_map(|h| h.join().unwrap())
        .collect();
    assert_eq!(all.len(), 60);
    all.sort();
    all.dedup();
    assert_eq!(all.len(), 60, "a job was claimed twice");
    let conn = store::open(&path).unwrap();
    assert_eq!(
        count(&conn, "SELECT count(*) FROM jobs WHERE state = 'done'"),
        60
    );
    assert_eq!(count(&conn, "SELECT count(*) FROM attempts"), 60);
    assert_eq!(count(&conn, "SELECT count(*) FROM samples"), 60);
}

#[test]
fn expired_lease_is_reclaimed_and_stale_writes_fenced() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let stale = claim(&conn, None, &prov(), Duration::ZERO)
        .unwrap()
        .unwrap();
    // Before anyone reclaims it, the token still fences in.
    write_steps(&conn, &stale.job_id, &stale.token, &[step(0)], &[]).unwrap();
    thread::sleep(Duration::from_millis(20));
    let fresh = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_eq!(fresh.job_id, stale.job_id);
    assert_eq!(fresh.attempt, 2);
    assert_ne!(fresh.token, stale.token);
    let job = store::read_job(&conn, &fresh.job_id).unwrap().unwrap();
    assert_eq!(job.attempts, 2);
    let attempts = store::read_attempts(&conn, &fresh.job_id).unwrap();
    assert_eq!(attempts[0].outcome.as_deref(), Some("lease_expired"));
    assert_eq!(attempts[1].outcome, None);

    // Every write of the stale worker is rejected and changes nothing.
    let id = &stale.job_id;
    let lost = |r: Result<(), QueueError>| {
        assert!(
            matches!(r, Err(QueueError::LeaseLost { ref job_id }) if job_id == id),
            "{r:?}"
        )
    };
    lost(write_steps(&conn, id, &stale.token, &[step(1)], &[]));
    lost(write_checkpoint(
        &conn,
        id,
        &stale.token,
        &Checkpoint {
            step: 1,
            alpha: 2.0,
            state: vec![1, 2, 3],
        },
    ));
    lost(complete(&conn, id, &stale.token, &result(10.0), &[]));
    lost(fail(&conn, id, &stale.token, "boom"));
    lost(release(&conn, id, &stale.token, "stop"));
    lost(discard_checkpoint(&conn, id, &stale.token));
    lost(heartbeat(&conn, id, &stale.token, LONG).map(|_| ()));
    lost(prepare_resume(&conn, id, &stale.token).map(|_| ()));
    assert_eq!(
        count(&conn, "SELECT count(*) FROM samples WHERE step = 1"),
        0
    );
    assert_eq!(count(&conn, "SELECT count(*) FROM checkpoints"), 0);
    assert_eq!(count(&conn, "SELECT count(*) FROM results"), 0);
    assert_eq!(state_of(&conn, id), JobState::Running);

    // The live worker's writes go through.
    let exp = heartbeat(&conn, id, &fresh.token, LONG).unwrap();
    assert!(exp > fresh.expires_at - 1.0);
    complete(
        &conn,
        id,
        &fresh.token,
        &result(10.0),
        &[StressRow {
            alpha: 30.0,
            sigma0_over_t: -0.5,
            buckled: false,
            onset_ratio: None,
        }],
    )
    .unwrap();
    assert_eq!(state_of(&conn, id), JobState::Done);
    // And after completion the live token is spent too.
    lost(write_steps(&conn, id, &fresh.token, &[step(2)], &[]));
    assert_eq!(store::read_stress_points(&conn, id).unwrap().len(), 1);
    assert_eq!(
        store::read_result(&conn, id).unwrap().unwrap().alpha_c,
        Some(30.0)
    );
}

#[test]
fn expired_leases_past_max_attempts_fail() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions { max_attempts: 2 }).unwrap();
    for _ in 0..2 {
        claim(&conn, None, &prov(), Duration::ZERO)
            .unwrap()
            .unwrap();
        thread::sleep(Duration::from_millis(20));
    }
    assert!(claim(&conn, None, &prov(), LONG).unwrap().is_none());
    let job = store::read_job(&conn, &s.jobs[0].id).unwrap().unwrap();
    assert_eq!(job.state, JobState::Failed);
    let why = job.last_error.unwrap();
    assert!(
        why.starts_with("lease expired 2 times in a row without progress"),
        "{why}"
    );
    // retry_failed gives it a fresh budget.
    assert_eq!(retry_failed(&conn, Some("a")).unwrap(), 1);
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_eq!(l.attempt, 3);
    assert_eq!(
        store::read_job(&conn, &l.job_id).unwrap().unwrap().attempts,
        1
    );
}

/// A worker that dies after storing a checkpoint made progress: that
/// attempt is not counted and the count starts again, so a job killed over
/// and over still finishes; one that dies before a checkpoint is counted,
/// so a crash loop stops after `max_attempts` deaths in a row.
#[test]
fn expired_attempts_that_checkpointed_are_not_counted() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions { max_attempts: 2 }).unwrap();
    let id = &s.jobs[0].id;
    // One killed run of the job: with a checkpoint written under its lease
    // (`step`) or without; then the job's attempt count and state.
    let killed = |step: Option<u32>| {
        let l = claim(&conn, None, &prov(), Duration::ZERO)
            .unwrap()
            .unwrap();
        prepare_resume(&conn, id, &l.token).unwrap();
        if let Some(step) = step {
            let cp = Checkpoint {
                step,
                alpha: 2.0 * f64::from(step),
                state: vec![1; 4],
            };
            write_checkpoint(&conn, id, &l.token, &cp).unwrap();
        }
        thread::sleep(Duration::from_millis(20));
        reap_expired(&conn).unwrap();
        let job = store::read_job(&conn, id).unwrap().unwrap();
        (job.attempts, job.state)
    };
    // Five killed runs, each a checkpoint further: none is counted.
    for k in 1..=5u32 {
        assert_eq!(killed(Some(5 * k)), (0, JobState::Queued), "run {k}");
        let last = store::read_attempts(&conn, id).unwrap().pop().unwrap();
        assert_eq!(last.outcome.as_deref(), Some("lease_expired"));
        let why = last.error.unwrap();
        assert!(
            why.contains(&format!("checkpoint at step {}", 5 * k)),
            "{why}"
        );
    }
    // A death without progress counts; progress after it starts again.
    assert_eq!(killed(None), (1, JobState::Queued));
    assert_eq!(killed(Some(30)), (0, JobState::Queued));
    // Two deaths in a row without a new checkpoint fail it, with the reason.
    assert_eq!(killed(None), (1, JobState::Queued));
    assert_eq!(killed(None), (2, JobState::Failed));
    let job = store::read_job(&conn, id).unwrap().unwrap();
    let why = job.last_error.unwrap();
    assert!(why.contains("2 times in a row without progress"), "{why}");
    assert!(why.contains("--retry-failed"), "{why}");
    assert_eq!(store::read_attempts(&conn, id).unwrap().len(), 9);
}

#[test]
fn fail_marks_the_job_failed_at_once() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001, 0.002]);
    enqueue(&conn, &s, &EnqueueOptions { max_attempts: 3 }).unwrap();
    let bad = &s.jobs[0].id;
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_eq!(&l.job_id, bad);
    write_checkpoint(
        &conn,
        bad,
        &l.token,
        &Checkpoint {
            step: 0,
            alpha: 0.0,
            state: vec![1],
        },
    )
    .unwrap();
    // Deterministic: no requeue although two attempts remain.
    fail(&conn, bad, &l.token, "solver diverged").unwrap();
    assert_eq!(state_of(&conn, bad), JobState::Failed);
    assert!(
        store::read_checkpoint(&conn, bad).unwrap().is_none(),
        "a retry by hand starts from zero"
    );
    let other = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_ne!(&other.job_id, bad);
    complete(&conn, &other.job_id, &other.token, &result(20.0), &[]).unwrap();
    assert!(claim(&conn, None, &prov(), LONG).unwrap().is_none());
    let st = status(&conn, Some("a")).unwrap();
    assert_eq!(
        (st.counts.done, st.counts.failed, st.counts.total),
        (1, 1, 2)
    );
    assert_eq!(st.failed.len(), 1);
    assert_eq!(st.failed[0].error.as_deref(), Some("solver diverged"));
    assert_eq!(st.failed[0].attempts, 1);
    let attempts = store::read_attempts(&conn, bad).unwrap();
    assert_eq!(attempts.len(), 1);
    assert_eq!(attempts[0].outcome.as_deref(), Some("failed"));
    assert_eq!(attempts[0].error.as_deref(), Some("solver diverged"));
    // --retry-failed requeues it with a fresh budget.
    assert_eq!(retry_failed(&conn, None).unwrap(), 1);
    assert_eq!(state_of(&conn, bad), JobState::Queued);
    let again = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_eq!((&again.job_id, again.attempt), (bad, 2));
}

#[test]
fn release_requeues_without_spending_an_attempt_and_keeps_the_checkpoint() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions { max_attempts: 1 }).unwrap();
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let id = &l.job_id;
    write_steps(&conn, id, &l.token, &[step(0), step(1)], &[]).unwrap();
    let cp = Checkpoint {
        step: 1,
        alpha: 2.0,
        state: vec![7; 8],
    };
    write_checkpoint(&conn, id, &l.token, &cp).unwrap();
    assert!(matches!(
        release(&conn, id, "not-the-token", "stop"),
        Err(QueueError::LeaseLost { .. })
    ));
    assert_eq!(state_of(&conn, id), JobState::Running);
    release(&conn, id, &l.token, "stopped by the user").unwrap();
    // Released once: the token fences nothing any more.
    assert!(matches!(
        release(&conn, id, &l.token, "again"),
        Err(QueueError::LeaseLost { .. })
    ));
    assert!(matches!(
        complete(&conn, id, &l.token, &result(1.0), &[]),
        Err(QueueError::LeaseLost { .. })
    ));
    let job = store::read_job(&conn, id).unwrap().unwrap();
    assert_eq!((job.state, job.attempts), (JobState::Queued, 0));
    let attempts = store::read_attempts(&conn, id).unwrap();
    assert_eq!(attempts[0].outcome.as_deref(), Some("interrupted"));
    assert_eq!(attempts[0].error.as_deref(), Some("stopped by the user"));
    assert!(attempts[0].ended_at.is_some());
    // With max_attempts = 1 the job can still be claimed, and resumes.
    let l2 = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    assert_eq!((&l2.job_id, l2.attempt), (id, 2));
    assert_eq!(prepare_resume(&conn, id, &l2.token).unwrap(), Some(cp));
    assert_eq!(store::read_steps(&conn, id).unwrap().len(), 2);
}

#[test]
fn steps_are_idempotent_and_resume_truncates() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let id = &l.job_id;
    let steps: Vec<StepRow> = (0..6).map(step).collect();
    let prof = |st: u32| ProfileRow {
        step: st,
        bin: 0,
        x_over_w: 0.0,
        sigma_yy_over_t: 1.0,
    };
    write_steps(&conn, id, &l.token, &steps[..4], &[prof(0), prof(3)]).unwrap();
    write_checkpoint(
        &conn,
        id,
        &l.token,
        &Checkpoint {
            step: 2,
            alpha: 4.0,
            state: vec![9; 16],
        },
    )
    .unwrap();
    write_steps(&conn, id, &l.token, &steps[2..], &[]).unwrap();
    assert_eq!(store::read_steps(&conn, id).unwrap(), steps);

    // The worker dies; the next one resumes from the checkpoint at step 2.
    conn.execute("UPDATE jobs SET lease_expires_at = 0 WHERE id = ?1", [id])
        .unwrap();
    let l2 = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let cp = prepare_resume(&conn, id, &l2.token).unwrap().unwrap();
    assert_eq!((cp.step, cp.alpha, cp.state.len()), (2, 4.0, 16));
    assert_eq!(store::read_steps(&conn, id).unwrap(), steps[..3].to_vec());
    assert_eq!(
        store::read_profiles(&conn, id, None).unwrap(),
        vec![prof(0)]
    );
    write_steps(&conn, id, &l2.token, &steps[3..], &[]).unwrap();
    let got = store::read_steps(&conn, id).unwrap();
    assert_eq!(got, steps, "no duplicates, no gaps");
    complete(&conn, id, &l2.token, &result(10.0), &[]).unwrap();
    assert!(store::read_checkpoint(&conn, id).unwrap().is_none());
    let done = store::read_results(&conn, Some("a")).unwrap();
    assert_eq!(done.len(), 1);
    assert_eq!(done[0].params::<SampleParams>().unwrap(), s.jobs[0].params);
}

#[test]
fn discard_checkpoint_drops_it_and_every_step() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let id = &l.job_id;
    let prof = ProfileRow {
        step: 1,
        bin: 0,
        x_over_w: 0.0,
        sigma_yy_over_t: 1.0,
    };
    write_steps(&conn, id, &l.token, &[step(0), step(1)], &[prof]).unwrap();
    let cp = Checkpoint {
        step: 1,
        alpha: 2.0,
        state: vec![1; 4],
    };
    write_checkpoint(&conn, id, &l.token, &cp).unwrap();
    assert!(matches!(
        discard_checkpoint(&conn, id, "not-the-token"),
        Err(QueueError::LeaseLost { .. })
    ));
    assert_eq!(store::read_checkpoint(&conn, id).unwrap(), Some(cp));
    discard_checkpoint(&conn, id, &l.token).unwrap();
    assert!(store::read_checkpoint(&conn, id).unwrap().is_none());
    assert!(store::read_steps(&conn, id).unwrap().is_empty());
    assert!(store::read_profiles(&conn, id, None).unwrap().is_empty());
    assert_eq!(state_of(&conn, id), JobState::Running);
}

#[test]
fn batched_writes_roll_back_only_the_lost_lease() {
    let (_d, path) = db();
    let mut conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001, 0.002]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let a = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let b = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    let tx = conn
        .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
        .unwrap();
    write_steps(&tx, &a.job_id, &a.token, &[step(0), step(1)], &[]).unwrap();
    let r = write_steps(&tx, &b.job_id, "not-the-token", &[step(0)], &[]);
    assert!(matches!(r, Err(QueueError::LeaseLost { .. })));
    complete(&tx, &a.job_id, &a.token, &result(10.0), &[]).unwrap();
    tx.commit().unwrap();
    assert_eq!(store::read_steps(&conn, &a.job_id).unwrap().len(), 2);
    assert_eq!(store::read_steps(&conn, &b.job_id).unwrap().len(), 0);
    assert_eq!(state_of(&conn, &a.job_id), JobState::Done);
}

#[test]
fn reader_is_not_blocked_by_a_writer() {
    let (_d, path) = db();
    let writer = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001, 0.002, 0.003]);
    enqueue(&writer, &s, &EnqueueOptions::default()).unwrap();
    let l = claim(&writer, None, &prov(), LONG).unwrap().unwrap();
    writer.execute_batch("BEGIN IMMEDIATE").unwrap();
    write_steps(&writer, &l.job_id, &l.token, &[step(0)], &[]).unwrap();

    // While the write transaction is open, a read-only connection in another
    // thread reads at once (WAL), seeing the last committed state.
    let p = path.clone();
    let reader = thread::spawn(move || {
        let t0 = std::time::Instant::now();
        let ro = store::open_read_only(&p).unwrap();
        let st = status(&ro, None).unwrap();
        let n: i64 = ro
            .query_row("SELECT count(*) FROM samples", [], |r| r.get(0))
            .unwrap();
        (st.counts, n, t0.elapsed())
    });
    let (counts, samples, took) = reader.join().unwrap();
    assert_eq!((counts.queued, counts.running, counts.total), (2, 1, 3));
    assert_eq!(samples, 0, "uncommitted rows are invisible");
    assert!(took < Duration::from_secs(5), "reader waited {took:?}");
    writer.execute_batch("COMMIT").unwrap();
    let ro = store::open_read_only(&path).unwrap();
    assert_eq!(count(&ro, "SELECT count(*) FROM samples"), 1);
}

#[test]
fn status_reports_running_throughput_and_eta() {
    let (_d, path) = db();
    let conn = store::open(&path).unwrap();
    let s = sweep_of("a", &[0.001, 0.002, 0.003, 0.004]);
    enqueue(&conn, &s, &EnqueueOptions::default()).unwrap();
    let st = status(&conn, None).unwrap();
    assert_eq!(st.counts.queued, 4);
    assert_eq!(st.jobs_per_hour, None);
    assert_eq!(st.eta_s, None);
    for _ in 0..2 {
        let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
        // Pretend each job took 10 s.
        conn.execute(
            "UPDATE attempts SET started_at = started_at - 10 WHERE job_id = ?1",
            [&l.job_id],
        )
        .unwrap();
        complete(&conn, &l.job_id, &l.token, &result(1.0), &[]).unwrap();
    }
    let l = claim(&conn, None, &prov(), LONG).unwrap().unwrap();
    write_steps(&conn, &l.job_id, &l.token, &[step(0), step(1)], &[]).unwrap();
    let st = status(&conn, Some("a")).unwrap();
    assert_eq!(
        (st.counts.queued, st.counts.running, st.counts.done),
        (1, 1, 2)
    );
    assert_eq!(st.campaigns.len(), 1);
    assert_eq!(st.campaigns[0].counts.total, 4);
    assert_eq!(st.running.len(), 1);
    assert_eq!(st.running[0].last_step, Some(1));
    assert_eq!(st.running[0].alpha, Some(2.0));
    assert!(!st.running[0].lease_expired);
    let rate = st.jobs_per_hour.unwrap();
    // Two jobs in a little over 10 s of wall clock: about 700 per hour.
    assert!(rate > 500.0 && rate < 720.0, "{rate}");
    let mean = st.mean_job_s.unwrap();
    assert!((mean - 10.0).abs() < 1.0, "{mean}");
    let eta = st.eta_s.unwrap();
    assert!((eta - 2.0 / rate * 3600.0).abs() < 1e-6);
}
