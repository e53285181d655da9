//! `ribbon campaign list|delete|archive` on a database holding two campaigns
//! that share jobs, and `ribbon status --campaign` / `--watch`.

mod common;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use common::{ribbon, run, write_sweep, SMALL};
use rusqlite::Connection;

/// Shares the two `h/W = 0.01` jobs of SMALL (campaign `a`) and adds one.
const B: &str = r#"campaign = "b"
[fixed]
nodes = 400
alpha_max = 40
alpha_step = 5
stress_alphas = [30]
[grid]
h_over_w = 0.01
width = 0.0254
tension = { values = [0.004, 0.008, 0.016] }
"#;

/// Every row of every per-job table, for the jobs of campaign `name`.
fn campaign_rows(conn: &Connection, name: &str) -> BTreeMap<String, Vec<String>> {
    let jobs = format!(
        "SELECT j.id FROM jobs j JOIN campaign_jobs cj ON cj.job_seq = j.seq
           JOIN campaigns c ON c.id = cj.campaign_id WHERE c.name = '{name}'"
    );
    let mut out = BTreeMap::new();
    for (table, key) in [
        ("jobs", "id"),
        ("attempts", "job_id"),
        ("samples", "job_id"),
        ("results", "job_id"),
        ("stress_points", "job_id"),
        ("profiles", "job_id"),
        ("checkpoints", "job_id"),
    ] {
        let mut stmt = conn
            .prepare(&format!(
                "SELECT * FROM {table} WHERE {key} IN ({jobs}) ORDER BY 1, 2"
            ))
            .unwrap();
        let n = stmt.column_count();
        let rows: Vec<String> = stmt
            .query_map([], |r| {
                Ok((0..n)
                    .map(|i| format!("{:?}", r.get_ref(i).unwrap()))
                    .collect::<Vec<_>>()
                    .join("|"))
            })
            .unwrap()
            .map(Result::unwrap)
            .collect();
        out.insert(table.to_string(), rows);
    }
    out
}

fn one(conn: &Connection, sql: &str) -> i64 {
    conn.query_row(sql, [], |r| r.get(0)).unwrap()
}

/// Integrity and foreign keys of the whole file, and no per-job row left
/// without its job.
fn assert_sound(path: &Path) {
    let conn = Connection::open(path).unwrap();
    let ok: String = conn
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(ok, "ok", "{}", path.display());
    assert_eq!(
        one(&conn, "SELECT count(*) FROM pragma_foreign_key_check"),
        0
    );
    for table in [
        "attempts",
        "samples",
        "results",
        "stress_points",
        "profiles",
        "checkpoints",
    ] {
        let orphans = one(
            &conn,
            &format!("SELECT count(*) FROM {table} WHERE job_id NOT IN (SELECT id FROM jobs)"),
        );
        assert_eq!(
            orphans,
            0,
            "{table} rows without their job in {}",
            path.display()
        );
    }
}

/// Two finished campaigns, `a` (4 jobs) and `b` (3 jobs, 2 of them a's),
/// in `dir/two.sqlite`; the WAL folded in so the file can be copied.
fn two_campaigns(dir: &Path) -> PathBuf {
    let a = write_sweep(dir, "a.toml", &SMALL.replace("\"small\"", "\"a\""));
    let b = write_sweep(dir, "b.toml", B);
    let db = dir.join("two.sqlite");
    let dbs = db.to_str().unwrap();
    for s in [&a, &b] {
        let out = run(
            &["run", s.to_str().unwrap(), "--db", dbs, "--workers", "2"],
            dir,
        );
        assert_eq!(out.code, 0, "{}", out.stderr);
    }
    let conn = Connection::open(&db).unwrap();
    conn.execute_batch("PRAGMA wal_checkpoint(TRUNCATE)")
        .unwrap();
    db
}

fn copy_db(from: &Path, to: &Path) {
    std::fs::copy(from, to).unwrap();
}

