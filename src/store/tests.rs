use super::*;

fn tmp() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.sqlite");
    (dir, path)
}

#[test]
fn open_creates_schema_with_pragmas() {
    let (_d, path) = tmp();
    let conn = open(&path).unwrap();
    assert_eq!(schema_version(&conn).unwrap(), SCHEMA_VERSION);
    let mode: String = conn
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(mode, "wal");
    let fk: i64 = conn
        .query_row("PRAGMA foreign_keys", [], |r| r.get(0))
        .unwrap();
    assert_eq!(fk, 1);
    let sync: i64 = conn
        .query_row("PRAGMA synchronous", [], |r| r.get(0))
        .unwrap();
    assert_eq!(sync, 1, "NORMAL");
    let tables: Vec<String> = conn
        .prepare("SELECT name FROM sqlite_schema WHERE type IN ('table', 'view') ORDER BY name")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    for t in [
        "attempts",
        "campaign_jobs",
        "campaigns",
        "checkpoints",
        "jobs",
        "profiles",
        "results",
        "results_view",
        "samples",
        "stress_points",
    ] {
        assert!(tables.iter().any(|x| x == t), "missing {t} in {tables:?}");
    }
    drop(conn);
    // Reopening is a no-op migration.
    let conn = open(&path).unwrap();
    assert_eq!(schema_version(&conn).unwrap(), SCHEMA_VERSION);
}

#[test]
fn state_check_constraint_holds() {
    let (_d, path) = tmp();
    let conn = open(&path).unwrap();
    let err = conn
        .execute(
            "INSERT INTO jobs (id, params_json, state, h_over_w, width, length, tension, inv_eps,
                 youngs_modulus, poisson, nodes, mesh, stretch, seed, created_at, updated_at)
             VALUES ('x', '{}', 'paused', 0.01, 0.0254, 0.457, 0.005, 50, 3.4e9, 0.3, 100,
                 'random', 'springs', 1, 0, 0)",
            [],
        )
        .unwrap_err();
    assert!(err.to_string().contains("CHECK"), "{err}");
    // Foreign keys are enforced.
    let err = conn
        .execute(
            "INSERT INTO samples (job_id, step, eta, alpha, energy_stretch, energy_bend,
                 energy_total, newton_iterations, wall_s) VALUES ('nope', 0, 0, 0, 0, 0, 0, 0, 0)",
            [],
        )
        .unwrap_err();
    assert!(err.to_string().contains("FOREIGN KEY"), "{err}");
}

#[test]
fn newer_schema_is_refused() {
    let (_d, path) = tmp();
    let conn = open(&path).unwrap();
    conn.pragma_update(None, "user_version", SCHEMA_VERSION as i64 + 1)
        .unwrap();
    drop(conn);
    let e = open(&path).unwrap_err();
    assert!(matches!(e, StoreError::NewerSchema { found, .. } if found == SCHEMA_VERSION + 1));
    assert!(
        e.to_string().contains("newer than this ribbon binary"),
        "{e}"
    );
    let e = open_read_only(&path).unwrap_err();
    assert!(matches!(e, StoreError::NewerSchema { .. }), "{e}");
}

#[test]
fn read_only_connection_cannot_write() {
    let (_d, path) = tmp();
    drop(open(&path).unwrap());
    let ro = open_read_only(&path).unwrap();
    let n: i64 = ro
        .query_row("SELECT count(*) FROM jobs", [], |r| r.get(0))
        .unwrap();
    assert_eq!(n, 0);
    let err = ro
        .execute(
            "INSERT INTO campaigns (name, created_at, updated_at) VALUES ('x', 0, 0)",
            [],
        )
        .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("readonly") || msg.contains("read-only"),
        "{msg}"
    );
    assert!(ro
        .execute_batch("PRAGMA query_only = OFF; DELETE FROM jobs")
        .is_err());
}

#[test]
fn read_only_refuses_missing_and_foreign_files() {
    let (d, path) = tmp();
    assert!(matches!(
        open_read_only(&path).unwrap_err(),
        StoreError::Missing(_)
    ));
    assert!(!path.exists(), "a read-only open must not create the file");
    let other = d.path().join("other.sqlite");
    Connection::open(&other)
        .unwrap()
        .execute_batch("CREATE TABLE t (x)")
        .unwrap();
    assert!(matches!(
        open_read_only(&other).unwrap_err(),
        StoreError::NotRibbon { .. }
    ));
}

