//! End-to-end tests of the campaign subcommands: plan, enqueue, status, sql.

mod common;
use common::{run, sweeps, write_sweep};

const GOOD: &str = r#"campaign = "t"
[fixed]
nodes = 2000
alpha_max = 64
[grid]
h_over_w = { values = [0.005, 0.01] }
width = 0.0254
tension = { logspace = [0.001, 0.01, 3] }
"#;

/// Malformed sweeps: (name, text, key the error must name).
fn malformed() -> Vec<(&'static str, String, &'static str)> {
    vec![
        ("unknown_top", format!("colour = 3\n{GOOD}"), "colour"),
        (
            "unknown_fixed",
            GOOD.replace("nodes = 2000", "nodez = 2000"),
            "fixed.nodez",
        ),
        (
            "unknown_axis_form",
            GOOD.replace("logspace", "range"),
            "grid.tension.range",
        ),
        (
            "wrong_type",
            GOOD.replace("nodes = 2000", "nodes = \"many\""),
            "fixed.nodes",
        ),
        (
            "negative",
            GOOD.replace("width = 0.0254", "width = -0.0254"),
            "grid.width",
        ),
        (
            "nan",
            GOOD.replace("[0.005, 0.01]", "[0.005, nan]"),
            "grid.h_over_w.values[1]",
        ),
        (
            "inf",
            GOOD.replace("alpha_max = 64", "alpha_max = inf"),
            "fixed.alpha_max",
        ),
        (
            "h_over_w_ge_1",
            GOOD.replace("[0.005, 0.01]", "[0.005, 1]"),
            "grid.h_over_w.values[1]",
        ),
        (
            "empty_values",
            GOOD.replace("[0.005, 0.01]", "[]"),
            "grid.h_over_w.values",
        ),
        (
            "no_grid",
            "campaign = \"x\"\n[fixed]\nnodes = 2000\n".to_string(),
            "grid",
        ),
        (
            "too_large",
            GOOD.replace(
                "{ values = [0.005, 0.01] }",
                "{ linspace = [0.001, 0.1, 1000] }",
            )
            .replace("[0.001, 0.01, 3]", "[0.001, 0.01, 200]"),
            "grid",
        ),
        (
            "duplicate",
            GOOD.replace("[0.005, 0.01]", "[0.01, 0.01]"),
            "grid.h_over_w.values[1]",
        ),
        (
            "missing_campaign",
            GOOD.replace("campaign = \"t\"\n", ""),
            "campaign",
        ),
        (
            "bad_count",
            GOOD.replace("[0.001, 0.01, 3]", "[0.001, 0.01, 2.5]"),
            "grid.tension.logspace[2]",
        ),
        (
            "length_below_width",
            GOOD.replace("[fixed]", "[fixed]\nlength = 0.01"),
            "fixed.length",
        ),
        (
            "stress_past_alpha_max",
            GOOD.replace("alpha_max = 64", "alpha_max = 40"),
            "fixed.stress_alphas",
        ),
        (
            "seed_in_grid",
            GOOD.replace("width = 0.0254", "width = 0.0254\nseed = 2"),
            "grid.seed",
        ),
        (
            "bad_mesh",
            GOOD.replace("[fixed]", "[fixed]\nmesh = \"hexagonal\""),
            "fixed.mesh",
        ),
        (
            // 2 x 3 x 10^5 combinations, refused by their count before any is built.
            "many_lists",
            GOOD.replace(
                "width = 0.0254",
                "width = 0.0254
youngs_modulus = [1e9, 2e9, 3e9, 4e9, 5e9, 6e9, 7e9, 8e9, 9e9, 10e9]
poisson = [0.1, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19]
length = [0.31, 0.32, 0.33, 0.34, 0.35, 0.36, 0.37, 0.38, 0.39, 0.40]
alpha_step = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
newton_max_iterations = [11, 12, 13, 14, 15, 16, 17, 18, 19, 20]",
            ),
            "grid",
        ),
        (
            "tiny_alpha_step",
            GOOD.replace("alpha_max = 64", "alpha_max = 64\nalpha_step = 1e-300"),
            "fixed.alpha_step",
        ),
        (
            "alpha_step_above_alpha_max",
            GOOD.replace("alpha_max = 64", "alpha_max = 64\nalpha_step = 65"),
            "fixed.alpha_step",
        ),
        (
            "mesh_too_coarse",
            GOOD.replace("nodes = 2000", "nodes = 300"),
            "fixed.nodes",
        ),
    ]
}

