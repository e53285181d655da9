//! The report's figures, each written as PNG and SVG with plotters.
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary
//! (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera license in
//! `assets/fonts/DejaVuSans-LICENSE.txt`), registered as plotters'
//! `sans-serif`, so no system font library is needed.
//!
//! Conventions: every quantity is dimensionless (stresses in units of `E h`,
//! lengths in the ribbon's own `W`, `h` or `L`); power laws are drawn on
//! log–log axes; samples are coloured and shaped by ribbon (`h/W`, `W`);
//! the legend goes in the corner of the frame with the fewest points.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::CoordTranslate;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::scan::{Quantity, Scan, ScanRow, NT_DELTA, NT_GAMMA};
use super::{ReportError, SampleRecord, ThresholdFree};

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FONT_FAMILY: &str = "sans-serif";

pub(super) fn ensure_font() -> Result<(), ReportError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "embedded DejaVu Sans font could not be parsed".to_string())
    })
    .clone()
    .map_err(ReportError::Plot)
}

/// One written figure.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FigureFile {
    /// File stem (`DIR/<name>.png`, `DIR/<name>.svg`).
    pub name: String,
    /// Title shown above the figure in the HTML page.
    pub title: String,
    /// What is drawn, and how.
    pub caption: String,
    /// PNG path.
    pub png: PathBuf,
    /// SVG path.
    pub svg: PathBuf,
}

/// Everything the figures draw.
pub struct FigureInput<'a> {
    /// Longitudinal samples.
    pub used: &'a [&'a SampleRecord],
    /// Samples left out of the fits for their phase: drawn grey and open in
    /// the scatter figures, so a campaign that is mostly not longitudinal
    /// still shows its data.
    pub others: &'a [&'a SampleRecord],
    /// The lower-bound scan.
    pub scan: &'a Scan,
    /// The fits with `alpha_0` free.
    pub threshold: &'a [ThresholdFree],
    /// The near-threshold boundary.
    pub nt_boundary: Option<f64>,
    /// Index into `scan.lower_bounds` of the thresholded-fit figure.
    pub threshold_index: usize,
    /// Threshold subtracted from `alpha_c`.
    pub alpha_0: f64,
}

struct PlotError(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError(e.to_string())
    }
}

type PResult = Result<(), PlotError>;

// ---------------------------------------------------------------------------
// Declarative plot description.

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Shape {
    Circle,
    Triangle,
    Square,
    Diamond,
    InvTriangle,
    Pentagon,
}

pub(super) const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
    Shape::InvTriangle,
    Shape::Pentagon,
];

/// Okabe–Ito colours (colour-blind safe), then dark grey.
pub(super) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(60, 60, 60),
];
pub(super) const GREY: RGBColor = RGBColor(120, 120, 120);

