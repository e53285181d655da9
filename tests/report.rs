//! `write_report` end to end on synthetic campaigns.

use std::path::Path;
use std::time::Instant;

use ribbon::report::{
    synthetic_campaign, write_report, BootstrapOptions, ReportOptions, SampleRecord, StressPoint,
    SyntheticLaws,
};

fn opts(resamples: usize) -> ReportOptions {
    ReportOptions {
        bootstrap: BootstrapOptions { resamples, seed: 7 },
        ..Default::default()
    }
}

fn check_outputs(dir: &Path, summary: &ribbon::report::ReportSummary) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("fits.json")).unwrap();
    assert!(
        !text.contains("NaN") && !text.contains("inf"),
        "non-finite number in fits.json"
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(dir.join("report.html").is_file());
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("nt_boundary"));
    for f in &summary.figures {
        for p in [&f.png, &f.svg] {
            let len = std::fs::metadata(p).unwrap().len();
            assert!(len > 1000, "{} is {len} bytes", p.display());
        }
        assert!(html.contains(&format!("id=\"{}\"", f.name)));
    }
    assert_eq!(
        v["figures"].as_array().unwrap().len(),
        summary.figures.len()
    );
    v
}

const FIGURES: [&str; 10] = [
    "alpha_c_vs_T",
    "alpha_c_minus_24_vs_eps",
    "lambda_vs_T",
    "lambda_vs_eps",
    "sigma_c_vs_WhT",
    "sigma_c_over_t_vs_eps",
    "stress_vs_eps",
    "exponents_vs_lower_bound",
    "thresholded_fits",
    "alpha_c_threshold_free",
];

#[test]
fn report_on_a_synthetic_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let samples = synthetic_campaign(3, 96, &SyntheticLaws::default());
    let s = write_report(&samples, dir.path(), &opts(500)).unwrap();
    let v = check_outputs(dir.path(), &s);
    for name in FIGURES {
        assert!(
            dir.path().join(format!("{name}.png")).is_file(),
            "{name}.png"
        );
        assert!(
            dir.path().join(format!("{name}.svg")).is_file(),
            "{name}.svg"
        );
    }
    assert_eq!(s.n_samples, 96);
    assert_eq!(s.n_longitudinal + s.n_excluded, 96);
    assert_eq!(v["n_excluded"].as_u64().unwrap() as usize, s.n_excluded);
    assert_eq!(v["excluded"].as_array().unwrap().len(), s.n_excluded);
    let rows = v["rows"].as_array().unwrap();
    let nlb = v["lower_bounds"].as_array().unwrap().len();
    // alpha_c, three wavelength normalisations, sigma_c, sigma_res
    assert_eq!(rows.len(), 6 * nlb);
    for key in [
        "quantity",
        "lower_bound",
        "exponent",
        "stderr",
        "ci95_low",
        "ci95_high",
        "block_ci95_low",
        "block_ci95_high",
        "prefactor",
        "n",
        "samples",
        "ribbons",
        "note",
    ] {
        assert!(rows[0].get(key).is_some(), "{key}");
    }
    let gamma = rows[0]["exponent"].as_f64().unwrap();
    assert!((gamma - 0.5).abs() < 0.1, "{gamma}");
    // both intervals contain the estimate, the block one over six ribbons
    let (lo, hi) = (
        rows[0]["ci95_low"].as_f64().unwrap(),
        rows[0]["ci95_high"].as_f64().unwrap(),
    );
    let (blo, bhi) = (
        rows[0]["block_ci95_low"].as_f64().unwrap(),
        rows[0]["block_ci95_high"].as_f64().unwrap(),
    );
    assert!(lo < gamma && gamma < hi && blo < gamma && gamma < bhi);
    assert_eq!(rows[0]["ribbons"], 6);
    for key in ["residual_stress_by_confinement", "wavelength_vs_tension"] {
        assert!(!v[key].as_array().unwrap().is_empty(), "{key}");
    }
    assert_eq!(v["wavelength_collapse"]["best"], "lambda_over_w");
    let a0 = v["alpha0_free"][0]["fit"]["alpha_0"].as_f64().unwrap();
    assert_eq!(v["alpha0_free"][0]["lower_bound"], 0.0);
    assert!((a0 - 24.0).abs() < 2.0, "{a0}");
    assert_eq!(v["bootstrap"]["resamples"], 500);
    let nt = &v["nt_boundary"];
    assert!(nt["rule"]
        .as_str()
        .unwrap()
        .contains("smallest lower bound"));
    assert_eq!(nt["min_points"], 8);
    // pure near-threshold laws: a boundary, and the reason says where
    assert!(nt["value"].is_number(), "{nt}");
    assert!(nt["reason"]
        .as_str()
        .unwrap()
        .starts_with("from (1/eps)_lb"));
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(html.contains("simultaneous 95 % band"));
}

fn sample(i: usize, inv_eps: f64, alpha_c: f64, lambda: f64, sigma: f64) -> SampleRecord {
    SampleRecord {
        job_id: format!("d{i}"),
        h_over_w: 0.01,
        width: 0.0254,
        length: 0.457,
        tension: inv_eps * 1e-4,
        poisson: 1.0 / 3.0,
        inv_eps,
        alpha_c: Some(alpha_c),
        alpha_c_amplitude: None,
        protocol: Default::default(),
        lambda_over_l: Some(lambda),
        sigma_c_over_t: Some(sigma),
        stress: vec![StressPoint {
            alpha: 60.0,
            sigma0_over_t: -0.1,
            buckled: true,
            onset_ratio: None,
        }],
        phase: "longitudinal".into(),
    }
}