fn run_stdin(args: &[&str], dir: &Path, input: &str) -> (i32, String, String) {
    let mut child = ribbon()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn delete_and_archive_keep_every_row_of_the_other_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let two = two_campaigns(d);
    let before = Connection::open(&two).unwrap();
    let b_rows = campaign_rows(&before, "b");
    let a_rows = campaign_rows(&before, "a");
    assert_eq!(b_rows["jobs"].len(), 3);
    assert_eq!(a_rows["jobs"].len(), 4);
    assert!(!b_rows["samples"].is_empty() && b_rows["results"].len() == 3);
    drop(before);

    // list: both campaigns, two shared jobs each.
    let out = run(&["campaign", "list", "--db", "two.sqlite", "--json"], d);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let list: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let shared: Vec<(String, u64, u64)> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["jobs"].as_u64().unwrap(),
                c["shared"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(shared, vec![("a".into(), 4, 2), ("b".into(), 3, 2)]);

    // delete: refused without a yes, then done in one go; b untouched.
    let del = d.join("del.sqlite");
    copy_db(&two, &del);
    let (code, _, err) = run_stdin(&["campaign", "delete", "a", "--db", "del.sqlite"], d, "n\n");
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("nothing deleted"), "{err}");
    assert_eq!(campaign_rows(&Connection::open(&del).unwrap(), "a"), a_rows);
    let (code, out, err) = run_stdin(&["campaign", "delete", "a", "--db", "del.sqlite"], d, "y\n");
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 job(s) with"), "{out}");
    assert!(
        err.contains("2 job(s) shared with other campaigns are kept"),
        "{err}"
    );
    let conn = Connection::open(&del).unwrap();
    assert_eq!(campaign_rows(&conn, "b"), b_rows);
    assert_eq!(
        one(&conn, "SELECT count(*) FROM campaigns WHERE name = 'a'"),
        0
    );
    assert_eq!(one(&conn, "SELECT count(*) FROM jobs"), 3);
    drop(conn);
    assert_sound(&del);

    // archive: a moves out whole (shared jobs copied), b stays whole.
    let out = run(
        &[
            "campaign",
            "archive",
            "a",
            "--db",
            "two.sqlite",
            "--to",
            "a.sqlite",
        ],
        d,
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out.stdout.contains("4 job(s) copied"), "{}", out.stdout);
    let src = Connection::open(&two).unwrap();
    assert_eq!(campaign_rows(&src, "b"), b_rows);
    assert_eq!(one(&src, "SELECT count(*) FROM campaigns"), 1);
    assert_eq!(one(&src, "SELECT count(*) FROM jobs"), 3);
    drop(src);
    let arch = Connection::open(d.join("a.sqlite")).unwrap();
    assert_eq!(campaign_rows(&arch, "a"), a_rows);
    drop(arch);
    assert!(!d.join("a.sqlite.partial").exists());
    let wal = std::fs::metadata(d.join("a.sqlite-wal")).map_or(0, |m| m.len());
    assert_eq!(wal, 0, "the archive is complete without its WAL");
    assert_sound(&two);
    assert_sound(&d.join("a.sqlite"));

    // The archive is an ordinary ribbon database.
    let st = run(&["status", "--db", "a.sqlite", "--json"], d);
    assert_eq!(st.code, 0, "{}", st.stderr);
    let st: serde_json::Value = serde_json::from_str(&st.stdout).unwrap();
    assert_eq!(st["counts"]["done"], 4);
    assert_eq!(st["campaigns"][0]["name"], "a");
    let sql = run(
        &[
            "sql",
            "--db",
            "a.sqlite",
            "--format",
            "csv",
            "SELECT count(*) AS n FROM results_view",
        ],
        d,
    );
    assert_eq!(
        (sql.code, sql.stdout.trim()),
        (0, "n\r\n4".trim()),
        "{}",
        sql.stderr
    );
    let rep = run(
        &[
            "report",
            "--db",
            "a.sqlite",
            "--out",
            "rep",
            "--resamples",
            "50",
        ],
        d,
    );
    assert_eq!(rep.code, 0, "{}", rep.stderr);
    assert!(d.join("rep/report.html").is_file());
}