fn desaturate(c: RGBColor) -> RGBColor {
    let m = |v: u8| (v as f64 + 0.72 * (255.0 - v as f64)).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

#[derive(Clone, Copy)]
pub(super) struct Marker {
    pub(super) shape: Shape,
    pub(super) color: RGBColor,
    pub(super) filled: bool,
    pub(super) size: i32,
}

pub(super) enum Layer {
    Points {
        label: Option<String>,
        marker: Marker,
        pts: Vec<(f64, f64)>,
    },
    Line {
        label: Option<String>,
        color: RGBColor,
        width: u32,
        dashed: bool,
        pts: Vec<(f64, f64)>,
    },
    /// A note centred just above `at`.
    Text { at: (f64, f64), text: String },
    /// Vertical error bars `(x, low, high)`.
    Bars {
        color: RGBColor,
        bars: Vec<(f64, f64, f64)>,
    },
}

pub(super) struct Panel {
    pub(super) title: String,
    pub(super) x_label: String,
    pub(super) y_label: String,
    pub(super) x_log: bool,
    pub(super) y_log: bool,
    pub(super) layers: Vec<Layer>,
    /// Clip the automatic y range to this interval.
    pub(super) y_clip: Option<(f64, f64)>,
    /// Shown instead of axes when the panel has no points or bars.
    pub(super) empty_note: String,
}

/// Marker outline in pixel offsets (`None` for a circle).
fn marker_outline(m: Marker) -> Option<Vec<(i32, i32)>> {
    let s = m.size;
    Some(match m.shape {
        Shape::Circle => return None,
        Shape::Square => {
            let h = (s as f64 * 0.9) as i32;
            vec![(-h, -h), (h, -h), (h, h), (-h, h)]
        }
        Shape::Triangle => vec![(0, -s - 1), (s + 1, s), (-s - 1, s)],
        Shape::InvTriangle => vec![(0, s + 1), (s + 1, -s), (-s - 1, -s)],
        Shape::Diamond => vec![(0, -s - 2), (s + 1, 0), (0, s + 2), (-s - 1, 0)],
        Shape::Pentagon => {
            let r = s as f64 + 1.0;
            (0..5)
                .map(|k| {
                    let a = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::TAU / 5.0;
                    ((r * a.cos()).round() as i32, (r * a.sin()).round() as i32)
                })
                .collect()
        }
    })
}

fn marker_style(m: Marker) -> ShapeStyle {
    if m.filled {
        ShapeStyle::from(m.color).filled()
    } else {
        ShapeStyle::from(m.color).stroke_width(2)
    }
}

/// Draw `pts` with marker `m` (and register a legend entry if labelled).
/// Three concrete element types (circle, filled polygon, open outline),
/// because plotters' boxed elements would require a `'static` backend.
fn draw_markers<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    pts: &[(f64, f64)],
    m: Marker,
    label: Option<&str>,
) -> PResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = (f64, f64)>,
{
    let style = marker_style(m);
    match marker_outline(m) {
        None => {
            let s = m.size;
            let a = chart.draw_series(
                pts.iter()
                    .map(|&c| EmptyElement::at(c) + Circle::new((0, 0), s, style)),
            )?;
            if let Some(l) = label {
                a.label(l).legend(move |(x, y)| {
                    EmptyElement::at((x + 10, y)) + Circle::new((0, 0), s, style)
                });
            }
        }
        Some(outline) if m.filled => {
            let o = outline.clone();
            let a = chart.draw_series(
                pts.iter()
                    .map(|&c| EmptyElement::at(c) + Polygon::new(o.clone(), style)),
            )?;
            if let Some(l) = label {
                a.label(l).legend(move |(x, y)| {
                    EmptyElement::at((x + 10, y)) + Polygon::new(outline.clone(), style)
                });
            }
        }
        Some(mut outline) => {
            outline.push(outline[0]);
            let o = outline.clone();
            let a = chart.draw_series(
                pts.iter()
                    .map(|&c| EmptyElement::at(c) + PathElement::new(o.clone(), style)),
            )?;
            if let Some(l) = label {
                a.label(l).legend(move |(x, y)| {
                    EmptyElement::at((x + 10, y)) + PathElement::new(outline.clone(), style)
                });
            }
        }
    }
    Ok(())
}

/// Tick label: plain decimals for moderate magnitudes, `a×10ⁿ` otherwise.
pub(super) fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let dec = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.dec$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        let sup: String = e
            .to_string()
            .chars()
            .map(|c| match c {
                '-' => '⁻',
                '0' => '⁰',
                '1' => '¹',
                '2' => '²',
                '3' => '³',
                '4' => '⁴',
                '5' => '⁵',
                '6' => '⁶',
                '7' => '⁷',
                '8' => '⁸',
                _ => '⁹',
            })
            .collect();
        if (m.abs() - 1.0).abs() < 1e-6 {
            format!("{}10{sup}", if m < 0.0 { "-" } else { "" })
        } else {
            format!("{}×10{sup}", fmt_num(m))
        }
    }
}

/// Tick values of a log axis on `[lo, hi]`: 1-2-3-…-9 within a decade, 1-2-5
/// up to 2.5 decades, every decade up to 7, every other decade beyond, so
/// that a short range still gets several labels.
pub(super) fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return vec![];
    }
    let decades = (hi / lo).log10();
    if decades < 1.0 {
        // within a decade, evenly spaced round values read best (and do
        // not leave a narrow range with a single label)
        return linear_ticks(lo, hi, 6);
    }
    let (mantissas, step): (&[f64], i32) = if decades < 2.5 {
        (&[1.0, 2.0, 5.0], 1)
    } else if decades < 7.0 {
        (&[1.0], 1)
    } else {
        (&[1.0], 2)
    };
    let e0 = lo.log10().floor() as i32;
    let e1 = hi.log10().ceil() as i32;
    let mut out = Vec::new();
    let mut e = e0;
    while e <= e1 {
        for &m in mantissas {
            let v = m * 10f64.powi(e);
            if v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12) {
                out.push(v);
            }
        }
        e += step;
    }
    out
}

