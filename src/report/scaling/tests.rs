//! Unit tests of the fitter and the scan.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::fit::*;
use super::scan::*;
use super::synthetic::*;
use super::*;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` points `y = a x^p exp(noise N(0,1))`, `x` log-uniform in 1e-4..1e-1.
fn power_data(seed: u64, n: usize, a: f64, p: f64, noise: f64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..n)
        .map(|_| 10f64.powf(-4.0 + 3.0 * rng.random::<f64>()))
        .collect();
    let y = x
        .iter()
        .map(|&x| a * x.powf(p) * (noise * normal(&mut rng)).exp())
        .collect();
    (x, y)
}

fn boot(resamples: usize, seed: u64) -> BootstrapOptions {
    BootstrapOptions { resamples, seed }
}

#[test]
fn recovers_exponent_and_prefactor() {
    let (x, y) = power_data(7, 60, 3.0, 0.5, 0.1);
    let f = fit_power_law(&x, &y, &boot(2000, 1)).unwrap();
    assert_eq!(f.n, 60);
    assert_eq!(f.dropped, 0);
    assert!((f.exponent - 0.5).abs() < 4.0 * f.exponent_stderr, "{f:?}");
    assert!(f.exponent_stderr > 0.0 && f.exponent_stderr < 0.05);
    assert!((f.ln_prefactor - 3f64.ln()).abs() < 4.0 * f.ln_prefactor_stderr);
    assert!((f.residual_std - 0.1).abs() < 0.04);
    let (lo, hi) = f.exponent_ci95.unwrap();
    assert!(lo < f.exponent && f.exponent < hi);
    // the bootstrap interval is close to +-1.96 standard errors
    let width = hi - lo;
    assert!(
        (width / (2.0 * 1.96 * f.exponent_stderr) - 1.0).abs() < 0.35,
        "{width}"
    );
    assert!(f.bootstrap.valid == 2000);
    let (plo, phi) = f.prefactor_ci95.unwrap();
    assert!(plo < f.prefactor && f.prefactor < phi);
    let v = f.prefactor * 0.01f64.powf(f.exponent);
    assert!((f.eval(0.01) - v).abs() < 1e-9 * v);
}

#[test]
fn bootstrap_is_reproducible_and_seeded() {
    let (x, y) = power_data(3, 30, 1.0, 0.25, 0.2);
    let a = fit_power_law(&x, &y, &boot(500, 9)).unwrap();
    let b = fit_power_law(&x, &y, &boot(500, 9)).unwrap();
    let c = fit_power_law(&x, &y, &boot(500, 10)).unwrap();
    assert_eq!(a.exponent_ci95, b.exponent_ci95);
    assert_ne!(a.exponent_ci95, c.exponent_ci95);
}

/// Coverage of the bootstrap 95 % interval over 200 independent data sets,
/// at 40 points and at the 96 of the reference campaign.
#[test]
fn interval_coverage_over_many_seeds() {
    for n in [40, 96] {
        let (mut covered, mut covered_se, trials) = (0, 0, 200);
        for seed in 0..trials {
            let (x, y) = power_data(1000 + seed, n, 2.0, 0.5, 0.15);
            let f = fit_power_law(&x, &y, &boot(1000, seed)).unwrap();
            let (lo, hi) = f.exponent_ci95.unwrap();
            if lo <= 0.5 && 0.5 <= hi {
                covered += 1;
            }
            // t quantile 0.975 for 38..94 degrees of freedom is 1.99..2.02
            if (f.exponent - 0.5).abs() <= 2.0 * f.exponent_stderr {
                covered_se += 1;
            }
        }
        let cov = covered as f64 / trials as f64;
        let cov_se = covered_se as f64 / trials as f64;
        println!("n = {n}: bootstrap coverage {cov:.3}, t-interval coverage {cov_se:.3}");
        assert!((0.88..=0.99).contains(&cov), "n = {n}: coverage {cov}");
        assert!(
            (0.88..=0.99).contains(&cov_se),
            "n = {n}: t coverage {cov_se}"
        );
    }
}

#[test]
fn degenerate_inputs_give_typed_reasons() {
    let b = boot(200, 1);
    let e = fit_power_law(&[], &[], &b).unwrap_err();
    assert_eq!(e.kind, FailureKind::Empty);
    assert_eq!(e.to_string(), "no points");

    let e = fit_power_law(&[1.0, 2.0], &[1.0, 2.0], &b).unwrap_err();
    assert_eq!(e.kind, FailureKind::TooFewPoints { needed: 3 });
    assert!(e.to_string().contains("only 2 usable points"));

    // negative and non-finite values are dropped and counted
    let x = [1.0, 2.0, 3.0, 4.0, -1.0, f64::NAN];
    let y = [1.0, -2.0, 0.0, 4.0, 1.0, 1.0];
    let e = fit_power_law(&x, &y, &b).unwrap_err();
    assert_eq!((e.n, e.dropped), (2, 4));
    assert!(e.to_string().contains("4 points dropped"), "{e}");
    let x = [1.0, 2.0, 3.0, 4.0, 5.0, -1.0];
    let y = [1.0, 2.1, 2.9, 4.2, 5.0, 1.0];
    let f = fit_power_law(&x, &y, &b).unwrap();
    assert_eq!((f.n, f.dropped), (5, 1));

    let e = fit_power_law(&[2.0; 5], &[1.0, 2.0, 3.0, 4.0, 5.0], &b).unwrap_err();
    assert!(matches!(e.kind, FailureKind::AllXEqual { .. }), "{e:?}");
    assert!(e.to_string().contains("same x"));

    let x = [1.0, 2.0, 4.0, 8.0];
    let y: Vec<f64> = x.iter().map(|v: &f64| 3.0 * v.powf(0.5)).collect();
    let e = fit_power_law(&x, &y, &b).unwrap_err();
    match e.kind {
        FailureKind::ZeroResidualVariance { exponent } => assert!((exponent - 0.5).abs() < 1e-9),
        k => panic!("{k:?}"),
    }

    let e = fit_power_law(&[1.0], &[1.0, 2.0], &b).unwrap_err();
    assert!(matches!(e.kind, FailureKind::LengthMismatch { .. }));

    // no bootstrap: a fit but no interval, and a note saying why
    let (x, y) = power_data(1, 10, 1.0, 1.0, 0.1);
    let f = fit_power_law(&x, &y, &boot(0, 1)).unwrap();
    assert!(f.exponent_ci95.is_none() && f.bootstrap.note.is_some());
}

#[test]
fn three_points_have_an_interval_or_a_reason() {
    let (x, y) = power_data(5, 3, 1.0, 0.5, 0.1);
    let f = fit_power_law(&x, &y, &boot(2000, 2)).unwrap();
    assert!(f.exponent.is_finite() && f.exponent_stderr.is_finite());
    // with 3 points many Poisson resamples leave < 2 distinct x
    assert!(f.bootstrap.valid < 2000);
    match f.exponent_ci95 {
        Some((lo, hi)) => assert!(lo.is_finite() && hi.is_finite() && lo <= hi),
        None => assert!(f.bootstrap.note.is_some()),
    }
}

#[test]
fn brent_finds_minimum() {
    let x = brent_min(|x| (x - 0.3).powi(2) + 1.0, 0.0, 2.0, 1e-9);
    assert!((x - 0.3).abs() < 1e-7);
    let x = brent_min(|x| (x - 5.0).powi(2), 0.0, 2.0, 1e-9);
    assert!((x - 2.0).abs() < 1e-6);
}

#[test]
fn profile_derivatives_and_newton() {
    let (eps, a) = alpha_data(21, 80, 0.05);
    let le: Vec<f64> = eps.iter().map(|e| e.ln()).collect();
    let w: Vec<f64> = (0..le.len()).map(|i| (i % 3) as f64).collect();
    let d = ThresholdData {
        ln_eps: &le,
        y: &a,
        w: Some(&w),
    };
    for g in [0.3, 0.5, 0.9] {
        let (s, d1, d2) = d.profile_derivs(g);
        assert!((s - d.profile(g).0).abs() < 1e-8 * s.abs());
        let h = 1e-4;
        let fd1 = (d.profile(g + h).0 - d.profile(g - h).0) / (2.0 * h);
        let fd2 = (d.profile(g + h).0 - 2.0 * s + d.profile(g - h).0) / (h * h);
        assert!((d1 - fd1).abs() < 1e-5 * (1.0 + fd1.abs()), "{d1} {fd1}");
        assert!((d2 - fd2).abs() < 1e-3 * (1.0 + fd2.abs()), "{d2} {fd2}");
    }
    let gn = d.newton_gamma(0.45, 0.1, 1.5).unwrap();
    let gb = brent_min(|g| d.profile(g).0, 0.1, 1.5, 1e-9);
    assert!((gn - gb).abs() < 1e-6, "{gn} {gb}");
}

fn alpha_data(seed: u64, n: usize, noise: f64) -> (Vec<f64>, Vec<f64>) {
    let laws = SyntheticLaws {
        rel_noise: noise,
        non_longitudinal_fraction: 0.0,
        ..Default::default()
    };
    let s = synthetic_campaign(seed, n, &laws);
    (
        s.iter().map(|r| 1.0 / r.inv_eps).collect(),
        s.iter().map(|r| r.alpha_c.unwrap()).collect(),
    )
}

#[test]
fn threshold_fit_recovers_alpha_0() {
    let (eps, a) = alpha_data(11, 96, 0.05);
    let f = fit_threshold_power_law(&eps, &a, &boot(1000, 3)).unwrap();
    println!("{f:?}");
    assert!((f.alpha_0 - 24.0).abs() < 1.0, "{f:?}");
    assert!((f.gamma - 0.5).abs() < 0.1, "{f:?}");
    assert!(f.alpha_0 < f.min_alpha_c);
    let (lo, hi) = f.alpha_0_ci95.unwrap();
    assert!(lo < f.alpha_0 && f.alpha_0 < hi);
    let (glo, ghi) = f.gamma_ci95.unwrap();
    assert!(glo < f.gamma && f.gamma < ghi);
    assert!(f.alpha_0_stderr.unwrap() > 0.0);
}

#[test]
fn threshold_interval_coverage() {
    let (mut cov, trials) = (0, 60);
    for seed in 0..trials {
        let (eps, a) = alpha_data(500 + seed, 96, 0.05);
        let f = fit_threshold_power_law(&eps, &a, &boot(500, seed)).unwrap();
        let (lo, hi) = f.alpha_0_ci95.unwrap();
        if lo <= 24.0 && 24.0 <= hi {
            cov += 1;
        }
    }
    let c = cov as f64 / trials as f64;
    println!("alpha_0 interval coverage {c:.3}");
    assert!((0.8..=1.0).contains(&c), "{c}");
}

#[test]
fn threshold_fit_degenerate() {
    let b = boot(100, 1);
    let e = fit_threshold_power_law(&[0.1, 0.2, 0.3], &[25.0, 26.0, 27.0], &b).unwrap_err();
    assert_eq!(e.kind, FailureKind::TooFewPoints { needed: 4 });
    let e =
        fit_threshold_power_law(&[0.1; 6], &[25.0, 26.0, 27.0, 28.0, 29.0, 30.0], &b).unwrap_err();
    assert!(matches!(e.kind, FailureKind::AllXEqual { .. }));
    let e = fit_threshold_power_law(&[], &[], &b).unwrap_err();
    assert_eq!(e.kind, FailureKind::Empty);
    // decreasing data: no threshold law
    let eps = [0.01, 0.02, 0.05, 0.1, 0.2, 0.3];
    let a: Vec<f64> = eps.iter().map(|e: &f64| 30.0 - 10.0 * e.sqrt()).collect();
    let mut a2 = a.clone();
    a2[2] += 0.01;
    let e = fit_threshold_power_law(&eps, &a2, &b).unwrap_err();
    assert!(
        matches!(
            e.kind,
            FailureKind::NonPositiveAmplitude { .. } | FailureKind::BoundaryOptimum { .. }
        ),
        "{e:?}"
    );
}

#[test]
fn lower_bound_grid() {
    let inv = [1.0, 2.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    let lbs = lower_bounds(&inv, 4, 40);
    // above 1: 7, above 2: 5, above 3: 4, above 4: 3 (stop)
    assert_eq!(lbs, vec![0.0, 1.0, 2.0, 3.0]);
    let inv: Vec<f64> = (1..=1000).map(|v| v as f64).collect();
    let lbs = lower_bounds(&inv, 4, 10);
    assert_eq!(lbs.len(), 11);
    assert_eq!(lbs[1], 1.0);
    assert_eq!(*lbs.last().unwrap(), 996.0);
    assert!(lbs.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(lower_bounds(&[], 4, 10), vec![0.0]);
}

#[test]
fn partition_and_residual_point() {
    let mut s = synthetic_campaign(1, 20, &SyntheticLaws::default());
    s[3].phase = "edge".into();
    s[5].inv_eps = f64::NAN;
    let (used, ex) = partition(&s);
    let n_trans = s.iter().filter(|r| r.phase == "transverse").count();
    assert_eq!(used.len(), 20 - 2 - n_trans);
    assert_eq!(ex.len(), 2 + n_trans);
    assert!(ex
        .iter()
        .any(|e| e.job_id == s[3].job_id && e.reason.contains("edge")));
    assert!(ex
        .iter()
        .any(|e| e.job_id == s[5].job_id && e.reason.contains("1/eps")));

    let r = SampleRecord {
        stress: vec![
            StressPoint {
                alpha: 30.0,
                sigma0_over_t: -0.25,
                buckled: false,
                onset_ratio: None,
            },
            StressPoint {
                alpha: 50.0,
                sigma0_over_t: -0.1,
                buckled: true,
                onset_ratio: None,
            },
            StressPoint {
                alpha: 40.0,
                sigma0_over_t: -0.2,
                buckled: true,
                onset_ratio: None,
            },
            StressPoint {
                alpha: 60.0,
                sigma0_over_t: -1.5,
                buckled: false,
                onset_ratio: None,
            },
        ],
        ..s[0].clone()
    };
    let alphas: Vec<f64> = residual_stress_points(&r).map(|p| p.alpha).collect();
    assert_eq!(alphas, [50.0, 40.0]);
    assert_eq!(Quantity::SigmaRes.values(&r, 24.0), [0.1, 0.2]);
}

fn opts(resamples: usize) -> ReportOptions {
    ReportOptions {
        bootstrap: boot(resamples, 42),
        ..Default::default()
    }
}

#[test]
fn scan_recovers_laws() {
    let s = synthetic_campaign(2, 300, &SyntheticLaws::default());
    let (used, _) = partition(&s);
    let scan = run_scan(&used, &opts(500));
    let m = scan.lower_bounds.len();
    assert_eq!(scan.rows.len(), Quantity::ALL.len() * m);
    assert_eq!(scan.lower_bounds[0], 0.0);
    for (q, p) in [
        (Quantity::AlphaC, 0.5),
        // (lambda/L is left out: its two widths lie on two curves and
        // the thin ribbons, at larger 1/eps, are the wide ones.)
        (Quantity::LambdaW, 0.25),
        (Quantity::SigmaC, 0.5),
        (Quantity::SigmaRes, 0.35),
    ] {
        let r = scan.row(q, 0).unwrap();
        assert_eq!(r.quantity, q.name());
        let e = r.exponent.unwrap();
        assert!((e - p).abs() < 4.0 * r.stderr.unwrap(), "{r:?}");
        let (lo, hi) = r.interval().unwrap();
        assert!(lo < e && e < hi);
    }
    // lambda rows record the missing wavelengths
    assert!(scan.row(Quantity::Lambda, 0).unwrap().missing > 0);
    // the last lower bound still has at least min_points samples for alpha_c
    assert!(scan.rows_of(Quantity::AlphaC)[m - 1].n >= 4);
    // sigma_res: samples with alpha_c above every stress confinement have no value
    // and the others one point per buckled confinement
    let r = scan.row(Quantity::SigmaRes, 0).unwrap();
    assert_eq!(r.dropped, 0);
    assert_eq!(r.samples + r.missing, used.len());
    let points: usize = used.iter().map(|s| residual_stress_points(s).count()).sum();
    assert_eq!(r.n, points);
    assert!(r.n > r.samples);
}

/// The simultaneous part of the rule, checked from the rows: every gamma
/// and delta fit at or above the boundary with enough points lies within
/// `c s` of its NT value.
fn assert_tail_in_band(scan: &Scan, nt: &NtBoundary) {
    let (k0, c) = (nt.index.unwrap(), nt.band_critical.unwrap());
    for k in k0..scan.lower_bounds.len() {
        for (q, v) in [(Quantity::AlphaC, NT_GAMMA), (Quantity::LambdaW, NT_DELTA)] {
            let r = scan.row(q, k).unwrap();
            if let (Some(e), Some((lo, hi))) = (r.exponent, r.interval()) {
                if r.n >= nt.min_points {
                    let s = (hi - lo) / 3.919_927_969;
                    assert!((e - v).abs() <= c * s * (1.0 + 1e-9), "{k} {q:?}: {r:?}");
                }
            }
        }
    }
    // and pointwise at the boundary itself
    for (q, v) in [(Quantity::AlphaC, NT_GAMMA), (Quantity::LambdaW, NT_DELTA)] {
        let r = scan.row(q, k0).unwrap();
        let (lo, hi) = r.interval().unwrap();
        assert!(lo <= v && v <= hi && r.n >= nt.min_points, "{r:?}");
    }
}

/// Pure near-threshold laws with 5 % noise, 96 samples (the reference
/// campaign size), 20 campaigns: a boundary always, at or next to the lowest
/// lower bound. Each bound is one test at 95 % family-wise confidence plus
/// two pointwise intervals, so about one campaign in six or seven is
/// expected not to stop at the very first bound.
#[test]
fn nt_boundary_on_pure_near_threshold_data() {
    let mut at_zero = 0;
    for seed in 0..20 {
        let s = synthetic_campaign(100 + seed, 96, &SyntheticLaws::default());
        let (used, _) = partition(&s);
        let scan = run_scan(&used, &opts(500));
        let nt = nt_boundary(&scan, NT_MIN_POINTS);
        let k = nt
            .index
            .unwrap_or_else(|| panic!("seed {seed}: {}", nt.reason));
        assert!(k <= 3, "seed {seed}: boundary at index {k}: {}", nt.reason);
        assert_eq!(nt.value, Some(scan.lower_bounds[k]));
        assert!(nt.reason.starts_with("from (1/eps)_lb"), "{}", nt.reason);
        assert_tail_in_band(&scan, &nt);
        at_zero += usize::from(k == 0);
    }
    assert!(at_zero >= 14, "only {at_zero} of 20 at the lowest bound");
}

/// Exponents 1.0 and 0.75 (NT + 0.5) for `1/eps` well below 200, the NT
/// values well above it (sharpness 8: nearly a broken power law): the
/// boundary lands within a factor of two of the crossover.
#[test]
fn nt_boundary_finds_a_sharp_crossover() {
    let laws = SyntheticLaws {
        shift: 0.5,
        crossover_eps: 1.0 / 200.0,
        crossover_sharpness: 8.0,
        tension_range: (1e-3, 0.5),
        ..Default::default()
    };
    for seed in 0..4 {
        let s = synthetic_campaign(4 + seed, 300, &laws);
        let (used, _) = partition(&s);
        let scan = run_scan(&used, &opts(400));
        let nt = nt_boundary(&scan, NT_MIN_POINTS);
        let v = nt
            .value
            .unwrap_or_else(|| panic!("seed {seed}: {}", nt.reason));
        assert!(
            (100.0..=400.0).contains(&v),
            "seed {seed}: {v}: {}",
            nt.reason
        );
        assert_tail_in_band(&scan, &nt);
        // all samples: gamma's interval is well away from 1/2
        let (lo, _) = scan.row(Quantity::AlphaC, 0).unwrap().interval().unwrap();
        assert!(lo > 0.55, "seed {seed}: {lo}");
    }
}

#[test]
fn nt_boundary_after_a_smooth_crossover() {
    // exponents shifted by +0.5 far from threshold (eps >> 0.02), with the
    // slow (1 + eps/0.02)^0.5 correction: the NT values hold only at
    // 1/eps well above 50.
    let laws = SyntheticLaws {
        shift: 0.5,
        crossover_eps: 0.02,
        rel_noise: 0.05,
        tension_range: (1e-3, 0.5),
        ..Default::default()
    };
    let s = synthetic_campaign(4, 600, &laws);
    let (used, _) = partition(&s);
    let scan = run_scan(&used, &opts(400));
    let nt = nt_boundary(&scan, NT_MIN_POINTS);
    let v = nt.value.expect("a boundary");
    assert!(v > 50.0, "nt_boundary {v}");
    assert!(v < *scan.lower_bounds.last().unwrap());
    assert_tail_in_band(&scan, &nt);
}

#[test]
fn nt_boundary_null_with_the_reason() {
    // wrong gamma everywhere
    let laws = SyntheticLaws {
        gamma: 0.9,
        rel_noise: 0.02,
        ..Default::default()
    };
    let s = synthetic_campaign(5, 300, &laws);
    let (used, _) = partition(&s);
    let scan = run_scan(&used, &opts(300));
    let nt = nt_boundary(&scan, NT_MIN_POINTS);
    assert_eq!((nt.value, nt.index), (None, None));
    assert!(nt.eligible > 10 && nt.pointwise_ok == 0, "{nt:?}");
    assert!(
        nt.reason
            .contains(&format!("gamma's excludes 1/2 at {}", nt.eligible)),
        "{}",
        nt.reason
    );
    assert!(nt.rule.contains("smallest lower bound") && nt.rule.contains("at least 8 points"));
    // too few points everywhere for the stated minimum
    let s = synthetic_campaign(6, 40, &SyntheticLaws::default());
    let (used, _) = partition(&s);
    let scan = run_scan(&used, &opts(300));
    let nt = nt_boundary(&scan, 100);
    assert_eq!(nt.value, None);
    assert!(nt.reason.contains("at least 100 points"), "{}", nt.reason);
    // no bootstrap, no intervals: nothing qualifies
    let nt = nt_boundary(&run_scan(&used, &opts(0)), NT_MIN_POINTS);
    assert_eq!(nt.value, None);
    assert!(nt.reason.contains("95 % interval"), "{}", nt.reason);
}

/// A hand-made scan of three lower bounds, each fit `(estimate, n)` with
/// interval `estimate +- 0.1` and 400 normal bootstrap draws of that spread,
/// independent across fits.
fn hand_scan(gamma: [(f64, usize); 3], delta: [(f64, usize); 3]) -> Scan {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let lower_bounds = vec![0.0, 10.0, 100.0];
    let mut rows = Vec::new();
    let mut exponent_draws = Vec::new();
    for q in Quantity::ALL {
        let fits = match q {
            Quantity::AlphaC => gamma,
            Quantity::LambdaW => delta,
            _ => [(1.0, 50); 3],
        };
        let mut per_q = Vec::new();
        for (k, &(e, n)) in fits.iter().enumerate() {
            let sd = 0.1 / 1.96;
            per_q.push(
                (0..400u32)
                    .map(|b| (b, e + sd * normal(&mut rng)))
                    .collect::<Vec<_>>(),
            );
            rows.push(ScanRow {
                quantity: q.name(),
                exponent_name: q.exponent_name(),
                lower_bound: lower_bounds[k],
                exponent: Some(e),
                stderr: Some(sd),
                ci95_low: Some(e - 0.1),
                ci95_high: Some(e + 0.1),
                block_ci95_low: None,
                block_ci95_high: None,
                prefactor: Some(1.0),
                prefactor_ci95_low: None,
                prefactor_ci95_high: None,
                ln_prefactor_stderr: None,
                residual_std: None,
                n,
                samples: n,
                ribbons: 1,
                dropped: 0,
                missing: 0,
                bootstrap_valid: 400,
                block_bootstrap_valid: 0,
                note: "ok".into(),
            });
        }
        exponent_draws.push(per_q);
    }
    Scan {
        lower_bounds,
        rows,
        exponent_draws,
    }
}

#[test]
fn nt_boundary_rule_cases_on_a_hand_made_scan() {
    // the top fit's pointwise interval misses 1/2 (0.51..0.71), but only
    // by 2.2 interval-sigmas: within the simultaneous band, boundary 0
    let scan = hand_scan([(0.5, 50), (0.48, 30), (0.61, 10)], [(0.25, 50); 3]);
    let nt = nt_boundary(&scan, 8);
    assert_eq!(nt.value, Some(0.0), "{}", nt.reason);
    assert!(nt.tail_max_deviation.unwrap() > 1.96);
    assert!(nt.tail_max_deviation.unwrap() <= nt.band_critical.unwrap());
    assert_eq!((nt.eligible, nt.pointwise_ok), (3, 2));
    // far off at the top: the lower bounds agree pointwise, but the tail
    // above them leaves the band, so null with that reason
    let scan = hand_scan([(0.5, 50), (0.48, 30), (0.9, 10)], [(0.25, 50); 3]);
    let nt = nt_boundary(&scan, 8);
    assert_eq!(nt.value, None);
    assert_eq!(nt.pointwise_ok, 2);
    assert!(
        nt.reason.contains("leaves the simultaneous band") && nt.reason.contains("0.0000e0"),
        "{}",
        nt.reason
    );
    // the same top fit with too few points is not counted: boundary 0
    let scan = hand_scan([(0.5, 50), (0.48, 30), (0.9, 7)], [(0.25, 50); 3]);
    let nt = nt_boundary(&scan, 8);
    assert_eq!(nt.value, Some(0.0), "{}", nt.reason);
    assert_eq!(nt.eligible, 2);
    // off at the bottom only (a crossover): the boundary is the first
    // bound above it
    let scan = hand_scan(
        [(0.8, 50), (0.52, 30), (0.5, 10)],
        [(0.4, 50), (0.26, 30), (0.25, 10)],
    );
    let nt = nt_boundary(&scan, 8);
    assert_eq!((nt.value, nt.index), (Some(10.0), Some(1)), "{}", nt.reason);
}

#[test]
fn scan_of_nothing_is_null_not_nan() {
    let scan = run_scan(&[], &opts(100));
    assert_eq!(scan.lower_bounds, vec![0.0]);
    assert!(scan
        .rows
        .iter()
        .all(|r| r.exponent.is_none() && r.note.contains("no points")));
    let nt = nt_boundary(&scan, NT_MIN_POINTS);
    assert_eq!(nt.value, None);
    assert!(nt.reason.starts_with("no lower bound"), "{}", nt.reason);
    let j = serde_json::to_string(&scan).unwrap();
    assert!(!j.contains("NaN"));
}

#[test]
fn axis_ranges_and_ticks_for_few_points() {
    use crate::report::plot::{linear_ticks, log_ticks, range_of};
    // one point on a log axis: at least a factor of two, several labels
    let (lo, hi) = range_of([0.05].into_iter(), true);
    assert!(lo < 0.05 && hi > 0.05 && hi / lo >= 2.0, "{lo} {hi}");
    assert!(log_ticks(lo, hi).len() >= 3, "{:?}", log_ticks(lo, hi));
    // a tight cluster within a decade gets round, evenly spaced ticks
    let t = log_ticks(0.6, 0.8);
    assert_eq!(t.len(), 5, "{t:?}");
    assert!((t[0] - 0.6).abs() < 1e-12 && (t[4] - 0.8).abs() < 1e-12);
    assert_eq!(
        linear_ticks(0.0, 1.0, 5),
        vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    );
    // several decades: decade ticks
    assert_eq!(log_ticks(1.0, 1e4), vec![1.0, 10.0, 100.0, 1e3, 1e4]);
    // ranges cover every value
    let v = [3.0, 7.0, 120.0];
    let (lo, hi) = range_of(v.into_iter(), true);
    assert!(lo < 3.0 && hi > 120.0);
}

#[test]
fn asked_lower_bounds_are_fitted_and_set_the_thresholded_figure() {
    let s = synthetic_campaign(3, 120, &SyntheticLaws::default());
    let (used, _) = partition(&s);
    // A bound between the campaign's distinct 1/eps, which the scan alone
    // would not choose.
    let asked = 17.25;
    assert!(used.iter().all(|s| s.inv_eps != asked));
    let o = ReportOptions {
        lower_bounds: vec![asked],
        ..opts(200)
    };
    let scan = run_scan(&used, &o);
    let k = scan.lower_bounds.iter().position(|&x| x == asked).unwrap();
    assert_eq!(scan.lower_bounds[0], 0.0);
    assert!(scan.lower_bounds.windows(2).all(|w| w[0] < w[1]));
    let above = used
        .iter()
        .filter(|s| s.inv_eps > asked && s.alpha_c.is_some())
        .count();
    let r = scan.row(Quantity::AlphaC, k).unwrap();
    assert_eq!(r.lower_bound, asked);
    assert_eq!(r.n, above);
    // The synthetic law is alpha_c - 24 = A eps^0.5 at every 1/eps.
    assert!(
        (r.exponent.unwrap() - 0.5).abs() < 4.0 * r.stderr.unwrap(),
        "{r:?}"
    );
    // The first bound asked for sets the thresholded figure, whatever
    // nt_boundary is, and gets its alpha_0-free fit.
    let nt = nt_boundary(&scan, o.nt_min_points);
    let (index, why) = threshold_choice(&scan, &nt, &o);
    assert_eq!(index, k);
    assert!(why.contains("--lower-bound"), "{why}");
    let free = threshold_free_fits(&used, scan.lower_bounds[index], &o);
    let bounds: Vec<f64> = free.iter().map(|t| t.lower_bound).collect();
    assert_eq!(bounds, vec![0.0, asked]);
}

/// Six ribbons over overlapping ranges of 1/eps, each with its own
/// prefactor (an error shared by a ribbon's samples, as a calibration bias
/// would be), and little noise within a ribbon. The pooled slope's error
/// comes from six offsets: resampling samples treats them as 90
/// independent residuals, resampling ribbons as six, an interval about
/// sqrt(90/6) ~ 4 times wider.
#[test]
fn block_bootstrap_sees_an_error_shared_by_a_ribbon() {
    let mut samples = Vec::new();
    let offsets: [f64; 6] = [0.1, -0.1, -0.1, 0.1, 0.1, -0.1];
    for (r, off) in offsets.iter().enumerate() {
        let h_over_w = 0.005 * (1 + r) as f64;
        for i in 0..15usize {
            let inv_eps = 2.0 * 1.3f64.powi(i as i32) * 2f64.powi(r as i32);
            let wiggle = 1.0 + 0.005 * ((i * 5 + r) % 3) as f64;
            let alpha = 24.0 + 30.0 * inv_eps.powf(-0.5) * off.exp() * wiggle;
            samples.push(SampleRecord {
                job_id: format!("{r}-{i}"),
                h_over_w,
                width: 0.0254,
                length: 0.457,
                tension: inv_eps * h_over_w * h_over_w,
                poisson: 1.0 / 3.0,
                inv_eps,
                alpha_c: Some(alpha),
                alpha_c_amplitude: None,
                protocol: Default::default(),
                lambda_over_l: None,
                sigma_c_over_t: None,
                stress: vec![],
                phase: "longitudinal".into(),
            });
        }
    }
    let (used, _) = partition(&samples);
    let scan = run_scan(&used, &opts(1000));
    let r = scan.row(Quantity::AlphaC, 0).unwrap();
    assert_eq!((r.n, r.samples, r.ribbons), (90, 90, 6));
    let (lo, hi) = r.interval().unwrap();
    let (blo, bhi) = (r.block_ci95_low.unwrap(), r.block_ci95_high.unwrap());
    assert!(
        bhi - blo > 2.0 * (hi - lo),
        "block [{blo}, {bhi}], samples [{lo}, {hi}]"
    );
    assert!(blo < 0.5 && 0.5 < bhi, "block [{blo}, {bhi}]");
}
