//! Figures 8 to 10: the exponents against the lower bound of the scan, the
//! thresholded fits, and the onset with the threshold free.

use super::{
    ci_text, eps_of, fit_line, pos, x_range, Ctx, Figure, ADJ_COLOR, EPS_LABEL, FIT_COLOR, NT_COLOR,
};
use crate::report::plot::{
    desaturate, fmt_num, range_of, Layer, Marker, Panel, Shape, GREY, PALETTE,
};
use crate::report::scaling::fit::ThresholdFit;
use crate::report::scaling::scan::{Quantity, NT_DELTA, NT_GAMMA};
use crate::report::scaling::SampleRecord;

/// γ and δ against the lower bound of 1/ε.
pub(super) fn exponents_vs_lower_bound(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let scan = cx.inp.scan;
    let lbs = &scan.lower_bounds;
    let first_pos = lbs.iter().copied().find(|&v| v > 0.0).unwrap_or(1.0);
    let zero_at = first_pos / 1.6;
    let xpos = |lb: f64| if lb > 0.0 { lb } else { zero_at };
    let mut p = Panel::new(
        "Exponents against the lower bound of 1/ε",
        "(1/ε)_{lb}: fits use 1/ε > (1/ε)_{lb} (dimensionless)",
        "exponent (dimensionless)",
        true,
        false,
    );
    for (q, color, shift, name) in [
        (Quantity::AlphaC, PALETTE[0], 1.0, "γ (α_c − 24)"),
        // the near-threshold rule's delta: lambda/W, which does not mix widths
        (Quantity::LambdaW, PALETTE[5], 1.06, "δ_W (λ/W)"),
    ] {
        let rows = scan.rows_of(q);
        let bars: Vec<(f64, f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((xpos(r.lower_bound) * shift, r.ci95_low?, r.ci95_high?)))
            .collect();
        p.layers.push(Layer::Bars { color, bars });
        p.layers.push(Layer::Points {
            label: Some(format!("{name}, 95 % bootstrap interval")),
            marker: Marker {
                shape: if q == Quantity::AlphaC {
                    Shape::Circle
                } else {
                    Shape::Square
                },
                color,
                filled: true,
                size: 4,
            },
            pts: rows
                .iter()
                .filter_map(|r| Some((xpos(r.lower_bound) * shift, r.exponent?)))
                .collect(),
        });
    }
    p.empty_note = format!(
        "No γ or δ fit to draw: {} longitudinal samples (a fit needs at least 3 with \
         distinct ε; see the degenerate fits in the report).",
        used.len()
    );
    let x_hi = lbs.last().copied().unwrap_or(1.0).max(zero_at) * 1.08;
    for (v, color, text) in [
        (NT_GAMMA, PALETTE[0], "γ = 1/2 (NT)"),
        (NT_DELTA, PALETTE[5], "δ = 1/4 (NT)"),
    ] {
        p.layers.push(Layer::Line {
            label: Some(text.into()),
            color,
            width: 2,
            dashed: true,
            pts: vec![(zero_at / 1.05, v), (x_hi, v)],
        });
    }
    // a sensible y range: the exponents and intervals of fits with enough points
    let vals: Vec<f64> = scan
        .rows
        .iter()
        .filter(|r| matches!(r.quantity, "alpha_c" | "lambda") && r.n >= 8)
        .flat_map(|r| [r.exponent, r.ci95_low, r.ci95_high])
        .flatten()
        .chain([0.0, 0.6])
        .collect();
    // label the lower bound 0 above its highest interval
    let top0 = [Quantity::AlphaC, Quantity::LambdaW]
        .iter()
        .filter_map(|&q| scan.row(q, 0))
        .filter_map(|r| r.ci95_high.or(r.exponent))
        .fold(f64::NEG_INFINITY, f64::max);
    if top0.is_finite() {
        p.layers.push(Layer::Text {
            at: (zero_at * 1.03, top0),
            text: "(1/ε)_{lb} = 0".into(),
        });
    }
    let (ylo, yhi) = range_of(vals.into_iter().chain([top0 + 0.05]), false);
    p.y_clip = Some((ylo.max(-1.0), yhi.min(2.5)));
    if let Some(nt) = cx.inp.nt_boundary {
        let x = xpos(nt);
        p.layers.push(Layer::Line {
            label: Some(format!(r"nt\_boundary = {}", fmt_num(nt))),
            color: GREY,
            width: 2,
            dashed: false,
            pts: vec![(x, ylo.max(-1.0)), (x, yhi.min(2.5))],
        });
    }
    Figure::new(
        "exponents_vs_lower_bound",
        "γ and δ against the lower bound (1/ε)_lb",
        format!(
            "Fitted exponents γ (α_c − 24 ~ ε^γ) and δ_W (λ/W ~ ε^δ_W, the wavelength normalisation of the near-threshold rule) using only the samples with \
             1/ε > (1/ε)_lb, with bootstrap 95 % intervals (δ drawn slightly to the right for \
             legibility). Dashed: the near-threshold values 1/2 and 1/4. The lower bound 0 \
             (all samples) is drawn at x = {}. The vertical line marks nt_boundary, if any. \
             Intervals of fits with fewer than 8 points may run outside the frame.",
            fmt_num(zero_at)
        ),
        vec![p],
    )
}

