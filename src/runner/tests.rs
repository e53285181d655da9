use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use super::*;
use crate::queue::{self, EnqueueOptions};
use crate::store;

const SWEEP: &str = r#"
campaign = "unit"
[fixed]
nodes = 400
alpha_max = 40
alpha_step = 5
stress_alphas = [30]
[grid]
h_over_w = 0.01
width = 0.0254
tension = { values = [0.002, 0.004, 0.008] }
"#;

/// Panics for the middle tension, runs the real sample otherwise.
fn panicky(
    p: &SampleParams,
    on_step: &mut dyn FnMut(&StepRecord),
) -> Result<SampleResult, SampleError> {
    if p.tension == 0.004 {
        panic!("boom at T = {}", p.tension);
    }
    simulate_sample(p, on_step)
}

#[test]
fn a_panicking_sample_is_recorded_as_failed_and_the_others_finish() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unit.toml");
    std::fs::write(&path, SWEEP).unwrap();
    let sweep = crate::sweep::load(&path).unwrap();
    let db = dir.path().join("unit.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions { max_attempts: 2 }).unwrap();
    let opts = RunOptions {
        workers: 2,
        lease: Duration::from_secs(5),
        progress: ProgressMode::Quiet,
        simulate: panicky,
    };
    let s = run(conn, "unit", &opts, Arc::new(AtomicBool::new(false))).unwrap();
    assert_eq!((s.done, s.failed, s.retried), (2, 1, 1), "{s:?}");
    let conn = store::open(&db).unwrap();
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!((st.counts.done, st.counts.failed), (2, 1));
    let err: String = conn
        .query_row(
            "SELECT last_error FROM jobs WHERE state = 'failed'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert!(err.starts_with("panic: boom at T = 0.004"), "{err}");
}

#[test]
fn a_stop_before_the_start_claims_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unit.toml");
    std::fs::write(&path, SWEEP).unwrap();
    let sweep = crate::sweep::load(&path).unwrap();
    let db = dir.path().join("unit.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions::default()).unwrap();
    let opts = RunOptions {
        workers: 2,
        progress: ProgressMode::Quiet,
        ..RunOptions::default()
    };
    let s = run(conn, "unit", &opts, Arc::new(AtomicBool::new(true))).unwrap();
    assert!(s.interrupted);
    assert_eq!(s.done, 0);
    let conn = store::open(&db).unwrap();
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!((st.counts.queued, st.counts.running), (3, 0));
}

#[test]
fn give_back_requeues_without_spending_an_attempt() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unit.toml");
    std::fs::write(&path, SWEEP).unwrap();
    let sweep = crate::sweep::load(&path).unwrap();
    let conn = store::open(&dir.path().join("unit.sqlite")).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions::default()).unwrap();
    let prov = Provenance::current();
    let lease = queue::claim(&conn, Some("unit"), &prov, Duration::from_secs(60))
        .unwrap()
        .unwrap();
    assert!(!give_back(&conn, &lease.job_id, "not-the-token").unwrap());
    assert!(give_back(&conn, &lease.job_id, &lease.token).unwrap());
    assert!(!give_back(&conn, &lease.job_id, &lease.token).unwrap());
    let (state, attempts): (String, u32) = conn
        .query_row(
            "SELECT state, attempts FROM jobs WHERE id = ?1",
            [&lease.job_id],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    assert_eq!((state.as_str(), attempts), ("queued", 0));
    // The old token fences nothing any more.
    assert!(matches!(
        queue::complete(
            &conn,
            &lease.job_id,
            &lease.token,
            &ResultRow {
                inv_eps: 1.0,
                alpha_c: None,
                alpha_c_amplitude: None,
                lambda_over_l: None,
                lambda_over_l_onset: None,
                r_wr_over_w: None,
                sigma_c_over_t: None,
                phase: "stable".into(),
                nodes: 1,
                solves: 1,
                wall_s: 0.0,
                result_json: "{}".into(),
            },
            &[],
        ),
        Err(QueueError::LeaseLost { .. })
    ));
}