#[test]
fn degenerate_campaigns_give_null_fits_and_valid_json() {
    let cases: Vec<(&str, Vec<SampleRecord>)> = vec![
        ("empty", vec![]),
        (
            "two samples",
            vec![
                sample(0, 10.0, 30.0, 0.05, -0.2),
                sample(1, 20.0, 28.0, 0.04, -0.15),
            ],
        ),
        (
            "negative values",
            (0..6)
                .map(|i| sample(i, 10.0 * (i + 1) as f64, 20.0, -0.05, 0.3))
                .collect(),
        ),
        (
            "all eps equal",
            (0..6)
                .map(|i| sample(i, 50.0, 30.0 + i as f64, 0.05, -0.2))
                .collect(),
        ),
        (
            "none longitudinal",
            (0..6)
                .map(|i| SampleRecord {
                    phase: "edge".into(),
                    ..sample(i, 10.0 * (i + 1) as f64, 30.0, 0.05, -0.2)
                })
                .collect(),
        ),
    ];
    for (name, samples) in cases {
        let dir = tempfile::tempdir().unwrap();
        // Six samples: below the default 8 points a fit needs, so the
        // degeneracy, not the count, must be what nulls them.
        let degenerate_opts = ReportOptions {
            min_points: 4,
            ..opts(200)
        };
        let s = write_report(&samples, dir.path(), &degenerate_opts)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let v = check_outputs(dir.path(), &s);
        let rows = v["rows"].as_array().unwrap();
        let gamma0 = &rows[0];
        assert!(gamma0["exponent"].is_null(), "{name}: {gamma0}");
        assert!(gamma0["ci95_low"].is_null());
        let note = gamma0["note"].as_str().unwrap();
        assert!(note.starts_with("no fit:"), "{name}: {note}");
        assert!(v["alpha0_free"][0]["fit"].is_null());
        assert!(v["alpha0_free"][0]["error"].is_string());
        assert!(v["nt_boundary"]["value"].is_null());
        assert!(v["nt_boundary"]["reason"]
            .as_str()
            .unwrap()
            .starts_with("no lower bound"));
        match name {
            "negative values" => {
                // alpha_c - 24 < 0 and lambda < 0 cannot be logged: dropped and counted
                assert_eq!(gamma0["dropped"], 6);
                assert!(note.contains("6 points dropped"), "{note}");
            }
            "all eps equal" => {
                assert!(note.contains("same x"), "{note}");
                // all equal: the only lower bound is 0
                assert_eq!(v["lower_bounds"].as_array().unwrap().len(), 1);
            }
            "none longitudinal" => {
                assert_eq!(v["n_excluded"], 6);
                assert_eq!(v["excluded_by_phase"]["edge"], 6);
                // still drawn, grey and open, with a legend entry per phase
                let svg = std::fs::read_to_string(dir.path().join("alpha_c_vs_T.svg")).unwrap();
                assert!(svg.contains("phase edge, not fitted (6)"), "legend");
                let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
                assert!(html.contains("Left out for their phase"));
                assert!(html.contains("6 excluded: 6 edge (listed below)"));
                assert!(html.contains("Grey open markers"));
                assert!(v["excluded"][0]["reason"]
                    .as_str()
                    .unwrap()
                    .contains("edge"));
            }
            "empty" => {
                // no data: a message in an empty frame, not default axes
                let svg = std::fs::read_to_string(dir.path().join("alpha_c_vs_T.svg")).unwrap();
                assert!(svg.contains("No sample to draw"), "empty note");
                assert!(
                    !svg.contains(">10<") && !svg.contains(">0.1<"),
                    "made-up ticks"
                );
            }
            _ => {}
        }
        let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
        assert!(html.contains("no fit:"), "{name}");
    }
}

/// Write the demo report of a synthetic campaign with a near-threshold
/// crossover (or, with `RIBBON_REPORT_DEMO_PURE` set, pure power laws) into `$RIBBON_REPORT_DEMO_DIR` (default: a temporary folder).
#[test]
#[ignore]
fn demo_report() {
    // RIBBON_REPORT_DEMO_PURE=1: 96 samples on pure power laws instead
    let pure = std::env::var("RIBBON_REPORT_DEMO_PURE").is_ok();
    let laws = if pure {
        SyntheticLaws::default()
    } else {
        SyntheticLaws {
            shift: 0.5,
            crossover_eps: 0.02,
            tension_range: (1e-3, 0.5),
            ..Default::default()
        }
    };
    let samples = synthetic_campaign(1, if pure { 96 } else { 96 * 3 }, &laws);
    let dir = std::env::var("RIBBON_REPORT_DEMO_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::env::temp_dir().join("ribbon-report-demo"));
    let s = write_report(&samples, &dir, &ReportOptions::default()).unwrap();
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
}

/// Time `write_report` on 10 000 samples with the default 2000 resamples.
#[test]
#[ignore]
fn bench_write_report_10000() {
    let samples = synthetic_campaign(9, 10_000, &SyntheticLaws::default());
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    let s = write_report(&samples, dir.path(), &ReportOptions::default()).unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "write_report on {} samples, {} resamples: {dt:.2} s (scan {:.2} s, alpha_0-free fits {:.2} s, figures {:.2} s, html {:.2} s); {} rayon threads",
        s.n_samples,
        ReportOptions::default().bootstrap.resamples,
        s.timings.scan,
        s.timings.threshold_fits,
        s.timings.figures,
        s.timings.html,
        rayon::current_num_threads()
    );
    assert!(dt <= 10.0, "{dt} s");
}