/// The three fits above the thresholded-fit bound, one panel each.
pub(super) fn thresholded_fits(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let scan = cx.inp.scan;
    let a0 = cx.inp.alpha_0;
    let lbs = &scan.lower_bounds;
    let k = cx.inp.threshold_index.min(lbs.len().saturating_sub(1));
    let lb = lbs.get(k).copied().unwrap_or(0.0);
    let keep = move |s: &SampleRecord| s.inv_eps > lb;
    let mut panels = Vec::new();
    type Getter = fn(&SampleRecord, f64) -> Option<f64>;
    let specs: [(Quantity, &str, &str, Getter, &str); 3] = [
        (
            Quantity::AlphaC,
            "α_c − 24 ~ ε^γ",
            "α_c − 24 (dimensionless)",
            |s, a0| pos(s.alpha_c? - a0),
            "γ",
        ),
        (
            Quantity::LambdaW,
            "λ/W ~ ε^{δ_W}",
            "λ/W (dimensionless)",
            |s, _| pos(s.lambda_over_l? * s.length / s.width),
            "δ_W",
        ),
        (
            Quantity::SigmaC,
            "−σ_c(0)/T ~ ε^{γ′}",
            "−σ_c(0)/T (dimensionless)",
            |s, _| pos(-s.sigma_c_over_t?),
            "γ′",
        ),
    ];
    for (q, law, ylab, f, sym) in specs {
        let mut p = Panel::new(
            &format!("{law}, 1/ε > {}", fmt_num(lb)),
            EPS_LABEL,
            ylab,
            true,
            true,
        );
        p.layers = rib.layers(
            used,
            |s| Some((eps_of(s), f(s, a0)?)),
            panels.is_empty(),
            keep,
        );
        p.empty_note = format!(
            "No longitudinal sample to draw ({} longitudinal, {} left out for their phase).",
            used.len(),
            cx.inp.others.len()
        );
        let inc: Vec<(f64, f64)> = used
            .iter()
            .filter(|s| keep(s))
            .filter_map(|s| Some((eps_of(s), f(s, a0)?)))
            .collect();
        let (lo, hi) = x_range(&inc);
        if let Some(r) = scan.row(q, k) {
            if let Some(l) = fit_line(r, lo, hi, format!("fit: {sym} = {}", ci_text(r)), FIT_COLOR)
            {
                p.layers.push(l);
            }
        }
        p.layers.push(Layer::Points {
            label: Some(format!("excluded: 1/ε ≤ {}", fmt_num(lb))),
            marker: Marker {
                shape: Shape::Circle,
                color: desaturate(GREY),
                filled: true,
                size: 4,
            },
            pts: vec![],
        });
        panels.push(p);
    }
    let why = cx.inp.threshold_why;
    Figure::new(
        "thresholded_fits",
        "Thresholded fits",
        format!(
            "The fits of α_c − 24, λ/W and −σ_c(0)/T restricted to 1/ε > {} ({why}). Samples \
             below the bound are drawn desaturated and do not enter the fit; the line spans the \
             samples that do.",
            fmt_num(lb)
        ),
        panels,
    )
}

