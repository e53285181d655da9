use std::time::Duration;

use super::*;
use crate::experiment::params::Method;
use crate::report::scaling::synthetic::{synthetic_campaign, SyntheticLaws};
use crate::report::{write_report, BootstrapOptions};

fn opts() -> ReportOptions {
    ReportOptions {
        bootstrap: BootstrapOptions {
            resamples: 400,
            seed: 5,
        },
        ..Default::default()
    }
}

fn implicit(rate: f64) -> Protocol {
    Protocol::of(Method::Implicit, Some(rate), None, None)
}

/// `qs` run again with `protocol`, each onset `24 + (alpha_c - 24) *
/// factor(eps)` (amplitude the same: a dynamic sample has only that one).
fn dynamic(qs: &[SampleRecord], protocol: Protocol, factor: fn(f64) -> f64) -> Vec<SampleRecord> {
    qs.iter()
        .map(|s| {
            let a = s
                .alpha_c
                .map(|x| 24.0 + (x - 24.0) * factor(1.0 / s.inv_eps));
            SampleRecord {
                job_id: format!("{}-{}", protocol.label(), s.job_id),
                alpha_c: a,
                alpha_c_amplitude: a,
                protocol,
                ..s.clone()
            }
        })
        .collect()
}

/// A quasi-static campaign, its run at `1e-3` with `alpha_c - 24` times
/// `eps^0.05` (gamma + 0.05 exactly), and at `1e-4` with it times 1.03
/// (the same gamma, a lag of `0.03 (alpha_qs - 24) / alpha_qs`).
fn three_protocols() -> (Vec<SampleRecord>, Vec<SampleRecord>) {
    let qs = synthetic_campaign(3, 200, &SyntheticLaws::default());
    let mut all = qs.clone();
    all.extend(dynamic(&qs, implicit(1e-3), |eps| eps.powf(0.05)));
    all.extend(dynamic(&qs, implicit(1e-4), |_| 1.03));
    (qs, all)
}

fn fit<'a>(m: &'a Methods, label: &str, q: &str, lb: f64) -> &'a GroupFit {
    m.groups
        .iter()
        .find(|g| g.label == label)
        .unwrap_or_else(|| panic!("no group {label}"))
        .fits
        .iter()
        .find(|f| f.quantity == q && f.lower_bound == lb)
        .unwrap()
}

#[test]
fn labels_name_the_method_the_rate_and_what_is_not_default() {
    assert_eq!(implicit(1e-4).label(), "implicit, ω = 1e-4 /t0");
    assert_eq!(
        Protocol::of(Method::Implicit, Some(2.5e-4), Some(5.0), Some(0.01)).label(),
        "implicit, ω = 2.5e-4 /t0, Δt = 5 t0, c = 0.01 /t0"
    );
    // the explicit default step is a rule, not shown
    assert_eq!(
        Protocol::of(Method::Explicit, None, None, None).label(),
        "explicit, ω = 1e-3 /t0"
    );
    assert_eq!(Protocol::default().label(), "quasi-static");
}

#[test]
fn groups_are_the_protocols_and_the_quasi_static_amplitude_onset() {
    let (_, all) = three_protocols();
    let labels: Vec<String> = groups(&all).into_iter().map(|g| g.label).collect();
    assert_eq!(
        labels,
        [
            "quasi-static",
            "quasi-static, amplitude",
            "implicit, ω = 1e-4 /t0",
            "implicit, ω = 1e-3 /t0"
        ]
    );
    // without quasi-static samples: continuum first, else the slowest rate
    let dyn_only: Vec<SampleRecord> = all
        .iter()
        .filter(|s| s.protocol.is_dynamic())
        .cloned()
        .collect();
    assert_eq!(main_protocol(&dyn_only), Some(implicit(1e-4)));
    let mut with_strip = dyn_only.clone();
    with_strip[0].protocol = Protocol::of(Method::Continuum, None, None, None);
    assert_eq!(
        main_protocol(&with_strip).unwrap().method,
        Method::Continuum
    );
}

