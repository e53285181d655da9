//! `jobs.failure_class` (migration 0005): back-filled on a schema-4 database
//! from the stored error by the stability study's rule, kept in step with
//! `last_error` by its trigger, written by `store::record_failure_class`,
//! and read back by the report as the solver's enum.

use ribbon::queue::{self, EnqueueOptions};
use ribbon::report::load::{accuracy_jobs, stability_jobs};
use ribbon::solver::FailureClass;
use ribbon::store;
use ribbon::sweep;
use rusqlite::Connection;

mod common;
use common::write_sweep;

const SWEEP: &str = r#"campaign = "fc"
[fixed]
nodes = 400
seed = 1

[grid]
h_over_w = { values = [0.005, 0.01, 0.02] }
width = 0.0254
tension = { values = [0.01, 0.03] }
"#;

/// The errors of the six jobs, in enqueue order, and the class each gets.
const ERRORS: [(&str, Option<&str>, Option<&str>); 6] = [
    (
        "failed",
        Some("stalled: equilibrium failed at step 0 (alpha = 30.0000, eta = 0.4): Stalled"),
        Some("stalled"),
    ),
    (
        "failed",
        Some("factorization_failed: stability analysis at alpha = 12.0000"),
        Some("factorization_failed"),
    ),
    (
        "failed",
        Some(" nan : explicit time step 4 failed"),
        Some("nan"),
    ),
    // not the method's: no class (today's accuracy rule said `panic`)
    ("failed", Some("panic: index out of bounds"), None),
    // from before the class prefix: names no class
    (
        "failed",
        Some("equilibrium failed at step 2 (alpha = 1.0000, eta = 0.1)"),
        None,
    ),
    ("queued", None, None),
];

fn classes(conn: &Connection) -> Vec<Option<String>> {
    conn.prepare("SELECT failure_class FROM jobs ORDER BY seq")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

/// A schema-4 database (the column and trigger of 0005 and the column of
/// 0006 removed again) with
/// the six jobs' states and errors written as a schema-4 ribbon wrote them.
fn schema_4_database(dir: &std::path::Path) -> std::path::PathBuf {
    let sweep = sweep::load(&write_sweep(dir, "fc.toml", SWEEP)).unwrap();
    assert_eq!(sweep.jobs.len(), ERRORS.len());
    let db = dir.join("fc.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions::default()).unwrap();
    conn.execute_batch(
        "ALTER TABLE stress_points DROP COLUMN onset_ratio;
         DROP TRIGGER jobs_failure_class_follows_last_error;
         ALTER TABLE jobs DROP COLUMN failure_class;
         PRAGMA user_version = 4;",
    )
    .unwrap();
    let ids: Vec<String> = conn
        .prepare("SELECT id FROM jobs ORDER BY seq")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    for (id, (state, error, _)) in ids.iter().zip(ERRORS) {
        conn.execute(
            "UPDATE jobs SET state = ?2, last_error = ?3 WHERE id = ?1",
            rusqlite::params![id, state, error],
        )
        .unwrap();
    }
    db
}

#[test]
fn migration_0005_back_fills_the_class_and_the_report_reads_the_enum() {
    let dir = tempfile::tempdir().unwrap();
    let db = schema_4_database(dir.path());
    assert!(
        store::open_read_only(&db).is_err(),
        "schema 4 must be migrated first"
    );
    let conn = store::open(&db).unwrap();
    assert_eq!(store::schema_version(&conn).unwrap(), store::SCHEMA_VERSION);
    let expected: Vec<Option<String>> = ERRORS.iter().map(|e| e.2.map(str::to_string)).collect();
    assert_eq!(classes(&conn), expected);

    // read back as the enum, by both studies' loaders
    let want = [
        Some(FailureClass::Stalled),
        Some(FailureClass::FactorizationFailed),
        Some(FailureClass::Nan),
        None,
        None,
        None,
    ];
    let acc: Vec<_> = accuracy_jobs(&conn, None)
        .unwrap()
        .iter()
        .map(|j| j.failure_class)
        .collect();
    assert_eq!(acc, want);
    let stab: Vec<_> = stability_jobs(&conn, Some("fc"))
        .unwrap()
        .iter()
        .map(|j| (j.failure_class, j.failure_class()))
        .collect();
    assert_eq!(stab[0], (want[0], Some("stalled".to_string())));
    assert_eq!(stab[3], (None, Some("other".to_string())));
    assert_eq!(stab[5], (None, None));
}

#[test]
fn the_class_follows_the_error_and_the_runner_s_write_stands() {
    let dir = tempfile::tempdir().unwrap();
    let db = schema_4_database(dir.path());
    let conn = store::open(&db).unwrap();
    let id = |seq: i64| -> String {
        conn.query_row(
            "SELECT id FROM jobs ORDER BY seq LIMIT 1 OFFSET ?1",
            [seq],
            |r| r.get(0),
        )
        .unwrap()
    };
    // another writer changes the text (a merge, a reaped lease): same rule
    conn.execute(
        "UPDATE jobs SET last_error = 'diverged: explicit time step 9' WHERE id = ?1",
        [id(3)],
    )
    .unwrap();
    conn.execute("UPDATE jobs SET last_error = NULL WHERE id = ?1", [id(0)])
        .unwrap();
    let c = classes(&conn);
    assert_eq!(c[3].as_deref(), Some("diverged"));
    assert_eq!(c[0], None);

    // the runner's write from the enum, on failed jobs only
    assert!(store::record_failure_class(&conn, &id(4), Some("stalled")).unwrap());
    assert!(!store::record_failure_class(&conn, &id(5), Some("nan")).unwrap());
    assert!(store::record_failure_class(&conn, &id(1), None).unwrap());
    let c = classes(&conn);
    assert_eq!(
        (c[4].as_deref(), c[5].as_deref(), c[1].as_deref()),
        (Some("stalled"), None, None)
    );
    // the column holds class words only
    assert!(store::record_failure_class(&conn, &id(4), Some("panic")).is_err());
}