#[test]
fn bad_requests_and_live_jobs_are_refused_with_nothing_changed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = write_sweep(d, "a.toml", &SMALL.replace("\"small\"", "\"a\""));
    let b = write_sweep(d, "b.toml", B);
    for s in [&a, &b] {
        let out = run(&["enqueue", s.to_str().unwrap(), "--db", "q.sqlite"], d);
        assert_eq!(out.code, 0, "{}", out.stderr);
    }
    let db = d.join("q.sqlite");
    let snapshot = |p: &Path| {
        let c = Connection::open(p).unwrap();
        (campaign_rows(&c, "a"), campaign_rows(&c, "b"))
    };

    let out = run(
        &["campaign", "delete", "nope", "--db", "q.sqlite", "--yes"],
        d,
    );
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("no campaign named `nope`") && out.stderr.contains("a, b"));
    let out = run(&["campaign", "list", "--db", "missing.sqlite"], d);
    assert_eq!(out.code, 2, "{}", out.stderr);
    std::fs::write(d.join("taken.sqlite"), b"x").unwrap();
    let out = run(
        &[
            "campaign",
            "archive",
            "a",
            "--db",
            "q.sqlite",
            "--to",
            "taken.sqlite",
        ],
        d,
    );
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("--to taken.sqlite"), "{}", out.stderr);
    assert_eq!(std::fs::read(d.join("taken.sqlite")).unwrap(), b"x");

    // A job a owns, leased by a (pretend) live run: both refuse.
    let conn = Connection::open(&db).unwrap();
    let lease = "UPDATE jobs SET state = 'running', lease_token = 't',
                        lease_expires_at = unixepoch() + 600
                  WHERE h_over_w = 0.02 AND tension = 0.004";
    conn.execute(lease, []).unwrap();
    drop(conn);
    let before = snapshot(&db);
    let out = run(&["campaign", "delete", "a", "--db", "q.sqlite", "--yes"], d);
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(out.stderr.contains("live lease"), "{}", out.stderr);
    let out = run(
        &[
            "campaign", "archive", "a", "--db", "q.sqlite", "--to", "a.sqlite",
        ],
        d,
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    assert!(!d.join("a.sqlite").exists() && !d.join("a.sqlite.partial").exists());
    assert_eq!(snapshot(&db), before);

    // A shared job leased (by b's run): a is archived, the job queued in the archive.
    let conn = Connection::open(&db).unwrap();
    conn.execute(
        "UPDATE jobs SET state = 'queued', lease_token = NULL, lease_expires_at = NULL",
        [],
    )
    .unwrap();
    conn.execute(&lease.replace("0.02", "0.01"), []).unwrap();
    drop(conn);
    let out = run(
        &[
            "campaign", "archive", "a", "--db", "q.sqlite", "--to", "a.sqlite",
        ],
        d,
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    let arch = Connection::open(d.join("a.sqlite")).unwrap();
    assert_eq!(
        one(&arch, "SELECT count(*) FROM jobs WHERE state = 'queued'"),
        4
    );
    let src = Connection::open(&db).unwrap();
    assert_eq!(
        one(&src, "SELECT count(*) FROM jobs WHERE state = 'running'"),
        1
    );
    assert_sound(&db);
    assert_sound(&d.join("a.sqlite"));
}

#[test]
fn status_restricts_to_a_campaign_and_watches() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = write_sweep(d, "a.toml", &SMALL.replace("\"small\"", "\"a\""));
    let b = write_sweep(d, "b.toml", B);
    for s in [&a, &b] {
        assert_eq!(run(&["enqueue", s.to_str().unwrap()], d).code, 0);
    }
    let out = run(&["status", "--campaign", "b", "--json"], d);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    assert_eq!(
        (v["campaign"].as_str(), v["counts"]["total"].as_u64()),
        (Some("b"), Some(3))
    );
    assert_eq!(v["campaigns"].as_array().unwrap().len(), 1);
    let out = run(&["status", "--campaign", "nope"], d);
    assert_eq!(out.code, 2);
    assert!(out.stderr.contains("nope"), "{}", out.stderr);
    for bad in ["0", "-1", "5000", "x"] {
        let out = run(&["status", &format!("--watch={bad}")], d);
        assert_eq!(out.code, 2, "--watch={bad}: {}", out.stderr);
        assert!(out.stderr.contains("--watch"), "{}", out.stderr);
    }

    // --watch 0.3 --json: one object per line until stopped.
    let mut child = ribbon()
        .args(["status", "--campaign", "a", "--json", "--watch", "0.3"])
        .current_dir(d)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    child.kill().unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 3, "{text}");
    for l in &lines[..lines.len() - 1] {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["counts"]["total"], 4);
    }
    // Text, with the default period.
    let mut child = ribbon()
        .args(["status", "--watch"])
        .current_dir(d)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    child.kill().unwrap();
    let text = String::from_utf8(child.wait_with_output().unwrap().stdout).unwrap();
    assert!(
        text.matches("(every 2 s; Ctrl-C to stop)").count() >= 1,
        "{text}"
    );
    assert!(text.contains("jobs: 5 total"), "{text}");
}