#[test]
fn malformed_sweeps_exit_2_and_touch_no_database() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, key) in malformed() {
        let file = format!("{name}.toml");
        write_sweep(dir.path(), &file, &text);
        for cmd in ["plan", "enqueue", "run"] {
            let out = if cmd == "plan" {
                run(&[cmd, &file], dir.path())
            } else {
                run(&[cmd, &file, "--db", "campaign.sqlite"], dir.path())
            };
            assert_eq!(out.code, 2, "{name} ({cmd}): {}", out.stderr);
            assert!(out.stderr.contains(&file), "{name}: {}", out.stderr);
            assert!(
                out.stderr.contains(&format!("`{key}`")),
                "{name}: expected key `{key}` in {}",
                out.stderr
            );
            assert!(out.stdout.is_empty(), "{name}: {}", out.stdout);
        }
        assert!(
            !dir.path().join("campaign.sqlite").exists(),
            "{name} created a database"
        );
        assert!(!dir.path().join("ribbon.sqlite").exists());
    }
    // Broken TOML: refused with its line and column.
    write_sweep(dir.path(), "broken.toml", "campaign = \"x\"\n[grid\n");
    let out = run(&["enqueue", "broken.toml"], dir.path());
    assert_eq!(out.code, 2);
    assert!(
        out.stderr.contains("broken.toml:2:") && out.stderr.contains("invalid TOML"),
        "{}",
        out.stderr
    );
    assert!(!dir.path().join("ribbon.sqlite").exists());
    // A missing file.
    let out = run(&["plan", "nope.toml"], dir.path());
    assert_eq!(out.code, 2);
    assert!(out.stderr.contains("nope.toml"), "{}", out.stderr);
}

#[test]
fn a_bad_sweep_leaves_an_existing_database_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    assert_eq!(
        run(&["enqueue", demo.to_str().unwrap()], dir.path()).code,
        0
    );
    let before = run(&["sql", "SELECT count(*) FROM jobs"], dir.path()).stdout;
    let (_, text, _) = malformed().remove(5);
    write_sweep(dir.path(), "bad.toml", &text);
    assert_eq!(run(&["enqueue", "bad.toml"], dir.path()).code, 2);
    let after = run(&["sql", "SELECT count(*) FROM jobs"], dir.path()).stdout;
    assert_eq!(before, after);
    assert!(before.contains("10"), "{before}");
}

