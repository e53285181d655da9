//! `ribbon report` end to end: a small real campaign (coarse meshes) run
//! through the queue into a temporary database, then the report on it; and
//! the bad-input and empty-campaign cases.

use std::path::Path;
use std::time::Duration;

use ribbon::experiment::{run_sample, SampleParams};
use ribbon::queue::{self, EnqueueOptions, Provenance};
use ribbon::report::load::load_samples_from;
use ribbon::store::{self, ResultRow, StressRow};
use ribbon::sweep;

mod common;
use common::{run, write_sweep};

/// Five coarse samples spanning 1/eps = 75 .. 1200, each under a second or so.
const SWEEP: &str = r#"campaign = "tiny"
description = "report_cli test: five 400-node samples"
[fixed]
nodes = 400
alpha_step = 4
alpha_max = 40
stress_alphas = [30]
seed = 1

[grid]
h_over_w = { values = [0.005, 0.01] }
width = 0.0254
tension = { values = [0.01, 0.03] }

[[ribbon]]
h_over_w = 0.02
width = 0.0254
tension = 0.03
"#;

/// Create `dir/ribbon.sqlite` with the sweep enqueued (campaign `tiny`).
fn enqueue(dir: &Path) -> std::path::PathBuf {
    let sweep_path = write_sweep(dir, "tiny.toml", SWEEP);
    let sweep = sweep::load(&sweep_path).unwrap();
    assert_eq!(sweep.jobs.len(), 5);
    let db = dir.join("ribbon.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions::default()).unwrap();
    db
}

/// A minimal in-test worker: claim, simulate, complete, until the queue is empty.
fn run_all(db: &Path) -> usize {
    let conn = store::open(db).unwrap();
    let prov = Provenance::current();
    let mut done = 0;
    while let Some(lease) =
        queue::claim(&conn, Some("tiny"), &prov, Duration::from_secs(600)).unwrap()
    {
        let r = run_sample(&lease.params, |_| {}).unwrap();
        let row = ResultRow {
            inv_eps: r.inv_eps,
            alpha_c: r.alpha_c,
            alpha_c_amplitude: r.alpha_c_amplitude,
            lambda_over_l: r.lambda_over_l,
            lambda_over_l_onset: r.lambda_over_l_onset,
            r_wr_over_w: r.r_wr_over_w,
            sigma_c_over_t: r.sigma_c_over_t,
            phase: r.phase.as_str().to_string(),
            nodes: r.nodes,
            solves: r.solves as u64,
            wall_s: r.wall_s,
            result_json: serde_json::to_string(&r).unwrap(),
        };
        let stress: Vec<StressRow> = r
            .stress
            .iter()
            .map(|s| StressRow {
                alpha: s.alpha,
                sigma0_over_t: s.sigma0_over_t,
                buckled: s.buckled,
                onset_ratio: s.onset_ratio,
            })
            .collect();
        queue::complete(&conn, &lease.job_id, &lease.token, &row, &stress).unwrap();
        done += 1;
    }
    done
}

const ALWAYS_DRAWN: [&str; 9] = [
    "alpha_c_vs_T",
    "alpha_c_minus_24_vs_eps",
    "lambda_vs_T",
    "lambda_vs_eps",
    "sigma_c_vs_WhT",
    "sigma_c_over_t_vs_eps",
    "stress_vs_eps",
    "exponents_vs_lower_bound",
    "thresholded_fits",
];

fn fits_json(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("fits.json")).unwrap();
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    serde_json::from_str(&text).unwrap()
}

/// Every file the report promises: report.html, fits.json, and each
/// figure named in fits.json as PNG and SVG.
fn check_files(out: &Path, v: &serde_json::Value) {
    assert!(out.join("report.html").is_file());
    assert!(out.join("fits.json").is_file());
    let figures = v["figures"].as_array().unwrap();
    // always drawn (alpha_c_threshold_free only when that fit succeeds)
    for name in ALWAYS_DRAWN {
        assert!(
            figures.iter().any(|f| f == name),
            "{name} not in {figures:?}"
        );
    }
    for f in figures {
        let name = f.as_str().unwrap();
        for ext in ["png", "svg"] {
            let p = out.join(format!("{name}.{ext}"));
            let len = std::fs::metadata(&p)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
                .len();
            assert!(len > 1000, "{} is {len} bytes", p.display());
        }
    }
}

