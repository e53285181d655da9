//! Fits beside the scan, over all longitudinal samples: the residual stress
//! at each recorded confinement alone (does the law depend on `alpha`?),
//! the wavelength against the tension (the older variable), and which
//! wavelength normalisation collapses the ribbons.

use serde::Serialize;

use super::fit::{
    fit_power_law, joint_bootstrap, loggable, ols_line, slope_interval, BootSeries, PowerLawFit,
    Resampled,
};
use super::scan::{residual_stress_points, Confinement, Quantity, Scan};
use super::{ReportOptions, SampleRecord};

/// A power law fitted beside the scan: what against what, and the fit or
/// why there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SideFit {
    /// The law, as printed.
    pub law: String,
    /// The confinement, for a residual-stress fit at one fixed confinement.
    pub alpha: Option<f64>,
    /// The multiple of the onset, for a residual-stress fit at one
    /// confinement relative to each sample's onset.
    pub onset_ratio: Option<f64>,
    /// Points offered to the fit (before non-positive values are dropped).
    pub offered: usize,
    /// The fit (with a sample bootstrap), or `None`.
    pub fit: Option<PowerLawFit>,
    /// The exponent's 95 % interval resampling whole ribbons (block
    /// bootstrap, as the scan's), or `None` without a fit or enough valid
    /// resamples.
    pub block_exponent_ci95: Option<[f64; 2]>,
    /// Why there is no fit.
    pub error: Option<String>,
}

impl SideFit {
    /// The fit of `y ~ x^p` over `points`, each `(sample, x, y)` with its
    /// sample an index into `used` (whose ribbons are the blocks).
    fn new(
        law: String,
        used: &[&SampleRecord],
        points: &[(usize, f64, f64)],
        opts: &ReportOptions,
    ) -> Self {
        let x: Vec<f64> = points.iter().map(|p| p.1).collect();
        let y: Vec<f64> = points.iter().map(|p| p.2).collect();
        let result = fit_power_law(&x, &y, &opts.bootstrap);
        SideFit {
            law,
            alpha: None,
            onset_ratio: None,
            offered: x.len(),
            error: result.as_ref().err().map(|e| e.to_string()),
            block_exponent_ci95: result
                .is_ok()
                .then(|| block_interval(used, points, opts))
                .flatten(),
            fit: result.ok(),
        }
    }
}

/// The exponent's 95 % block-bootstrap interval over `points` (see
/// [`SideFit::new`]): every point of a ribbon's samples carries the
/// ribbon's weight.
fn block_interval(
    used: &[&SampleRecord],
    points: &[(usize, f64, f64)],
    opts: &ReportOptions,
) -> Option<[f64; 2]> {
    let (keys, blocks) = super::ribbons_of(used);
    let mut series = BootSeries {
        rank: Vec::new(),
        lx: Vec::new(),
        ly: Vec::new(),
        ends: Vec::new(),
    };
    for &(sample, x, y) in points {
        if loggable(x, y) {
            series.rank.push(sample);
            series.lx.push(x.ln());
            series.ly.push(y.ln());
        }
    }
    series.ends.push(series.lx.len());
    let items = Resampled::Blocks {
        blocks: &blocks,
        n_blocks: keys.len(),
    };
    let draws = joint_bootstrap(&items, std::slice::from_ref(&series), &opts.bootstrap);
    slope_interval(&draws[0][0], opts.bootstrap.resamples).map(|(lo, hi)| [lo, hi])
}

/// The residual stress at each distinct recorded confinement (a fixed
/// `alpha`, or a multiple of the samples' onsets), fitted alone against
/// `eps` over the samples buckled there.
pub fn residual_by_confinement(used: &[&SampleRecord], opts: &ReportOptions) -> Vec<SideFit> {
    Confinement::distinct(used.iter().flat_map(|s| residual_stress_points(s)))
        .into_iter()
        .map(|c| {
            let points: Vec<(usize, f64, f64)> = used
                .iter()
                .enumerate()
                .flat_map(|(i, s)| {
                    residual_stress_points(s)
                        .filter(move |p| c.holds(p))
                        .map(move |p| (i, 1.0 / s.inv_eps, -p.sigma0_over_t))
                })
                .collect();
            let law = format!("-sigma_yy(0)/T at {} ~ eps^gamma'_res", c.describe());
            let mut f = SideFit::new(law, used, &points, opts);
            match c {
                Confinement::Fixed(a) => f.alpha = Some(a),
                Confinement::OnsetRatio(m) => f.onset_ratio = Some(m),
            }
            f
        })
        .collect()
}

