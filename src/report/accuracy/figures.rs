//! The accuracy study's figure: per sample, the error of each job against
//! its wall time with the Pareto front, one panel per quantity.

use plotters::style::RGBColor;

use super::{Reference, SampleStudy, StudyQuantity};
use crate::report::plot::{escape, fmt_num, Layer, Marker, Panel, PALETTE, SHAPES};

const FRONT_COLOR: RGBColor = RGBColor(0, 0, 0);

/// Raise the top of a log–log panel so that its legend (one row per
/// labelled layer) sits above the data instead of on it: an unlabelled
/// one-point line (drawn as nothing, but part of the axis range) above the
/// highest point.
fn legend_headroom(p: &mut Panel) {
    let mut n = 0usize;
    let (mut lo, mut hi, mut x_lo) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
    for l in &p.layers {
        if let Layer::Points { pts, label, .. } | Layer::Line { pts, label, .. } = l {
            n += usize::from(label.is_some());
            for &(x, y) in pts {
                if x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite() {
                    lo = lo.min(y);
                    hi = hi.max(y);
                    x_lo = x_lo.min(x);
                }
            }
        }
    }
    if n == 0 || hi < lo || hi.is_nan() || lo.is_nan() {
        return;
    }
    // the legend's share of the frame's height (plot::draw's box is some
    // 0.034 per row plus 0.05 of it), plus a margin; the data keep the rest
    let share = (0.036 * n as f64 + 0.09).min(0.6);
    let span = (hi / lo).ln().max(std::f64::consts::LN_2);
    let k = share / (1.0 - share);
    p.layers.push(Layer::Line {
        label: None,
        color: FRONT_COLOR,
        width: 1,
        dashed: false,
        pts: vec![(x_lo, hi * (k * span * 1.12).exp())],
    });
}

/// The y axis' name: the relative error of `q` (markup).
fn error_label(q: StudyQuantity) -> String {
    let (v, reference) = match q {
        StudyQuantity::AlphaC => ("α_c", "α_{c,ref}"),
        StudyQuantity::Lambda => ("λ/L", "(λ/L)_{ref}"),
    };
    format!("|{v} − {reference}| / |{reference}|")
}

/// The figure of one sample: error in `alpha_c` and in `lambda` against
/// wall time, log–log.
pub(super) fn sample_panels(s: &SampleStudy) -> (Vec<Panel>, String) {
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    for q in StudyQuantity::ALL {
        let r = s.reference(q);
        let mut p = Panel::new(
            &format!("{}: error against cost", q.symbol()),
            "wall time (s)",
            &error_label(q),
            true,
            true,
        );
        let Some(f_ref) = r.value else {
            p.empty_note = format!("No reference for {}: {}", q.symbol(), escape(&r.reason));
            panels.push(p);
            continue;
        };
        p.layers.extend(front_layer(s, q));
        let unplottable = variant_layers(s, q, &mut p);
        p.empty_note = format!("No job of this sample has an error in {}", q.symbol());
        legend_headroom(&mut p);
        notes.push(reference_note(q, r, f_ref, unplottable));
        panels.push(p);
    }
    (panels, notes.join(" "))
}

/// The Pareto front of `q` as a step line: the best error reachable within
/// a budget of wall time.
fn front_layer(s: &SampleStudy, q: StudyQuantity) -> Option<Layer> {
    let mut front: Vec<(f64, f64)> = s
        .jobs
        .iter()
        .filter(|j| j.value(q).on_front)
        .filter_map(|j| Some((j.wall_s?, j.value(q).rel_error?)))
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let max_wall = s
        .jobs
        .iter()
        .filter_map(|j| j.wall_s.filter(|_| j.value(q).rel_error.is_some()))
        .fold(0.0f64, f64::max);
    if front.is_empty() {
        return None;
    }
    let mut step = Vec::new();
    for (k, &pt) in front.iter().enumerate() {
        if k > 0 {
            step.push((pt.0, front[k - 1].1));
        }
        step.push(pt);
    }
    let last = *front.last().expect("non-empty");
    if max_wall > last.0 {
        step.push((max_wall, last.1));
    }
    Some(Layer::Line {
        label: Some("Pareto front".into()),
        color: FRONT_COLOR,
        width: 1,
        dashed: false,
        pts: step,
    })
}

/// One points layer per variant (open markers labelled with the target
/// error for automatically sized jobs); returns how many points could not
/// be drawn on log axes.
fn variant_layers(s: &SampleStudy, q: StudyQuantity, p: &mut Panel) -> usize {
    let mut unplottable = 0;
    for (vi, v) in s.variants.iter().enumerate() {
        let pts: Vec<(f64, f64, Option<f64>)> = s
            .jobs
            .iter()
            .filter(|j| j.variant_index == vi)
            .filter_map(|j| Some((j.wall_s?, j.value(q).rel_error?, j.target_error)))
            .collect();
        let (ok, bad): (Vec<_>, Vec<_>) = pts.into_iter().partition(|p| p.0 > 0.0 && p.1 > 0.0);
        unplottable += bad.len();
        if ok.is_empty() {
            continue;
        }
        let marker = Marker {
            shape: SHAPES[v.style % SHAPES.len()],
            color: PALETTE[v.style % PALETTE.len()],
            filled: !v.key.auto,
            size: if v.key.auto { 7 } else { 5 },
        };
        p.layers.push(Layer::Points {
            label: Some(if v.key.auto {
                format!("{} (label: target error)", escape(&v.label))
            } else {
                escape(&v.label)
            }),
            marker,
            pts: ok.iter().map(|p| (p.0, p.1)).collect(),
        });
        if v.key.auto {
            for &(x, y, t) in &ok {
                if let Some(t) = t {
                    p.layers.push(Layer::Text {
                        at: (x, y),
                        text: format!("target {}", fmt_num(t)),
                    });
                }
            }
        }
    }
    unplottable
}

/// The caption's sentence on the reference of `q`.
fn reference_note(q: StudyQuantity, r: &Reference, f_ref: f64, unplottable: usize) -> String {
    let how = match (r.richardson(), r.finest_run_change) {
        (Some(rich), _) => format!(
            "± {} (Richardson of {}, p = {:.2}, GCI {:.2} %)",
            fmt_num(rich.uncertainty),
            r.variant.as_deref().unwrap_or("?"),
            rich.order,
            100.0 * rich.gci
        ),
        (None, change) => format!(
            "(the finest run of {}, not in its asymptotic range: last change {})",
            r.variant.as_deref().unwrap_or("?"),
            fmt_num(change.unwrap_or(f64::NAN))
        ),
    };
    format!(
        "{}: reference {} {}{}{}.",
        q.symbol(),
        fmt_num(f_ref),
        how,
        match (r.continuum, r.continuum_rel_diff) {
            (Some(c), Some(d)) => format!("; continuum {} ({:+.2} %)", fmt_num(c), 100.0 * d),
            _ => String::new(),
        },
        if unplottable > 0 {
            format!("; {unplottable} point(s) with zero error or time not drawn")
        } else {
            String::new()
        }
    )
}
