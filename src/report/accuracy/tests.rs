use super::*;
use serde_json::json;

fn law(n: f64, f_inf: f64, c: f64, p: f64) -> f64 {
    f_inf + c * n.powf(-0.5 * p)
}

#[test]
fn three_grid_is_exact_on_a_power_law_with_unequal_ratios() {
    for &(p, c) in &[(1.0, -40.0), (2.0, 3.0e3), (2.7, -1.0e4), (4.5, 5.0e7)] {
        let ns = [1500.0, 2500.0, 11250.0];
        let pts: Vec<(f64, f64)> = ns.iter().map(|&n| (n, law(n, 36.0, c, p))).collect();
        let r = three_grid(&pts).unwrap();
        assert!((r.order - p).abs() < 1e-8, "p {} vs {p}", r.order);
        assert!((r.extrapolated - 36.0).abs() < 1e-9, "{}", r.extrapolated);
        assert_eq!(r.nodes, [11250.0, 2500.0, 1500.0]);
        // unequal ratios really were used
        assert!((r.r21 - r.r32).abs() > 0.1);
        // GCI = 1.25 |f1 - f_inf| / |f1| for an exact law
        let f1 = law(11250.0, 36.0, c, p);
        let expect = SAFETY_FACTOR * (f1 - 36.0).abs() / f1.abs();
        assert!(
            (r.gci - expect).abs() < 1e-9 * expect.max(1e-12),
            "{} {expect}",
            r.gci
        );
        assert!((r.uncertainty - r.gci * f1.abs()).abs() < 1e-12);
    }
}

#[test]
fn three_grid_uses_the_three_finest_points() {
    // a coarse outlier must not matter
    let mut pts: Vec<(f64, f64)> = [2000.0, 5000.0, 20000.0]
        .iter()
        .map(|&n| (n, law(n, 1.0, 5.0, 2.0)))
        .collect();
    pts.push((300.0, 99.0));
    let r = three_grid(&pts).unwrap();
    assert!((r.order - 2.0).abs() < 1e-8);
    assert!((r.extrapolated - 1.0).abs() < 1e-12);
}

#[test]
fn three_grid_refuses_oscillating_and_out_of_range_series() {
    // oscillating: up, then down
    let e = three_grid(&[(1000.0, 35.0), (2000.0, 36.5), (4000.0, 36.1)]).unwrap_err();
    assert!(matches!(e, RichardsonError::NotMonotone { .. }), "{e}");
    // order 8 (a pre-asymptotic series): refused, with its order
    let pts: Vec<(f64, f64)> = [1000.0, 1600.0, 2500.0]
        .iter()
        .map(|&n| (n, law(n, 36.0, -1e14, 8.0)))
        .collect();
    match three_grid(&pts).unwrap_err() {
        RichardsonError::OrderOutOfRange { order: Some(p), .. } => {
            assert!((p - 8.0).abs() < 1e-6, "{p}")
        }
        e => panic!("{e}"),
    }
    // order 0.2: too slow to trust
    let pts: Vec<(f64, f64)> = [1000.0, 4000.0, 16000.0]
        .iter()
        .map(|&n| (n, law(n, 3.0, 1.0, 0.2)))
        .collect();
    assert!(matches!(
        three_grid(&pts).unwrap_err(),
        RichardsonError::OrderOutOfRange { .. }
    ));
    assert_eq!(
        three_grid(&[(1000.0, 1.0), (2000.0, 2.0)]).unwrap_err(),
        RichardsonError::TooFewPoints(2)
    );
    assert_eq!(
        three_grid(&[(1000.0, 1.0), (2000.0, 2.0), (2000.0, 2.1)]).unwrap_err(),
        RichardsonError::TooFewPoints(2)
    );
    assert_eq!(
        three_grid(&[(1000.0, 1.0), (2000.0, 2.0), (3000.0, 2.0)]).unwrap_err(),
        RichardsonError::NoChange
    );
    assert_eq!(
        three_grid(&[(1000.0, 1.0), (2000.0, f64::NAN), (3000.0, 2.0)]).unwrap_err(),
        RichardsonError::NonFinite
    );
}

#[test]
fn pareto_front_keeps_the_undominated_points() {
    let pts = [
        (1.0, 0.10),     // cheapest: on
        (2.0, 0.05),     // on
        (3.0, 0.07),     // dominated by (2, 0.05)
        (4.0, 0.01),     // on
        (4.0, 0.02),     // same cost, worse: off
        (5.0, 0.01),     // same error, dearer: off
        (f64::NAN, 0.0), // never
        (0.5, f64::NAN), // never, and dominates nothing
        (10.0, 0.001),   // on
    ];
    let front = pareto_front(&pts);
    assert_eq!(
        front,
        vec![true, true, false, true, false, false, false, false, true]
    );
    // exact ties are both on the front
    assert_eq!(pareto_front(&[(1.0, 0.1), (1.0, 0.1)]), vec![true, true]);
    assert!(pareto_front(&[]).is_empty());
}

