//! Dynamic samples on coarse meshes (seconds each): the explicit
//! integrator's measured stability limit, the implicit integrator against
//! the quasi-static path, and every method's failures classified.

mod common;

use ribbon::experiment::dynamic::{explicit_stable_step, StableStepSearch};
use ribbon::experiment::run_sample;
use ribbon::experiment::SampleError;
use ribbon::experiment::{Method, Observe, SampleParams};
use ribbon::solver::FailureClass;

/// A coarse reference ribbon twisted a little, fast: a short trajectory.
fn short(method: Method) -> SampleParams {
    SampleParams {
        nodes: 500,
        alpha_step: 0.5,
        alpha_max: 1.0,
        stress_alphas: vec![0.5],
        twist_rate: Some(1e-2),
        ..Default::default()
    }
    .with_method(method)
}

fn class_of(r: Result<ribbon::experiment::SampleResult, SampleError>) -> FailureClass {
    let e = r.expect_err("the sample should fail");
    let class = e.class().expect("a method's failure has a class");
    // The stored failure reason (the error's message) starts with the class word.
    let msg = e.to_string();
    assert!(msg.starts_with(&format!("{class}: ")), "{msg}");
    assert!(msg.contains("alpha = "), "names the twist: {msg}");
    class
}

#[test]
fn explicit_diverges_at_twice_its_measured_step_and_stays_bounded_at_half() {
    let base = short(Method::Explicit);
    let search = StableStepSearch::default().steps(1000).tolerance(0.02);
    let s = explicit_stable_step(&base, &search).unwrap();
    println!(
        "measured stable step {:.4e} (bracket {:?}, {} probes), stiffest-element estimate {:.4e}, ratio {:.3}",
        s.measured,
        s.bracket,
        s.probes,
        s.estimate,
        s.measured / s.estimate
    );
    assert!(s.bracket[1] - s.bracket[0] <= 0.02 * s.bracket[0] * 1.0001);
    // The estimate is of the right order: within a factor of a few of the measured limit.
    assert!(s.measured > 0.2 * s.estimate && s.measured < 5.0 * s.estimate);
    // The default safety fraction stays below the measured limit.
    assert!(ribbon::experiment::params::EXPLICIT_SAFETY * s.estimate < s.measured);

    let with_step = |dt: f64| SampleParams {
        time_step: Some(dt),
        ..base.clone()
    };
    // Half the measured step: a full (short) trajectory, bounded and finite.
    let res = run_sample(&with_step(0.5 * s.measured), |_| {}).unwrap();
    let d = res.dynamics.unwrap();
    assert!(d.time_steps > 100, "{d:?}");
    assert!(d.max_speed.is_finite() && d.max_speed < 1e-2, "{d:?}");
    assert!(res
        .steps
        .iter()
        .all(|s| s.energy_total.is_finite() && s.amplitude < 1.0));
    // Twice and three times the measured step: blow-up, classified.
    for factor in [2.0, 3.0] {
        let class = class_of(run_sample(&with_step(factor * s.measured), |_| {}));
        assert_eq!(class, FailureClass::Diverged, "at {factor}x");
    }
}

/// Implicit dynamics at a slow twist against the quasi-static path, both
/// by the amplitude criterion, on an 800-node reference ribbon at T = 0.005.
///
/// Measured (2 shared cores): quasi-static `alpha_c` 28.565 (stability),
/// 28.567 (amplitude), 1.9 s; implicit, `omega = 1e-3`, `dt = 20`,
/// `c = 0.005`, imperfection `2e-3` (in `(h/W) T`; 1e-5 in the earlier
/// `(h/W)` units, the same load here): 30.06, 21 s. The dynamic onset lags:
/// the wrinkles need time to grow once the helicoid is unstable, and the
/// lag shrinks with the twist rate (30.96 at `c = 0.005` with a 100 times
/// smaller imperfection, 31.42 at `c = 0.02`). Tolerance: the implicit
/// onset within 0 .. +8 % of the quasi-static one.
#[test]
fn implicit_and_quasistatic_agree_on_the_amplitude_onset() {
    let base = SampleParams {
        tension: 0.005,
        nodes: 800,
        alpha_step: 4.0,
        alpha_max: 40.0,
        stress_alphas: vec![20.0],
        ..Default::default()
    };
    let qs = run_sample(&base, |_| {}).unwrap();
    let a_qs = qs.alpha_c_amplitude.expect("quasi-static amplitude onset");
    let dynamic = SampleParams {
        observe: Observe::Onset,
        twist_rate: Some(1e-3),
        time_step: Some(20.0),
        damping: Some(0.005),
        imperfection: Some(2e-3),
        ..base.clone()
    }
    .with_method(Method::Implicit);
    let dy = run_sample(&dynamic, |_| {}).unwrap();
    let a_dy = dy.alpha_c_amplitude.expect("dynamic amplitude onset");
    println!(
        "alpha_c: quasi-static {:.4} (stability {:.4}, {:.2} s), implicit {a_dy:.4} ({:.2} s, {} time steps), lag {:+.2} %",
        a_qs,
        qs.alpha_c.unwrap(),
        qs.wall_s,
        dy.wall_s,
        dy.dynamics.unwrap().time_steps,
        100.0 * (a_dy - a_qs) / a_qs
    );
    assert!(a_dy > a_qs, "the dynamic onset lags: {a_dy} vs {a_qs}");
    assert!(
        a_dy < 1.08 * a_qs,
        "within 8 %: implicit {a_dy}, quasi-static {a_qs}"
    );
    // Every state before the onset is on the helicoid within the imperfection's small response.
    let last = dy.steps.last().unwrap();
    assert!(last.amplitude >= dynamic.amplitude_threshold);
    assert!(dy
        .steps
        .iter()
        .filter(|s| s.alpha < 0.95 * a_qs)
        .all(|s| s.amplitude < 0.1 * dynamic.amplitude_threshold));
    assert!(dy.steps.iter().all(|s| s.branch == "dynamic"));
    // The onset state is compressed at the centreline, as at the quasi-static onset.
    assert!(dy.sigma_c_over_t.unwrap() < 0.0);
}