/// Every file in `dir` with its bytes (the `-wal` and `-shm` included).
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn foreign_databases_are_refused_without_a_byte_changed() {
    let d = tempfile::tempdir().unwrap();
    let make = |name: &str, sql: &str| {
        let p = d.path().join(name);
        Connection::open(&p).unwrap().execute_batch(sql).unwrap();
        p
    };
    let foreign = [
        make(
            "mine.db",
            "CREATE TABLE my_data (x); INSERT INTO my_data VALUES (1)",
        ),
        make("version3.db", "PRAGMA user_version = 3"),
        make(
            "wal.db",
            "PRAGMA journal_mode = WAL; CREATE TABLE t (x); INSERT INTO t VALUES (2)",
        ),
        make(
            "other_app.db",
            "PRAGMA application_id = 1196444487; CREATE TABLE jobs (id)",
        ),
        // Ribbon's table names, but neither the id nor a schema version.
        make(
            "lookalike.db",
            "CREATE TABLE jobs (id); CREATE TABLE campaigns (id)",
        ),
    ];
    let text = d.path().join("notes.txt");
    std::fs::write(
        &text,
        "not a database at all, but longer than a header ".repeat(4),
    )
    .unwrap();
    let garbage = d.path().join("garbage.db");
    let mut bytes = b"SQLite format 3\0".to_vec();
    bytes.extend(std::iter::repeat_n(0xA5u8, 4096));
    std::fs::write(&garbage, bytes).unwrap();
    let before = snapshot(d.path());
    for path in foreign.iter().chain([&text, &garbage]) {
        for e in [open(path).unwrap_err(), open_read_only(path).unwrap_err()] {
            assert!(
                matches!(e, StoreError::NotRibbon { .. }),
                "{}: {e:?}",
                path.display()
            );
            let msg = e.to_string();
            assert!(msg.starts_with(&path.display().to_string()), "{msg}");
            assert!(msg.contains("is not a ribbon database"), "{msg}");
            assert!(!msg.contains('\n'), "{msg}");
            assert_eq!(crate::cli::exit_code(&anyhow::Error::new(e)), 2);
        }
    }
    assert_eq!(
        snapshot(d.path()),
        before,
        "a foreign file was changed or added to"
    );
}

#[test]
fn new_and_legacy_databases_get_the_application_id() {
    let app_id = |p: &Path| -> i32 {
        Connection::open(p)
            .unwrap()
            .query_row("PRAGMA application_id", [], |r| r.get(0))
            .unwrap()
    };
    let (d, path) = tmp();
    drop(open(&path).unwrap());
    assert_eq!(app_id(&path), APPLICATION_ID);
    // A database from before the id (schema 3, id 0) is still ribbon's:
    // readers accept it as it is, the next writer stamps it.
    Connection::open(&path)
        .unwrap()
        .pragma_update(None, "application_id", 0)
        .unwrap();
    drop(open_read_only(&path).unwrap());
    assert_eq!(app_id(&path), 0);
    drop(open(&path).unwrap());
    assert_eq!(app_id(&path), APPLICATION_ID);
    // An empty file (e.g. made by `touch` or a temp-file helper) is new.
    let empty = d.path().join("empty.sqlite");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(
        open_read_only(&empty).unwrap_err(),
        StoreError::NotRibbon { .. }
    ));
    let conn = open(&empty).unwrap();
    assert_eq!(schema_version(&conn).unwrap(), SCHEMA_VERSION);
    assert_eq!(app_id(&empty), APPLICATION_ID);
}