#[test]
fn report_on_a_small_real_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let db = enqueue(dir.path());
    assert_eq!(run_all(&db), 5);

    // The loader's single query agrees with the store's typed reads.
    let loaded = load_samples_from(&db, Some("tiny")).unwrap();
    assert_eq!(loaded, load_samples_from(&db, None).unwrap());
    let conn = store::open_read_only(&db).unwrap();
    let finished = store::read_results(&conn, Some("tiny")).unwrap();
    assert_eq!(loaded.len(), 5);
    for (s, f) in loaded.iter().zip(&finished) {
        assert_eq!(s.job_id, f.job_id);
        let params: SampleParams = f.params().unwrap();
        assert_eq!(s.h_over_w, params.h_over_w);
        assert_eq!(s.width, params.width);
        assert_eq!(s.length, params.length);
        assert_eq!(s.tension, params.tension);
        assert_eq!(s.inv_eps, f.result.inv_eps);
        assert_eq!(s.alpha_c, f.result.alpha_c);
        assert_eq!(s.lambda_over_l, f.result.lambda_over_l);
        assert_eq!(s.sigma_c_over_t, f.result.sigma_c_over_t);
        assert_eq!(s.phase, f.result.phase);
        let points = store::read_stress_points(&conn, &s.job_id).unwrap();
        assert_eq!(s.stress.len(), points.len());
        assert_eq!(s.stress.len(), 1, "one stress confinement per sample");
        for (a, b) in s.stress.iter().zip(&points) {
            assert_eq!(
                (a.alpha, a.sigma0_over_t, a.buckled),
                (b.alpha, b.sigma0_over_t, b.buckled)
            );
        }
    }
    drop(conn);

    let db_s = db.to_str().unwrap();
    let out = dir.path().join("out");
    let out_s = out.to_str().unwrap();
    let r = run(
        &[
            "report",
            "--db",
            db_s,
            "--out",
            out_s,
            "--campaign",
            "tiny",
            "--resamples",
            "200",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("fits over all samples"), "{}", r.stdout);
    assert!(r.stdout.contains("nt_boundary"), "{}", r.stdout);
    assert!(r.stdout.contains("5 finished"), "{}", r.stdout);
    let v = fits_json(&out);
    check_files(&out, &v);
    assert_eq!(v["n_samples"], 5);
    assert_eq!(
        v["n_longitudinal"].as_u64().unwrap() + v["n_excluded"].as_u64().unwrap(),
        5
    );
    assert_eq!(v["options"]["bootstrap"]["resamples"], 200);
    assert_eq!(v["bootstrap"]["resamples"], 200);
    // Every sample beside its infinite strip.
    let continuum = v["continuum"].as_array().unwrap();
    assert_eq!(continuum.len(), 5);
    for c in continuum {
        assert!(c["continuum_alpha_c"].as_f64().unwrap() > 0.0, "{c}");
        if let Some(a) = c["alpha_c"].as_f64() {
            let ratio = a / c["continuum_alpha_c"].as_f64().unwrap();
            assert!((c["ratio"].as_f64().unwrap() - ratio).abs() < 1e-12, "{c}");
        }
    }
    assert!(r.stdout.contains("alpha_c / continuum"), "{}", r.stdout);
    let rows = v["rows"].as_array().unwrap();
    for q in ["alpha_c", "lambda", "sigma_c", "sigma_res"] {
        let row = rows
            .iter()
            .find(|r| r["quantity"] == q && r["lower_bound"] == 0.0)
            .unwrap_or_else(|| panic!("no {q} row at lower bound 0"));
        // a real number or null, never anything else
        assert!(
            row["exponent"].is_null() || row["exponent"].is_f64(),
            "{row}"
        );
        assert!(row["note"].is_string());
    }

    // --json: the same run, machine-readable, default seed
    let out2 = dir.path().join("out2");
    let r = run(
        &[
            "report",
            "--db",
            db_s,
            "--out",
            out2.to_str().unwrap(),
            "--resamples",
            "50",
            "--seed",
            "3",
            "--lower-bound",
            "1.5",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["summary"]["n_samples"], 5);
    // Six fits over all samples, then six over 1/eps > 1.5.
    let fits = j["fits"].as_array().unwrap();
    assert_eq!(fits.len(), 12);
    assert!(fits[..6].iter().all(|f| f["lower_bound"] == 0.0));
    assert!(fits[6..].iter().all(|f| f["lower_bound"] == 1.5));
    let v2 = fits_json(&out2);
    assert_eq!(v2["bootstrap"]["seed"], 3);
    assert_eq!(v2["options"]["lower_bounds"][0], 1.5);
    assert_eq!(v2["thresholded_figure_lower_bound"], 1.5);
    check_files(&out2, &v2);
    for bad in ["0", "-2", "nan", "inf", "x"] {
        let r = run(&["report", "--db", db_s, "--lower-bound", bad], dir.path());
        assert_eq!(r.code, 2, "--lower-bound {bad}: {}", r.stderr);
        assert!(r.stderr.contains("--lower-bound"), "{}", r.stderr);
    }
    // A database against itself: the same points on both sides (at most
    // five, below the 8 a fit needs, so the fits are null on both).
    let cmp = dir.path().join("cmp");
    let args = [
        "report",
        "--compare",
        db_s,
        db_s,
        "--resamples",
        "50",
        "--out",
    ];
    let r = run(&[&args[..], &[cmp.to_str().unwrap()]].concat(), dir.path());
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("| law | 1/ε | A | B | B − A |"),
        "{}",
        r.stdout
    );
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cmp.join("compare.json")).unwrap()).unwrap();
    for row in c["exponents"].as_array().unwrap() {
        assert_eq!(row["a"]["n"], row["b"]["n"], "{row}");
        assert!(
            row["difference"].is_null() || row["difference"] == 0.0,
            "{row}"
        );
    }
    assert_eq!(c["exponents"][0]["a"]["n"], v["rows"][0]["n"]);
    assert_eq!(c["matched"].as_array().unwrap().len(), 5);
    assert!(cmp.join("compare_vs_continuum.png").is_file());
    // A side that is neither a database nor a campaign of --db.
    let r = run(
        &["report", "--db", db_s, "--compare", "nope", db_s],
        dir.path(),
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("nope"), "{}", r.stderr);
}

