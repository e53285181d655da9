//! The nine figures of the scaling report, one function each, drawn with
//! the report's plotting toolkit.
//!
//! Conventions: every quantity is dimensionless (stresses in units of `E h`,
//! lengths in the ribbon's own `W`, `h` or `L`); power laws are drawn on
//! log–log axes; samples are coloured and shaped by ribbon (`h/W`, `W`);
//! the legend goes in the corner of the frame with the fewest points.

use std::path::Path;

use plotters::style::RGBColor;

use super::fit::ThresholdFit;
use super::scan::{Quantity, Scan, ScanRow, NT_DELTA, NT_GAMMA};
use super::{SampleRecord, ThresholdFree};
use crate::report::plot::{
    desaturate, ensure_font, fmt_num, range_of, render, FigureFile, Layer, Marker, Panel, Shape,
    GREY, PALETTE, SHAPES,
};
use crate::report::ReportError;

/// Everything the figures draw.
pub(crate) struct FigureInput<'a> {
    /// Longitudinal samples.
    pub(crate) used: &'a [&'a SampleRecord],
    /// Samples left out of the fits for their phase: drawn grey and open in
    /// the scatter figures, so a campaign that is mostly not longitudinal
    /// still shows its data.
    pub(crate) others: &'a [&'a SampleRecord],
    /// The lower-bound scan.
    pub(crate) scan: &'a Scan,
    /// The fits with `alpha_0` free.
    pub(crate) threshold: &'a [ThresholdFree],
    /// The near-threshold boundary.
    pub(crate) nt_boundary: Option<f64>,
    /// Index into `scan.lower_bounds` of the thresholded-fit figure.
    pub(crate) threshold_index: usize,
    /// Threshold subtracted from `alpha_c`.
    pub(crate) alpha_0: f64,
}

/// One figure before it is drawn: its file stem, title, caption and panels.
struct Figure {
    name: &'static str,
    title: &'static str,
    caption: String,
    panels: Vec<Panel>,
}

impl Figure {
    fn new(name: &'static str, title: &'static str, caption: String, panels: Vec<Panel>) -> Self {
        Figure {
            name,
            title,
            caption,
            panels,
        }
    }
}

/// What every figure function reads: the input, and the samples grouped by
/// ribbon (fitted) and by phase (left out).
struct Ctx<'a> {
    inp: &'a FigureInput<'a>,
    rib: Ribbons,
    oth: Others<'a>,
}

/// Draw every figure into `out_dir`, in the order of the report.
pub(crate) fn write_figures(
    inp: &FigureInput<'_>,
    out_dir: &Path,
) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let cx = Ctx {
        inp,
        rib: Ribbons::new(inp.used),
        oth: Others::new(inp.others, inp.used.len()),
    };
    let figures: [fn(&Ctx<'_>) -> Figure; 9] = [
        alpha_c_vs_t,
        alpha_c_minus_24_vs_eps,
        lambda_over_sqrt_hw_vs_t,
        lambda_over_l_vs_eps,
        sigma_c_vs_wht,
        sigma_c_over_t_vs_eps,
        stress_vs_eps,
        exponents_vs_lower_bound,
        thresholded_fits,
    ];
    let mut files = Vec::new();
    let all = figures
        .iter()
        .map(|f| Some(f(&cx)))
        .chain([alpha_c_threshold_free(&cx)]);
    for fig in all.flatten() {
        let (png, svg) = render(out_dir, fig.name, &fig.panels)?;
        files.push(FigureFile {
            name: fig.name.into(),
            title: fig.title.into(),
            caption: fig.caption,
            png,
            svg,
        });
    }
    Ok(files)
}

/// Ribbons `(h/W, W, L)` in a fixed order, with their marker. `L` is named
/// in the legend only when the campaign has more than one length.
struct Ribbons {
    keys: Vec<(f64, f64, f64)>,
    several_lengths: bool,
}

fn ribbon_of(s: &SampleRecord) -> (f64, f64, f64) {
    (s.h_over_w, s.width, s.length)
}

