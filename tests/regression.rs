//! The quasi-static protocol held to the results it gave before the
//! sample-cost work (`tests/data/regression.json`: every quasi-static job
//! of `sweeps/demo.toml` and `sweeps/accuracy.toml`, computed at commit
//! 8fc23f4): `alpha_c` within the onset tolerance (1e-4 relative), the
//! wavelengths, `r_wr`, `sigma_c`, the amplitude onset and the stress at
//! every recorded confinement within 1e-3, the phase and which stresses are
//! buckled equal.
//!
//! The test suite reruns the jobs of up to 3 200 nodes (31 of 69, about a
//! minute on two cores). All of them:
//! `cargo test --release --test regression -- --ignored all_jobs`; or a
//! database where the sweeps were run (`ribbon run sweeps/accuracy.toml
//! --db acc.sqlite`):
//! `RIBBON_REGRESSION_DB=acc.sqlite cargo test --release --test regression -- --ignored database`.

use std::sync::Mutex;

use ribbon::experiment::{run_sample, SampleParams};
use serde_json::Value;

/// Relative tolerance of `alpha_c`: the onset tolerance of the jobs.
const ALPHA_TOLERANCE: f64 = 1e-4;
/// Relative tolerance of the other observables.
const TOLERANCE: f64 = 1e-3;
/// Relative tolerance of the onset wavelength of a critical mode that is
/// not a wrinkle or a transverse bow (phase `global`, `edge`, `other`): a
/// mode of about one period whose spectral wavelength follows its shape,
/// which moves by 0.16 % between `alpha_c (1 - 1.2e-5)` and
/// `alpha_c (1 + 1e-7)` on the demo's h/W 0.01, T 0.003 job (measured: the
/// protocol before this change read it on the stable side, the one after on
/// the unstable side, nearer the root), so by about 1 % across the onset
/// tolerance.
const LONG_MODE_TOLERANCE: f64 = 1e-2;
/// Largest mesh the default test reruns.
const SMALL: u64 = 3200;

fn table() -> Vec<Value> {
    let text = include_str!("data/regression.json");
    let v: Value = serde_json::from_str(text).expect("regression table parses");
    v["jobs"].as_array().expect("jobs").clone()
}

/// How `new` departs from the table's `old`, one line per departure.
fn departures(old: &Value, new: &Value) -> Vec<String> {
    let mut out = Vec::new();
    let mut scalar = |key: &str, tol: f64| match (old[key].as_f64(), new[key].as_f64()) {
        (None, None) => {}
        (Some(a), Some(b)) if (b / a - 1.0).abs() <= tol => {}
        (a, b) => out.push(format!("{key}: {a:?} -> {b:?}")),
    };
    scalar("alpha_c", ALPHA_TOLERANCE);
    for key in [
        "alpha_c_amplitude",
        "lambda_over_l",
        "r_wr_over_w",
        "sigma_c_over_t",
    ] {
        scalar(key, TOLERANCE);
    }
    let wrinkle_or_bow =
        ["\"longitudinal\"", "\"transverse\""].contains(&old["phase"].to_string().as_str());
    scalar(
        "lambda_over_l_onset",
        if wrinkle_or_bow {
            TOLERANCE
        } else {
            LONG_MODE_TOLERANCE
        },
    );
    if old["phase"] != new["phase"] {
        out.push(format!("phase: {} -> {}", old["phase"], new["phase"]));
    }
    let points = |v: &Value| -> Vec<(f64, f64, bool)> {
        v["stress"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|p| {
                        (
                            p["alpha"].as_f64().unwrap(),
                            p["sigma0_over_t"].as_f64().unwrap(),
                            p["buckled"].as_bool().unwrap_or(false),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    let (a, b) = (points(old), points(new));
    if a.len() != b.len() {
        out.push(format!("stress points: {a:?} -> {b:?}"));
    }
    for ((aa, sa, ba), (ab, sb, bb)) in a.iter().zip(&b) {
        if aa != ab || ba != bb || (sb / sa - 1.0).abs() > TOLERANCE {
            out.push(format!(
                "stress at {aa}: {sa} ({ba}) -> at {ab}: {sb} ({bb})"
            ));
        }
    }
    out
}

/// Rerun `jobs` on two threads; the departures of every job that departs.
fn rerun(jobs: &[Value]) -> Vec<String> {
    let failures = Mutex::new(Vec::new());
    let next = Mutex::new(0usize);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = {
                    let mut n = next.lock().unwrap();
                    *n += 1;
                    *n - 1
                };
                let Some(job) = jobs.get(i) else { break };
                let p: SampleParams = serde_json::from_value(job["params"].clone()).unwrap();
                let new = match run_sample(&p, |_| {}) {
                    Ok(res) => serde_json::to_value(&res).unwrap(),
                    Err(e) => {
                        failures
                            .lock()
                            .unwrap()
                            .push(format!("{}: failed: {e}", job["id"]));
                        continue;
                    }
                };
                for d in departures(job, &new) {
                    failures
                        .lock()
                        .unwrap()
                        .push(format!("{} ({} nodes): {d}", job["id"], job["nodes"]));
                }
            });
        }
    });
    failures.into_inner().unwrap()
}

#[test]
fn small_jobs_match_the_table() {
    let jobs: Vec<Value> = table()
        .into_iter()
        .filter(|j| j["nodes"].as_u64().unwrap() <= SMALL)
        .collect();
    assert!(jobs.len() >= 30, "{} small jobs", jobs.len());
    let failures = rerun(&jobs);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
#[ignore = "every job, up to 45 000 nodes: run by hand"]
fn all_jobs_match_the_table() {
    let failures = rerun(&table());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
#[ignore = "needs RIBBON_REGRESSION_DB, a database where the sweeps ran"]
fn database_matches_the_table() {
    let path = std::env::var("RIBBON_REGRESSION_DB").expect("RIBBON_REGRESSION_DB");
    let conn =
        rusqlite::Connection::open_with_flags(&path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .unwrap();
    let (mut compared, mut failures) = (0, Vec::new());
    for job in table() {
        let found: Option<String> = conn
            .query_row(
                "SELECT result_json FROM results WHERE job_id = ?1",
                [job["id"].as_str().unwrap()],
                |r| r.get(0),
            )
            .ok();
        let Some(text) = found else { continue };
        let mut new: Value = serde_json::from_str(&text).unwrap();
        // Stress points live in their own table.
        let mut stmt = conn
            .prepare("SELECT alpha, sigma0_over_t, buckled FROM stress_points WHERE job_id = ?1 ORDER BY alpha")
            .unwrap();
        let points: Vec<Value> = stmt
            .query_map([job["id"].as_str().unwrap()], |r| {
                Ok(serde_json::json!({
                    "alpha": r.get::<_, f64>(0)?,
                    "sigma0_over_t": r.get::<_, f64>(1)?,
                    "buckled": r.get::<_, i64>(2)? != 0,
                }))
            })
            .unwrap()
            .map(Result::unwrap)
            .collect();
        new["stress"] = Value::Array(points);
        compared += 1;
        for d in departures(&job, &new) {
            failures.push(format!("{} ({} nodes): {d}", job["id"], job["nodes"]));
        }
    }
    eprintln!("{compared} jobs compared");
    assert!(compared > 0, "no job of the table in {path}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