#[test]
fn a_known_exponent_shift_and_a_known_lag_are_found() {
    let (qs, all) = three_protocols();
    let m = analyse(&all, &opts());
    assert_eq!(m.reference, "quasi-static");
    assert_eq!(m.lower_bounds, [20.0]);
    for lb in [0.0, 20.0] {
        let g = fit(&m, "implicit, ω = 1e-3 /t0", "alpha_c", lb);
        // the same points moved by exactly eps^0.05: the slopes differ by
        // 0.05 up to rounding
        let d = g.difference.unwrap();
        assert!((d - 0.05).abs() < 1e-9, "{d}");
        let (lo, hi) = g.difference_ci95.unwrap();
        assert!(lo > 0.0 && lo < 0.05 && 0.05 < hi, "[{lo}, {hi}]");
        // wavelength and stress untouched
        for q in ["lambda_over_w", "sigma_c"] {
            let w = fit(&m, "implicit, ω = 1e-3 /t0", q, lb);
            assert!(w.difference.unwrap().abs() < 1e-12, "{q}");
        }
        // a constant factor leaves the slope alone
        let s = fit(&m, "implicit, ω = 1e-4 /t0", "alpha_c", lb);
        assert!(s.difference.unwrap().abs() < 1e-9);
        assert_eq!(s.within_intervals, Some(true));
        // the synthetic amplitude onset is the stability one
        let a = fit(&m, "quasi-static, amplitude", "alpha_c", lb);
        assert!(a.difference.unwrap().abs() < 1e-12);
        let r = fit(&m, "quasi-static", "alpha_c", lb);
        assert_eq!((r.difference, r.within_intervals), (None, None));
    }
    let slow = m
        .groups
        .iter()
        .find(|g| g.label == "implicit, ω = 1e-4 /t0")
        .unwrap();
    let expected: Vec<&SampleRecord> = qs.iter().filter(|s| s.phase == "longitudinal").collect();
    assert_eq!(slow.lag.len(), expected.len());
    for s in expected {
        let row = slow
            .lag
            .iter()
            .find(|r| r.job_id.ends_with(&s.job_id))
            .unwrap();
        let a = s.alpha_c.unwrap();
        let want = 0.03 * (a - 24.0) / a;
        assert!((row.lag - want).abs() < 1e-12, "{} {want}", row.lag);
        assert_eq!(row.reference_samples, 1);
    }
    let text = markdown::sentences(&m).join("\n");
    assert!(
        text.contains("“implicit, ω = 1e-4 /t0” (1/ε > 20): gamma = ")
            && text.contains("within intervals: yes"),
        "{text}"
    );
    assert!(text.contains("an interval that excludes 0"), "{text}");
}

fn fits_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("fits.json")).unwrap()).unwrap()
}

#[test]
fn one_protocol_writes_no_methods_section() {
    let qs = synthetic_campaign(4, 60, &SyntheticLaws::default());
    let dir = tempfile::tempdir().unwrap();
    let s = write_report(&qs, dir.path(), &opts()).unwrap();
    assert_eq!(s.methods, None);
    assert_eq!(s.n_samples, 60);
    assert!(!dir.path().join("methods.md").exists());
    assert!(fits_json(dir.path())["methods"].is_null());
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(!html.contains("id=\"methods\""));
}