impl Ribbons {
    fn new(used: &[&SampleRecord]) -> Self {
        let mut keys: Vec<(f64, f64, f64)> = Vec::new();
        for s in used {
            if !keys.contains(&ribbon_of(s)) {
                keys.push(ribbon_of(s));
            }
        }
        keys.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then(a.0.total_cmp(&b.0))
                .then(a.2.total_cmp(&b.2))
        });
        let several_lengths = keys.iter().any(|k| k.2 != keys[0].2);
        Ribbons {
            keys,
            several_lengths,
        }
    }

    fn marker(&self, k: usize) -> Marker {
        Marker {
            shape: SHAPES[k % SHAPES.len()],
            color: PALETTE[k % PALETTE.len()],
            filled: true,
            size: 4,
        }
    }

    fn label(&self, k: usize) -> String {
        let (h, w, l) = self.keys[k];
        let mut s = format!("h/W = {}, W = {} cm", fmt_num(h), fmt_num(w * 100.0));
        if self.several_lengths {
            s.push_str(&format!(", L = {} cm", fmt_num(l * 100.0)));
        }
        s
    }

    /// One points layer per ribbon of `f(sample)` (skipping `None`).
    fn layers(
        &self,
        used: &[&SampleRecord],
        f: impl Fn(&SampleRecord) -> Option<(f64, f64)>,
        labelled: bool,
        keep: impl Fn(&SampleRecord) -> bool,
    ) -> Vec<Layer> {
        let mut out = Vec::new();
        for k in 0..self.keys.len() {
            let mut inc = Vec::new();
            let mut exc = Vec::new();
            for s in used.iter().filter(|s| ribbon_of(s) == self.keys[k]) {
                if let Some(p) = f(s) {
                    if keep(s) {
                        inc.push(p);
                    } else {
                        exc.push(p);
                    }
                }
            }
            let m = self.marker(k);
            if !exc.is_empty() {
                out.push(Layer::Points {
                    label: None,
                    marker: Marker {
                        color: desaturate(m.color),
                        ..m
                    },
                    pts: exc,
                });
            }
            out.push(Layer::Points {
                label: labelled.then(|| self.label(k)),
                marker: m,
                pts: inc,
            });
        }
        out
    }
}

/// Samples left out of the fits for their phase, grouped by phase (sorted by
/// name): grey open markers, one shape and one legend entry per phase.
struct Others<'a> {
    phases: Vec<(String, Vec<&'a SampleRecord>)>,
    n_used: usize,
}

const OTHER_COLOR: RGBColor = RGBColor(150, 150, 150);

