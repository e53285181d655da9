//! One complete sample on a coarse mesh (seconds): onset bracket, branch
//! switching onto a stable wrinkled branch, stress points.

use ribbon::experiment::resolution;
use ribbon::experiment::run_sample;
use ribbon::experiment::SampleParams;

/// The reference ribbon (h/W 0.01, T 0.002, 1/eps 20) on a coarse
/// structured CST mesh, against the continuum (`lsa`): phase equal,
/// `alpha_c` and the onset wavelength within the discretisation's error law
/// at that mesh (`resolution::STRUCTURED_CST_HINGE`, measured by the accuracy
/// study) plus the gap the finite length and clamps leave to the infinite
/// strip (the study's converged values: `alpha_c` +0.39 %, `lambda` -1.72 %
/// from the continuum).
#[test]
fn coarse_reference_ribbon_wrinkles_as_the_continuum_predicts() {
    let p = SampleParams {
        nodes: 1500,
        mesh: ribbon::mesh::MeshKind::Structured,
        stretch: ribbon::mechanics::StretchModel::Cst,
        alpha_step: 4.0,
        stress_alphas: vec![20.0, 58.0],
        alpha_max: 70.0,
        ..Default::default()
    };
    let continuum = resolution::predict_mode(&p).unwrap();
    let mut steps = 0;
    let res = run_sample(&p, |_| steps += 1).unwrap();
    assert_eq!(steps, res.steps.len());
    let alpha_c = res.alpha_c.expect("an onset below alpha_max");
    let [lo, hi] = res.alpha_c_bracket.unwrap();
    assert_eq!(continuum.phase, "longitudinal");
    assert_eq!(res.phase.as_str(), continuum.phase);
    let law = resolution::STRUCTURED_CST_HINGE;
    let points = resolution::resolved_length(&continuum)
        / resolution::lattice_spacing(res.nodes, p.length / p.width);
    let alpha_tolerance = law.alpha_c.error(points) + 0.0039;
    let lambda_tolerance = law.lambda.error(points) + 0.0172;
    assert!(
        (alpha_c / continuum.alpha_c - 1.0).abs() < alpha_tolerance,
        "alpha_c = {alpha_c}, continuum {}, tolerance {alpha_tolerance}",
        continuum.alpha_c
    );
    let lambda = res.lambda_over_l_onset.unwrap();
    assert!(
        (lambda / continuum.lambda_over_l - 1.0).abs() < lambda_tolerance,
        "lambda/L = {lambda}, continuum {}, tolerance {lambda_tolerance}",
        continuum.lambda_over_l
    );
    assert!(lo <= alpha_c && alpha_c <= hi, "{lo} <= {alpha_c} <= {hi}");
    // The bracket came from a step of 4 and was refined to the tolerance (or the secant stalled on it).
    assert!(hi - lo <= 4.0);
    let first_unstable = res.steps.iter().find(|s| s.stable == Some(false)).unwrap();
    assert!(alpha_c < first_unstable.alpha);
    assert!(first_unstable.alpha - alpha_c < 4.0 + 1e-9);
    // Stability is known at every step (the lowest eigenvalue only where the
    // protocol computed it, and negative there exactly when unstable); the
    // reported wrinkled states are stable and off the helicoid.
    assert!(res.steps.iter().all(|s| s.stable.is_some()));
    for s in &res.steps {
        if let Some(l) = s.min_eigenvalue {
            assert_eq!(l > 0.0, s.stable == Some(true), "step {}: {l}", s.step);
        }
    }
    let wrinkled: Vec<_> = res
        .steps
        .iter()
        .filter(|s| s.branch == "wrinkled")
        .collect();
    assert!(!wrinkled.is_empty());
    assert!(wrinkled
        .iter()
        .all(|s| s.stable == Some(true) && s.amplitude > 0.1));
    // The helicoid branch keeps its symmetry exactly: no symmetry-breaking deflection.
    for s in res.steps.iter().filter(|s| s.branch != "wrinkled") {
        assert!(
            s.amplitude < 1e-6,
            "step {} at alpha {}: amplitude {} h",
            s.step,
            s.alpha,
            s.amplitude
        );
    }
    // Stress: one point below the onset on the helicoid, one above on the wrinkled branch.
    assert_eq!(res.stress.len(), 2);
    assert!(!res.stress[0].buckled && res.stress[1].buckled);
    // On the helicoid at alpha = 20 the centreline is still in tension: 1 - 20/24 = 1/6.
    assert!(
        (res.stress[0].sigma0_over_t - 1.0 / 6.0).abs() < 0.05,
        "{}",
        res.stress[0].sigma0_over_t
    );
    // At onset the centreline is compressed, more than the infinitely thin ribbon's zero.
    assert!(res.sigma_c_over_t.unwrap() < 0.0);
    // The amplitude criterion sees the wrinkles at or after the stability onset.
    assert!(res.alpha_c_amplitude.unwrap() >= alpha_c - 1e-9);
}