#[test]
fn read_only_opens_create_no_file() {
    // A closed WAL database has no -wal or -shm beside it; reading it must
    // not create them (they could not be, in a read-only directory), and no
    // statement may write anywhere: not `VACUUM INTO`, not `ATTACH`.
    let (d, path) = tmp();
    let conn = open(&path).unwrap();
    conn.execute_batch("INSERT INTO campaigns (name, created_at, updated_at) VALUES ('c', 0, 0)")
        .unwrap();
    drop(conn);
    let before = snapshot(d.path());
    assert_eq!(
        before.len(),
        1,
        "{:?}",
        before.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    let ro = open_read_only(&path).unwrap();
    let n: i64 = ro
        .query_row("SELECT count(*) FROM campaigns", [], |r| r.get(0))
        .unwrap();
    assert_eq!(n, 1);
    let copy = d.path().join("copy.db");
    for sql in [
        format!("VACUUM INTO '{}'", copy.display()),
        format!("ATTACH '{}' AS x", copy.display()),
        "PRAGMA query_only = OFF".to_string(),
        "PRAGMA temp_store = FILE".to_string(),
        "CREATE TEMP TABLE t (x)".to_string(),
        "DELETE FROM campaigns".to_string(),
    ] {
        assert!(ro.execute_batch(&sql).is_err(), "{sql} was allowed");
    }
    let ok: Vec<String> = ro
        .prepare("PRAGMA table_info(jobs)")
        .unwrap()
        .query_map([], |r| r.get(1))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert!(ok.iter().any(|c| c == "params_json"));
    drop(ro);
    assert_eq!(snapshot(d.path()), before);
}

#[test]
fn open_errors_name_the_path_once() {
    let d = tempfile::tempdir().unwrap();
    let dir_as_db = d.path().join("sub");
    std::fs::create_dir(&dir_as_db).unwrap();
    let e = open(&dir_as_db).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(&dir_as_db.display().to_string()), "{msg}");
    // No part of a cause is repeated (rusqlite's errors print their
    // message and then their source, the same text).
    let garbage = d.path().join("g.db");
    let mut bytes = b"SQLite format 3\0".to_vec();
    bytes.extend(std::iter::repeat_n(0xA5u8, 4096));
    std::fs::write(&garbage, bytes).unwrap();
    let e = anyhow::Error::new(open(&garbage).unwrap_err());
    let shown = format!("{e:#}");
    assert_eq!(shown.matches("not a database").count(), 1, "{shown}");
    assert!(!shown.contains("Error code"), "{shown}");
}

#[test]
fn concurrent_first_opens_all_succeed() {
    // Eight threads race to create and migrate the same new file, ten times.
    for _ in 0..10 {
        let (_d, path) = tmp();
        let handles: Vec<_> = (0..8)
            .map(|_| {
                let p = path.clone();
                std::thread::spawn(move || open(&p).map(|c| schema_version(&c).unwrap()))
            })
            .collect();
        for h in handles {
            match h.join().unwrap() {
                Ok(v) => assert_eq!(v, SCHEMA_VERSION),
                Err(e) => panic!("open failed: {e:?}"),
            }
        }
    }
}

#[test]
fn iso8601_formats_utc() {
    assert_eq!(iso8601(0.0), "1970-01-01T00:00:00Z");
    assert_eq!(iso8601(951_782_400.5), "2000-02-29T00:00:00Z");
    assert_eq!(iso8601(1_700_000_000.0), "2023-11-14T22:13:20Z");
}

/// A database at schema version 1 (only the first migration applied), with
/// one job, a finished attempt and a step, as a `ribbon` of that version
/// left it.
fn v1_database(path: &Path) {
    let mut conn = Connection::open(path).unwrap();
    Migrations::new(vec![M::up(MIGRATIONS[0])])
        .to_latest(&mut conn)
        .unwrap();
    assert_eq!(schema_version(&conn).unwrap(), 1);
    conn.execute_batch(
        "INSERT INTO jobs (id, params_json, state, h_over_w, width, length, tension, inv_eps,
             youngs_modulus, poisson, nodes, mesh, stretch, seed, created_at, updated_at)
         VALUES ('j1', '{}', 'done', 0.01, 0.0254, 0.457, 0.005, 50, 3.4e9, 0.3, 400,
             'random', 'springs', 1, 10, 20);
         INSERT INTO attempts (job_id, attempt, version, host, pid, started_at, ended_at,
             outcome, error)
         VALUES ('j1', 1, '0.1.0', 'h', 42, 10, 15, 'lease_expired', 'lease expired'),
                ('j1', 2, '0.1.0', 'h', 43, 16, 20, 'done', NULL);
         INSERT INTO samples (job_id, step, eta, alpha, energy_stretch, energy_bend,
             energy_total, min_eigenvalue, amplitude, contraction, sigma0_over_t,
             newton_iterations, wall_s)
         VALUES ('j1', 0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.5, 0.0003, 0.002, 1.0, 3, 0.25);
         INSERT INTO results (job_id, inv_eps, phase, nodes, solves, wall_s, result_json,
             created_at)
         VALUES ('j1', 50, 'stable', 400, 1, 0.25, '{}', 20);",
    )
    .unwrap();
    // The version-1 CHECK knows no 'interrupted' outcome.
    assert!(conn
        .execute(
            "UPDATE attempts SET outcome = 'interrupted' WHERE attempt = 1",
            []
        )
        .is_err());
}

