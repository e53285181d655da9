//! The wavelength figures: against the tension in the older normalisations,
//! each with its power law in `T`, and against `eps` normalised by the
//! length and by the width, each with its fit, the near-threshold slope
//! 1/4 and the slope `gamma/2` the onset fit implies.

use super::{
    ci_text, eps_of, fit_line, pos, power_line, slope_line, x_range, Ctx, Figure, ADJ_COLOR,
    EPS_LABEL, FIT_COLOR, NT_COLOR,
};
use crate::report::plot::Panel;
use crate::report::scaling::laws::SideFit;
use crate::report::scaling::scan::{Quantity, NT_DELTA};
use crate::report::scaling::SampleRecord;

/// The single value of a wavelength quantity of a sample.
fn wavelength(q: Quantity, s: &SampleRecord) -> Option<f64> {
    q.values(s, 0.0).first().copied().and_then(pos)
}

/// Axis label of a wavelength normalisation.
fn label(q: Quantity) -> &'static str {
    match q {
        Quantity::LambdaW => "λ/W (dimensionless)",
        Quantity::LambdaHw => "λ/√(hW) (dimensionless)",
        _ => "λ/L (dimensionless)",
    }
}

/// One panel of `q` against `T` with its fit `fit` in `T`.
fn against_tension(cx: &Ctx<'_>, q: Quantity, fit: Option<&SideFit>) -> (Panel, String) {
    let all = |_: &SampleRecord| true;
    let mut p = Panel::new(
        match q {
            Quantity::LambdaHw => "λ/√(hW) against tension",
            _ => "λ/L against tension",
        },
        "T = F/(E h W) (dimensionless)",
        label(q),
        true,
        true,
    );
    let f = |s: &SampleRecord| Some((pos(s.tension)?, wavelength(q, s)?));
    let (mut layers, note) = cx.oth.layers(f, "a wavelength");
    layers.extend(cx.rib.layers(cx.inp.used, f, true, all));
    p.layers = layers;
    p.empty_note = cx.oth.empty_note("a wavelength");
    let pts: Vec<(f64, f64)> = cx.inp.used.iter().filter_map(|s| f(s)).collect();
    let (lo, hi) = x_range(&pts);
    if let Some(l) = fit
        .and_then(|s| s.fit.as_ref())
        .and_then(|fit| power_line(fit, lo, hi, "fit in T", FIT_COLOR))
    {
        p.layers.push(l);
    }
    (p, note)
}

/// λ/L and λ/√(hW) against T, each with its power law in T.
pub(super) fn lambda_vs_t(cx: &Ctx<'_>) -> Figure {
    let fits = &cx.inp.side.wavelength_vs_tension;
    let (p1, note) = against_tension(cx, Quantity::Lambda, fits.first());
    let (p2, _) = against_tension(cx, Quantity::LambdaHw, fits.get(1));
    let exps: Vec<String> = fits
        .iter()
        .map(|f| match &f.fit {
            Some(p) => format!("{}: exponent {:.3}", f.law, p.exponent),
            None => format!("{}: no fit", f.law),
        })
        .collect();
    Figure::new(
        "lambda_vs_T",
        "λ against T",
        format!(
            "Longitudinal wrinkle wavelength against the tension T (log–log), normalised by the \
             length L (the published normalisation) and by √(hW) (the classical tension-field \
             scale), one marker per ribbon, each with a power-law fit in T over all samples \
             ({}). Each ribbon lies on its own curve: T alone does not collapse the data.{note}",
            exps.join("; ")
        ),
        vec![p1, p2],
    )
}

/// One panel of `q` against ε with its fit, the NT slope and γ/2.
fn against_eps(cx: &Ctx<'_>, q: Quantity) -> (Panel, String) {
    let scan = cx.inp.scan;
    let all = |_: &SampleRecord| true;
    let mut p = Panel::new(
        match q {
            Quantity::LambdaW => "λ/W against ε",
            _ => "λ/L against ε",
        },
        EPS_LABEL,
        label(q),
        true,
        true,
    );
    let f = |s: &SampleRecord| Some((pos(eps_of(s))?, wavelength(q, s)?));
    let (mut layers, note) = cx.oth.layers(f, "a wavelength");
    layers.extend(cx.rib.layers(cx.inp.used, f, true, all));
    p.layers = layers;
    p.empty_note = cx.oth.empty_note("a wavelength");
    let pts: Vec<(f64, f64)> = cx.inp.used.iter().filter_map(|s| f(s)).collect();
    let (e_lo, e_hi) = x_range(&pts);
    if let Some(r) = scan.row(q, 0) {
        let name = q.exponent_name().replace("delta", "δ").replace("_w", "_W");
        if let Some(l) = fit_line(
            r,
            e_lo,
            e_hi,
            format!("fit: {name} = {}", ci_text(r)),
            FIT_COLOR,
        ) {
            p.layers.push(l);
        }
    }
    if let Some(l) = slope_line(&pts, NT_DELTA, "NT: 1/4".into(), NT_COLOR) {
        p.layers.push(l);
    }
    if let Some(g) = scan.row(Quantity::AlphaC, 0).and_then(|r| r.exponent) {
        if let Some(l) = slope_line(&pts, g / 2.0, format!("γ/2 = {:.3}", g / 2.0), ADJ_COLOR) {
            p.layers.push(l);
        }
    }
    (p, note)
}

/// λ/L and λ/W against ε, each with its fit, and the collapse ratios.
pub(super) fn lambda_vs_eps(cx: &Ctx<'_>) -> Figure {
    let (p1, note) = against_eps(cx, Quantity::Lambda);
    let (p2, _) = against_eps(cx, Quantity::LambdaW);
    let c = &cx.inp.side.collapse;
    let ratios: Vec<String> = c
        .rows
        .iter()
        .filter_map(|r| Some(format!("{} {:.2}", r.quantity, r.collapse_ratio?)))
        .collect();
    let merit = if ratios.is_empty() {
        String::new()
    } else {
        format!(
            " Collapse ratio (scatter about one law over scatter about a law per ribbon; 1 is a \
             perfect collapse): {}.",
            ratios.join(", ")
        )
    };
    Figure::new(
        "lambda_vs_eps",
        "λ/L and λ/W against ε",
        format!(
            "Wrinkle wavelength against ε (log–log), normalised by the length L (left, the \
             published normalisation; with L fixed and W varied it puts each width on its own \
             curve) and by the width W (right). Solid: power-law fit over all samples. Dashed \
             red: the near-threshold slope 1/4; dashed purple: γ/2 with γ fitted from α_c − 24; \
             both through the centroid of the points.{merit}{note}"
        ),
        vec![p1, p2],
    )
}
