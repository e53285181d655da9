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
        StoreError::OlderSchema { found: 0, .. }
    ));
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