#[test]
fn a_mixed_campaign_fits_only_the_quasi_static_samples_and_adds_the_section() {
    let qs = synthetic_campaign(4, 60, &SyntheticLaws::default());
    let mut all = qs.clone();
    // a dynamic run whose wavelength and onset follow other laws: were it
    // pooled, every main fit would move
    all.extend(
        dynamic(&qs, implicit(1e-3), |eps| 1.1 * eps.powf(0.1))
            .into_iter()
            .map(|s| SampleRecord {
                lambda_over_l: s
                    .lambda_over_l
                    .map(|l| 3.0 * l * (1.0 / s.inv_eps).powf(0.3)),
                ..s
            }),
    );
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    write_report(&qs, a.path(), &opts()).unwrap();
    let s = write_report(&all, b.path(), &opts()).unwrap();
    let (ja, jb) = (fits_json(a.path()), fits_json(b.path()));
    assert_eq!(ja["rows"], jb["rows"]);
    assert_eq!(jb["n_samples"], 60);
    let n_lambda = qs
        .iter()
        .filter(|s| s.phase == "longitudinal" && s.lambda_over_l.is_some())
        .count();
    let row = jb["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["quantity"] == "lambda_over_w" && r["lower_bound"] == 0.0)
        .unwrap();
    assert_eq!(row["n"], n_lambda);
    let m = s.methods.unwrap();
    assert_eq!(m.main_fits, "quasi-static");
    assert_eq!(jb["methods"]["main_fits"], "quasi-static");
    assert!(jb["figures"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "onset_lag_vs_eps"));
    for f in [
        "methods.md",
        "methods.json",
        "onset_lag_vs_eps.png",
        "onset_lag_vs_eps.svg",
    ] {
        assert!(b.path().join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(b.path().join("report.html")).unwrap();
    assert!(html.contains("<a href=\"#methods\">Onset methods</a></li>"));
    assert!(html.contains("use only the 60 “quasi-static” samples"));
}

/// Enqueue quasi-static and implicit jobs, complete them with written-down
/// results (no simulation), and load them back.
#[test]
fn a_dynamic_sample_loads_with_its_protocol_and_its_amplitude_onset() {
    use crate::queue::{self, EnqueueOptions, Provenance};
    use crate::store::{self, ResultRow};
    let dir = tempfile::tempdir().unwrap();
    let sweep_path = dir.path().join("m.toml");
    std::fs::write(
        &sweep_path,
        "campaign = \"m\"\ndescription = \"methods load test\"\n[fixed]\nnodes = 400\n\
         [[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.01\n\
         [[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\ntension = 0.01\n\
         method = \"implicit\"\ntwist_rate = 1e-4\n",
    )
    .unwrap();
    let sweep = crate::sweep::load(&sweep_path).unwrap();
    let db = dir.path().join("r.sqlite");
    let conn = store::open(&db).unwrap();
    queue::enqueue(&conn, &sweep, &EnqueueOptions::default()).unwrap();
    let prov = Provenance::current();
    while let Some(lease) = queue::claim(&conn, Some("m"), &prov, Duration::from_secs(60)).unwrap()
    {
        let dynamic = lease.params.method.is_dynamic();
        let row = ResultRow {
            inv_eps: 100.0,
            alpha_c: (!dynamic).then_some(40.0),
            alpha_c_amplitude: Some(if dynamic { 42.0 } else { 40.1 }),
            lambda_over_l: Some(0.05),
            lambda_over_l_onset: Some(0.05),
            r_wr_over_w: None,
            sigma_c_over_t: Some(-0.5),
            phase: "longitudinal".into(),
            nodes: 400,
            solves: 1,
            wall_s: 1.0,
            result_json: "{}".into(),
        };
        queue::complete(&conn, &lease.job_id, &lease.token, &row, &[]).unwrap();
    }
    let samples = crate::report::load::load_samples(&conn, Some("m")).unwrap();
    assert_eq!(samples.len(), 2);
    let (qs, imp) = if samples[0].protocol.is_dynamic() {
        (&samples[1], &samples[0])
    } else {
        (&samples[0], &samples[1])
    };
    assert_eq!(qs.protocol, Protocol::default());
    assert_eq!((qs.alpha_c, qs.alpha_c_amplitude), (Some(40.0), Some(40.1)));
    assert_eq!(
        imp.protocol,
        Protocol::of(Method::Implicit, Some(1e-4), Some(20.0), Some(0.005))
    );
    assert_eq!(
        (imp.alpha_c, imp.alpha_c_amplitude),
        (Some(42.0), Some(42.0))
    );
}

/// `qs` run at `rate` with the onset lagging by `k sqrt(omega eps)`: the
/// lag of a slow passage through the threshold, a law with exponent 1/2.
fn lagging(qs: &[SampleRecord], rate: f64, k: f64) -> Vec<SampleRecord> {
    qs.iter()
        .map(|s| {
            let a = s.alpha_c.map(|x| x * (1.0 + k * (rate / s.inv_eps).sqrt()));
            SampleRecord {
                job_id: format!("{rate}-{}", s.job_id),
                alpha_c: a,
                alpha_c_amplitude: a,
                protocol: implicit(rate),
                ..s.clone()
            }
        })
        .collect()
}

/// The rate law read back from two rates: exponent 1/2 on every sample,
/// the rate that brings the least bendable sample within the tolerance
/// (`tol^2 / (k^2 eps)`, solved from the law), and the `1/eps` from which
/// the slow rate already is within (`eps <= tol^2 / (k^2 omega)`).
#[test]
fn the_lag_s_rate_law_and_the_rate_it_needs_are_read_from_two_rates() {
    let qs = synthetic_campaign(4, 60, &SyntheticLaws::default());
    let (slow, k, tol) = (1e-4, 20.0, 0.02);
    let mut all = qs.clone();
    all.extend(lagging(&qs, slow, k));
    all.extend(lagging(&qs, 4.0 * slow, k));
    let o = ReportOptions {
        lag_tolerance: tol,
        lower_bounds: vec![10.0],
        ..opts()
    };
    let m = analyse(&all, &o);
    let [r] = &m.rate_scaling[..] else {
        panic!("one family: {:?}", m.rate_scaling)
    };
    assert_eq!((r.omega_slow, r.omega_fast), (slow, 4.0 * slow));
    assert!(r
        .pairs
        .iter()
        .all(|p| (p.exponent.unwrap() - 0.5).abs() < 1e-9));
    let (used, _) = crate::report::partition(&qs);
    let inv_eps: Vec<f64> = used.iter().map(|s| s.inv_eps).collect();
    for (bound, got) in &r.needed_rate {
        let least = inv_eps
            .iter()
            .copied()
            .filter(|x| x > bound)
            .fold(f64::INFINITY, f64::min);
        let want = (tol * tol * least / (k * k)).min(slow);
        assert!(
            (got.unwrap() / want - 1.0).abs() < 1e-9,
            "{bound}: {got:?} vs {want}"
        );
    }
    let a = m
        .agreement
        .iter()
        .find(|a| a.label == implicit(slow).label())
        .unwrap();
    let from = inv_eps
        .iter()
        .copied()
        .filter(|&x| k * (slow / x).sqrt() <= tol)
        .fold(f64::INFINITY, f64::min);
    assert!(
        inv_eps.iter().any(|&x| x < from),
        "the premise: some samples lag beyond tol"
    );
    assert_eq!(a.within_from_inv_eps, Some(from));
    assert!(!a.all_within);
}