#[test]
fn a_v1_database_migrates_to_v2_with_its_data_intact() {
    let (_d, path) = tmp();
    v1_database(&path);
    // Read-only opens do not migrate: they ask for a writing command first.
    assert!(matches!(
        open_read_only(&path).unwrap_err(),
        StoreError::OlderSchema { found: 1, .. }
    ));
    let conn = open(&path).unwrap();
    assert_eq!(schema_version(&conn).unwrap(), SCHEMA_VERSION);
    const { assert!(SCHEMA_VERSION >= 2) };

    let attempts = read_attempts(&conn, "j1").unwrap();
    assert_eq!(attempts.len(), 2);
    assert_eq!(
        (
            attempts[0].pid,
            attempts[0].outcome.as_deref(),
            attempts[0].error.as_deref(),
            attempts[0].ended_at
        ),
        (42, Some("lease_expired"), Some("lease expired"), Some(15.0))
    );
    assert_eq!(attempts[1].outcome.as_deref(), Some("done"));
    // The rebuilt table has its index, its foreign key and the new CHECK.
    let index: i64 = conn
        .query_row(
            "SELECT count(*) FROM sqlite_schema WHERE type = 'index' AND name = 'attempts_ended'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(index, 1);
    conn.execute(
        "UPDATE attempts SET outcome = 'interrupted' WHERE attempt = 1",
        [],
    )
    .unwrap();
    assert!(conn
        .execute(
            "UPDATE attempts SET outcome = 'paused' WHERE attempt = 1",
            []
        )
        .is_err());
    assert!(conn
        .execute(
            "INSERT INTO attempts (job_id, attempt, version, host, pid, started_at)
             VALUES ('nope', 1, 'v', 'h', 1, 0)",
            []
        )
        .unwrap_err()
        .to_string()
        .contains("FOREIGN KEY"));

    // The old step is there; the new columns are NULL except the extension,
    // recovered from the contraction.
    let steps = read_steps(&conn, "j1").unwrap();
    assert_eq!(steps.len(), 1);
    let s = &steps[0];
    assert_eq!(
        (s.energy_total, s.contraction, s.newton_iterations, s.wall_s),
        (1.0, Some(0.002), 3, 0.25)
    );
    assert_eq!(s.extension, Some(-0.002));
    // `amplitude` (always in units of W) is `amplitude_over_w` since 0005.
    assert_eq!(s.amplitude_over_w, Some(0.0003));
    assert!(conn.prepare("SELECT amplitude FROM samples").is_err());
    assert_eq!(
        (
            s.branch.as_deref(),
            s.stable,
            s.gradient_norm,
            s.regularized_iterations
        ),
        (None, None, None, None)
    );
    assert!(conn
        .execute("UPDATE samples SET branch = 'sideways'", [])
        .is_err());
    // The view still works, and the result is in it.
    let (id, phase): (String, String) = conn
        .query_row("SELECT job_id, phase FROM results_view", [], |r| {
            Ok((r.get(0)?, r.get(1)?))
        })
        .unwrap();
    assert_eq!((id.as_str(), phase.as_str()), ("j1", "stable"));
    drop(conn);
    // Migrated once: read-only opens now succeed and reopening is a no-op.
    drop(open_read_only(&path).unwrap());
    assert_eq!(
        schema_version(&open(&path).unwrap()).unwrap(),
        SCHEMA_VERSION
    );
}

#[test]
fn a_live_reader_opened_before_the_writer_sees_its_commits() {
    // Opened on a closed database (no writer, so a one-shot reader would be
    // an immutable snapshot), a live connection must see what a writer
    // started afterwards commits, as the dashboard's pool does.
    let (_d, path) = tmp();
    drop(open(&path).unwrap());
    let live = open_read_only_live(&path).unwrap();
    let count = |c: &Connection| -> i64 {
        c.query_row("SELECT count(*) FROM campaigns", [], |r| r.get(0))
            .unwrap()
    };
    assert_eq!(count(&live), 0);
    let writer = open(&path).unwrap();
    writer
        .execute_batch("INSERT INTO campaigns (name, created_at, updated_at) VALUES ('c', 0, 0)")
        .unwrap();
    assert_eq!(count(&live), 1);
}