/// The wavelength against the tension `T`: `lambda/L` and `lambda/sqrt(hW)`,
/// each `~ T^p`.
pub fn wavelength_vs_tension(used: &[&SampleRecord], opts: &ReportOptions) -> Vec<SideFit> {
    [
        (Quantity::Lambda, "lambda/L ~ T^p"),
        (Quantity::LambdaHw, "lambda/sqrt(hW) ~ T^p"),
    ]
    .into_iter()
    .map(|(q, law)| {
        let points: Vec<(usize, f64, f64)> = used
            .iter()
            .enumerate()
            .flat_map(|(i, s)| {
                q.values(s, opts.alpha_0)
                    .into_iter()
                    .map(move |y| (i, s.tension, y))
            })
            .collect();
        SideFit::new(law.to_string(), used, &points, opts)
    })
    .collect()
}

/// How well one wavelength normalisation collapses the ribbons onto one
/// power law of `eps`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollapseRow {
    /// `lambda`, `lambda_over_w` or `lambda_over_sqrt_hw`.
    pub quantity: &'static str,
    /// Exponent of the pooled fit (all samples).
    pub exponent: Option<f64>,
    /// Residual standard deviation of `ln y` about the pooled fit: the
    /// scatter of the samples about one law.
    pub residual_std: Option<f64>,
    /// `residual_std / within_ribbon_std`: 1 when one law fits the ribbons
    /// together as well as each ribbon's own law fits it; above 1 the
    /// ribbons lie on separate curves.
    pub collapse_ratio: Option<f64>,
}

/// The wavelength collapse: the scatter about each normalisation's pooled
/// fit against the scatter within ribbons (the same for every
/// normalisation, which differ only by a constant factor per ribbon).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Collapse {
    /// What the figure of merit is.
    pub rule: &'static str,
    /// Residual standard deviation of `ln lambda` about a separate power law
    /// per ribbon (ribbons with at least 3 samples), pooled.
    pub within_ribbon_std: Option<f64>,
    /// Ribbons in it.
    pub ribbons: usize,
    pub rows: Vec<CollapseRow>,
    /// The normalisation with the smallest scatter.
    pub best: Option<&'static str>,
}

/// The rule of [`Collapse`], as printed.
pub const COLLAPSE_RULE: &str = "collapse_ratio = residual_std / within_ribbon_std: the scatter \
of ln(y) about one power law of eps over all samples, over the scatter about a separate power law \
per ribbon (h/W, W, L). Near 1 the normalisation collapses the ribbons; well above 1 they lie on \
separate curves.";

