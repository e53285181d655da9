//! Drawing a [`Panel`]: title, frame and ticks, layers, axis names and
//! legend, at `Ink::scale` pixels per pixel of the figure and with the text
//! of one backend ([`Flavor`]).
//!
//! The layout is plotters' own (`ChartBuilder` margins, label areas,
//! title band and legend box), but every text is drawn by [`Label`], so
//! titles, axis names and legend entries are markup; the y axis' name runs
//! upwards along its rotated baseline.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::text::{wrap, Dir, Flavor, Label};
use super::ticks::{tick_labeler, ticked, ticks};
use super::{Layer, Marker, PResult, Panel, PlotError, Shape, FONT_FAMILY};

/// How one backend is drawn: `scale` of its pixels per pixel of the
/// figure, and how it sets text.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ink {
    pub(super) scale: u32,
    pub(super) flavor: Flavor,
}

impl Ink {
    fn px(self, v: i32) -> i32 {
        v * self.scale as i32
    }

    fn stroke(self, width: u32) -> u32 {
        width * self.scale
    }

    fn font(self, size: f64) -> f64 {
        size * self.scale as f64
    }

    fn label(self, markup: &str, size: f64) -> Label {
        Label::new(markup, self.font(size), self.flavor)
    }
}

// Sizes in pixels of the figure.
const TITLE_SIZE: f64 = 20.0;
/// Axis names and the note of an empty panel.
const NAME_SIZE: f64 = 16.0;
/// Tick labels, legend entries and notes at points.
const SMALL_SIZE: f64 = 14.0;
const MARGIN: i32 = 12;
const MARGIN_RIGHT: i32 = 24;
const TITLE_PAD: i32 = 5;
const X_LABEL_AREA: i32 = 52;
const Y_LABEL_AREA: i32 = 78;
const TICK_MARK: i32 = 5;
/// Gap between a note and its point.
const NOTE_RISE: i32 = 6;
const LEGEND_INSET: i32 = 5;
const MESH: RGBColor = RGBColor(225, 225, 225);
const NOTE_COLOR: RGBColor = RGBColor(90, 90, 90);
const LEGEND_BORDER: RGBColor = RGBColor(160, 160, 160);

/// The panels side by side on `root`.
pub(super) fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    ink: Ink,
) -> PResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p, ink)?;
    }
    root.present()?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel, ink: Ink) -> PResult
where
    DB::ErrorType: 'static,
{
    let body = titled(area, p, ink)?;
    if !p.has_data() {
        return draw_empty(&body, p, ink);
    }
    // every axis, log or linear, with the ticks of plot::ticks
    let ((x0, x1), (y0, y1)) = p.ranges();
    let (xt, yt) = (ticks(x0, x1, p.x_log), ticks(y0, y1, p.y_log));
    let t = (&xt[..], &yt[..]);
    match (p.x_log, p.y_log) {
        (true, true) => {
            let (x, y) = (
                ticked((x0..x1).log_scale(), &xt),
                ticked((y0..y1).log_scale(), &yt),
            );
            draw_in(&body, p, ink, t, x, y)
        }
        (true, false) => {
            let (x, y) = (ticked((x0..x1).log_scale(), &xt), ticked(y0..y1, &yt));
            draw_in(&body, p, ink, t, x, y)
        }
        (false, true) => {
            let (x, y) = (ticked(x0..x1, &xt), ticked((y0..y1).log_scale(), &yt));
            draw_in(&body, p, ink, t, x, y)
        }
        (false, false) => {
            let (x, y) = (ticked(x0..x1, &xt), ticked(y0..y1, &yt));
            draw_in(&body, p, ink, t, x, y)
        }
    }
}

/// The title centred in a band at the top of `area` (inside the margins,
/// as plotters' caption); returns the area below it.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    ink: Ink,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    let m = ink.px(MARGIN);
    let inner = area.margin(m, m, m, ink.px(MARGIN_RIGHT));
    let title = ink.label(&p.title, TITLE_SIZE);
    let pad = ink.px(TITLE_PAD);
    let (w, _) = inner.dim_in_pixel();
    let top = Pos::new(HPos::Center, VPos::Top);
    title.draw(&inner, (w as i32 / 2, pad), top, Dir::Right, &BLACK)?;
    Ok(inner.split_vertically(2 * pad + title.height() as i32).1)
}

