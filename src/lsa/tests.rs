use super::*;

fn spec(h_over_w: f64, tension: f64) -> StripSpec {
    StripSpec {
        h_over_w,
        tension,
        poisson: 1.0 / 3.0,
        aspect: 18.0,
    }
}

#[test]
fn assembled_forms_integrate_a_uniform_deflection_exactly() {
    // Z = 1 (node values 1, slopes 0): Z Z'' + Z'^2 = 0, so the bending
    // form is B/4 k^4 and the tension form T/4 k^2 over the unit width; the
    // compressive part of sigma_yy averages to zero across the width.
    let s = spec(0.01, 0.003);
    let k = 7.0;
    let f = assemble(&s, k, 12, false);
    let z = DVector::from_fn(f.a0.nrows(), |i, _| if i % 2 == 0 { 1.0 } else { 0.0 });
    let q0 = (z.transpose() * &f.a0 * &z)[0];
    let exact = s.bending_modulus() / 4.0 * k.powi(4) + s.tension / 4.0 * k * k;
    assert!((q0 / exact - 1.0).abs() < 1e-12, "{q0} vs {exact}");
    // A uniform deflection of a twisted strip shears it (gamma = -2 tau Z):
    // the relaxed membrane energy is positive and below the unrelaxed one,
    // (1 - nu) / (8 (1 - nu^2)) * 4 = 1 / (2 (1 + nu)) per unit T.
    let q1 = (z.transpose() * &f.a1 * &z)[0] / s.tension;
    let unrelaxed = 1.0 / (2.0 * (1.0 + s.poisson));
    assert!(q1 > 0.0 && q1 < unrelaxed, "{q1} vs {unrelaxed}");
}

#[test]
fn thin_strips_wrinkle_at_alpha_24_with_the_near_threshold_exponents() {
    // T = 0.4 h/W, so eps = 2.5 h/W.
    let run = |t: f64| onset(&spec(t, 0.4 * t), &LsaSettings::default()).unwrap();
    let series: Vec<(f64, LsaOnset)> = [1e-4, 2.5e-5, 6.25e-6]
        .iter()
        .map(|&t| (2.5 * t, run(t)))
        .collect();
    for (eps, r) in &series {
        assert_eq!(r.phase, "longitudinal", "eps {eps}");
        assert!(r.alpha_c > 24.0, "eps {eps}: {}", r.alpha_c);
    }
    let last = &series[2].1;
    assert!(
        last.alpha_c - 24.0 < 0.5,
        "alpha_c {} at eps 1.6e-5",
        last.alpha_c
    );
    // Local exponents between successive points (eps falls by 4 each time).
    let slope = |a: f64, b: f64| (a / b).ln() / 4f64.ln();
    let gamma = slope(series[1].1.alpha_c - 24.0, series[2].1.alpha_c - 24.0);
    let delta = slope(series[1].1.lambda_over_l, series[2].1.lambda_over_l);
    assert!((gamma - 0.5).abs() < 0.03, "gamma {gamma}");
    assert!((delta - 0.25).abs() < 0.03, "delta {delta}");
}

#[test]
fn the_onset_converges_under_refinement_across_the_width() {
    let s = spec(0.005, 0.002);
    let a: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| {
            onset(&s, &LsaSettings::default().elements(n))
                .unwrap()
                .alpha_c
        })
        .collect();
    let (d1, d2) = ((a[1] - a[0]).abs(), (a[2] - a[1]).abs());
    assert!(d2 < d1 / 4.0, "differences {d1} then {d2}: {a:?}");
    assert!(d2 < 1e-4 * a[2], "32 elements not converged: {a:?}");
}