/// Compare the wavelength normalisations over all samples (the scan's
/// rows at lower bound 0).
pub fn wavelength_collapse(used: &[&SampleRecord], scan: &Scan) -> Collapse {
    let (within, ribbons) = within_ribbon_std(used);
    let rows: Vec<CollapseRow> = Quantity::WAVELENGTHS
        .iter()
        .map(|&q| {
            let row = scan.row(q, 0);
            let residual_std = row.and_then(|r| r.residual_std);
            CollapseRow {
                quantity: q.name(),
                exponent: row.and_then(|r| r.exponent),
                residual_std,
                collapse_ratio: residual_std.zip(within).map(|(r, w)| r / w),
            }
        })
        .collect();
    let best = rows
        .iter()
        .filter_map(|r| Some((r.quantity, r.residual_std?)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|b| b.0);
    Collapse {
        rule: COLLAPSE_RULE,
        within_ribbon_std: within,
        ribbons,
        rows,
        best,
    }
}

/// Pooled residual standard deviation of `ln lambda` about one OLS line in
/// `ln eps` per ribbon, and the ribbons that entered.
fn within_ribbon_std(used: &[&SampleRecord]) -> (Option<f64>, usize) {
    let (mut keys, _) = super::ribbons_of(used);
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let (mut ssr, mut dof, mut ribbons) = (0.0, 0usize, 0);
    for key in keys {
        let (lx, ly): (Vec<f64>, Vec<f64>) = used
            .iter()
            .filter(|s| s.ribbon() == key)
            .filter_map(|s| {
                let l = s.lambda_over_l.filter(|l| *l > 0.0 && l.is_finite())?;
                Some(((1.0 / s.inv_eps).ln(), l.ln()))
            })
            .unzip();
        if let Ok(line) = ols_line(&lx, &ly) {
            ssr += line.residual_std.powi(2) * (lx.len() - 2) as f64;
            dof += lx.len() - 2;
            ribbons += 1;
        }
    }
    ((dof > 0).then(|| (ssr / dof as f64).sqrt()), ribbons)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::scaling::scan::{partition, run_scan};
    use crate::report::scaling::StressPoint;

    /// A longitudinal sample of ribbon `(h/W, W, T)` at `L = 45.7 cm`.
    fn record(
        job_id: String,
        (h_over_w, width, tension): (f64, f64, f64),
        lambda_over_l: f64,
        stress: Vec<StressPoint>,
    ) -> SampleRecord {
        let inv_eps = tension / (h_over_w * h_over_w);
        SampleRecord {
            job_id,
            h_over_w,
            width,
            length: 0.457,
            tension,
            poisson: 1.0 / 3.0,
            inv_eps,
            alpha_c: Some(24.0 + 30.0 / inv_eps.sqrt()),
            alpha_c_amplitude: None,
            protocol: Default::default(),
            lambda_over_l: Some(lambda_over_l),
            sigma_c_over_t: Some(-1.0),
            stress,
            phase: "longitudinal".into(),
        }
    }

    /// Two widths at one length, as in the published campaign (the wide
    /// ribbon thinner): `lambda = c W eps^(1/4)` up to a small deterministic
    /// wiggle, so `lambda/W` collapses, `lambda/L` (a factor 2 between the
    /// widths) does not, nor `lambda/sqrt(hW)` (a factor `sqrt(2)`).
    fn two_widths() -> Vec<SampleRecord> {
        let mut v = Vec::new();
        for (k, &(w, h_over_w)) in [(0.0254, 0.01), (0.0508, 0.005)].iter().enumerate() {
            for i in 0..10usize {
                let t = 1e-4 * 1.5f64.powi(i as i32);
                let inv_eps = t / (h_over_w * h_over_w);
                let wiggle = 1.0 + 0.01 * ((i * 7 + k * 3) % 5) as f64;
                let lambda = 0.8 * w * inv_eps.powf(-0.25) * wiggle;
                let buckled = |alpha, c: f64| StressPoint {
                    alpha,
                    sigma0_over_t: -c * inv_eps.powf(-0.5) * wiggle,
                    buckled: true,
                    onset_ratio: None,
                };
                v.push(record(
                    format!("{k}-{i}"),
                    (h_over_w, w, t),
                    lambda / 0.457,
                    vec![buckled(60.0, 2.0), buckled(80.0, 3.0)],
                ));
            }
        }
        v
    }

    /// Six ribbons whose residual stress follows `eps^(1/2)` exactly
    /// within each ribbon, each ribbon offset by its own factor (a
    /// ribbon-wide error, as a mesh's calibration would make): the samples
    /// are not independent, and only resampling whole ribbons sees it. With
    /// six ribbons of ten samples on nearly disjoint ranges of `eps`, the
    /// block interval should be about `sqrt(10)` times the sample one.
    #[test]
    fn a_ribbon_wide_error_widens_the_block_interval_and_not_the_sample_one() {
        let mut samples = Vec::new();
        for k in 0..6usize {
            // eps ranges of the ribbons barely overlapping
            let h_over_w = 0.002 * 2f64.powi(k as i32);
            let offset = 1.0 + 0.08 * [1.0, -1.0, 0.5, -0.5, 1.0, -1.0][k];
            for i in 0..10usize {
                let t = 1e-4 * 1.2f64.powi(i as i32);
                let inv_eps = t / (h_over_w * h_over_w);
                let stress = StressPoint {
                    alpha: 60.0,
                    sigma0_over_t: -2.0 * offset * inv_eps.powf(-0.5),
                    buckled: true,
                    onset_ratio: None,
                };
                samples.push(record(
                    format!("{k}-{i}"),
                    (h_over_w, 0.0254, t),
                    0.05,
                    vec![stress],
                ));
            }
        }
        let (used, _) = partition(&samples);
        let fits = residual_by_confinement(&used, &ReportOptions::default());
        let f = &fits[0];
        let fit = f.fit.as_ref().unwrap();
        let [slo, shi] = fit.exponent_ci95.map(|(a, b)| [a, b]).unwrap();
        let [blo, bhi] = f.block_exponent_ci95.unwrap();
        assert!(blo <= fit.exponent && fit.exponent <= bhi, "{blo} {bhi}");
        assert!(
            bhi - blo > 2.0 * (shi - slo),
            "block [{blo}, {bhi}] against samples [{slo}, {shi}]"
        );
    }

    #[test]
    fn lambda_over_w_collapses_two_widths_and_lambda_over_l_does_not() {
        let samples = two_widths();
        let (used, _) = partition(&samples);
        let opts = ReportOptions::default();
        let scan = run_scan(&used, &opts);
        let c = wavelength_collapse(&used, &scan);
        assert_eq!(c.ribbons, 2);
        assert_eq!(c.best, Some("lambda_over_w"));
        let ratio = |name| {
            c.rows
                .iter()
                .find(|r| r.quantity == name)
                .and_then(|r| r.collapse_ratio)
                .unwrap()
        };
        // ln 2 between the two curves against a ~1 % wiggle.
        assert!(ratio("lambda") > 10.0, "{}", ratio("lambda"));
        assert!(
            ratio("lambda_over_sqrt_hw") > 5.0,
            "{}",
            ratio("lambda_over_sqrt_hw")
        );
        assert!(ratio("lambda_over_w") < 1.5, "{}", ratio("lambda_over_w"));
    }

    #[test]
    fn residual_stress_is_fitted_at_each_confinement_with_its_own_prefactor() {
        let samples = two_widths();
        let (used, _) = partition(&samples);
        let fits = residual_by_confinement(&used, &ReportOptions::default());
        assert_eq!(fits.len(), 2);
        for (f, a) in fits.iter().zip([2.0, 3.0]) {
            let fit = f.fit.as_ref().expect("a fit");
            assert_eq!(fit.n, 20);
            // Exponent 1/2 in eps, prefactors 2 and 3, up to the wiggle
            // (at most 4 % in y over a factor 38 in eps: <= 0.02 in the
            // slope, <= 5 % in the prefactor).
            assert!((fit.exponent - 0.5).abs() < 0.02, "{}", fit.exponent);
            assert!((fit.prefactor / a - 1.0).abs() < 0.05, "{}", fit.prefactor);
        }
    }

    /// Points asked as multiples of each sample's onset sit at a different
    /// `alpha` in every sample: they are grouped by their multiple (one fit
    /// each, after the fixed confinements), not one fit per `alpha`.
    #[test]
    fn residual_stress_at_multiples_of_the_onset_is_fitted_per_multiple() {
        let mut samples = two_widths();
        for (i, s) in samples.iter_mut().enumerate() {
            let (alpha_c, eps) = (s.alpha_c.unwrap(), 1.0 / s.inv_eps);
            let wiggle = 1.0 + 0.01 * ((i * 7) % 5) as f64;
            for (m, a) in [(1.25, 4.0), (1.5, 5.0)] {
                s.stress.push(StressPoint {
                    alpha: m * alpha_c,
                    sigma0_over_t: -a * eps.powf(0.75) * wiggle,
                    buckled: true,
                    onset_ratio: Some(m),
                });
            }
        }
        let (used, _) = partition(&samples);
        let fits = residual_by_confinement(&used, &ReportOptions::default());
        let keys: Vec<_> = fits.iter().map(|f| (f.alpha, f.onset_ratio)).collect();
        assert_eq!(
            keys,
            [
                (Some(60.0), None),
                (Some(80.0), None),
                (None, Some(1.25)),
                (None, Some(1.5))
            ]
        );
        for (f, a) in fits[2..].iter().zip([4.0, 5.0]) {
            let fit = f.fit.as_ref().unwrap_or_else(|| panic!("{:?}", f.error));
            assert_eq!(fit.n, 20);
            // Up to the wiggle, as above: <= 0.02 in the slope, <= 5 % in
            // the prefactor.
            assert!((fit.exponent - 0.75).abs() < 0.02, "{}", fit.exponent);
            assert!((fit.prefactor / a - 1.0).abs() < 0.05, "{}", fit.prefactor);
            assert!(f.law.contains("alpha_c"), "{}", f.law);
        }
    }
}