/// Onset only (seconds): the critical mode of a thin ribbon at moderate
/// tension is a longitudinal wrinkle, with a wavelength well below the width.
#[test]
fn thin_ribbon_critical_mode_is_longitudinal() {
    let p = SampleParams {
        h_over_w: 0.005,
        tension: 0.002,
        nodes: 3000,
        stress_alphas: vec![],
        observe: ribbon::experiment::Observe::Onset,
        ..Default::default()
    };
    let res = run_sample(&p, |_| {}).unwrap();
    assert_eq!(res.phase.as_str(), "longitudinal");
    let alpha_c = res.alpha_c.unwrap();
    assert!(alpha_c > 24.0 && alpha_c < 40.0, "alpha_c = {alpha_c}");
    // lambda / W = (lambda / L) (L / W): shorter than the width, longer than the spacing.
    let lambda_w = res.lambda_over_l_onset.unwrap() * p.aspect();
    assert!(lambda_w > 0.2 && lambda_w < 1.0, "lambda / W = {lambda_w}");
    // Onset only: no wrinkled branch was followed.
    assert!(res.steps.iter().all(|s| s.branch != "wrinkled"));
    assert!(res.lambda_over_l.is_none());
}

/// At large tension (T > h/W) the helicoid first buckles across its width,
/// well below alpha = 24: the phase is transverse and no wrinkle wavelength
/// is reported at onset.
#[test]
fn large_tension_buckles_transversally_first() {
    let p = SampleParams {
        h_over_w: 0.005,
        tension: 0.01,
        nodes: 3000,
        stress_alphas: vec![],
        observe: ribbon::experiment::Observe::Onset,
        ..Default::default()
    };
    let res = run_sample(&p, |_| {}).unwrap();
    assert_eq!(res.phase.as_str(), "transverse");
    let alpha_c = res.alpha_c.unwrap();
    assert!(alpha_c > 3.0 && alpha_c < 12.0, "alpha_c = {alpha_c}");
}

/// A stable ribbon whose last stress confinement is `alpha_max` visits it
/// once: each confinement gives one stress point and one step (a second
/// visit as the probe clipped to `alpha_max` repeated both, and the
/// store's unique key on `(job, alpha)` failed the whole run's write).
#[test]
fn a_stress_confinement_at_alpha_max_is_visited_once() {
    let p = SampleParams {
        h_over_w: 0.02,
        tension: 0.004,
        nodes: 500,
        alpha_max: 40.0,
        stress_alphas: vec![30.0, 40.0],
        ..Default::default()
    };
    let res = run_sample(&p, |_| {}).unwrap();
    assert_eq!(
        res.phase.as_str(),
        "stable",
        "the premise: no onset below 40"
    );
    let alphas: Vec<f64> = res.stress.iter().map(|s| s.alpha).collect();
    assert_eq!(alphas, [30.0, 40.0]);
    let steps: Vec<f64> = res.steps.iter().map(|s| s.alpha).collect();
    assert_eq!(steps, [30.0, 40.0]);
}

