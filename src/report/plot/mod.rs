//! The plotting toolkit of every report: panels, axes and ticks, legends,
//! markers and colours, and the PNG and SVG writers (plotters).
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

use super::ReportError;

mod ticks;

#[cfg(test)]
pub(crate) use ticks::linear_ticks;
pub(crate) use ticks::{fmt_num, log_ticks, range_of};

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FONT_FAMILY: &str = "sans-serif";

pub(crate) fn ensure_font() -> Result<(), ReportError> {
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
pub(crate) enum Shape {
    Circle,
    Triangle,
    Square,
    Diamond,
    InvTriangle,
    Pentagon,
}

pub(crate) const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
    Shape::InvTriangle,
    Shape::Pentagon,
];

/// Okabe–Ito colours (colour-blind safe), then dark grey.
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(60, 60, 60),
];
pub(crate) const GREY: RGBColor = RGBColor(120, 120, 120);

pub(crate) fn desaturate(c: RGBColor) -> RGBColor {
    let m = |v: u8| (v as f64 + 0.72 * (255.0 - v as f64)).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

#[derive(Clone, Copy)]
pub(crate) struct Marker {
    pub(crate) shape: Shape,
    pub(crate) color: RGBColor,
    pub(crate) filled: bool,
    pub(crate) size: i32,
}

pub(crate) enum Layer {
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

pub(crate) struct Panel {
    pub(crate) title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) x_log: bool,
    pub(crate) y_log: bool,
    pub(crate) layers: Vec<Layer>,
    /// Clip the automatic y range to this interval.
    pub(crate) y_clip: Option<(f64, f64)>,
    /// Shown instead of axes when the panel has no points or bars.
    pub(crate) empty_note: String,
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

impl Panel {
    pub(crate) fn new(title: &str, x_label: &str, y_label: &str, x_log: bool, y_log: bool) -> Self {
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

    pub(crate) fn xs(&self) -> impl Iterator<Item = f64> + '_ {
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

pub(crate) fn render(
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
