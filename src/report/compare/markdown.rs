//! `compare.md`: the exponent table of a comparison and its per-sample
//! summary as Markdown, the form `docs/results/` ships.

use std::fmt::Write as _;

use super::{Comparison, ExponentRow};
use crate::report::scaling::difference::md_interval as interval;
use crate::report::text::sig;

fn row(r: &ExponentRow) -> String {
    let bound = if r.lower_bound == 0.0 {
        "all".to_string()
    } else {
        format!("> {}", sig(r.lower_bound, 3))
    };
    format!(
        "| `{}` | {} | {} | {} | {} {} |",
        r.law,
        bound,
        r.a.cell(),
        r.b.cell(),
        r.difference.map_or("–".into(), |d| format!("{:+.3}", d)),
        interval(r.difference_ci95)
    )
}

/// Min, mean and max of the finite values.
fn spread(v: impl Iterator<Item = f64>) -> Option<(f64, f64, f64)> {
    let v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    let n = v.len() as f64;
    (!v.is_empty()).then(|| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().sum::<f64>() / n,
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    })
}

/// The comparison as Markdown.
pub(super) fn render(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {} against {}\n\nA = `{}`: {} samples, {} longitudinal. B = `{}`: {} samples, {} \
         longitudinal. {} ribbons and tensions in both ({} only in A, {} only in B).\n",
        c.b,
        c.a,
        c.a,
        c.a_samples,
        c.a_longitudinal,
        c.b,
        c.b_samples,
        c.b_longitudinal,
        c.matched.len(),
        c.only_a,
        c.only_b
    );
    s.push_str(
        "## Exponents\n\nEach cell: exponent, 95 % bootstrap interval resampling samples, then \
         resampling ribbons (block bootstrap), and the points in the fit. `B − A` with the \
         percentile interval of the difference of independent bootstraps.\n\n\
         | law | 1/ε | A | B | B − A |\n|---|---|---|---|---|\n",
    );
    for r in &c.exponents {
        s.push_str(&row(r));
        s.push('\n');
    }
    s.push_str("\n## Near-threshold boundary\n\n");
    for (label, nt) in [(&c.a, &c.nt_boundary[0]), (&c.b, &c.nt_boundary[1])] {
        let value = nt
            .value
            .map_or("none".to_string(), |v| format!("1/ε > {}", sig(v, 4)));
        let _ = writeln!(s, "- {label}: **{value}**: {}.", nt.reason);
    }
    s.push_str("\nThe rule is in each side's `fits.json` (`nt_boundary.rule`).\n");
    s.push_str(
        "\n## Per sample against the continuum\n\nRatio of each campaign's value to the \
         continuum strip's (`ribbon onset`, same h/W, T, ν, L/W), over the matched samples \
         longitudinal in that campaign (λ/L only where the strip is longitudinal too): \
         min / mean / max.\n\n\
         | quantity | A | B |\n|---|---|---|\n",
    );
    type Pick = fn(&crate::report::scaling::continuum::ContinuumRow) -> Option<f64>;
    let quantities: [(&str, Pick); 3] = [
        ("α_c", |r| r.ratio),
        ("λ/L", |r| r.lambda_ratio),
        ("σ_c(0)/T", |r| r.sigma_c_ratio),
    ];
    for (name, pick) in quantities {
        let cell = |a: bool| {
            let v = c.matched.iter().filter_map(|m| {
                let r = if a { &m.a } else { &m.b };
                (r.phase == "longitudinal").then(|| pick(r)).flatten()
            });
            spread(v).map_or("–".into(), |(lo, mean, hi)| {
                format!("{} / {} / {}", sig(lo, 4), sig(mean, 4), sig(hi, 4))
            })
        };
        let _ = writeln!(s, "| {name} | {} | {} |", cell(true), cell(false));
    }
    let disagree = |a: bool| {
        c.matched
            .iter()
            .filter(|m| !(if a { &m.a } else { &m.b }).phase_agrees)
            .count()
    };
    let _ = writeln!(
        s,
        "\nPhase differs from the strip's: {} samples of A, {} of B. Every sample is in \
         `compare.json` (`matched`); the figure is `compare_vs_continuum.png`.",
        disagree(true),
        disagree(false)
    );
    s
}
