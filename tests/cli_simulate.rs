//! `ribbon simulate` / `validate` / `bench` from the outside: exit codes, messages, JSON.

use assert_cmd::Command;

fn ribbon() -> Command {
    Command::cargo_bin("ribbon").unwrap()
}

#[test]
fn bad_input_is_refused_with_the_flag_and_range() {
    let cases: &[(&[&str], &str)] = &[
        (&["--h-over-w", "0"], "--h-over-w"),
        (&["--tension=-0.01"], "--tension"),
        (&["--nodes", "3"], "--nodes"),
        (&["--poisson", "0.5"], "--poisson"),
        (&["--tension", "NaN"], "--tension"),
        (&["--width", "inf"], "--width"),
        (&["--length", "0.01"], "--length"),
        (&["--mesh", "hexagonal"], "--mesh"),
        (&["--nodes", "fine"], "--nodes"),
        // auto sizes only a discretisation with a measured error law
        (&["--nodes", "auto"], "--nodes auto"),
        (
            &["--nodes", "3000", "--target-error", "0.01"],
            "--target-error",
        ),
        (
            &[
                "--nodes",
                "auto",
                "--mesh",
                "structured",
                "--stretch",
                "cst",
                "--target-error",
                "0.9",
            ],
            "target_error",
        ),
    ];
    for (args, flag) in cases {
        let out = ribbon().arg("simulate").args(*args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
    }
}

/// Negative numbers in the `--flag -0.001` form reach the flag's own check
/// (clap took them for flags: "unexpected argument '-0' found"), and
/// every refusal names the flag and its range.
#[test]
fn negative_values_are_checked_against_the_flag_range() {
    let cases: &[(&[&str], &str, &str)] = &[
        (&["--tension", "-0.001"], "--tension", "(0, 1)"),
        (&["--length", "-1"], "--length", "positive"),
        (&["--h-over-w", "-0.01"], "--h-over-w", "(0, 1)"),
        (&["--poisson", "-1.5"], "--poisson", "(-1, 0.5)"),
        (&["--alpha-max", "-5"], "--alpha-max", "(0, 1e4)"),
        (&["--stress-alphas", "-30"], "--stress-alphas", "(0, 1e4)"),
        (&["--nodes", "-5"], "--nodes", "at most 2000000"),
        (&["--seed", "-1"], "--seed", "0..=18446744073709551615"),
        (
            &["--newton-max-iterations", "-3"],
            "--newton-max-iterations",
            "0..=",
        ),
    ];
    for (args, flag, range) in cases {
        let out = ribbon().arg("simulate").args(*args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains(range), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    // A negative value that is in range is taken in either form.
    for args in [
        ["--poisson", "-0.2"].as_slice(),
        ["--poisson=-0.2"].as_slice(),
    ] {
        let out = ribbon()
            .args([
                "onset",
                "--h-over-w",
                "0.01",
                "--tension",
                "0.005",
                "--json",
            ])
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// What the protocol cannot run is refused before anything runs: a twist of
/// more than 10 000 steps (`1e-300` aborted on memory), a step above
/// `alpha_max`, a mesh too coarse to calibrate, for `simulate` and `validate`.
#[test]
fn unrunnable_protocols_and_meshes_are_refused() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["simulate", "--alpha-step", "1e-300"],
            "at most 10000 twist steps",
        ),
        (
            &[
                "simulate",
                "--alpha-max",
                "1",
                "--alpha-step",
                "2",
                "--stress-alphas",
                "1",
            ],
            "must not exceed alpha_max",
        ),
        (&["simulate", "--nodes", "300"], "between 358 and 2000000"),
        (&["simulate", "--nodes", "50"], "bending calibration"),
        (
            &["simulate", "--nodes", "500", "--mesh", "structured"],
            "between 604",
        ),
        (&["validate", "bend", "--nodes", "300"], "between 604"),
    ];
    for (args, want) in cases {
        let t0 = std::time::Instant::now();
        let out = ribbon().args(*args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(t0.elapsed().as_secs() < 10, "{args:?} ran");
    }
}

#[test]
fn simulate_json_has_every_step_field() {
    let out = ribbon()
        .args([
            "simulate",
            "--nodes",
            "800",
            "--alpha-max",
            "8",
            "--alpha-step",
            "4",
            "--stress-alphas",
            "2,6",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = v["steps"].as_array().unwrap();
    // Below any onset the helicoid is visited at the stress confinements
    // and at the probe, here cut to alpha_max: 2, 6, 8.
    let alphas: Vec<f64> = steps.iter().map(|s| s["alpha"].as_f64().unwrap()).collect();
    assert_eq!(alphas, [2.0, 6.0, 8.0]);
    for key in [
        "eta",
        "alpha",
        "energy_stretch",
        "energy_bend",
        "newton_iterations",
        "sigma0_over_t",
        "wall_s",
    ] {
        assert!(steps[2][key].is_number(), "missing {key}");
    }
    assert!((steps[2]["alpha"].as_f64().unwrap() - 8.0).abs() < 1e-12);
    assert!(v["nodes"].as_u64().unwrap() > 600);
}

#[test]
fn validate_rejects_unknown_checks_and_reports_json() {
    let out = ribbon().args(["validate", "nonsense"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = ribbon()
        .args(["validate", "derivatives", "--nodes", "400", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["name"], "derivatives");
    assert_eq!(v["pass"], true);
}

#[test]
fn bench_newton_prints_its_figures() {
    let out = ribbon()
        .args([
            "bench", "newton", "--nodes", "600", "--repeat", "2", "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "nodes",
        "unknowns",
        "assembly_s",
        "factorization_s",
        "solve_s",
        "line_search_s",
        "iteration_s",
    ] {
        assert!(v[key].is_number(), "missing {key}");
    }
}

#[test]
fn onset_scans_tensions_and_names_the_phase() {
    let out = ribbon()
        .args([
            "onset",
            "--h-over-w",
            "0.005",
            "--tension",
            "0.002,0.01",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["phase"], "longitudinal");
    let a = rows[0]["alpha_c"].as_f64().unwrap();
    assert!(a > 30.0 && a < 40.0, "alpha_c {a}");
    assert!((rows[0]["inv_eps"].as_f64().unwrap() - 80.0).abs() < 1e-9);
    assert_eq!(rows[1]["phase"], "transverse");
    let out = ribbon()
        .args(["onset", "--tension", "0.002,1.5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tension"));
    assert!(out.stdout.is_empty());
}
