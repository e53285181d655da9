use super::*;
use crate::experiment::params::{Method, SampleParams};
use crate::solver::FailureClass;

fn job(
    state: &str,
    p: SampleParams,
    result: Option<serde_json::Value>,
    err: Option<&str>,
) -> StudyJob {
    StudyJob {
        job_id: format!("{:032x}", rand_id(&p)),
        state: state.into(),
        params: p,
        last_error: err.map(str::to_string),
        // what the runner stores beside such an error
        failure_class: err.map(|_| FailureClass::Stalled),
        result,
        steps: 10,
        newton_max: Some(4),
        newton_total: Some(30),
        regularized_total: Some(0),
        lambda_min_0: Some(1e-3),
    }
}

fn rand_id(p: &SampleParams) -> u128 {
    let s = serde_json::to_string(p).unwrap();
    s.bytes()
        .fold(7u128, |h, b| h.wrapping_mul(131).wrapping_add(b as u128))
}

#[test]
fn a_failed_job_is_counted_by_its_stored_class() {
    let p = SampleParams::default();
    let mut j = job(
        "failed",
        p.clone(),
        None,
        Some("panic: index out of bounds"),
    );
    j.failure_class = None;
    assert_eq!(j.failure_class().as_deref(), Some("other"));
    j.failure_class = Some(FailureClass::FactorizationFailed);
    assert_eq!(j.failure_class().as_deref(), Some("factorization_failed"));
    let done = job("done", p, None, None);
    assert_eq!(done.failure_class(), None);
}

#[test]
fn studies_find_their_references() {
    let base = SampleParams {
        nodes: 800,
        ..Default::default()
    };
    let qs = |step: f64, ls: bool| SampleParams {
        alpha_step: step,
        line_search: ls,
        ..base.clone()
    };
    let onset = |a: f64| Some(serde_json::json!({"alpha_c": a, "nodes": 790}));
    let implicit = |dt: f64| {
        SampleParams {
            time_step: Some(dt),
            ..base.clone()
        }
        .with_method(Method::Implicit)
    };
    let jobs = vec![
        job("done", qs(2.0, true), onset(30.0), None),
        job("done", qs(8.0, true), onset(30.3), None),
        job(
            "failed",
            qs(8.0, false),
            None,
            Some("stalled: equilibrium failed"),
        ),
        job(
            "done",
            implicit(100.0),
            Some(serde_json::json!({"alpha_c_amplitude": 33.0, "nodes": 790,
                "dynamics": {"time_step": 100.0, "final_time": 1000.0, "time_steps": 20,
                             "newton_iterations": 60}})),
            None,
        ),
    ];
    let s = analyse(&jobs);
    assert_eq!(s.newton.len(), 3);
    let r = s
        .newton
        .iter()
        .find(|r| r.alpha_step == 8.0 && r.line_search)
        .unwrap();
    assert_eq!(r.alpha_c_reference, Some(30.0));
    assert!((r.alpha_c_rel_error.unwrap() - 0.01).abs() < 1e-12);
    let f = s.newton.iter().find(|r| !r.line_search).unwrap();
    assert_eq!(f.failure_class.as_deref(), Some("stalled"));
    assert_eq!(s.failures_by_class.get("stalled"), Some(&1));
    assert_eq!(s.implicit.len(), 1);
    let i = &s.implicit[0];
    assert!((i.alpha_c_rel_error.unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(i.mean_time_step, Some(50.0));
    assert_eq!(i.newton_per_step, Some(3.0));
    assert!(s.thin.is_empty() && s.angles.is_empty() && s.explicit.is_empty());
    let text = csv(&s);
    assert_eq!(text.lines().count(), 1 + 4);
    assert!(text.lines().next().unwrap().contains("failure_class"));
}
