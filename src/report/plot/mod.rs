//! The plotting toolkit of every report: panels, axes and ticks, legends,
//! markers and colours, and the PNG and SVG writers (plotters).
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary
//! (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera license in
//! `assets/fonts/DejaVuSans-LICENSE.txt`), registered with plotters, so
//! no system font library is needed. Every text of a figure is markup with
//! real subscripts and superscripts (`α_c`, `ε^{γ'}`: [`text`]); [`draw`]
//! lays a panel out and draws it in either backend, the PNG supersampled
//! and averaged down so that its lines are anti-aliased ([`raster`]).
//!
//! Conventions: every quantity is dimensionless (stresses in units of `E h`,
//! lengths in the ribbon's own `W`, `h` or `L`); power laws are drawn on
//! log–log axes; samples are coloured and shaped by ribbon (`h/W`, `W`);
//! the legend goes in the corner of the frame with the fewest points;
//! every axis, log or linear, has the one tick style of [`ticks`].

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use super::ReportError;

mod draw;
mod raster;
mod text;
mod ticks;

use draw::{draw_all, Ink};
pub(crate) use text::escape;
use text::Flavor;
pub(crate) use ticks::{fmt_num, range_of};
#[cfg(test)]
pub(crate) use ticks::{linear_ticks, log_ticks};

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// The name plotters finds the embedded font by, which is also the SVG's
/// `font-family`: DejaVu Sans where the viewer has it (the runs of a label
/// are placed for its metrics, [`text`]), else its own sans-serif.
const FONT_FAMILY: &str = "DejaVu Sans, sans-serif";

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

/// What a panel draws; labels (legend entries) are markup ([`text`]).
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
    /// A note (markup) centred just above `at`.
    Text { at: (f64, f64), text: String },
    /// Vertical error bars `(x, low, high)`.
    Bars {
        color: RGBColor,
        bars: Vec<(f64, f64, f64)>,
    },
}

/// One panel of a figure; its title, axis names and note are markup
/// ([`text`]).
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
        self.layers.iter().any(|l| match l {
            Layer::Points { pts, .. } => pts.iter().any(|&p| self.placeable(p)),
            Layer::Bars { bars, .. } => bars
                .iter()
                .any(|b| b.0.is_finite() && (!self.x_log || b.0 > 0.0)),
            _ => false,
        })
    }

    /// Whether a point has a place on these axes (finite, and positive on
    /// a log axis).
    fn placeable(&self, (x, y): (f64, f64)) -> bool {
        let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        ok(x, self.x_log) && ok(y, self.y_log)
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

    /// The corner whose legend-sized box (`w` by `h`, fractions of the
    /// plotting area) holds the fewest data points; a note at a point
    /// reaches `note_h` above it.
    fn legend_corner(&self, w: f64, h: f64, note_h: f64) -> Corner {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let norm = |v: f64, lo: f64, hi: f64, log: bool| {
            if log {
                (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
            } else {
                (v - lo) / (hi - lo)
            }
        };
        let (w, h) = (w.min(0.95), h.min(0.95));
        let corners = [
            (Corner::UpperLeft, 0.0, 1.0 - h),
            (Corner::UpperRight, 1.0 - w, 1.0 - h),
            (Corner::LowerRight, 1.0 - w, 0.0),
            (Corner::LowerLeft, 0.0, 0.0),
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
                Layer::Text { at, .. } => {
                    let (u, v) = (nx(at.0), ny(at.1));
                    marks.extend([(u, v, 5), (u, v + note_h, 5)]);
                }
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
        corners[best].0
    }
}

/// A corner of the plotting area, where a legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Corner {
    UpperLeft,
    UpperRight,
    LowerRight,
    LowerLeft,
}

impl Corner {
    /// Top-left of a box of size `size` placed `inset` pixels inside this
    /// corner of an area of size `area`.
    fn place(self, size: (i32, i32), area: (i32, i32), inset: i32) -> (i32, i32) {
        let left = matches!(self, Corner::UpperLeft | Corner::LowerLeft);
        let upper = matches!(self, Corner::UpperLeft | Corner::UpperRight);
        (
            if left { inset } else { area.0 - size.0 - inset },
            if upper {
                inset
            } else {
                area.1 - size.1 - inset
            },
        )
    }
}

/// Write `panels` side by side as `DIR/<name>.png` (anti-aliased,
/// [`raster`]) and `DIR/<name>.svg`.
pub(crate) fn render(
    out_dir: &Path,
    name: &str,
    panels: &[Panel],
) -> Result<(PathBuf, PathBuf), ReportError> {
    let size = (820 * panels.len() as u32, 620);
    let png = out_dir.join(format!("{name}.png"));
    let svg = out_dir.join(format!("{name}.svg"));
    let plot = |e: PlotError| ReportError::Plot(format!("{name}: {}", e.0));
    let ink = Ink {
        scale: raster::SUPERSAMPLE,
        flavor: Flavor::Bitmap,
    };
    raster::write_png(&png, size, |root| draw_all(root, panels, ink)).map_err(plot)?;
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        let ink = Ink {
            scale: 1,
            flavor: Flavor::Svg,
        };
        draw_all(&root, panels, ink).map_err(plot)?;
    }
    Ok((png, svg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_goes_where_the_points_are_not() {
        let mut p = Panel::new("t", "x", "y", false, false);
        // a diagonal from the upper left to the lower right
        p.layers.push(Layer::Points {
            label: Some("a".into()),
            marker: Marker {
                shape: Shape::Circle,
                color: GREY,
                filled: true,
                size: 4,
            },
            pts: (0..=20).map(|k| (k as f64, 20.0 - k as f64)).collect(),
        });
        let c = p.legend_corner(0.3, 0.2, 0.0);
        assert!(matches!(c, Corner::UpperRight | Corner::LowerLeft), "{c:?}");
        assert_eq!(Corner::UpperLeft.place((10, 5), (100, 50), 5), (5, 5));
        assert_eq!(Corner::LowerRight.place((10, 5), (100, 50), 5), (85, 40));
    }
}