#[test]
fn missing_database_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let r = run(&["report", "--db", "nope.sqlite", "--out", "r"], dir.path());
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("no database at nope.sqlite"),
        "{}",
        r.stderr
    );
    assert!(!dir.path().join("nope.sqlite").exists());
    assert!(!dir.path().join("r").exists());
    // the default --db is ribbon.sqlite in the current directory
    let r = run(&["report"], dir.path());
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("ribbon.sqlite"), "{}", r.stderr);
}

#[test]
fn unknown_campaign_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    enqueue(dir.path());
    let r = run(&["report", "--campaign", "other", "--out", "r"], dir.path());
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("no campaign named `other`"),
        "{}",
        r.stderr
    );
    assert!(!dir.path().join("r").exists());
}

#[test]
fn campaign_without_finished_samples_gives_null_fits() {
    let dir = tempfile::tempdir().unwrap();
    enqueue(dir.path());
    for campaign in [Some("tiny"), None] {
        let mut args = vec!["report", "--resamples", "20"];
        if let Some(c) = campaign {
            args.extend(["--campaign", c]);
        }
        let r = run(&args, dir.path());
        assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
        assert!(r.stdout.contains("no finished samples"), "{}", r.stdout);
        // default --out is report/
        let out = dir.path().join("report");
        let v = fits_json(&out);
        check_files(&out, &v);
        assert_eq!(v["n_samples"], 0);
        let rows = v["rows"].as_array().unwrap();
        assert!(!rows.is_empty());
        for row in rows {
            assert!(row["exponent"].is_null(), "{row}");
            assert!(row["ci95_low"].is_null(), "{row}");
        }
        assert!(v["nt_boundary"]["value"].is_null());
        assert!(v["alpha0_free"][0]["fit"].is_null());
    }
}