type Chart<'a, DB, X, Y> = ChartContext<
    'a,
    DB,
    Cartesian2d<<X as AsRangedCoord>::CoordDescType, <Y as AsRangedCoord>::CoordDescType>,
>;

/// Axes on `body` with room for the tick labels and axis names.
fn frame<'a, DB: DrawingBackend, X: AsRangedCoord, Y: AsRangedCoord>(
    body: &'a DrawingArea<DB, Shift>,
    xr: X,
    yr: Y,
    ink: Ink,
) -> Result<Chart<'a, DB, X, Y>, PlotError> {
    Ok(ChartBuilder::on(body)
        .x_label_area_size(ink.px(X_LABEL_AREA))
        .y_label_area_size(ink.px(Y_LABEL_AREA))
        .build_cartesian_2d(xr, yr)?)
}

fn axis_style(ink: Ink) -> ShapeStyle {
    ShapeStyle::from(BLACK).stroke_width(ink.stroke(1))
}

/// Pixel position in `body` of the absolute backend position `c`.
fn in_body<DB: DrawingBackend>(body: &DrawingArea<DB, Shift>, c: (i32, i32)) -> (i32, i32) {
    let (bx, by) = body.get_base_pixel();
    (c.0 - bx, c.1 - by)
}

/// The axis names where plotters puts `x_desc` and `y_desc`: centred on
/// the plotting area `plot` (absolute pixels), at the outer edges of the
/// label areas; the y name reads upwards.
fn axis_names<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    plot: &(Range<i32>, Range<i32>),
    p: &Panel,
    ink: Ink,
) -> PResult {
    let (_, h) = body.dim_in_pixel();
    let centre = in_body(
        body,
        (
            (plot.0.start + plot.0.end) / 2,
            (plot.1.start + plot.1.end) / 2,
        ),
    );
    let bottom = Pos::new(HPos::Center, VPos::Bottom);
    ink.label(&p.x_label, NAME_SIZE).draw(
        body,
        (centre.0, h as i32),
        bottom,
        Dir::Right,
        &BLACK,
    )?;
    let top = Pos::new(HPos::Center, VPos::Top);
    ink.label(&p.y_label, NAME_SIZE)
        .draw(body, (0, centre.1), top, Dir::Up, &BLACK)?;
    Ok(())
}

/// A panel without data: title, axis names and the reason in the middle of
/// an empty frame (no made-up tick values).
fn draw_empty<DB: DrawingBackend>(body: &DrawingArea<DB, Shift>, p: &Panel, ink: Ink) -> PResult
where
    DB::ErrorType: 'static,
{
    let mut chart = frame(body, 0.0..1.0, 0.0..1.0, ink)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .axis_style(axis_style(ink))
        .draw()?;
    axis_names(body, &chart.plotting_area().get_pixel_range(), p, ink)?;
    let lines = wrap(&p.empty_note, 60);
    let n = lines.len() as f64;
    let centre = Pos::new(HPos::Center, VPos::Center);
    for (i, l) in lines.iter().enumerate() {
        let y = 0.5 + 0.045 * ((n - 1.0) / 2.0 - i as f64);
        let at = in_body(body, chart.backend_coord(&(0.5, y)));
        ink.label(l, NAME_SIZE)
            .draw(body, at, centre, Dir::Right, &NOTE_COLOR)?;
    }
    Ok(())
}

/// What a legend entry shows beside its label.
enum Glyph {
    Marker(Marker),
    Line {
        color: RGBColor,
        width: u32,
        dashed: bool,
    },
}

/// A panel with data on axes `xr`, `yr` whose tick values are `ticks`.
fn draw_in<DB, X, Y>(
    body: &DrawingArea<DB, Shift>,
    p: &Panel,
    ink: Ink,
    ticks: (&[f64], &[f64]),
    xr: X,
    yr: Y,
) -> PResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let (fx, fy) = (tick_labeler(ticks.0), tick_labeler(ticks.1));
    let mut chart = frame(body, xr, yr, ink)?;
    // one mesh line per labelled tick and no minor lines (key points
    // carry none), on every axis
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FONT_FAMILY, ink.font(SMALL_SIZE)))
        .axis_style(axis_style(ink))
        .set_all_tick_mark_size(ink.px(TICK_MARK))
        .bold_line_style(ShapeStyle::from(MESH).stroke_width(ink.stroke(1)))
        .draw()?;
    let plot = chart.plotting_area().get_pixel_range();
    axis_names(body, &plot, p, ink)?;
    let mut legend = Vec::new();
    for l in &p.layers {
        if let Some(entry) = draw_layer(&mut chart, body, p, l, ink)? {
            legend.push(entry);
        }
    }
    if !legend.is_empty() {
        draw_legend(body, &plot, p, &legend, ink)?;
    }
    Ok(())
}

