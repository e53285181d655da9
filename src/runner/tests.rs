use std::path::PathBuf;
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

/// The unit campaign (three jobs, `max_attempts` each) enqueued in a fresh
/// database: the directory (kept alive by the caller), the database path,
/// and a connection to hand to [`run`].
fn campaign(max_attempts: u32) -> (tempfile::TempDir, PathBuf, Connection) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unit.toml");
    std::fs::write(&path, SWEEP).unwrap();
    let sweep = crate::sweep::load(&path).unwrap();
    let db = dir.path().join("unit.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions { max_attempts }).unwrap();
    (dir, db, conn)
}

/// Two quiet workers with a short lease, running `simulate`.
fn options(simulate: Simulate) -> RunOptions {
    RunOptions {
        workers: 2,
        lease: Duration::from_secs(5),
        progress: ProgressMode::Quiet,
        simulate,
    }
}

/// Panics for the middle tension, returns an error for the largest, runs
/// the real sample otherwise.
fn faulty(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    observer: &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError> {
    if p.tension == 0.004 {
        panic!("boom at T = {}", p.tension);
    }
    if p.tension == 0.008 {
        return Err(SampleError::Calibration(format!(
            "no luck at T = {}",
            p.tension
        )));
    }
    simulate_sample(p, resume, observer)
}

#[test]
fn panicking_and_failing_samples_are_failed_at_once_and_the_other_finishes() {
    let (_dir, db, conn) = campaign(3);
    let s = run(
        conn,
        "unit",
        &options(faulty),
        Arc::new(AtomicBool::new(false)),
    )
    .unwrap();
    assert_eq!(
        (s.done, s.failed, s.lost, s.given_back),
        (1, 2, 0, 0),
        "{s:?}"
    );
    let conn = store::open(&db).unwrap();
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!((st.counts.done, st.counts.failed), (1, 2));
    let mut stmt = conn
        .prepare(
            "SELECT last_error, attempts, (SELECT count(*) FROM attempts a WHERE a.job_id = j.id)
               FROM jobs j WHERE state = 'failed' ORDER BY tension",
        )
        .unwrap();
    let failed: Vec<(String, i64, i64)> = stmt
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert!(
        failed[0].0.starts_with("panic: boom at T = 0.004"),
        "{failed:?}"
    );
    assert!(failed[1].0.contains("no luck at T = 0.008"), "{failed:?}");
    // a panic and a calibration failure are not the method's: no class
    let classes: Vec<Option<String>> = conn
        .prepare("SELECT failure_class FROM jobs WHERE state = 'failed'")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(classes, vec![None, None]);
    for (_, attempts, rows) in &failed {
        assert_eq!(
            (*attempts, *rows),
            (1, 1),
            "deterministic failures are not retried"
        );
    }
}

#[test]
fn a_stop_before_the_start_claims_nothing() {
    let (_dir, db, conn) = campaign(3);
    let s = run(
        conn,
        "unit",
        &options(simulate_sample),
        Arc::new(AtomicBool::new(true)),
    )
    .unwrap();
    assert!(s.interrupted);
    assert_eq!(s.done, 0);
    let conn = store::open(&db).unwrap();
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!((st.counts.queued, st.counts.running), (3, 0));
}

/// A write that fails mid-run (here the database may not grow: SQLITE_FULL,
/// as on a full disk) ends the run with an error that says what failed and
/// what became of the running jobs: given back, queued again at once, the
/// attempt not counted.
/// The real sample, each step reported a hundred times more (under step
/// numbers of its own): enough rows that the first job's writes cannot fit
/// in the free space of the database's existing pages, whatever the
/// protocol's step count.
fn wordy(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    observer: &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError> {
    /// Passes every step on a hundred and one times, checkpoints once.
    struct Repeat<'a>(&'a mut dyn SampleObserver);
    impl SampleObserver for Repeat<'_> {
        fn step(&mut self, r: &StepRecord) {
            self.0.step(r);
            for k in 1..=100 {
                self.0.step(&StepRecord {
                    step: r.step + 1_000_000 * k,
                    ..r.clone()
                });
            }
        }
        fn checkpoint(&mut self, progress: &SampleProgress) {
            self.0.checkpoint(progress)
        }
    }
    simulate_sample(p, resume, &mut Repeat(observer))
}

#[test]
fn a_failed_write_gives_the_running_jobs_back_and_says_so() {
    let (_dir, db, conn) = campaign(3);
    let pages: i64 = conn
        .query_row("PRAGMA page_count", [], |r| r.get(0))
        .unwrap();
    conn.pragma_update(None, "max_page_count", pages).unwrap();
    let e = run(
        conn,
        "unit",
        &options(wordy),
        Arc::new(AtomicBool::new(false)),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("writing the database failed: database or disk is full; "),
        "{msg}"
    );
    assert!(msg.contains("given back to the queue"), "{msg}");
    assert!(!msg.contains("could not"), "{msg}");
    let conn = store::open(&db).unwrap();
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!(
        (st.counts.queued, st.counts.running, st.counts.done),
        (3, 0, 0)
    );
    let (outcomes, counted): (Vec<String>, i64) = (
        conn.prepare("SELECT outcome FROM attempts")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .map(Result::unwrap)
            .collect(),
        conn.query_row("SELECT sum(attempts) FROM jobs", [], |r| r.get(0))
            .unwrap(),
    );
    assert!(!outcomes.is_empty());
    assert!(outcomes.iter().all(|o| o == "interrupted"), "{outcomes:?}");
    assert_eq!(counted, 0);
}

/// When the give-back cannot be written either, the jobs stay held and the
/// message says for how long and what happens next.
#[test]
fn jobs_that_cannot_be_given_back_are_reported_held() {
    let (_dir, db, conn) = campaign(3);
    let lease = queue::claim(&conn, Some("unit"), &Provenance::current(), DEFAULT_LEASE)
        .unwrap()
        .unwrap();
    let mut active = HashMap::new();
    let job = || ActiveJob {
        token: lease.token.clone(),
        worker: 0,
        cancel: Arc::new(AtomicBool::new(false)),
    };
    active.insert(lease.job_id.clone(), job());
    let read_only = store::open_read_only(&db).unwrap();
    let (given, held) = give_back_all(&read_only, &mut active, Duration::from_millis(200));
    assert_eq!(given, 0);
    let (n, why) = held.clone().unwrap();
    assert_eq!(n, 1);
    assert!(
        why.contains("readonly") && !why.starts_with("database"),
        "{why}"
    );
    let text = aftermath(given, held, DEFAULT_LEASE);
    assert!(
        text.contains("1 running job could not be given back")
            && text.contains("held until their leases expire (within 60 s)"),
        "{text}"
    );
    // Through a writable connection the same give-back goes through.
    let (given, held) = give_back_all(&conn, &mut active, Duration::from_millis(200));
    assert_eq!((given, held), (1, None));
    assert!(active.is_empty());
    let st = queue::status(&conn, Some("unit")).unwrap();
    assert_eq!((st.counts.queued, st.counts.running), (3, 0));
}
