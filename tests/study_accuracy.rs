//! `ribbon report --study accuracy` end to end: a tiny accuracy campaign run
//! by the real runner (`ribbon run`), then the study on its database.
//!
//! One sample (h/W 0.005, T 0.002, onset only, alpha up to 40): structured
//! CST lattices of ~1600, 2000, 2500 nodes (1605, 1984, 2426 reached; they
//! converge monotonically with an observed order near 2 towards the
//! continuum 36.02), one random-springs mesh, and one job that fails on
//! purpose (a Newton cap of one iteration: class `stalled`). About 15 s of
//! simulation on two workers.

use std::path::Path;

mod common;
use common::{run, write_sweep};

const SWEEP: &str = r#"campaign = "acc"
description = "study_accuracy test"
[fixed]
alpha_max = 40
alpha_step = 4
stress_alphas = [30]
observe = "onset"
mesh = "structured"
stretch = "cst"

[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
nodes = 1600

[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
nodes = 2000

[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
nodes = 2500

[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
nodes = 1600
mesh = "random"
stretch = "springs"

[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.002
nodes = 1000
mesh = "random"
stretch = "springs"
newton_max_iterations = 1
"#;

fn read_json(p: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(p).unwrap();
    assert!(!text.contains("NaN"), "{text}");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn accuracy_study_on_a_real_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "acc.toml", SWEEP);
    let sweep = sweep.to_str().unwrap();
    let r = run(
        &["run", sweep, "--db", "acc.sqlite", "--workers", "2"],
        dir.path(),
    );
    // exit 1: the campaign has a failed job (on purpose)
    assert_eq!(r.code, 1, "{}\n{}", r.stdout, r.stderr);

    let r = run(
        &[
            "report",
            "--db",
            "acc.sqlite",
            "--study",
            "accuracy",
            "--out",
            "out",
            "--json",
            "--resamples",
            "20",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let out = dir.path().join("out");
    let printed: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let v = read_json(&out.join("accuracy.json"));
    assert_eq!(
        printed["study"], v,
        "--json prints what accuracy.json holds"
    );
    assert_eq!(v["schema"], "ribbon.report.accuracy/1");
    assert_eq!(v["n_jobs"], 5);
    assert_eq!(v["n_done"], 4);
    assert_eq!(v["n_failed"], 1);
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 1);
    let s = &samples[0];

    // the reference: the structured CST series, extrapolated, near the continuum
    let jobs = s["jobs"].as_array().unwrap();
    let series: Vec<&serde_json::Value> = jobs
        .iter()
        .filter(|j| j["variant"] == "structured cst quasistatic")
        .collect();
    assert_eq!(series.len(), 3);
    for q in ["alpha_c", "lambda"] {
        let r = s["references"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["quantity"] == q)
            .unwrap();
        assert_eq!(r["variant"], "structured cst quasistatic", "{q}: {r}");
        let f_ref = r["value"].as_f64().unwrap();
        let cand = &r["candidates"][r["chosen"].as_u64().unwrap() as usize];
        let rich = &cand["richardson"];
        let p = rich["order"].as_f64().unwrap();
        assert!((0.5..=6.0).contains(&p), "{q}: p = {p}");
        // the extrapolation lies beyond the finest value, on the side the
        // series converges from
        let vals: Vec<f64> = rich["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            (vals[0] - vals[1]) * (f_ref - vals[0]) > 0.0,
            "{q}: {vals:?} -> {f_ref}"
        );
        // and the finest three node counts are those the series reached
        let mut reached: Vec<u64> = series
            .iter()
            .map(|j| j["nodes"].as_u64().unwrap())
            .collect();
        reached.sort_unstable();
        let used: Vec<u64> = rich["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .rev()
            .map(|x| x.as_f64().unwrap() as u64)
            .collect();
        assert_eq!(used, reached);
        // continuum check beside it: within a few per cent
        let d = r["continuum_rel_diff"].as_f64().unwrap();
        assert!(d.abs() < 0.05, "{q}: continuum differs by {d}");
        // every job's error is |f - f_ref| / |f_ref|
        for j in jobs.iter().filter(|j| j["state"] == "done") {
            // a job whose first mode is not a wrinkle has no lambda_lon
            let Some(f) = j[q]["value"].as_f64() else {
                assert_eq!(q, "lambda", "{j}");
                assert_ne!(j["phase"], "longitudinal", "{j}");
                assert!(j[q]["rel_error"].is_null(), "{j}");
                continue;
            };
            let e = j[q]["rel_error"].as_f64().unwrap();
            assert!((e - (f - f_ref).abs() / f_ref.abs()).abs() < 1e-12, "{j}");
        }
        // the finest structured job is the most accurate, hence on the front
        let finest = series
            .iter()
            .max_by_key(|j| j["nodes"].as_u64().unwrap())
            .unwrap();
        assert_eq!(finest[q]["on_front"], true, "{q}");
    }
    // the continuum onset itself is the one `ribbon onset` prints
    let c = s["continuum"]["alpha_c"].as_f64().unwrap();
    assert!((c - 36.018).abs() < 0.01, "{c}");

    // the failed job: in the tables with its class, not plotted
    let failed: Vec<&serde_json::Value> = jobs.iter().filter(|j| j["state"] == "failed").collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0]["failure_class"], "stalled");
    assert!(failed[0]["alpha_c"]["value"].is_null());
    let csv = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    assert_eq!(csv.lines().count(), 6, "{csv}");
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("sample,variant,job_id,state,failure_class"));
    assert!(csv.lines().any(|l| l.contains(",failed,stalled,")), "{csv}");

    // files: figure, the study section appended to the (scaling) report page
    for ext in ["png", "svg"] {
        let p = out.join(format!("accuracy_sample1.{ext}"));
        assert!(
            std::fs::metadata(&p).unwrap().len() > 5000,
            "{}",
            p.display()
        );
    }
    assert!(
        out.join("fits.json").is_file(),
        "the scaling report is written too"
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let study_at = html
        .find("<h2 id=\"accuracy\">Accuracy study</h2>")
        .unwrap();
    assert!(html.find("Near-threshold boundary").unwrap() < study_at);
    assert!(html[study_at..].contains("data:image/png;base64,"));
    assert!(html.trim_end().ends_with("</body></html>"));

    // the text form names the reference and the failure
    let r = run(
        &[
            "report",
            "--db",
            "acc.sqlite",
            "--study",
            "accuracy",
            "--out",
            "out2",
            "--campaign",
            "acc",
            "--resamples",
            "0",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("alpha_c reference"), "{}", r.stdout);
    assert!(r.stdout.contains("failed (stalled)"), "{}", r.stdout);
    // the same numbers whichever way the jobs were selected
    let v2 = read_json(&dir.path().join("out2/accuracy.json"));
    assert_eq!(v2["samples"][0]["references"], s["references"]);
}

#[test]
fn study_without_samples_writes_a_page_of_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "acc.toml", SWEEP);
    let r = run(
        &["enqueue", sweep.to_str().unwrap(), "--db", "q.sqlite"],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = run(
        &[
            "report", "--db", "q.sqlite", "--study", "accuracy", "--out", "o",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let o = dir.path().join("o");
    assert!(
        !o.join("fits.json").exists(),
        "no scaling report without samples"
    );
    let html = std::fs::read_to_string(o.join("report.html")).unwrap();
    assert!(html.contains("No scaling sections") && html.contains("Accuracy study"));
    let v = read_json(&o.join("accuracy.json"));
    assert_eq!(v["n_pending"], 5);
    let refs = v["samples"][0]["references"].as_array().unwrap();
    assert!(refs.iter().all(|r| r["value"].is_null()));
    assert!(r.stdout.contains("no reference"), "{}", r.stdout);
    // an unknown campaign is bad input
    let r = run(
        &[
            "report",
            "--db",
            "q.sqlite",
            "--study",
            "accuracy",
            "--campaign",
            "nope",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
}
