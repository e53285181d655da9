//! `methods.md`: the groups, the exponent table with each group's
//! difference to the reference, the sentences that read it, and the lags.
//! The sentences ([`sentences`]) are the page's too.

use std::fmt::Write as _;

use super::fits::GroupFit;
use super::{GroupReport, Methods};
use crate::report::scaling::difference::md_interval;
use crate::report::text::sig;

/// `"all"` or `"> 20"`.
fn bound(lb: f64) -> String {
    if lb == 0.0 {
        "all".into()
    } else {
        format!("> {}", sig(lb, 3))
    }
}

pub(super) fn yes_no(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => "yes",
        Some(false) => "no",
        None => "–",
    }
}

/// The reference group's fit of the same law at the same bound.
fn reference_fit<'a>(m: &'a Methods, f: &GroupFit) -> Option<&'a GroupFit> {
    m.groups
        .iter()
        .find(|g| g.is_reference)?
        .fits
        .iter()
        .find(|r| r.quantity == f.quantity && r.lower_bound == f.lower_bound)
}

/// Min, mean and max lag of a group, over its matched samples.
pub(super) fn lag_spread(g: &GroupReport) -> Option<(f64, f64, f64)> {
    let v: Vec<f64> = g.lag.iter().map(|r| r.lag).collect();
    (!v.is_empty()).then(|| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().sum::<f64>() / v.len() as f64,
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    })
}

fn pct(x: f64) -> String {
    format!("{:+.2} %", 100.0 * x)
}

/// One sentence per group besides the reference and per lower bound, on
/// `gamma`: the two exponents with their intervals, whether the intervals
/// overlap ("within intervals"), the difference and whether its interval
/// excludes 0; then the group's onset lag.
pub(super) fn sentences(m: &Methods) -> Vec<String> {
    let mut out = Vec::new();
    for g in m.groups.iter().filter(|g| !g.is_reference) {
        for f in g.fits.iter().filter(|f| f.quantity == "alpha_c") {
            let Some(r) = reference_fit(m, f) else {
                continue;
            };
            let (Some(e), Some(er)) = (f.fit.exponent, r.fit.exponent) else {
                out.push(format!(
                    "“{}” (1/ε {}): no gamma to compare ({} points here, {} in “{}”).",
                    g.label,
                    bound(f.lower_bound),
                    f.fit.n,
                    r.fit.n,
                    m.reference
                ));
                continue;
            };
            let diff = match (f.difference, f.difference_ci95) {
                (Some(d), Some((lo, hi))) => format!(
                    "the difference is {:+.3} [{}, {}], an interval that {} 0",
                    d,
                    sig(lo, 3),
                    sig(hi, 3),
                    if lo <= 0.0 && 0.0 <= hi {
                        "contains"
                    } else {
                        "excludes"
                    }
                ),
                (Some(d), None) => format!("the difference is {d:+.3} (no interval)"),
                _ => "no difference".into(),
            };
            out.push(format!(
                "“{}” (1/ε {}): gamma = {} {} against {} {} for “{}”; within intervals: {}; {}.",
                g.label,
                bound(f.lower_bound),
                sig(e, 3),
                md_interval(f.fit.ci95),
                sig(er, 3),
                md_interval(r.fit.ci95),
                m.reference,
                yes_no(f.within_intervals),
                diff
            ));
        }
        out.push(match lag_spread(g) {
            Some((lo, mean, hi)) => format!(
                "“{}”: onset lag alpha_c / alpha_c(“{}”) − 1 of {} on average (from {} to {}) \
                 over {} samples matched by ribbon and tension.",
                g.label,
                m.reference,
                pct(mean),
                pct(lo),
                pct(hi),
                g.lag.len()
            ),
            None => format!(
                "“{}”: no sample matched one of “{}” by ribbon and tension, so no lag.",
                g.label, m.reference
            ),
        });
    }
    out.extend(accuracy_sentences(m));
    out
}

