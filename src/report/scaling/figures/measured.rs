//! Figures 1 to 7: the measured onset, wavelength and stresses against the
//! tension or `eps`, with the fits over all samples.

use super::groups::{Others, OTHER_COLOR};
use super::{
    ci_text, eps_of, fit_line, pos, slope_line, x_range, Ctx, Figure, ADJ_COLOR, EPS_LABEL,
    FIT_COLOR, NT_COLOR,
};
use crate::report::plot::{
    escape, fmt_num, range_of, Layer, Marker, Panel, Shape, GREY, PALETTE, SHAPES,
};
use crate::report::scaling::scan::{Confinement, Quantity, NT_GAMMA};
use crate::report::scaling::SampleRecord;

/// α_c against T with the threshold α₀.
pub(super) fn alpha_c_vs_t(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let all = |_: &SampleRecord| true;
    let mut p = Panel::new(
        "Onset against tension (older normalisation)",
        "T = F/(E h W) (dimensionless)",
        "α_c (dimensionless)",
        true,
        false,
    );
    let f = |s: &SampleRecord| Some((pos(s.tension)?, s.alpha_c?));
    let (mut layers, note) = oth.layers(f, "an α_c");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("an α_c");
    let (t_lo, t_hi) = range_of(p.xs(), true);
    p.layers.push(Layer::Line {
        label: Some(format!(
            "α_0 = {} (helicoid centre turns compressive)",
            fmt_num(cx.inp.alpha_0)
        )),
        color: NT_COLOR,
        width: 2,
        dashed: true,
        pts: vec![(t_lo, cx.inp.alpha_0), (t_hi, cx.inp.alpha_0)],
    });
    Figure::new(
        "alpha_c_vs_T",
        "α_c against T",
        "Critical confinement α_c = η²/T at the onset of longitudinal wrinkles against the \
         tension T, one marker per ribbon (h/W, W). The dashed line is the thin-ribbon \
         threshold α₀ = 24. Each ribbon lies on its own curve: T alone does not collapse the data."
            .to_string()
            + &note,
        vec![p],
    )
}

/// α_c − α₀ against ε with its fit and the near-threshold slope.
pub(super) fn alpha_c_minus_24_vs_eps(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let scan = cx.inp.scan;
    let all = |_: &SampleRecord| true;
    let row0 = |q| scan.row(q, 0);
    let mut p = Panel::new(
        "Onset above threshold against ε",
        EPS_LABEL,
        "α_c − 24 (dimensionless)",
        true,
        true,
    );
    let a0 = cx.inp.alpha_0;
    let f = |s: &SampleRecord| Some((pos(eps_of(s))?, pos(s.alpha_c? - a0)?));
    let (mut layers, note) = oth.layers(f, "an α_c above 24");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("an α_c above 24");
    let pts_a: Vec<(f64, f64)> = used
        .iter()
        .filter_map(|s| Some((eps_of(s), pos(s.alpha_c? - a0)?)))
        .collect();
    let (e_lo, e_hi) = x_range(&pts_a);
    if let Some(r) = row0(Quantity::AlphaC) {
        if let Some(l) = fit_line(r, e_lo, e_hi, format!("fit: γ = {}", ci_text(r)), FIT_COLOR) {
            p.layers.push(l);
        }
    }
    if let Some(l) = slope_line(&pts_a, NT_GAMMA, "NT: γ = 1/2".into(), NT_COLOR) {
        p.layers.push(l);
    }
    Figure::new(
        "alpha_c_minus_24_vs_eps",
        "α_c − 24 against ε",
        format!(
            "α_c − {} against the inverse bendability ε = (h/W)²/T (log–log), all longitudinal \
             samples. Solid: least-squares power-law fit over all samples (exponent with its \
             bootstrap 95 % interval). Dashed: the near-threshold slope 1/2 through the centroid \
             of the points (in log–log). Samples with α_c ≤ 24 cannot be shown on a log axis.{note}",
            fmt_num(a0)
        ),
        vec![p],
    )
}

