//! The figures of the scaling report, one function each, drawn with
//! the report's plotting toolkit.
//!
//! Conventions: every quantity is dimensionless (stresses in units of `E h`,
//! lengths in the ribbon's own `W`, `h` or `L`); power laws are drawn on
//! log–log axes; samples are coloured and shaped by ribbon (`h/W`, `W`);
//! the legend goes in the corner of the frame with the fewest points.

use std::path::Path;

use plotters::style::RGBColor;

use super::continuum::ContinuumRow;
use super::fit::PowerLawFit;
use super::scan::{Scan, ScanRow};
use super::{SampleRecord, SideFits, ThresholdFree};
use crate::report::plot::{ensure_font, render, FigureFile, Layer, Panel};
use crate::report::ReportError;

mod continuum;
mod fits;
mod groups;
mod measured;
mod wavelength;

use fits::{alpha_c_threshold_free, exponents_vs_lower_bound, thresholded_fits};
use groups::{Others, Ribbons};
use measured::{
    alpha_c_minus_24_vs_eps, alpha_c_vs_t, sigma_c_over_t_vs_eps, sigma_c_vs_wht, stress_vs_eps,
};
use wavelength::{lambda_vs_eps, lambda_vs_t};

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
    /// Why that lower bound (for the caption).
    pub(crate) threshold_why: &'static str,
    /// Threshold subtracted from `alpha_c`.
    pub(crate) alpha_0: f64,
    /// Every sample beside its infinite strip.
    pub(crate) continuum: &'a [ContinuumRow],
    /// The fits beside the scan.
    pub(crate) side: &'a SideFits,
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
        lambda_vs_t,
        lambda_vs_eps,
        sigma_c_vs_wht,
        sigma_c_over_t_vs_eps,
        stress_vs_eps,
        exponents_vs_lower_bound,
        thresholded_fits,
    ];
    let mut files = Vec::new();
    let all = figures.iter().map(|f| Some(f(&cx))).chain([
        alpha_c_threshold_free(&cx),
        continuum::alpha_c_over_continuum(&cx),
    ]);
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

/// A fitted power law drawn over `[x_lo, x_hi]`.
fn power_line(
    fit: &PowerLawFit,
    x_lo: f64,
    x_hi: f64,
    label: &str,
    color: RGBColor,
) -> Option<Layer> {
    (x_lo.is_finite() && x_hi.is_finite()).then(|| Layer::Line {
        label: Some(format!("{label}: exponent {:.3}", fit.exponent)),
        color,
        width: 2,
        dashed: false,
        pts: vec![(x_lo, fit.eval(x_lo)), (x_hi, fit.eval(x_hi))],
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

const EPS_LABEL: &str = "ε = (h/W)^2/T (dimensionless)";
const FIT_COLOR: RGBColor = RGBColor(0, 0, 0);
const NT_COLOR: RGBColor = RGBColor(200, 30, 30);
const ADJ_COLOR: RGBColor = RGBColor(110, 60, 170);