/// About `target` round values (1, 2, 2.5 or 5 times a power of ten apart)
/// in `[lo, hi]`.
pub(super) fn linear_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let raw = (hi - lo) / target.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return vec![];
    }
    let e = raw.log10().floor() as i32;
    let mag = 10f64.powi(e);
    let m = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|&m| m * mag >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0);
    // k m 10^e, dividing by 10^-e for negative e so that 0.6 is 6 / 10
    // (the nearest double), not 6 * 0.1
    let value = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * mag
        }
    };
    let mut out = Vec::new();
    let mut k = (lo / (m * mag)).ceil();
    while value(k) <= hi * (1.0 + 1e-12) {
        out.push(value(k));
        k += 1.0;
    }
    out
}

pub(super) fn range_of(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // at least a factor of two, so a single point or a tight cluster
        // still gets labelled ticks
        if hi / lo < 2.0 {
            let c = (lo * hi).sqrt();
            (lo, hi) = (c / std::f64::consts::SQRT_2, c * std::f64::consts::SQRT_2);
        }
        let span = (hi / lo).ln();
        let pad = (0.06 * span).exp();
        (lo / pad, hi * pad)
    } else {
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.06 * span, hi + 0.06 * span)
    }
}

impl Panel {
    pub(super) fn new(title: &str, x_label: &str, y_label: &str, x_log: bool, y_log: bool) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log,
            y_log,
            layers: Vec::new(),
            y_clip: None,
            empty_note: "nothing to draw".into(),
        }
    }

    /// Whether any point or bar can be drawn on these axes (reference lines
    /// alone do not count: their extent comes from the data).
    fn has_data(&self) -> bool {
        let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        self.layers.iter().any(|l| match l {
            Layer::Points { pts, .. } => pts
                .iter()
                .any(|p| ok(p.0, self.x_log) && ok(p.1, self.y_log)),
            Layer::Bars { bars, .. } => bars.iter().any(|b| ok(b.0, self.x_log)),
            _ => false,
        })
    }

    fn xs(&self) -> impl Iterator<Item = f64> + '_ {
        self.layers
            .iter()
            .flat_map(|l| -> Box<dyn Iterator<Item = f64> + '_> {
                match l {
                    Layer::Points { pts, .. } | Layer::Line { pts, .. } => {
                        Box::new(pts.iter().map(|p| p.0))
                    }
                    Layer::Bars { bars, .. } => Box::new(bars.iter().map(|b| b.0)),
                    Layer::Text { at, .. } => Box::new(std::iter::once(at.0)),
                }
            })
    }

    fn ys(&self) -> impl Iterator<Item = f64> + '_ {
        self.layers
            .iter()
            .flat_map(|l| -> Box<dyn Iterator<Item = f64> + '_> {
                match l {
                    Layer::Points { pts, .. } | Layer::Line { pts, .. } => {
                        Box::new(pts.iter().map(|p| p.1))
                    }
                    Layer::Bars { bars, .. } => Box::new(bars.iter().flat_map(|b| [b.1, b.2])),
                    Layer::Text { at, .. } => Box::new(std::iter::once(at.1)),
                }
            })
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xr = range_of(self.xs(), self.x_log);
        let mut yr = range_of(self.ys(), self.y_log);
        if let Some((lo, hi)) = self.y_clip {
            yr = (yr.0.max(lo), yr.1.min(hi));
        }
        (xr, yr)
    }

    /// The corner whose legend-sized box holds the fewest data points.
    fn legend_corner(&self, n_entries: usize, max_chars: usize) -> SeriesLabelPosition {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let norm = |v: f64, lo: f64, hi: f64, log: bool| {
            if log {
                (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
            } else {
                (v - lo) / (hi - lo)
            }
        };
        // legend size as a fraction of a ~700 x 500 px plotting area
        // (18 px per entry, ~7.5 px per character plus the glyph)
        let h = (0.036 * n_entries as f64 + 0.05).min(0.95);
        let w = ((7.5 * max_chars as f64 + 55.0) / 700.0).min(0.95);
        let corners = [
            (SeriesLabelPosition::UpperLeft, 0.0, 1.0 - h),
            (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0 - h),
            (SeriesLabelPosition::LowerRight, 1.0 - w, 0.0),
            (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
        ];
        let mut counts = [0usize; 4];
        let nx = |x: f64| norm(x, x0, x1, self.x_log);
        let ny = |y: f64| norm(y, y0, y1, self.y_log);
        // (u, v, weight) in the unit square of the frame
        let mut marks: Vec<(f64, f64, usize)> = Vec::new();
        let segment = |a: (f64, f64), b: (f64, f64), k: usize, w: usize, out: &mut Vec<_>| {
            for i in 0..=k {
                let t = i as f64 / k as f64;
                out.push((a.0 * (1.0 - t) + b.0 * t, a.1 * (1.0 - t) + b.1 * t, w));
            }
        };
        for l in &self.layers {
            match l {
                Layer::Points { pts, .. } => {
                    marks.extend(pts.iter().map(|&(x, y)| (nx(x), ny(y), 1)))
                }
                // lines weigh more than points: a legend must not hide them
                Layer::Line { pts, .. } => {
                    for w in pts.windows(2) {
                        let a = (nx(w[0].0), ny(w[0].1));
                        let b = (nx(w[1].0), ny(w[1].1));
                        segment(a, b, 40, 3, &mut marks);
                    }
                }
                Layer::Bars { bars, .. } => {
                    for &(x, lo, hi) in bars {
                        segment((nx(x), ny(lo)), (nx(x), ny(hi)), 10, 1, &mut marks);
                    }
                }
                Layer::Text { at, .. } => marks.push((nx(at.0), ny(at.1), 5)),
            }
        }
        for (u, v, wt) in marks {
            for (k, &(_, cx, cy)) in corners.iter().enumerate() {
                if u >= cx && u <= cx + w && v >= cy && v <= cy + h {
                    counts[k] += wt;
                }
            }
        }
        let best = (0..4).min_by_key(|&k| counts[k]).unwrap_or(0);
        corners[best].0.clone()
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> PResult
where
    DB::ErrorType: 'static,
{
    if !p.has_data() {
        return draw_empty(area, p);
    }
    let ((x0, x1), (y0, y1)) = p.ranges();
    let lx = || (x0..x1).log_scale().with_key_points(log_ticks(x0, x1));
    let ly = || (y0..y1).log_scale().with_key_points(log_ticks(y0, y1));
    match (p.x_log, p.y_log) {
        (true, true) => draw_in(area, p, lx(), ly()),
        (true, false) => draw_in(area, p, lx(), y0..y1),
        (false, true) => draw_in(area, p, x0..x1, ly()),
        (false, false) => draw_in(area, p, x0..x1, y0..y1),
    }
}

/// A panel without data: title, axis names and the reason in the middle of
/// an empty frame (no made-up tick values).
fn draw_empty<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> PResult
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT_FAMILY, 20))
        .margin(12)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(78)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style((FONT_FAMILY, 16))
        .draw()?;
    let style = TextStyle::from((FONT_FAMILY, 16).into_font())
        .color(&RGBColor(90, 90, 90))
        .pos(Pos::new(HPos::Center, VPos::Center));
    // split a long note over lines of about 60 characters
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in p.empty_note.split_whitespace() {
        if !cur.is_empty() && cur.chars().count() + w.chars().count() > 60 {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    lines.push(cur);
    let n = lines.len() as f64;
    chart.draw_series(lines.into_iter().enumerate().map(|(i, l)| {
        let y = 0.5 + 0.045 * ((n - 1.0) / 2.0 - i as f64);
        Text::new(l, (0.5, y), style.clone())
    }))?;
    Ok(())
}

fn draw_in<DB, X, Y>(area: &DrawingArea<DB, Shift>, p: &Panel, xr: X, yr: Y) -> PResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    // linear axes: a tick at rounding distance from 0 is 0
    let ((x0, x1), (y0, y1)) = p.ranges();
    let xspan = if p.x_log { 0.0 } else { x1 - x0 };
    let yspan = if p.y_log { 0.0 } else { y1 - y0 };
    let snap = |v: f64, span: f64| if v.abs() < 1e-9 * span { 0.0 } else { v };
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT_FAMILY, 20))
        .margin(12)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(78)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&|v| fmt_num(snap(*v, xspan)))
        .y_label_formatter(&|v| fmt_num(snap(*v, yspan)))
        .x_labels(8)
        .y_labels(8)
        .label_style((FONT_FAMILY, 14))
        .axis_desc_style((FONT_FAMILY, 16))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()?;
    let mut n_labels = 0;
    let max_chars = p
        .layers
        .iter()
        .filter_map(|l| match l {
            Layer::Points { label, .. } | Layer::Line { label, .. } => label.as_ref(),
            _ => None,
        })
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(0);
    for l in &p.layers {
        match l {
            Layer::Points { label, marker, pts } => {
                if label.is_some() {
                    n_labels += 1;
                }
                draw_markers(&mut chart, pts, *marker, label.as_deref())?;
            }
            Layer::Line {
                label,
                color,
                width,
                dashed,
                pts,
            } => {
                let style = ShapeStyle::from(*color).stroke_width(*width);
                let s = if *dashed {
                    chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 9, 6, style))?
                } else {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), style))?
                };
                if let Some(label) = label {
                    n_labels += 1;
                    let d = *dashed;
                    s.label(label.as_str()).legend(move |(x, y)| {
                        let (a, b) = if d {
                            (vec![(0, 0), (8, 0)], vec![(13, 0), (21, 0)])
                        } else {
                            (vec![(0, 0), (21, 0)], vec![(21, 0), (21, 0)])
                        };
                        EmptyElement::at((x, y))
                            + PathElement::new(a, style)
                            + PathElement::new(b, style)
                    });
                }
            }
            Layer::Text { at, text } => {
                let style = TextStyle::from((FONT_FAMILY, 14).into_font())
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Bottom));
                chart.draw_series(std::iter::once(
                    EmptyElement::at(*at) + Text::new(text.clone(), (0, -6), style),
                ))?;
            }
            Layer::Bars { color, bars } => {
                let style = ShapeStyle::from(*color).stroke_width(2);
                chart.draw_series(
                    bars.iter()
                        .map(|&(x, lo, hi)| PathElement::new(vec![(x, lo), (x, hi)], style)),
                )?;
                for end in [1, 2] {
                    chart.draw_series(bars.iter().map(|&b| {
                        let y = if end == 1 { b.1 } else { b.2 };
                        EmptyElement::at((b.0, y)) + PathElement::new(vec![(-5, 0), (5, 0)], style)
                    }))?;
                }
            }
        }
    }
    if n_labels > 0 {
        chart
            .configure_series_labels()
            .position(p.legend_corner(n_labels, max_chars))
            .margin(10)
            .legend_area_size(30)
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
    }
    Ok(())
}