/// −σ_c(0) against (W/h)T.
pub(super) fn sigma_c_vs_wht(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let all = |_: &SampleRecord| true;
    let mut p = Panel::new(
        "Critical stress against (W/h)T (older normalisation)",
        "(W/h) T (dimensionless)",
        "−σ_c(0)/(E h) (dimensionless)",
        true,
        true,
    );
    let f = |s: &SampleRecord| {
        Some((
            pos(s.tension / s.h_over_w)?,
            pos(-s.sigma_c_over_t? * s.tension)?,
        ))
    };
    let (mut layers, note) = oth.layers(f, "a compressive σ_c");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("a compressive σ_c");
    Figure::new(
        "sigma_c_vs_WhT",
        "σ_c(0) against (W/h)T",
        "Centreline longitudinal stress at onset, −σ_c(0) in units of E h (compressive, so \
         plotted with a minus sign), against (W/h)T (log–log), one marker per ribbon. \
         Non-compressive values cannot be shown on a log axis."
            .to_string()
            + &note,
        vec![p],
    )
}

/// −σ_c(0)/T against ε with its fit.
pub(super) fn sigma_c_over_t_vs_eps(cx: &Ctx<'_>) -> Figure {
    let scan = cx.inp.scan;
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let all = |_: &SampleRecord| true;
    let row0 = |q| scan.row(q, 0);
    let mut p = Panel::new(
        "Critical stress against ε",
        EPS_LABEL,
        "−σ_c(0)/T (dimensionless)",
        true,
        true,
    );
    let f = |s: &SampleRecord| Some((pos(eps_of(s))?, pos(-s.sigma_c_over_t?)?));
    let (mut layers, note) = oth.layers(f, "a compressive σ_c");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("a compressive σ_c");
    let pts_s: Vec<(f64, f64)> = used
        .iter()
        .filter_map(|s| Some((eps_of(s), pos(-s.sigma_c_over_t?)?)))
        .collect();
    let (e_lo, e_hi) = x_range(&pts_s);
    if let Some(r) = row0(Quantity::SigmaC) {
        if let Some(l) = fit_line(
            r,
            e_lo,
            e_hi,
            format!("fit: γ′ = {}", ci_text(r)),
            FIT_COLOR,
        ) {
            p.layers.push(l);
        }
    }
    // The helicoid's centre stress 1 - alpha/24 at the onset: the onset
    // fit A eps^gamma, divided by 24, predicts this law outright.
    if let Some(r) = row0(Quantity::AlphaC) {
        let mut from_onset = r.clone();
        from_onset.prefactor = r.prefactor.map(|a| a / cx.inp.alpha_0);
        let label = format!("onset fit / 24: γ = {}", ci_text(r));
        if let Some(mut l) = fit_line(&from_onset, e_lo, e_hi, label, ADJ_COLOR) {
            if let crate::report::plot::Layer::Line { dashed, .. } = &mut l {
                *dashed = true;
            }
            p.layers.push(l);
        }
    }
    Figure::new(
        "sigma_c_over_t_vs_eps",
        "−σ_c(0)/T against ε",
        "Critical centreline stress over tension against ε (log–log), with the power-law fit \
         over all samples (solid) and, dashed, the law the onset fit implies if the centre \
         stress at onset is the helicoid's, σ_c(0)/T = 1 − α_c/24: (α_c − 24)/24 = (A/24) ε^γ. \
         The two agree where the centre is still on the helicoid at onset."
            .to_string()
            + &note,
        vec![p],
    )
}

/// The centreline stress at every recorded confinement against ε.
pub(super) fn stress_vs_eps(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let confinements = Confinement::distinct(used.iter().flat_map(|s| s.stress.iter()));
    let mut p = Panel::new(
        "Centreline stress at the recorded confinements",
        EPS_LABEL,
        "σ_{yy}(0)/T (dimensionless)",
        true,
        false,
    );
    let note = left_out_stress(&cx.oth, &mut p.layers);
    p.empty_note = cx.oth.empty_note("a recorded stress point");
    stress_by_confinement(used, &confinements, &mut p.layers);
    for (filled, text) in [
        (false, "open: before buckling"),
        (true, "filled: after (residual)"),
    ] {
        p.layers.push(Layer::Points {
            label: Some(text.into()),
            marker: Marker {
                shape: Shape::Circle,
                color: PALETTE[6],
                filled,
                size: 4,
            },
            pts: vec![],
        });
    }
    let residual = residual_panel(cx, &confinements);
    Figure::new(
        "stress_vs_eps",
        "Stress at the recorded confinements against ε",
        "Left: centreline longitudinal stress σ_yy(0)/T at each recorded confinement α \
         (colour), against ε, one colour and marker shape per confinement. Open markers: the \
         ribbon had not buckled yet (helicoid value 1 − α/24); filled markers: after buckling, \
         the residual stress. Right: −σ_res(0)/T of every buckled point (log–log), with the \
         fit over all of them (one point per sample and confinement)."
            .to_string()
            + &note,
        vec![p, residual],
    )
}