#[test]
fn candidates_average_equal_node_counts() {
    let c = candidate("x", &[(2000, 1.0), (1000, 3.0), (1000, 5.0), (4000, 0.5)]);
    assert_eq!(c.nodes, vec![1000, 2000, 4000]);
    assert_eq!(c.values, vec![4.0, 1.0, 0.5]);
}

#[test]
fn reference_is_the_valid_candidate_with_the_smallest_gci() {
    let series = |c: f64, p: f64| -> Vec<(u64, f64)> {
        [1500u64, 3000, 6000]
            .iter()
            .map(|&n| (n, law(n as f64, 36.0, c, p)))
            .collect()
    };
    let a = candidate("random springs quasistatic", &series(-300.0, 1.0)); // valid, large GCI
    let b = candidate("structured cst quasistatic", &series(-2e4, 2.0)); // valid, smaller GCI
    let bad = candidate(
        "random cst quasistatic",
        &[(1500, 30.0), (3000, 37.0), (6000, 35.0)],
    );
    assert!(a.richardson.is_some() && b.richardson.is_some() && bad.richardson.is_none());
    assert!(b.richardson.as_ref().unwrap().gci < a.richardson.as_ref().unwrap().gci);
    let r = choose_reference(StudyQuantity::AlphaC, vec![a.clone(), bad.clone(), b]);
    assert_eq!(r.chosen, Some(2));
    assert_eq!(r.variant.as_deref(), Some("structured cst quasistatic"));
    assert!((r.value.unwrap() - 36.0).abs() < 1e-9);
    // none valid: the finest run of the finest series stands in, flagged,
    // and the reason names each series
    let r = choose_reference(StudyQuantity::Lambda, vec![bad.clone()]);
    let n = bad.values.len();
    assert_eq!(r.value, Some(bad.values[n - 1]));
    assert!(r.richardson().is_none());
    assert_eq!(
        r.finest_run_change,
        Some((bad.values[n - 1] - bad.values[n - 2]).abs())
    );
    assert!(
        r.reason.contains("random cst quasistatic: not monotone")
            && r.reason.contains("finest run is the reference"),
        "{}",
        r.reason
    );
    let r = choose_reference(StudyQuantity::Lambda, vec![]);
    assert!(r.value.is_none() && r.reason.contains("no quasi-static"));
}

fn job(seq: i64, params: serde_json::Value, result: Option<JobResult>) -> JobRecord {
    let state = if result.is_some() { "done" } else { "failed" };
    JobRecord {
        job_id: format!("job{seq:03}"),
        seq,
        state: state.into(),
        last_error: result
            .is_none()
            .then(|| "nan: equilibrium failed at step 0".to_string()),
        failure_class: result.is_none().then_some(crate::solver::FailureClass::Nan),
        params,
        result,
    }
}

fn params(nodes: u64, mesh: &str, stretch: &str, method: &str, tension: f64) -> serde_json::Value {
    let mut p = json!({
        "h_over_w": 0.005, "width": 0.0254, "length": 0.457, "tension": tension,
        "youngs_modulus": 3.4e9, "poisson": 1.0 / 3.0, "nodes": nodes,
        "mesh": mesh, "stretch": stretch, "seed": 1,
    });
    if method != "quasistatic" {
        p["method"] = json!(method);
        p["time_step"] = json!(0.5);
    }
    p
}

fn res(nodes: u64, wall_s: f64, alpha_c: Option<f64>, amp: Option<f64>, lam: f64) -> JobResult {
    JobResult {
        alpha_c,
        alpha_c_amplitude: amp,
        lambda_over_l_onset: Some(lam),
        lambda_over_l: Some(2.0 * lam),
        nodes,
        wall_s,
        phase: "longitudinal".into(),
    }
}