#[test]
fn newton_capped_at_one_iteration_stalls_in_both_newton_methods() {
    for method in [Method::Quasistatic, Method::Implicit] {
        let p = SampleParams {
            newton_max_iterations: Some(1),
            nodes: 500,
            alpha_step: 4.0,
            alpha_max: 8.0,
            stress_alphas: vec![4.0],
            ..Default::default()
        }
        .with_method(method);
        assert_eq!(
            class_of(run_sample(&p, |_| {})),
            FailureClass::Stalled,
            "{method}"
        );
    }
}

#[test]
fn simulate_json_names_the_failure_class() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::run(
        &[
            "simulate",
            "--nodes",
            "500",
            "--alpha-max",
            "1",
            "--alpha-step",
            "0.5",
            "--stress-alphas",
            "0.5",
            "--method",
            "explicit",
            "--twist-rate",
            "1e-2",
            "--time-step",
            "1",
            "--json",
        ],
        dir.path(),
    );
    assert_eq!(out.code, 1, "{}", out.stderr);
    let v: serde_json::Value = serde_json::from_str(out.stdout.trim()).unwrap();
    assert_eq!(v["failure_class"], "diverged", "{v}");
    assert!(v["error"].as_str().unwrap().contains("t = "), "{v}");
    assert!(
        out.stderr.contains("diverged: explicit time step"),
        "{}",
        out.stderr
    );
}

#[test]
fn sweeps_take_the_method_and_keep_quasistatic_ids() {
    let text = |extra: &str| {
        format!(
            "campaign = \"m\"\n[fixed]\nnodes = 500\n{extra}\n[grid]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.005\n"
        )
    };
    let path = std::path::Path::new("m.toml");
    let plain = ribbon::sweep::parse(path, &text("")).unwrap();
    let qs = ribbon::sweep::parse(path, &text("method = \"quasistatic\"")).unwrap();
    assert_eq!(plain.jobs[0].id, qs.jobs[0].id);
    let dy = ribbon::sweep::parse(path, &text("method = \"implicit\"\ndamping = 0.01")).unwrap();
    assert_ne!(dy.jobs[0].id, plain.jobs[0].id);
    let p = &dy.jobs[0].params;
    assert_eq!(p.method, Method::Implicit);
    assert_eq!(p.damping, Some(0.01));
    assert!(p.twist_rate.is_some() && p.time_step.is_some(), "{p:?}");
    let err = ribbon::sweep::parse(path, &text("damping = 0.01")).unwrap_err();
    assert!(err.to_string().contains("damping"), "{err}");
    // The plan's cost model prices a dynamic job without building its mesh.
    let cost = ribbon::runner::cost::COST_MODEL;
    for m in [Method::Implicit, Method::Explicit] {
        let job = dy.jobs[0].params.clone().with_method(m);
        let s = cost.seconds(&job);
        assert!(s.is_finite() && s > 0.0, "{m}: {s}");
        assert!(cost.steps(&job) > 100, "{m}");
    }
}

/// A slack ribbon (h/W 0.005, T = 5e-5, 1/eps = 2; quasi-static onset near
/// alpha 118) twisted to alpha 20: its imperfection's response must stay
/// small. The load is proportional to `T` because the string stiffness
/// that resists it is (deflection ~ `f L^2 / (pi^2 T)`); the default's
/// response then stays below a hundredth of the amplitude threshold, as on
/// the reference ribbon at T = 0.005 (0.003 to 0.009 h near its onset;
/// `DEFAULT_IMPERFECTION`). The load fixed in `(h/W) E h / W` at the
/// reference's value (before December 2026) is 100 times this one here:
/// measured on this mesh, 0.019 h by alpha 20, and on a 2 403-node
/// structured shell mesh the threshold (0.1 h) at alpha 36, which called
/// the sample `global`. Beyond alpha ~ 20 this ribbon's amplitude grows
/// from round-off even without an imperfection (measured: 1e-12 h at
/// alpha 12, 0.015 h at 60), which this test leaves out.
#[test]
fn a_slack_ribbons_imperfection_response_stays_below_the_threshold() {
    let p = SampleParams {
        h_over_w: 0.005,
        tension: 5e-5,
        nodes: 1500,
        alpha_step: 4.0,
        alpha_max: 20.0,
        stress_alphas: vec![20.0],
        twist_rate: Some(4e-3),
        ..Default::default()
    }
    .with_method(Method::Implicit);
    let res = run_sample(&p, |_| {}).unwrap();
    assert!(
        res.alpha_c_amplitude.is_none(),
        "{:?}",
        res.alpha_c_amplitude
    );
    let peak = res.steps.iter().fold(0.0f64, |m, s| m.max(s.amplitude));
    assert!(
        peak < 0.01 * p.amplitude_threshold,
        "peak amplitude {peak} h"
    );
}
