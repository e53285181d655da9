use super::*;
use crate::report::scaling::difference::difference_interval;
use crate::report::scaling::synthetic::{synthetic_campaign, SyntheticLaws};
use crate::report::BootstrapOptions;

fn opts() -> ReportOptions {
    ReportOptions {
        bootstrap: BootstrapOptions {
            resamples: 400,
            seed: 5,
        },
        lower_bounds: vec![20.0],
        ..Default::default()
    }
}

/// B is A with `alpha_c - 24` multiplied by `eps^0.05`: its gamma is A's
/// plus 0.05 exactly, its other laws A's.
fn steeper(a: &[SampleRecord]) -> Vec<SampleRecord> {
    a.iter()
        .map(|s| SampleRecord {
            job_id: format!("b-{}", s.job_id),
            alpha_c: s
                .alpha_c
                .map(|x| 24.0 + (x - 24.0) * (1.0 / s.inv_eps).powf(0.05)),
            ..s.clone()
        })
        .collect()
}

#[test]
fn the_difference_of_a_known_exponent_shift_is_found_and_the_rest_is_zero() {
    let a = synthetic_campaign(3, 200, &SyntheticLaws::default());
    let b = steeper(&a);
    let dir = tempfile::tempdir().unwrap();
    let cmp = write_comparison(
        &Side {
            label: "A".into(),
            samples: &a,
        },
        &Side {
            label: "B".into(),
            samples: &b,
        },
        dir.path(),
        &opts(),
    )
    .unwrap();
    assert_eq!((cmp.matched.len(), cmp.only_a, cmp.only_b), (200, 0, 0));
    let at = |q: &str, lb: f64| {
        cmp.exponents
            .iter()
            .find(|r| r.quantity == q && r.lower_bound == lb)
            .unwrap()
    };
    for lb in [0.0, 20.0] {
        let g = at("alpha_c", lb);
        let d = g.difference.unwrap();
        // The same points moved by exactly eps^0.05: the fitted slopes
        // differ by 0.05 up to rounding.
        assert!((d - 0.05).abs() < 1e-9, "{d}");
        let (lo, hi) = g.difference_ci95.unwrap();
        assert!(lo < 0.05 && 0.05 < hi && lo > 0.0, "[{lo}, {hi}]");
        let l = at("lambda_over_w", lb);
        assert!(l.difference.unwrap().abs() < 1e-12);
        let (lo, hi) = l.difference_ci95.unwrap();
        assert!(lo < 0.0 && 0.0 < hi, "[{lo}, {hi}]");
    }
    for f in [
        "compare.json",
        "compare.md",
        "compare_vs_continuum.png",
        "A/fits.json",
        "B/fits.json",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(dir.path().join("compare.md")).unwrap();
    assert!(md.contains("| `alpha_c - 24 ~ eps^gamma` | > 20 |"), "{md}");
}

#[test]
fn the_difference_interval_pairs_resamples_by_index() {
    let a: Vec<(u32, f64)> = (0..100).map(|b| (b, 0.0)).collect();
    // B valid on even resamples only: 50 of 100, at the gate.
    let b: Vec<(u32, f64)> = (0..100).step_by(2).map(|b| (b, b as f64)).collect();
    let (lo, hi) = difference_interval(&a, &b, 100).unwrap();
    assert!(
        lo > 0.0 && lo < 5.0 && hi > 93.0 && hi < 98.0,
        "[{lo}, {hi}]"
    );
    // Fewer than half valid: no interval.
    assert_eq!(difference_interval(&a, &b[..20], 100), None);
}

#[test]
fn same_labels_get_distinct_directories() {
    assert_eq!(
        side_dirs("paper", "paper"),
        ("paper-a".into(), "paper-b".into())
    );
    assert_eq!(side_dirs("a/b", "c d"), ("a_b".into(), "c_d".into()));
}