#[test]
fn a_strip_at_high_tension_buckles_across_its_width_first() {
    // h/W 0.005, T 0.01: the triangulated ribbon buckles transversally at
    // alpha ~ 6 (measured); the longitudinal onset would lie near 40.
    let r = onset(&spec(0.005, 0.01), &LsaSettings::default()).unwrap();
    assert_eq!(r.phase, "transverse");
    assert!(r.alpha_c > 3.0 && r.alpha_c < 12.0, "{}", r.alpha_c);
    // Without the transverse pre-stress that drives it, the strip wrinkles.
    let settings = LsaSettings::default().transverse_prestress(false);
    let r = onset(&spec(0.005, 0.01), &settings).unwrap();
    assert_eq!(r.phase, "longitudinal");
}

#[test]
fn the_critical_mode_is_even_and_centred() {
    let r = onset(&spec(0.005, 0.002), &LsaSettings::default()).unwrap();
    let n = r.mode.len();
    assert_eq!(r.mode[n / 2], 1.0);
    for i in 0..n {
        assert!(
            (r.mode[i] - r.mode[n - 1 - i]).abs() < 1e-8,
            "not even at node {i}"
        );
    }
    assert!(
        r.half_width > 0.05 && r.half_width < 0.3,
        "{}",
        r.half_width
    );
    assert!(r.mode[0].abs() < 0.1, "edge amplitude {}", r.mode[0]);
}

#[test]
fn bad_input_is_refused() {
    let bad = StripSpec {
        tension: 0.0,
        ..spec(0.005, 0.002)
    };
    assert!(matches!(
        onset(&bad, &LsaSettings::default()),
        Err(LsaError::Invalid {
            field: "tension",
            ..
        })
    ));
}

#[test]
fn half_max_extent_interpolates_between_nodes() {
    // A Gaussian of half-maximum half-width 0.2 sqrt(ln 2) = 0.16651,
    // sampled at 17 and 33 nodes: both land within 1e-2 of it, where the
    // nearest node alone would be up to a grid step (1/16) off.
    let exact = 0.2 * std::f64::consts::LN_2.sqrt();
    for n in [17usize, 33] {
        let mode: Vec<f64> = (0..n)
            .map(|i| {
                let x = -0.5 + i as f64 / (n - 1) as f64;
                (-(x / 0.2).powi(2)).exp()
            })
            .collect();
        let got = half_max_extent(&mode);
        assert!((got - exact).abs() < 1e-2, "{n} nodes: {got} vs {exact}");
    }
    // A mode at half maximum across the whole width reaches the edges.
    assert_eq!(half_max_extent(&[1.0, 1.0, 1.0]), 0.5);
}

#[test]
fn without_the_transverse_prestress_the_strip_depends_on_the_bendability_alone() {
    // Föppl–von Kármán scaling: at a fixed 1/eps = T (W/h)^2 the scaled
    // problem is the same whatever T, so alpha_c and lambda are too. The
    // transverse pre-stress is second order in the twist (tau^2 = alpha T),
    // outside that scaling: it shifts alpha_c in proportion to T.
    let inv_eps = 6.11;
    let at = |h: f64, prestress: bool| {
        let settings = LsaSettings::default().transverse_prestress(prestress);
        onset(&spec(h, inv_eps * h * h), &settings).unwrap()
    };
    let thin = at(0.0025, false);
    for h in [0.005, 0.01, 0.02] {
        let r = at(h, false);
        assert!(
            (r.alpha_c / thin.alpha_c - 1.0).abs() < 1e-6,
            "h/W {h}: {} vs {}",
            r.alpha_c,
            thin.alpha_c
        );
        assert!(
            (r.lambda_over_l / thin.lambda_over_l - 1.0).abs() < 1e-4,
            "h/W {h}"
        );
    }
    // With it: the shift from the FvK value is linear in T (quadrupling T
    // quadruples it, up to its own O(T^2) remainder, here ~ 2 %).
    let shift = |h: f64| at(h, true).alpha_c - thin.alpha_c;
    let (s1, s2) = (shift(0.01), shift(0.02));
    assert!(
        s1 < 0.0 && s2 < 0.0,
        "the pre-stress lowers the onset: {s1}, {s2}"
    );
    assert!(
        (s2 / s1 / 4.0 - 1.0).abs() < 0.05,
        "shift ratio {}",
        s2 / s1
    );
}