/// The lags against `--lag-tolerance`: where each group is within it, and
/// for each dynamic family the rate law and the rate it would take.
fn accuracy_sentences(m: &Methods) -> Vec<String> {
    let tol = pct(m.lag_tolerance).trim_start_matches('+').to_string();
    let mut out: Vec<String> = m
        .agreement
        .iter()
        .map(|a| {
            let r#where = match (a.all_within, a.within_from_inv_eps) {
                (true, _) => "on every matched sample".to_string(),
                (false, Some(b)) => format!("from 1/ε = {} on only", sig(b, 4)),
                (false, None) => "not even on the most bendable sample".to_string(),
            };
            format!(
                "“{}” is within {tol} of “{}” {where} (largest |lag| {}).",
                a.label,
                m.reference,
                pct(a.max_abs_lag).trim_start_matches('+')
            )
        })
        .collect();
    for r in &m.rate_scaling {
        let n = r.pairs.iter().filter(|p| p.exponent.is_some()).count();
        let Some(p) = r.median_exponent else {
            out.push(format!(
                "{} between ω = {:e} and {:e}: the lag does not grow with the rate on any of {} \
                 samples matched at both, so no rate law.",
                r.method,
                r.omega_slow,
                r.omega_fast,
                r.pairs.len()
            ));
            continue;
        };
        let needed: Vec<String> = r
            .needed_rate
            .iter()
            .map(|&(b, w)| {
                let at = w.map_or("no rate (an early onset beyond it)".into(), |w| {
                    if w >= r.omega_slow {
                        format!("ω = {:e} already", r.omega_slow)
                    } else {
                        format!("ω ≈ {w:.1e} (extrapolated)")
                    }
                });
                format!("1/ε {}: {at}", bound(b))
            })
            .collect();
        out.push(format!(
            "{} between ω = {:e} and {:e}: the lag grows as ω^p, median p = {} over {n} of {} \
             samples matched at both rates; within {tol} of the reference at {}.",
            r.method,
            r.omega_slow,
            r.omega_fast,
            sig(p, 3),
            r.pairs.len(),
            needed.join("; ")
        ));
    }
    out
}

fn groups_table(m: &Methods, s: &mut String) {
    s.push_str(
        "## Groups\n\n| group | criterion | samples | longitudinal | bootstrap seed |\n\
         |---|---|---|---|---|\n",
    );
    for g in &m.groups {
        let _ = writeln!(
            s,
            "| `{}`{} | {} | {} | {} | {} |",
            g.label,
            if g.is_reference { " (reference)" } else { "" },
            g.criterion.as_str(),
            g.n_samples,
            g.n_longitudinal,
            g.seed
        );
    }
}

fn exponent_table(m: &Methods, s: &mut String) {
    s.push_str(
        "\n## Exponents\n\nEach cell: exponent, 95 % bootstrap interval resampling samples, then \
         resampling ribbons, and the points in the fit; the difference to the reference with \
         the percentile interval of independent bootstraps; “within intervals”: the two \
         sample intervals overlap.\n\n\
         | law | 1/ε | group | exponent | − reference | within intervals |\n\
         |---|---|---|---|---|---|\n",
    );
    for (g, f) in m.table_rows() {
        let _ = writeln!(
            s,
            "| `{}` | {} | `{}` | {} | {} {} | {} |",
            f.law,
            bound(f.lower_bound),
            g.label,
            f.fit.cell(),
            f.difference.map_or("–".into(), |d| format!("{d:+.3}")),
            md_interval(f.difference_ci95),
            yes_no(f.within_intervals)
        );
    }
}

/// The section as Markdown.
pub(super) fn render(m: &Methods) -> String {
    let mut s = format!(
        "# Onset methods\n\nThe samples grouped by how their onset was seen. The reference, \
         and the only group the report's main fits use, is `{}`; differences are the group's \
         exponent minus the reference's.\n\n",
        m.reference
    );
    groups_table(m, &mut s);
    exponent_table(m, &mut s);
    s.push_str("\n## Reading\n\n");
    for line in sentences(m) {
        let _ = writeln!(s, "- {line}");
    }
    s.push_str(
        "\nEvery matched sample's lag is in `methods.json` (`groups[].lag`); the figure is \
         `onset_lag_vs_eps.png`.\n",
    );
    s
}