/// `onset_probe` places the first helicoid equilibrium above the stress
/// confinements at that multiple of the continuum onset (`lsa`), and the
/// onset it refines to does not depend on where the probe started: each
/// refinement is within the onset tolerance (1e-4 relative) of the exact
/// onset, so the two are within 2e-4 of each other.
#[test]
fn onset_probe_sets_the_first_helicoid_probe() {
    let base = SampleParams {
        h_over_w: 0.01,
        tension: 0.004,
        nodes: 1400,
        stress_alphas: vec![],
        observe: ribbon::experiment::Observe::Onset,
        ..Default::default()
    };
    let continuum = ribbon::experiment::resolution::predict_mode(&base)
        .unwrap()
        .alpha_c;
    let mut onsets = Vec::new();
    for probe in [1.06, 1.3] {
        let p = SampleParams {
            onset_probe: probe,
            ..base.clone()
        };
        let res = run_sample(&p, |_| {}).unwrap();
        let first = &res.steps[0];
        assert_eq!(first.branch, "helicoid");
        assert!(
            (first.alpha / (probe * continuum) - 1.0).abs() < 1e-12,
            "probe {probe}: first equilibrium at {} for a continuum onset {continuum}",
            first.alpha
        );
        onsets.push(res.alpha_c.unwrap());
    }
    assert!(
        (onsets[0] / onsets[1] - 1.0).abs() < 2e-4,
        "onsets {onsets:?}"
    );
}

/// `stress_onset_ratios` records the centreline stress at multiples of the
/// sample's own onset, marked with their multiple, on the same wrinkled
/// branch as fixed confinements: the same ribbon asked for fixed
/// confinements at those `alpha`s gives the same stress (both are the
/// branch's equilibrium there, solved to the Newton tolerance), and a
/// multiple beyond `alpha_max` records nothing.
#[test]
fn stress_at_multiples_of_the_onset_lies_on_the_wrinkled_branch() {
    let base = SampleParams {
        nodes: 1500,
        mesh: ribbon::mesh::MeshKind::Structured,
        stretch: ribbon::mechanics::StretchModel::Cst,
        stress_alphas: vec![20.0],
        alpha_max: 70.0,
        ..Default::default()
    };
    let relative = SampleParams {
        stress_onset_ratios: vec![1.1, 1.25, 3.0],
        ..base.clone()
    };
    let a = run_sample(&relative, |_| {}).unwrap();
    let alpha_c = a.alpha_c.expect("an onset below alpha_max");
    assert!(
        3.0 * alpha_c > relative.alpha_max,
        "the premise: 3 alpha_c is out of reach"
    );
    let points: Vec<_> = a
        .stress
        .iter()
        .filter(|s| s.onset_ratio.is_some())
        .collect();
    assert_eq!(
        points.len(),
        2,
        "1.1 and 1.25 recorded, 3.0 not: {points:?}"
    );
    for (p, m) in points.iter().zip([1.1, 1.25]) {
        assert_eq!(p.onset_ratio, Some(m));
        assert!(p.buckled);
        assert!(
            (p.alpha / (m * alpha_c) - 1.0).abs() < 1e-12,
            "{} vs {m} alpha_c",
            p.alpha
        );
    }
    let fixed = SampleParams {
        stress_alphas: vec![20.0, points[0].alpha, points[1].alpha],
        ..base
    };
    let b = run_sample(&fixed, |_| {}).unwrap();
    let b_alpha_c = b.alpha_c.expect("the same onset");
    assert!((b_alpha_c / alpha_c - 1.0).abs() < 2.0 * relative.onset_tolerance);
    for p in &points {
        let q = b
            .stress
            .iter()
            .find(|q| q.alpha == p.alpha)
            .expect("the fixed run records the same confinement");
        assert_eq!(q.onset_ratio, None);
        assert!(q.buckled);
        assert!(
            (q.sigma0_over_t / p.sigma0_over_t - 1.0).abs() < 1e-5,
            "at alpha {}: {} (multiple) vs {} (fixed)",
            p.alpha,
            p.sigma0_over_t,
            q.sigma0_over_t
        );
    }
}
