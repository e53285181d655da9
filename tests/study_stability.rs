//! `ribbon report --study stability` end to end: a tiny stability-like
//! campaign run by the real runner (800-node meshes: one probe, a line-search pair, implicit
//! steps, a jittered mesh, and three jobs that must fail), then the study.

use std::path::Path;

mod common;
use common::{run, write_sweep};

const SWEEP: &str = r#"campaign = "tiny-stability"
[fixed]
nodes = 800
observe = "onset"
alpha_max = 60
stress_alphas = [60]

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
probe = "explicit_step"

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
alpha_step = 4

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
alpha_step = 8
line_search = false

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
method = "implicit"
time_step = 200

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
method = "implicit"
time_step = 100
newton_max_iterations = 1

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
method = "explicit"
time_step = 1.0

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
mesh = "structured"
mesh_jitter = 0

[[ribbon]]
h_over_w = 0.01
width = 0.0254
tension = 0.005
mesh = "structured"
mesh_jitter = 0.3
"#;

fn json(dir: &Path, args: &[&str]) -> serde_json::Value {
    let out = run(args, dir);
    assert_eq!(out.code, 0, "{args:?}: {}", out.stderr);
    serde_json::from_str(&out.stdout).unwrap()
}

#[test]
fn stability_study_records_failures_and_writes_its_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let sweep = write_sweep(dir, "tiny.toml", SWEEP);
    let sweep = sweep.to_str().unwrap();
    // Failed jobs end the run with status 1, never a crash.
    let out = run(&["run", sweep, "--db", "s.sqlite", "--workers", "1"], dir);
    assert_eq!(out.code, 1, "{}\n{}", out.stdout, out.stderr);
    assert!(
        out.stderr.contains("5 done, 3 failed") || out.stdout.contains("5 done, 3 failed"),
        "{}",
        out.stderr
    );

    // The runner stored each failure's class from the solver's enum.
    let conn = rusqlite::Connection::open(dir.join("s.sqlite")).unwrap();
    let mut classes: Vec<String> = conn
        .prepare("SELECT failure_class FROM jobs WHERE state = 'failed' ORDER BY failure_class")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(classes.pop().as_deref(), Some("stalled"), "{classes:?}");
    assert_eq!(classes.pop().as_deref(), Some("stalled"), "{classes:?}");
    assert!(
        matches!(classes[0].as_str(), "diverged" | "nan"),
        "{classes:?}"
    );
    drop(conn);

    let v = json(
        dir,
        &[
            "report",
            "--db",
            "s.sqlite",
            "--study",
            "stability",
            "--out",
            "study",
            "--json",
        ],
    );
    let study = &v["study"];
    assert_eq!(study["jobs_by_state"]["done"], 5, "{study}");
    assert_eq!(study["jobs_by_state"]["failed"], 3, "{study}");
    // The implicit job capped at one Newton iteration stalls, and so does
    // full Newton without a line search from the analytic helicoid at the
    // first probe (the quasi-static protocol starts there, not from a small
    // twist step); the explicit step 15 times its limit blows up (diverged
    // or nan).
    let classes = &study["failures_by_class"];
    assert_eq!(classes["stalled"], 2, "{classes}");
    let blowups = classes["diverged"].as_u64().unwrap_or(0) + classes["nan"].as_u64().unwrap_or(0);
    assert_eq!(blowups, 1, "{classes}");

    let explicit = study["explicit"].as_array().unwrap();
    assert_eq!(explicit.len(), 1);
    let (dt, est) = (
        explicit[0]["dt_measured"].as_f64().unwrap(),
        explicit[0]["dt_estimate"].as_f64().unwrap(),
    );
    assert!(dt > 0.5 * est && dt < 3.0 * est, "{dt} vs {est}");

    let implicit = study["implicit"].as_array().unwrap();
    assert_eq!(implicit.len(), 2);
    let failed = implicit.iter().find(|r| r["state"] == "failed").unwrap();
    assert_eq!(failed["failure_class"], "stalled");
    assert!(failed["error"].as_str().unwrap().starts_with("stalled: "));
    let ok = implicit.iter().find(|r| r["state"] == "done").unwrap();
    let reference = ok["alpha_c_reference"]
        .as_f64()
        .expect("the quasi-static reference");
    assert!(reference > 10.0 && reference < 40.0, "{ok}");

    let newton = study["newton"].as_array().unwrap();
    assert_eq!(newton.len(), 2, "{newton:?}");
    assert!(newton.iter().any(|r| r["line_search"] == false));

    let angles = study["angles"].as_array().unwrap();
    assert_eq!(angles.len(), 2);
    let angle = |j: f64| {
        angles
            .iter()
            .find(|r| r["mesh_jitter"].as_f64() == Some(j))
            .and_then(|r| r["min_angle_deg"].as_f64())
            .unwrap()
    };
    assert!(angle(0.3) < angle(0.0) - 5.0, "{angles:?}");
    assert_eq!(
        angles
            .iter()
            .find(|r| r["mesh_jitter"].as_f64() == Some(0.0))
            .unwrap()["alpha_c_rel_error"],
        0.0
    );

    for f in [
        "stability.json",
        "stability.csv",
        "report.html",
        "stability_explicit.png",
        "stability_explicit.svg",
        "stability_implicit.png",
        "stability_newton.png",
        "stability_thin.png",
        "stability_angles.png",
    ] {
        let p = dir.join("study").join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    let csv = std::fs::read_to_string(dir.join("study/stability.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7, "{csv}");
    let html = std::fs::read_to_string(dir.join("study/report.html")).unwrap();
    assert!(html.contains("Stability study") && html.contains("stalled"));

    // The scaling-law report leaves the probe out: 4 finished samples, of
    // two onset protocols, so the main fits take the 3 quasi-static ones and
    // the implicit one is fitted in the methods section.
    let r = json(
        dir,
        &["report", "--db", "s.sqlite", "--out", "fits", "--json"],
    );
    let summary = &r["summary"];
    assert_eq!(summary["n_samples"], 3, "{summary}");
    assert_eq!(summary["methods"]["main_fits"], "quasi-static", "{summary}");
    let groups = summary["methods"]["groups"].as_array().unwrap();
    let total: u64 = groups.iter().map(|g| g[1].as_u64().unwrap()).sum();
    assert_eq!(total, 4, "{summary}");
}