impl<'a> Others<'a> {
    fn new(others: &[&'a SampleRecord], n_used: usize) -> Self {
        let mut phases: Vec<(String, Vec<&'a SampleRecord>)> = Vec::new();
        for &s in others {
            match phases.iter_mut().find(|p| p.0 == s.phase) {
                Some(p) => p.1.push(s),
                None => phases.push((s.phase.clone(), vec![s])),
            }
        }
        phases.sort_by(|a, b| a.0.cmp(&b.0));
        Others { phases, n_used }
    }

    /// Layers of `f(sample)` (any number of points per sample), and the
    /// caption sentence saying how many samples of each phase are drawn.
    fn layers_multi(
        &self,
        f: impl Fn(&SampleRecord) -> Vec<(f64, f64)>,
        what: &str,
    ) -> (Vec<Layer>, String) {
        let mut layers = Vec::new();
        let mut counts = Vec::new();
        for (k, (phase, samples)) in self.phases.iter().enumerate() {
            let mut pts = Vec::new();
            let mut drawn = 0;
            for s in samples {
                let p: Vec<(f64, f64)> = f(s)
                    .into_iter()
                    .filter(|q| q.0.is_finite() && q.1.is_finite())
                    .collect();
                drawn += usize::from(!p.is_empty());
                pts.extend(p);
            }
            counts.push(format!("{phase}: {drawn} of {}", samples.len()));
            if drawn > 0 {
                layers.push(Layer::Points {
                    label: Some(format!("phase {phase}, not fitted ({drawn})")),
                    marker: Marker {
                        shape: SHAPES[k % SHAPES.len()],
                        color: OTHER_COLOR,
                        filled: false,
                        size: 4,
                    },
                    pts,
                });
            }
        }
        let note = if self.phases.is_empty() {
            String::new()
        } else {
            format!(
                " Grey open markers: samples left out of the fits for their phase, drawn when \
                 they have {what} ({}).",
                counts.join(", ")
            )
        };
        (layers, note)
    }

    fn layers(
        &self,
        f: impl Fn(&SampleRecord) -> Option<(f64, f64)>,
        what: &str,
    ) -> (Vec<Layer>, String) {
        self.layers_multi(|s| f(s).into_iter().collect(), what)
    }

    /// What an empty panel says.
    fn empty_note(&self, what: &str) -> String {
        let n_other: usize = self.phases.iter().map(|p| p.1.len()).sum();
        let phases: Vec<String> = self
            .phases
            .iter()
            .map(|(p, v)| format!("{} {p}", v.len()))
            .collect();
        let mut s = format!(
            "No sample to draw: none of the {} samples has {what}.",
            self.n_used + n_other
        );
        if n_other > 0 {
            s.push_str(&format!(
                " {} longitudinal; left out for their phase: {}.",
                self.n_used,
                phases.join(", ")
            ));
        }
        s
    }
}

fn pos(v: f64) -> Option<f64> {
    (v.is_finite() && v > 0.0).then_some(v)
}

fn eps_of(s: &SampleRecord) -> f64 {
    1.0 / s.inv_eps
}

fn fit_line(row: &ScanRow, x_lo: f64, x_hi: f64, label: String, color: RGBColor) -> Option<Layer> {
    let (p, a) = (row.exponent?, row.prefactor?);
    Some(Layer::Line {
        label: Some(label),
        color,
        width: 2,
        dashed: false,
        pts: vec![(x_lo, a * x_lo.powf(p)), (x_hi, a * x_hi.powf(p))],
    })
}

/// A line of slope `p` (log–log) through the centroid of `pts`.
fn slope_line(pts: &[(f64, f64)], p: f64, label: String, color: RGBColor) -> Option<Layer> {
    let pts: Vec<(f64, f64)> = pts
        .iter()
        .filter(|q| pos(q.0).is_some() && pos(q.1).is_some())
        .map(|q| (q.0.ln(), q.1.ln()))
        .collect();
    if pts.is_empty() || !p.is_finite() {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|q| q.0).sum::<f64>() / n,
        pts.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
            (a.min(q.0), b.max(q.0))
        });
    Some(Layer::Line {
        label: Some(label),
        color,
        width: 2,
        dashed: true,
        pts: [lo, hi]
            .iter()
            .map(|&x| (x.exp(), (my + p * (x - mx)).exp()))
            .collect(),
    })
}

fn ci_text(r: &ScanRow) -> String {
    match (r.exponent, r.interval()) {
        (Some(e), Some((lo, hi))) => format!("{e:.3} [{lo:.3}, {hi:.3}]"),
        (Some(e), None) => format!("{e:.3}"),
        _ => "no fit".into(),
    }
}

fn x_range(pts: &[(f64, f64)]) -> (f64, f64) {
    pts.iter()
        .filter(|p| p.0 > 0.0 && p.0.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        })
}

const EPS_LABEL: &str = "ε = (h/W)²/T (dimensionless)";
const FIT_COLOR: RGBColor = RGBColor(0, 0, 0);
const NT_COLOR: RGBColor = RGBColor(200, 30, 30);
const ADJ_COLOR: RGBColor = RGBColor(110, 60, 170);