/// α_c against ε^γ with α₀ free, one panel per fit (none when no fit succeeded).
pub(super) fn alpha_c_threshold_free(cx: &Ctx<'_>) -> Option<Figure> {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let a0 = cx.inp.alpha_0;
    let all = |_: &SampleRecord| true;
    let fits: Vec<(f64, &ThresholdFit)> = cx
        .inp
        .threshold
        .iter()
        .filter_map(|t| Some((t.lower_bound, t.result.as_ref().ok()?)))
        .collect();
    if fits.is_empty() {
        return None;
    }
    // One panel per fit: alpha_c against eps^gamma (gamma fitted), where
    // the law is a straight line whose intercept at 0 is alpha_0.
    let mut panels = Vec::new();
    for (k, (lb, t)) in fits.iter().enumerate() {
        let g = t.gamma;
        let mut p = Panel::new(
            &format!("1/ε > {}: α_c against ε^γ, γ = {:.3}", fmt_num(*lb), g),
            &format!("ε^{{{g:.3}}} (dimensionless)"),
            "α_c (dimensionless)",
            false,
            false,
        );
        let lbv = *lb;
        p.layers = rib.layers(
            &used
                .iter()
                .copied()
                .filter(|s| s.inv_eps > lbv)
                .collect::<Vec<_>>(),
            |s| Some((eps_of(s).powf(g), s.alpha_c?)),
            k == 0,
            all,
        );
        let x_hi = p.xs().filter(|x| x.is_finite()).fold(0.0f64, f64::max);
        p.layers.push(Layer::Line {
            label: Some(format!("fit: α_0 + A ε^γ, α_0 = {:.3}", t.alpha_0)),
            color: FIT_COLOR,
            width: 2,
            dashed: false,
            pts: vec![(0.0, t.alpha_0), (x_hi, t.alpha_0 + t.amplitude * x_hi)],
        });
        p.layers.push(Layer::Line {
            label: Some(format!("α_0 = {}", fmt_num(a0))),
            color: NT_COLOR,
            width: 2,
            dashed: true,
            pts: vec![(0.0, a0), (x_hi, a0)],
        });
        if let Some((lo, hi)) = t.alpha_0_ci95 {
            p.layers.push(Layer::Bars {
                color: ADJ_COLOR,
                bars: vec![(0.0, lo, hi)],
            });
            p.layers.push(Layer::Points {
                label: Some(format!("α_0 with 95 % interval [{lo:.3}, {hi:.3}]")),
                marker: Marker {
                    shape: Shape::Diamond,
                    color: ADJ_COLOR,
                    filled: true,
                    size: 5,
                },
                pts: vec![(0.0, t.alpha_0)],
            });
        }
        panels.push(p);
    }
    Some(Figure::new(
        "alpha_c_threshold_free",
        "α_c with the threshold free",
        "The fit α_c = α₀ + A ε^γ with α₀ free (least squares in α_c), drawn against \
             x = ε^γ with the fitted γ, where it is a straight line whose intercept at x = 0 is \
             α₀ (purple: α₀ with its bootstrap 95 % interval; dashed red: α₀ = 24). One panel \
             over all samples and, if the scan has one, one over the samples above the \
             thresholded-fit bound. An unweighted fit in α_c is dominated by the largest α_c, \
             so the fit over all samples tests the threshold only if one law holds across the \
             whole range."
            .into(),
        panels,
    ))
}