#[test]
fn plan_demo_and_paper() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    let out = run(&["plan", demo.to_str().unwrap()], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out.stdout.contains("campaign `demo`"), "{}", out.stdout);
    assert!(out.stdout.contains("10 jobs"), "{}", out.stdout);
    assert!(out.stdout.contains("estimate only"), "{}", out.stdout);
    assert_eq!(
        out.stdout.lines().filter(|l| l.contains(" 3000 ")).count(),
        10
    );

    let paper = sweeps().join("paper.toml");
    let out = run(
        &["plan", paper.to_str().unwrap(), "--json", "--workers", "2"],
        dir.path(),
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(v["campaign"], "paper");
    assert_eq!(v["count"], 96);
    let jobs = v["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 96);
    let big = jobs.iter().filter(|j| j["nodes"] == 22500).count();
    assert_eq!(big, 32);
    let lo = v["inv_eps_range"][0].as_f64().unwrap();
    let hi = v["inv_eps_range"][1].as_f64().unwrap();
    assert!(lo < 3.0 && hi > 100.0, "{lo} {hi}");
    assert_eq!(v["estimate"]["workers"], 2);
    let cpu = v["estimate"]["cpu_seconds"].as_f64().unwrap();
    let wall = v["estimate"]["wall_seconds"].as_f64().unwrap();
    assert!(wall >= cpu / 2.0 - 1e-6 && wall < cpu, "{cpu} {wall}");
    // plan writes nothing.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn status_and_sql_on_an_enqueued_demo() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    let demo = demo.to_str().unwrap();
    let out = run(&["enqueue", demo, "--db", "c.sqlite"], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out.stdout.contains("10 jobs, 10 new"), "{}", out.stdout);
    let out = run(&["enqueue", demo, "--db", "c.sqlite", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(
        (v["inserted"].as_u64(), v["existing"].as_u64()),
        (Some(0), Some(10))
    );

    let out = run(&["status", "--db", "c.sqlite"], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(
        out.stdout
            .contains("10 total, 10 queued, 0 running, 0 done, 0 failed"),
        "{}",
        out.stdout
    );
    assert!(out.stdout.contains("demo"), "{}", out.stdout);
    let out = run(&["status", "--db", "c.sqlite", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(v["counts"]["queued"], 10);
    assert_eq!(v["campaigns"][0]["name"], "demo");
    assert!(v["eta_s"].is_null());
    let out = run(
        &["status", "--db", "c.sqlite", "--campaign", "nope"],
        dir.path(),
    );
    assert_eq!(out.code, 2, "{}", out.stderr);

    let q = "SELECT h_over_w, count(*) AS n, min(inv_eps) AS lo, max(inv_eps) AS hi \
             FROM jobs GROUP BY h_over_w ORDER BY h_over_w";
    let out = run(
        &["sql", "--db", "c.sqlite", q, "--format", "csv"],
        dir.path(),
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert_eq!(
        out.stdout,
        "h_over_w,n,lo,hi\r\n0.005,5,20.0,400.0\r\n0.01,3,10.0,30.0\r\n0.02,2,5.0,10.0\r\n"
    );
    let out = run(
        &[
            "sql",
            "--db",
            "c.sqlite",
            "SELECT id, state FROM jobs",
            "--format",
            "json",
        ],
        dir.path(),
    );
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 10);
    assert!(v.as_array().unwrap().iter().all(|r| r["state"] == "queued"));
    let out = run(
        &[
            "sql",
            "--db",
            "c.sqlite",
            "SELECT count(*) AS n FROM results_view",
        ],
        dir.path(),
    );
    assert!(out.stdout.contains("(1 row)"), "{}", out.stdout);

    // plan --db shows what the database already holds.
    let out = run(&["plan", demo, "--db", "c.sqlite", "--json"], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert!(v["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|j| j["state"] == "queued"));
    assert_eq!(v["done"], 0);
    let conn = rusqlite::Connection::open(dir.path().join("c.sqlite")).unwrap();
    conn.execute("UPDATE jobs SET state = 'done' WHERE seq = 1", [])
        .unwrap();
    drop(conn);
    let out = run(&["plan", demo, "--db", "c.sqlite"], dir.path());
    assert!(
        out.stdout.contains("1 of 10 jobs are already done"),
        "{}",
        out.stdout
    );

    // Read-only: writes are refused with status 2 and change nothing.
    for w in [
        "DELETE FROM jobs",
        "UPDATE jobs SET state = 'done'",
        "DROP TABLE samples",
        "PRAGMA query_only = OFF; DELETE FROM jobs",
    ] {
        let out = run(&["sql", "--db", "c.sqlite", w], dir.path());
        assert_eq!(out.code, 2, "{w}: {}", out.stderr);
    }
    let out = run(
        &[
            "sql",
            "--db",
            "c.sqlite",
            "SELECT count(*) FROM jobs WHERE state = 'queued'",
        ],
        dir.path(),
    );
    // Nine: one job was marked done above; the refused writes changed nothing.
    assert_eq!(
        out.stdout.lines().nth(1).map(str::trim),
        Some("9"),
        "{}",
        out.stdout
    );
    // Bad SQL and a missing database are input errors too.
    assert_eq!(
        run(&["sql", "--db", "c.sqlite", "SELEKT"], dir.path()).code,
        2
    );
    let out = run(&["sql", "--db", "missing.sqlite", "SELECT 1"], dir.path());
    assert_eq!(out.code, 2);
    assert!(!dir.path().join("missing.sqlite").exists());
}

#[test]
fn a_newer_database_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    assert_eq!(
        run(&["enqueue", demo.to_str().unwrap()], dir.path()).code,
        0
    );
    let conn = rusqlite::Connection::open(dir.path().join("ribbon.sqlite")).unwrap();
    conn.pragma_update(None, "user_version", 99).unwrap();
    drop(conn);
    for args in [
        vec!["status"],
        vec!["sql", "SELECT 1"],
        vec!["enqueue", demo.to_str().unwrap()],
    ] {
        let out = run(&args, dir.path());
        assert_eq!(out.code, 2, "{args:?}: {}", out.stderr);
        assert!(
            out.stderr.contains("schema version 99") && out.stderr.contains("newer"),
            "{}",
            out.stderr
        );
    }
}

#[test]
fn readers_run_while_a_writer_holds_the_write_lock() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    assert_eq!(
        run(&["enqueue", demo.to_str().unwrap()], dir.path()).code,
        0
    );
    let writer = ribbon::store::open(&dir.path().join("ribbon.sqlite")).unwrap();
    writer.execute_batch("BEGIN IMMEDIATE").unwrap();
    writer
        .execute("UPDATE jobs SET last_error = 'pending' WHERE seq = 1", [])
        .unwrap();
    let t0 = std::time::Instant::now();
    let status = run(&["status", "--json"], dir.path());
    let sql = run(
        &[
            "sql",
            "SELECT count(*) AS n FROM jobs WHERE last_error IS NOT NULL",
        ],
        dir.path(),
    );
    let took = t0.elapsed();
    assert_eq!(status.code, 0, "{}", status.stderr);
    assert_eq!(sql.code, 0, "{}", sql.stderr);
    assert!(!status.stderr.contains("locked") && !sql.stderr.contains("locked"));
    let v: serde_json::Value = serde_json::from_str(&status.stdout).unwrap();
    assert_eq!(v["counts"]["total"], 10);
    assert!(
        sql.stdout.starts_with("n\n0\n"),
        "uncommitted write visible: {}",
        sql.stdout
    );
    assert!(
        took < std::time::Duration::from_secs(5),
        "readers waited {took:?}"
    );
    // And the writer is not blocked by them either.
    writer.execute_batch("COMMIT").unwrap();
    let sql = run(
        &[
            "sql",
            "SELECT count(*) AS n FROM jobs WHERE last_error IS NOT NULL",
        ],
        dir.path(),
    );
    assert!(sql.stdout.starts_with("n\n1\n"), "{}", sql.stdout);
}

/// Every file under `dir` (names and bytes), sorted.
fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let bytes = if e.path().is_file() {
                std::fs::read(e.path()).unwrap()
            } else {
                Vec::new()
            };
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    files.sort();
    files
}

#[test]
fn foreign_databases_are_refused_with_exit_2_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "good.toml", GOOD);
    let sweep = sweep.to_str().unwrap();
    let make = |name: &str, sql: &str| {
        rusqlite::Connection::open(dir.path().join(name))
            .unwrap()
            .execute_batch(sql)
            .unwrap();
    };
    make(
        "f.db",
        "CREATE TABLE my_data (x); INSERT INTO my_data VALUES (42)",
    );
    make("v3.db", "PRAGMA user_version = 3");
    make(
        "wal.db",
        "PRAGMA journal_mode = WAL; CREATE TABLE my_data (x)",
    );
    std::fs::write(dir.path().join("notes.txt"), "x".repeat(200)).unwrap();
    let before = snapshot(dir.path());
    for db in ["f.db", "v3.db", "wal.db", "notes.txt"] {
        for args in [
            vec!["enqueue", sweep, "--db", db],
            vec!["run", sweep, "--db", db],
            vec!["status", "--db", db],
            vec!["sql", "--db", db, "SELECT 1"],
            vec!["plan", sweep, "--db", db],
            vec!["report", "--db", db, "--out", "out"],
        ] {
            let out = run(&args, dir.path());
            assert_eq!(out.code, 2, "{args:?}: {}", out.stderr);
            let line = format!("error: {db} is not a ribbon database: ");
            assert!(out.stderr.starts_with(&line), "{args:?}: {}", out.stderr);
            assert_eq!(out.stderr.lines().count(), 1, "{args:?}: {}", out.stderr);
        }
    }
    assert_eq!(snapshot(dir.path()), before, "a foreign file was changed");
}

#[test]
fn sql_cannot_create_or_change_any_file() {
    let dir = tempfile::tempdir().unwrap();
    let demo = sweeps().join("demo.toml");
    assert_eq!(
        run(&["enqueue", demo.to_str().unwrap()], dir.path()).code,
        0
    );
    let before = snapshot(dir.path());
    // The closed database has no -wal or -shm; reading must not add them.
    assert_eq!(before.len(), 1);
    for q in [
        "VACUUM INTO 'x.db'",
        "ATTACH 'y.db' AS y",
        "ATTACH 'ribbon.sqlite' AS again",
        "PRAGMA temp_store = FILE",
        "PRAGMA query_only = OFF",
        "PRAGMA journal_mode = DELETE",
        "CREATE TEMP TABLE t AS SELECT * FROM jobs",
        "VACUUM",
        "REINDEX",
        "ANALYZE",
        "INSERT INTO campaigns (name, created_at, updated_at) VALUES ('z', 0, 0)",
    ] {
        let out = run(&["sql", q], dir.path());
        assert_eq!(out.code, 2, "{q}: {}", out.stderr);
        assert_eq!(snapshot(dir.path()), before, "{q} changed the directory");
    }
    let out = run(&["sql", "SELECT count(*) AS n FROM jobs"], dir.path());
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn sql_precision_short_ids_and_one_campaign() {
    let dir = tempfile::tempdir().unwrap();
    write_sweep(dir.path(), "a.toml", GOOD);
    write_sweep(
        dir.path(),
        "b.toml",
        &GOOD
            .replace("campaign = \"t\"", "campaign = \"other\"")
            .replace("{ values = [0.005, 0.01] }", "0.02"),
    );
    for f in ["a.toml", "b.toml"] {
        assert_eq!(run(&["enqueue", f], dir.path()).code, 0);
    }
    let count = |args: &[&str]| {
        let out = run(args, dir.path());
        assert_eq!(out.code, 0, "{args:?}: {}", out.stderr);
        out.stdout.lines().nth(1).unwrap().trim().to_string()
    };
    let q = "SELECT count(*) FROM jobs";
    assert_eq!(count(&["sql", q]), "9");
    assert_eq!(count(&["sql", "--campaign", "t", q]), "6");
    assert_eq!(count(&["sql", "--campaign", "other", q]), "3");
    // Every unqualified table and view narrows; main.* still sees all.
    let q = "SELECT (SELECT count(*) FROM results_view) + (SELECT count(*) FROM campaigns) \
             + (SELECT count(*) FROM campaign_jobs) + (SELECT count(*) FROM main.jobs)";
    assert_eq!(count(&["sql", "--campaign", "other", q]), "13");
    let out = run(&["sql", "--campaign", "nope", "SELECT 1"], dir.path());
    assert_eq!(out.code, 2);
    assert!(
        out.stderr.contains("no campaign named `nope`") && out.stderr.contains("other, t"),
        "{}",
        out.stderr
    );

    // Table output: ids cut to 12 characters (said below the table);
    // CSV and JSON print them whole.
    let q = "SELECT id, inv_eps / 7.0 AS x FROM jobs ORDER BY seq LIMIT 1";
    let table = run(&["sql", "--campaign", "t", q], dir.path()).stdout;
    let csv = run(
        &["sql", "--campaign", "t", q, "--format", "csv"],
        dir.path(),
    )
    .stdout;
    let id = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .to_string();
    assert_eq!(id.len(), 32, "{csv}");
    let row = table.lines().nth(1).unwrap();
    assert!(row.starts_with(&format!("{}  ", &id[..12])), "{table}");
    assert!(
        !table.contains(&id) && table.contains("ids shortened"),
        "{table}"
    );
    let json = run(&["sql", q, "--format", "json"], dir.path()).stdout;
    assert!(json.contains(&id), "{json}");
    // --precision: significant digits in table and CSV; JSON stays exact.
    // The first job has 1/eps = T (W/h)^2 = 0.001 / 0.005^2 = 40.
    let full = csv.lines().nth(1).unwrap().split(',').nth(1).unwrap();
    assert_eq!(full, (40.0f64 / 7.0).to_string(), "{csv}");
    let p3 = run(
        &["sql", q, "--precision", "3", "--format", "csv"],
        dir.path(),
    )
    .stdout;
    assert_eq!(
        p3.lines().nth(1).unwrap().split(',').nth(1),
        Some("5.71"),
        "{p3}"
    );
    let t3 = run(&["sql", q, "--precision", "3"], dir.path()).stdout;
    assert!(t3.lines().nth(1).unwrap().ends_with(" 5.71"), "{t3}");
    let pj = run(
        &["sql", q, "--precision", "3", "--format", "json"],
        dir.path(),
    )
    .stdout;
    assert!(pj.contains(full), "{pj}");
    for bad in ["0", "18", "-1"] {
        let out = run(&["sql", "SELECT 1", "--precision", bad], dir.path());
        assert_eq!(out.code, 2, "{bad}");
        assert!(out.stderr.contains("--precision"), "{bad}: {}", out.stderr);
    }
}