/// α_c against T with the threshold α₀.
fn alpha_c_vs_t(cx: &Ctx<'_>) -> Figure {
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
            "α₀ = {} (helicoid centre turns compressive)",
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
fn alpha_c_minus_24_vs_eps(cx: &Ctx<'_>) -> Figure {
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

/// λ/√(hW) against T.
fn lambda_over_sqrt_hw_vs_t(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let all = |_: &SampleRecord| true;
    let mut p = Panel::new(
        "Wavelength against tension (older normalisation)",
        "T = F/(E h W) (dimensionless)",
        "λ/√(hW) (dimensionless)",
        true,
        true,
    );
    let f = |s: &SampleRecord| {
        let lam = s.lambda_over_l? * s.length;
        let h = s.h_over_w * s.width;
        Some((pos(s.tension)?, pos(lam / (h * s.width).sqrt())?))
    };
    let (mut layers, note) = oth.layers(f, "a wavelength");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("a wavelength");
    Figure::new(
        "lambda_over_sqrt_hw_vs_T",
        "λ/√(hW) against T",
        "Longitudinal wrinkle wavelength λ normalised by √(hW), the scale of the classical \
         tension-field estimate, against the tension T (log–log), one marker per ribbon."
            .to_string()
            + &note,
        vec![p],
    )
}

/// λ/L against ε with its fit, the near-threshold and the adjusted slopes.
fn lambda_over_l_vs_eps(cx: &Ctx<'_>) -> Figure {
    let scan = cx.inp.scan;
    let used = cx.inp.used;
    let rib = &cx.rib;
    let oth = &cx.oth;
    let all = |_: &SampleRecord| true;
    let row0 = |q| scan.row(q, 0);
    let mut p = Panel::new(
        "Wavelength against ε",
        EPS_LABEL,
        "λ/L (dimensionless)",
        true,
        true,
    );
    let f = |s: &SampleRecord| Some((pos(eps_of(s))?, pos(s.lambda_over_l?)?));
    let (mut layers, note) = oth.layers(f, "a wavelength");
    layers.extend(rib.layers(used, f, true, all));
    p.layers = layers;
    p.empty_note = oth.empty_note("a wavelength");
    let pts_l: Vec<(f64, f64)> = used
        .iter()
        .filter_map(|s| Some((eps_of(s), pos(s.lambda_over_l?)?)))
        .collect();
    let (e_lo, e_hi) = x_range(&pts_l);
    if let Some(r) = row0(Quantity::Lambda) {
        if let Some(l) = fit_line(r, e_lo, e_hi, format!("fit: δ = {}", ci_text(r)), FIT_COLOR) {
            p.layers.push(l);
        }
    }
    if let Some(l) = slope_line(&pts_l, NT_DELTA, "NT: δ = 1/4".into(), NT_COLOR) {
        p.layers.push(l);
    }
    let gamma0 = row0(Quantity::AlphaC).and_then(|r| r.exponent);
    if let Some(g) = gamma0 {
        if let Some(l) = slope_line(
            &pts_l,
            g / 2.0,
            format!("adjusted: δ = γ/2 = {:.3}", g / 2.0),
            ADJ_COLOR,
        ) {
            p.layers.push(l);
        }
    }
    Figure::new(
        "lambda_over_l_vs_eps",
        "λ/L against ε",
        "Wavelength over length against ε (log–log). Solid: power-law fit over all samples. \
         Dashed red: near-threshold prediction δ = 1/4; dashed purple: the adjusted exponent \
         δ = γ/2 with γ fitted from α_c − 24; both are drawn through the centroid of the \
         longitudinal points."
            .to_string()
            + &note,
        vec![p],
    )
}

/// −σ_c(0) against (W/h)T.
fn sigma_c_vs_wht(cx: &Ctx<'_>) -> Figure {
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
fn sigma_c_over_t_vs_eps(cx: &Ctx<'_>) -> Figure {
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
    Figure::new(
        "sigma_c_over_t_vs_eps",
        "−σ_c(0)/T against ε",
        "Critical centreline stress over tension against ε (log–log), with the power-law fit \
         over all samples."
            .to_string()
            + &note,
        vec![p],
    )
}

/// The centreline stress at every recorded confinement against ε.
fn stress_vs_eps(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let oth = &cx.oth;
    let mut alphas: Vec<f64> = used
        .iter()
        .flat_map(|s| s.stress.iter().map(|p| p.alpha))
        .filter(|a| a.is_finite())
        .collect();
    alphas.sort_by(|a, b| a.total_cmp(b));
    alphas.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1.0));
    let mut p = Panel::new(
        "Centreline stress at the recorded confinements",
        EPS_LABEL,
        "σ_yy(0)/T (dimensionless)",
        true,
        false,
    );
    let many = alphas.len() > PALETTE.len();
    // left-out samples first (underneath): light grey, open before
    // buckling and filled after, like the others, one shape per phase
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
            p.layers.push(Layer::Points {
                label: (!buckled && drawn > 0)
                    .then(|| format!("phase {phase}, not fitted ({drawn})")),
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
    let note = if counts.is_empty() {
        String::new()
    } else {
        format!(
            " Light grey markers (open and filled as above): samples left out of the fits for \
             their phase, at every recorded confinement ({}).",
            counts.join(", ")
        )
    };
    p.empty_note = oth.empty_note("a recorded stress point");
    for (k, &a) in alphas.iter().enumerate() {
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
                        .filter(move |q| {
                            q.buckled == buckled && (q.alpha - a).abs() <= 1e-9 * a.abs().max(1.0)
                        })
                        .map(move |q| (eps_of(s), q.sigma0_over_t))
                })
                .filter(|q| q.1.is_finite())
                .collect();
            p.layers.push(Layer::Points {
                label: (buckled && !many).then(|| format!("α = {}", fmt_num(a))),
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
    Figure::new(
        "stress_vs_eps",
        "Stress at the four confinements against ε",
        "Centreline longitudinal stress σ_yy(0)/T at each recorded confinement α (colour), \
         against ε, one colour and marker shape per confinement. Open markers: the ribbon had not buckled yet (helicoid value 1 − α/24); \
         filled markers: after buckling, the residual stress. The residual-stress fit uses, for \
         each sample, the buckled point at the largest α."
            .to_string()
            + &note,
        vec![p],
    )
}

/// γ and δ against the lower bound of 1/ε.
fn exponents_vs_lower_bound(cx: &Ctx<'_>) -> Figure {
    let used = cx.inp.used;
    let scan = cx.inp.scan;
    let lbs = &scan.lower_bounds;
    let first_pos = lbs.iter().copied().find(|&v| v > 0.0).unwrap_or(1.0);
    let zero_at = first_pos / 1.6;
    let xpos = |lb: f64| if lb > 0.0 { lb } else { zero_at };
    let mut p = Panel::new(
        "Exponents against the lower bound of 1/ε",
        "(1/ε)_lb: fits use 1/ε > (1/ε)_lb (dimensionless)",
        "exponent (dimensionless)",
        true,
        false,
    );
    for (q, color, shift, name) in [
        (Quantity::AlphaC, PALETTE[0], 1.0, "γ (α_c − 24)"),
        (Quantity::Lambda, PALETTE[5], 1.06, "δ (λ/L)"),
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
    let top0 = [Quantity::AlphaC, Quantity::Lambda]
        .iter()
        .filter_map(|&q| scan.row(q, 0))
        .filter_map(|r| r.ci95_high.or(r.exponent))
        .fold(f64::NEG_INFINITY, f64::max);
    if top0.is_finite() {
        p.layers.push(Layer::Text {
            at: (zero_at * 1.03, top0),
            text: "lb = 0".into(),
        });
    }
    let (ylo, yhi) = range_of(vals.into_iter().chain([top0 + 0.05]), false);
    p.y_clip = Some((ylo.max(-1.0), yhi.min(2.5)));
    if let Some(nt) = cx.inp.nt_boundary {
        let x = xpos(nt);
        p.layers.push(Layer::Line {
            label: Some(format!("nt_boundary = {}", fmt_num(nt))),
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
            "Fitted exponents γ (α_c − 24 ~ ε^γ) and δ (λ/L ~ ε^δ) using only the samples with \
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
fn thresholded_fits(cx: &Ctx<'_>) -> Figure {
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
            Quantity::Lambda,
            "λ/L ~ ε^δ",
            "λ/L (dimensionless)",
            |s, _| pos(s.lambda_over_l?),
            "δ",
        ),
        (
            Quantity::SigmaC,
            "−σ_c(0)/T ~ ε^γ′",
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
    let why = match cx.inp.nt_boundary {
        Some(_) => "the near-threshold boundary nt_boundary".to_string(),
        None => "the middle of the scan (nt_boundary is null)".to_string(),
    };
    Figure::new(
        "thresholded_fits",
        "Thresholded fits",
        format!(
            "The fits of α_c − 24, λ/L and −σ_c(0)/T restricted to 1/ε > {} ({why}). Samples \
             below the bound are drawn desaturated and do not enter the fit; the line spans the \
             samples that do.",
            fmt_num(lb)
        ),
        panels,
    )
}

/// α_c against ε^γ with α₀ free, one panel per fit (none when no fit succeeded).
fn alpha_c_threshold_free(cx: &Ctx<'_>) -> Option<Figure> {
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
            &format!("ε^{g:.3} (dimensionless)"),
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
            label: Some(format!("fit: α₀ + A ε^γ, α₀ = {:.3}", t.alpha_0)),
            color: FIT_COLOR,
            width: 2,
            dashed: false,
            pts: vec![(0.0, t.alpha_0), (x_hi, t.alpha_0 + t.amplitude * x_hi)],
        });
        p.layers.push(Layer::Line {
            label: Some(format!("α₀ = {}", fmt_num(a0))),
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
                label: Some(format!("α₀ with 95 % interval [{lo:.3}, {hi:.3}]")),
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