/// Draw one layer; returns its legend entry, if labelled.
fn draw_layer<'l, DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    body: &DrawingArea<DB, Shift>,
    p: &Panel,
    layer: &'l Layer,
    ink: Ink,
) -> Result<Option<(&'l str, Glyph)>, PlotError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    Ok(match layer {
        Layer::Points { label, marker, pts } => {
            for &c in pts.iter().filter(|&&c| p.placeable(c)) {
                draw_marker(body, in_body(body, chart.backend_coord(&c)), *marker, ink)?;
            }
            label.as_deref().map(|l| (l, Glyph::Marker(*marker)))
        }
        Layer::Line {
            label,
            color,
            width,
            dashed,
            pts,
        } => {
            let style = ShapeStyle::from(*color).stroke_width(ink.stroke(*width));
            let pts = pts.iter().copied();
            if *dashed {
                let (dash, gap) = (ink.px(9), ink.px(6));
                chart.draw_series(DashedLineSeries::new(pts, dash, gap, style))?;
            } else {
                chart.draw_series(LineSeries::new(pts, style))?;
            }
            let glyph = || Glyph::Line {
                color: *color,
                width: *width,
                dashed: *dashed,
            };
            label.as_deref().map(|l| (l, glyph()))
        }
        Layer::Text { at, text } => {
            let (x, y) = in_body(body, chart.backend_coord(at));
            let bottom = Pos::new(HPos::Center, VPos::Bottom);
            ink.label(text, SMALL_SIZE).draw(
                body,
                (x, y - ink.px(NOTE_RISE)),
                bottom,
                Dir::Right,
                &BLACK,
            )?;
            None
        }
        Layer::Bars { color, bars } => {
            draw_bars(chart, *color, bars, ink)?;
            None
        }
    })
}

/// Vertical error bars with their end caps.
fn draw_bars<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    color: RGBColor,
    bars: &[(f64, f64, f64)],
    ink: Ink,
) -> PResult
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let style = ShapeStyle::from(color).stroke_width(ink.stroke(2));
    chart.draw_series(
        bars.iter()
            .map(|&(x, lo, hi)| PathElement::new(vec![(x, lo), (x, hi)], style)),
    )?;
    let cap = ink.px(5);
    for end in [1, 2] {
        chart.draw_series(bars.iter().map(|&b| {
            let y = if end == 1 { b.1 } else { b.2 };
            EmptyElement::at((b.0, y)) + PathElement::new(vec![(-cap, 0), (cap, 0)], style)
        }))?;
    }
    Ok(())
}

/// Marker outline in pixel offsets at scale 1 (`None` for a circle).
fn marker_outline(m: Marker) -> Option<Vec<(f64, f64)>> {
    let s = m.size as f64;
    Some(match m.shape {
        Shape::Circle => return None,
        Shape::Square => {
            let h = (s * 0.9).trunc();
            vec![(-h, -h), (h, -h), (h, h), (-h, h)]
        }
        Shape::Triangle => vec![(0.0, -s - 1.0), (s + 1.0, s), (-s - 1.0, s)],
        Shape::InvTriangle => vec![(0.0, s + 1.0), (s + 1.0, -s), (-s - 1.0, -s)],
        Shape::Diamond => vec![
            (0.0, -s - 2.0),
            (s + 1.0, 0.0),
            (0.0, s + 2.0),
            (-s - 1.0, 0.0),
        ],
        Shape::Pentagon => {
            let r = s + 1.0;
            (0..5)
                .map(|k| {
                    let a = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::TAU / 5.0;
                    (r * a.cos(), r * a.sin())
                })
                .collect()
        }
    })
}