/// −σ_res/T of every buckled point against ε, one colour per confinement,
/// with the pooled fit.
fn residual_panel(cx: &Ctx<'_>, confinements: &[Confinement]) -> Panel {
    let mut p = Panel::new(
        "Residual stress after buckling",
        EPS_LABEL,
        "−σ_{res}(0)/T (dimensionless)",
        true,
        true,
    );
    let mut layers = Vec::new();
    stress_by_confinement(cx.inp.used, confinements, &mut layers);
    for l in layers.iter_mut() {
        if let Layer::Points { pts, marker, .. } = l {
            if !marker.filled {
                pts.clear();
            }
            pts.retain_mut(|q| {
                q.1 = -q.1;
                q.1 > 0.0
            });
        }
    }
    p.layers = layers;
    let pts: Vec<(f64, f64)> = p
        .layers
        .iter()
        .flat_map(|l| match l {
            Layer::Points { pts, .. } => pts.clone(),
            _ => Vec::new(),
        })
        .collect();
    let (lo, hi) = x_range(&pts);
    if let Some(r) = cx.inp.scan.row(Quantity::SigmaRes, 0) {
        let label = format!("fit: γ′_{{res}} = {} (n = {})", ci_text(r), r.n);
        if let Some(l) = fit_line(r, lo, hi, label, FIT_COLOR) {
            p.layers.push(l);
        }
    }
    p.empty_note = "no buckled stress point".into();
    p
}

/// The left-out samples' stress points, drawn first (underneath): light
/// grey, open before buckling and filled after, one shape per phase; returns
/// the caption's sentence on them.
fn left_out_stress(oth: &Others<'_>, layers: &mut Vec<Layer>) -> String {
    let mut counts = Vec::new();
    for (k, (phase, samples)) in oth.phases.iter().enumerate() {
        let drawn = samples
            .iter()
            .filter(|s| {
                pos(eps_of(s)).is_some() && s.stress.iter().any(|q| q.sigma0_over_t.is_finite())
            })
            .count();
        counts.push(format!("{phase}: {drawn} of {}", samples.len()));
        for buckled in [false, true] {
            let pts: Vec<(f64, f64)> = samples
                .iter()
                .filter(|s| pos(eps_of(s)).is_some())
                .flat_map(|s| {
                    s.stress
                        .iter()
                        .filter(move |q| q.buckled == buckled && q.sigma0_over_t.is_finite())
                        .map(move |q| (eps_of(s), q.sigma0_over_t))
                })
                .collect();
            if pts.is_empty() && buckled {
                continue;
            }
            layers.push(Layer::Points {
                label: (!buckled && drawn > 0)
                    .then(|| format!("phase {}, not fitted ({drawn})", escape(phase))),
                marker: Marker {
                    shape: SHAPES[k % SHAPES.len()],
                    color: OTHER_COLOR,
                    filled: buckled,
                    size: 4,
                },
                pts,
            });
        }
    }
    if counts.is_empty() {
        String::new()
    } else {
        format!(
            " Light grey markers (open and filled as above): samples left out of the fits for \
             their phase, at every recorded confinement ({}).",
            counts.join(", ")
        )
    }
}

/// The fitted samples' stress points, one colour and shape per recorded
/// confinement (grey, unlabelled, when there are more than the palette).
fn stress_by_confinement(
    used: &[&SampleRecord],
    confinements: &[Confinement],
    layers: &mut Vec<Layer>,
) {
    let many = confinements.len() > PALETTE.len();
    for (k, &c) in confinements.iter().enumerate() {
        let color = if many {
            GREY
        } else {
            PALETTE[k % PALETTE.len()]
        };
        for buckled in [false, true] {
            let pts: Vec<(f64, f64)> = used
                .iter()
                .flat_map(|s| {
                    s.stress
                        .iter()
                        .filter(move |q| q.buckled == buckled && c.holds(q))
                        .map(move |q| (eps_of(s), q.sigma0_over_t))
                })
                .filter(|q| q.1.is_finite())
                .collect();
            layers.push(Layer::Points {
                label: (buckled && !many).then(|| match c {
                    Confinement::Fixed(a) => format!("α = {}", fmt_num(a)),
                    Confinement::OnsetRatio(m) => format!("α = {} α_c", fmt_num(m)),
                }),
                marker: Marker {
                    shape: SHAPES[k % SHAPES.len()],
                    color,
                    filled: buckled,
                    size: 4,
                },
                pts,
            });
        }
    }
}