#[test]
fn analyse_groups_chooses_and_measures() {
    let a = |n: f64| law(n, 36.0, -2e3, 2.0);
    let l = |n: f64| law(n, 0.03, -30.0, 2.0);
    let mut jobs = Vec::new();
    for (k, &n) in [1500u64, 3000, 6000].iter().enumerate() {
        jobs.push(job(
            k as i64,
            params(n, "structured", "cst", "quasistatic", 0.002),
            Some(res(
                n,
                n as f64 / 100.0,
                Some(a(n as f64)),
                None,
                l(n as f64),
            )),
        ));
    }
    // random springs: cheap, wrong
    jobs.push(job(
        10,
        params(1500, "random", "springs", "quasistatic", 0.002),
        Some(res(1480, 10.0, Some(33.0), None, 0.028)),
    ));
    // an auto job
    let mut pa = params(3000, "structured", "cst", "quasistatic", 0.002);
    pa["target_error"] = json!(0.01);
    jobs.push(job(11, pa, Some(res(2500, 20.0, Some(35.5), None, 0.0299))));
    // explicit: alpha_c NULL, amplitude onset used
    jobs.push(job(
        12,
        params(1500, "random", "springs", "explicit", 0.002),
        Some(res(1480, 4.0, None, Some(37.8), 0.031)),
    ));
    // failed
    jobs.push(job(
        13,
        params(400, "structured", "cst", "quasistatic", 0.002),
        None,
    ));
    // another sample with a single job: no reference
    jobs.push(job(
        14,
        params(1500, "structured", "cst", "quasistatic", 0.001),
        Some(res(1500, 9.0, Some(42.0), None, 0.04)),
    ));
    let study = analyse(&jobs, &AccuracyOptions { continuum: false });
    assert_eq!(study.samples.len(), 2);
    assert_eq!((study.n_jobs, study.n_done, study.n_failed), (8, 7, 1));
    let s = &study.samples[0];
    assert_eq!(s.jobs.len(), 7);
    let labels: Vec<&str> = s.variants.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(
        labels,
        vec![
            "random springs quasistatic",
            "structured cst quasistatic",
            "structured cst quasistatic auto",
            "random springs explicit dt 0.5",
        ]
    );
    for q in StudyQuantity::ALL {
        let r = s.reference(q);
        assert_eq!(r.variant.as_deref(), Some("structured cst quasistatic"));
        // the random springs series has one point: a candidate, refused
        assert_eq!(r.candidates.len(), 2);
    }
    let f_ref = s.reference(StudyQuantity::AlphaC).value.unwrap();
    assert!((f_ref - 36.0).abs() < 1e-9);
    let by_id = |id: &str| s.jobs.iter().find(|j| j.job_id == id).unwrap();
    let springs = by_id("job010");
    assert!((springs.alpha_c.rel_error.unwrap() - 3.0 / 36.0).abs() < 1e-12);
    let explicit = by_id("job012");
    assert_eq!(explicit.alpha_c.source, Some("alpha_c_amplitude"));
    assert_eq!(explicit.alpha_c.value, Some(37.8));
    assert_eq!(explicit.lambda.source, Some("lambda_over_l_onset"));
    let auto = by_id("job011");
    assert_eq!(auto.target_error, Some(0.01));
    assert_eq!(auto.nodes, Some(2500));
    let failed = by_id("job013");
    assert_eq!(failed.failure_class.as_deref(), Some("nan"));
    assert!(failed.alpha_c.value.is_none() && !failed.alpha_c.on_front);
    // front on alpha_c (wall s, error): explicit (4, 5 %), structured 1500
    // (15, 3.7 %), auto (20, 1.4 %), structured 6000 (60, 0.93 %); springs
    // (10, 8.3 %) is dominated by explicit, structured 3000 (30, 1.9 %) by auto
    let on: Vec<&str> = s
        .jobs
        .iter()
        .filter(|j| j.alpha_c.on_front)
        .map(|j| j.job_id.as_str())
        .collect();
    assert_eq!(on, vec!["job000", "job002", "job011", "job012"]);
    // the second sample has no reference, hence no errors
    let s2 = &study.samples[1];
    assert!(s2.reference(StudyQuantity::AlphaC).value.is_none());
    assert!(s2.jobs[0].alpha_c.rel_error.is_none());
    // the CSV has a row per job and the failure class
    let csv = csv_text(&study);
    assert_eq!(csv.lines().count(), 1 + 8);
    assert!(
        csv.lines().any(|l| l.contains("job013,failed,nan,")),
        "{csv}"
    );
    // text and HTML mention the reason of the missing reference
    let text = render_text(&study);
    assert!(text.contains("no reference"), "{text}");
    let html = html_section(&study).unwrap();
    assert!(html.contains("Accuracy study") && html.contains("1 distinct node counts"));
}

#[test]
fn dynamic_lambda_falls_back_to_the_wrinkled_branch() {
    let r = JobResult {
        lambda_over_l_onset: None,
        lambda_over_l: Some(0.03),
        phase: "longitudinal".into(),
        ..Default::default()
    };
    assert_eq!(
        StudyQuantity::Lambda.value(false, &r),
        Some((0.03, "lambda_over_l"))
    );
    // a first mode that is not a wrinkle has no lambda_lon; alpha_c stays
    let global = JobResult {
        phase: "global".into(),
        lambda_over_l_onset: Some(0.88),
        alpha_c: Some(30.0),
        ..r.clone()
    };
    assert_eq!(StudyQuantity::Lambda.value(true, &global), None);
    assert_eq!(
        StudyQuantity::AlphaC.value(true, &global),
        Some((30.0, "alpha_c"))
    );
    // quasi-static jobs do not: the critical mode is their wavelength
    assert_eq!(StudyQuantity::Lambda.value(true, &r), None);
    assert_eq!(StudyQuantity::AlphaC.value(false, &r), None);
}