pub(super) fn render(
    out_dir: &Path,
    name: &str,
    panels: &[Panel],
) -> Result<(PathBuf, PathBuf), ReportError> {
    let size = (820 * panels.len() as u32, 620);
    let png = out_dir.join(format!("{name}.png"));
    let svg = out_dir.join(format!("{name}.svg"));
    let plot = |e: PlotError| ReportError::Plot(format!("{name}: {}", e.0));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw_all(&root, panels).map_err(plot)?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw_all(&root, panels).map_err(plot)?;
    }
    Ok((png, svg))
}

fn draw_all<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, panels: &[Panel]) -> PResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p)?;
    }
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------
// The figures.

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

/// Draw every figure into `out_dir`.
pub fn write_figures(
    inp: &FigureInput<'_>,
    out_dir: &Path,
) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let used = inp.used;
    let rib = Ribbons::new(used);
    let oth = Others::new(inp.others, used.len());
    let scan = inp.scan;
    let all = |_: &SampleRecord| true;
    let mut figs = Vec::new();
    let mut emit = |name: &str, title: &str, caption: String, panels: Vec<Panel>| {
        let (png, svg) = render(out_dir, name, &panels)?;
        figs.push(FigureFile {
            name: name.into(),
            title: title.into(),
            caption,
            png,
            svg,
        });
        Ok::<(), ReportError>(())
    };

    // 1. alpha_c against T, alpha_0 = 24 line.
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
            fmt_num(inp.alpha_0)
        )),
        color: NT_COLOR,
        width: 2,
        dashed: true,
        pts: vec![(t_lo, inp.alpha_0), (t_hi, inp.alpha_0)],
    });
    emit(
        "alpha_c_vs_T",
        "α_c against T",
        "Critical confinement α_c = η²/T at the onset of longitudinal wrinkles against the \
         tension T, one marker per ribbon (h/W, W). The dashed line is the thin-ribbon \
         threshold α₀ = 24. Each ribbon lies on its own curve: T alone does not collapse the data."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 2. alpha_c - 24 against eps with the fit.
    let row0 = |q| scan.row(q, 0);
    let mut p = Panel::new(
        "Onset above threshold against ε",
        EPS_LABEL,
        "α_c − 24 (dimensionless)",
        true,
        true,
    );
    let a0 = inp.alpha_0;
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
    emit(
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
    )?;

    // 3. lambda / sqrt(hW) against T.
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
    emit(
        "lambda_over_sqrt_hw_vs_T",
        "λ/√(hW) against T",
        "Longitudinal wrinkle wavelength λ normalised by √(hW), the scale of the classical \
         tension-field estimate, against the tension T (log–log), one marker per ribbon."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 4. lambda / L against eps with fit, NT and adjusted lines.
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
    emit(
        "lambda_over_l_vs_eps",
        "λ/L against ε",
        "Wavelength over length against ε (log–log). Solid: power-law fit over all samples. \
         Dashed red: near-threshold prediction δ = 1/4; dashed purple: the adjusted exponent \
         δ = γ/2 with γ fitted from α_c − 24; both are drawn through the centroid of the \
         longitudinal points."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 5. sigma_c(0) against (W/h) T.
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
    emit(
        "sigma_c_vs_WhT",
        "σ_c(0) against (W/h)T",
        "Centreline longitudinal stress at onset, −σ_c(0) in units of E h (compressive, so \
         plotted with a minus sign), against (W/h)T (log–log), one marker per ribbon. \
         Non-compressive values cannot be shown on a log axis."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 6. -sigma_c(0)/T against eps.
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
    emit(
        "sigma_c_over_t_vs_eps",
        "−σ_c(0)/T against ε",
        "Critical centreline stress over tension against ε (log–log), with the power-law fit \
         over all samples."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 7. stress at the four confinements against eps.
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
    emit(
        "stress_vs_eps",
        "Stress at the four confinements against ε",
        "Centreline longitudinal stress σ_yy(0)/T at each recorded confinement α (colour), \
         against ε, one colour and marker shape per confinement. Open markers: the ribbon had not buckled yet (helicoid value 1 − α/24); \
         filled markers: after buckling, the residual stress. The residual-stress fit uses, for \
         each sample, the buckled point at the largest α."
            .to_string()
            + &note,
        vec![p],
    )?;

    // 8. gamma and delta against the lower bound.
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
    if let Some(nt) = inp.nt_boundary {
        let x = xpos(nt);
        p.layers.push(Layer::Line {
            label: Some(format!("nt_boundary = {}", fmt_num(nt))),
            color: GREY,
            width: 2,
            dashed: false,
            pts: vec![(x, ylo.max(-1.0)), (x, yhi.min(2.5))],
        });
    }
    emit(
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
    )?;

    // 9. the three thresholded fits.
    let k = inp.threshold_index.min(lbs.len().saturating_sub(1));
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
            inp.others.len()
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
    let why = match inp.nt_boundary {
        Some(_) => "the near-threshold boundary nt_boundary".to_string(),
        None => "the middle of the scan (nt_boundary is null)".to_string(),
    };
    emit(
        "thresholded_fits",
        "Thresholded fits",
        format!(
            "The fits of α_c − 24, λ/L and −σ_c(0)/T restricted to 1/ε > {} ({why}). Samples \
             below the bound are drawn desaturated and do not enter the fit; the line spans the \
             samples that do.",
            fmt_num(lb)
        ),
        panels,
    )?;

    // threshold-free fit is reported in the tables; draw it with figure 2's data
    let fits: Vec<(f64, &super::fit::ThresholdFit)> = inp
        .threshold
        .iter()
        .filter_map(|t| Some((t.lower_bound, t.result.as_ref().ok()?)))
        .collect();
    if !fits.is_empty() {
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
        emit(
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
        )?;
    }
    Ok(figs)
}