/// One marker centred at `at` (pixels of `area`).
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    m: Marker,
    ink: Ink,
) -> PResult {
    let style = if m.filled {
        ShapeStyle::from(m.color).filled()
    } else {
        ShapeStyle::from(m.color).stroke_width(ink.stroke(2))
    };
    let k = ink.scale as f64;
    let place = |o: &[(f64, f64)]| -> Vec<(i32, i32)> {
        o.iter()
            .map(|&(x, y)| (at.0 + (k * x).round() as i32, at.1 + (k * y).round() as i32))
            .collect()
    };
    match marker_outline(m) {
        None => area.draw(&Circle::new(at, ink.px(m.size), style))?,
        Some(o) if m.filled => area.draw(&Polygon::new(place(&o), style))?,
        Some(mut o) => {
            o.push(o[0]);
            area.draw(&PathElement::new(place(&o), style))?
        }
    }
    Ok(())
}

/// A legend entry's glyph, its column starting at `x`, centred on `y`.
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    g: &Glyph,
    ink: Ink,
) -> PResult {
    match *g {
        Glyph::Marker(m) => draw_marker(area, (x + ink.px(10), y), m, ink),
        Glyph::Line {
            color,
            width,
            dashed,
        } => {
            let style = ShapeStyle::from(color).stroke_width(ink.stroke(width));
            let dashes: &[(i32, i32)] = if dashed {
                &[(0, 8), (13, 21)]
            } else {
                &[(0, 21)]
            };
            for &(a, b) in dashes {
                let seg = vec![(x + ink.px(a), y), (x + ink.px(b), y)];
                area.draw(&PathElement::new(seg, style))?;
            }
            Ok(())
        }
    }
}

/// The legend as plotters draws it (a box inset 5 px in a corner of the
/// plotting area, padded 10 px, a 30 px column of glyphs, rows 1.25 lines
/// apart), in the corner [`Panel::legend_corner`] picks for its size.
fn draw_legend<DB: DrawingBackend>(
    body: &DrawingArea<DB, Shift>,
    plot: &(Range<i32>, Range<i32>),
    p: &Panel,
    entries: &[(&str, Glyph)],
    ink: Ink,
) -> PResult {
    let labels: Vec<Label> = entries
        .iter()
        .map(|(l, _)| ink.label(l, SMALL_SIZE))
        .collect();
    let (pad, column) = (ink.px(10), ink.px(30));
    let row = 1.25 * ink.font(SMALL_SIZE);
    let text_h = labels[0].height();
    let widest = labels.iter().map(Label::width).fold(0.0, f64::max);
    let w = widest.ceil() as i32 + column + 2 * pad;
    let h = (row * (labels.len() - 1) as f64 + text_h) as i32 + 2 * pad;
    let area = (plot.0.end - plot.0.start, plot.1.end - plot.1.start);
    // the box with its inset and a marker's reach beyond it, so that no
    // marker pokes under it
    let reach = ink.px(LEGEND_INSET + 6);
    let note_h = ink.px(NOTE_RISE) as f64 + ink.font(SMALL_SIZE) / 1.24;
    let corner = p.legend_corner(
        (w + reach) as f64 / area.0 as f64,
        (h + reach) as f64 / area.1 as f64,
        note_h / area.1 as f64,
    );
    let (ox, oy) = in_body(body, (plot.0.start, plot.1.start));
    let (cx, cy) = corner.place((w, h), area, ink.px(LEGEND_INSET));
    let (x, y) = (ox + cx, oy + cy);
    let rect = [(x, y), (x + w, y + h)];
    body.draw(&Rectangle::new(rect, WHITE.mix(0.88).filled()))?;
    let border = ShapeStyle::from(LEGEND_BORDER).stroke_width(ink.stroke(1));
    body.draw(&Rectangle::new(rect, border))?;
    let top_left = Pos::new(HPos::Left, VPos::Top);
    for (k, (label, (_, glyph))) in labels.iter().zip(entries).enumerate() {
        let top = y + pad + (row * k as f64).round() as i32;
        draw_glyph(body, (x + pad, top + (text_h / 2.0) as i32), glyph, ink)?;
        label.draw(body, (x + pad + column, top), top_left, Dir::Right, &BLACK)?;
    }
    Ok(())
}
