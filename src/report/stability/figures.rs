//! The stability study's figures, one function each.

use std::path::Path;

use plotters::style::RGBColor;

use super::{StabilityStudy, StudyRow};
use crate::report::plot::{
    ensure_font, escape, render, FigureFile, Layer, Marker, Panel, PALETTE, SHAPES,
};
use crate::report::ReportError;

fn marker(k: usize, filled: bool) -> Marker {
    Marker {
        shape: SHAPES[k % SHAPES.len()],
        color: PALETTE[k % PALETTE.len()],
        filled,
        size: 6,
    }
}

fn points(label: impl Into<String>, m: Marker, pts: Vec<(f64, f64)>) -> Option<Layer> {
    (!pts.is_empty()).then(|| Layer::Points {
        label: Some(label.into()),
        marker: m,
        pts,
    })
}

/// One series in colour `k`: its line (dashed or not) and its labelled
/// markers (filled or open).
fn series(
    k: usize,
    label: impl Into<String>,
    dashed: bool,
    filled: bool,
    pts: Vec<(f64, f64)>,
) -> impl Iterator<Item = Layer> {
    line(PALETTE[k % PALETTE.len()], dashed, pts.clone())
        .into_iter()
        .chain(points(label, marker(k, filled), pts))
}

/// `rows` split by `(nodes, h/W)`, the pairs in [`series_keys`] order.
fn groups<'a>(rows: &[&'a StudyRow]) -> Vec<((usize, f64), Vec<&'a StudyRow>)> {
    series_keys(rows)
        .into_iter()
        .map(|(n, h)| {
            let g = rows
                .iter()
                .copied()
                .filter(|r| r.nodes == n && r.h_over_w == h)
                .collect();
            ((n, h), g)
        })
        .collect()
}

fn line(color: RGBColor, dashed: bool, pts: Vec<(f64, f64)>) -> Option<Layer> {
    (pts.len() >= 2).then_some(Layer::Line {
        label: None,
        color,
        width: 2,
        dashed,
        pts,
    })
}

/// Failed rows drawn as open grey-edged markers at `(x, y)` with their class above.
fn failures(
    rows: &[&StudyRow],
    k: usize,
    at: impl Fn(&StudyRow) -> Option<(f64, f64)>,
) -> Vec<Layer> {
    let mut out = Vec::new();
    let mut pts = Vec::new();
    for r in rows.iter().filter(|r| r.state == "failed") {
        if let Some(p) = at(r) {
            pts.push(p);
            out.push(Layer::Text {
                at: p,
                text: escape(r.failure_class.as_deref().unwrap_or_default()),
            });
        }
    }
    if let Some(l) = (!pts.is_empty()).then(|| Layer::Points {
        label: None,
        marker: Marker {
            size: 8,
            ..marker(k, false)
        },
        pts,
    }) {
        out.insert(0, l);
    }
    out
}

fn sorted(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn fmt_h(h: f64) -> String {
    format!("h/W = {h}")
}

fn distinct(vals: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = vals.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn explicit_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Explicit (Verlet): largest stable step",
        "mesh spacing (units of W)",
        "time step dt (units of t_0)",
        true,
        true,
    );
    a.empty_note = "no explicit-step probes in the campaign".into();
    let plain: Vec<&StudyRow> = s
        .explicit
        .iter()
        .filter(|r| r.mesh_jitter.is_none())
        .collect();
    let mut b = Panel::new(
        "Measured limit / stiffest-element estimate",
        "mesh spacing (units of W)",
        "dt measured / dt estimate",
        true,
        false,
    );
    b.empty_note = a.empty_note.clone();
    for (k, h) in distinct(plain.iter().map(|r| r.h_over_w))
        .into_iter()
        .enumerate()
    {
        let rows: Vec<&&StudyRow> = plain.iter().filter(|r| r.h_over_w == h).collect();
        let meas = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_measured?)))
                .collect(),
        );
        let est = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_estimate?)))
                .collect(),
        );
        let ratio = sorted(
            rows.iter()
                .filter_map(|r| Some((r.spacing?, r.dt_ratio?)))
                .collect(),
        );
        a.layers.extend(series(
            k,
            format!("measured, {}", fmt_h(h)),
            false,
            true,
            meas,
        ));
        a.layers.extend(series(
            k,
            format!("estimate, {}", fmt_h(h)),
            true,
            false,
            est,
        ));
        b.layers.extend(series(k, fmt_h(h), false, true, ratio));
    }
    vec![a, b]
}

fn implicit_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Implicit (backward Euler): onset error",
        "time step dt (units of t_0)",
        "α_c(amplitude) / α_c(quasi-static) − 1  (%)",
        true,
        false,
    );
    a.empty_note = "no implicit jobs with a quasi-static reference".into();
    let mut b = Panel::new(
        "Implicit: Newton iterations per time step",
        "time step dt (units of t_0)",
        "Newton iterations / time step",
        true,
        false,
    );
    b.empty_note = "no implicit jobs".into();
    let rows: Vec<&StudyRow> = s.implicit.iter().collect();
    for (k, ((n, h), g)) in groups(&rows).into_iter().enumerate() {
        let label = format!("{n} nodes, {}", fmt_h(h));
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.time_step?, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        let it = sorted(
            g.iter()
                .filter_map(|r| Some((r.time_step?, r.newton_per_step?)))
                .collect(),
        );
        a.layers.extend(series(k, label.clone(), false, true, err));
        b.layers.extend(series(k, label, false, true, it));
        a.layers
            .extend(failures(&g, k, |r| Some((r.time_step?, 0.0))));
        // a finished run that never crossed the threshold: no onset
        let none: Vec<(f64, f64)> = g
            .iter()
            .filter(|r| r.state == "done" && r.alpha_c.is_none())
            .filter_map(|r| Some((r.time_step?, 0.0)))
            .collect();
        for p in &none {
            a.layers.push(Layer::Text {
                at: *p,
                text: "no onset".into(),
            });
        }
    }
    vec![a, b]
}

/// Distinct `(nodes, h/W)` pairs of `rows`, in order.
fn series_keys(rows: &[&StudyRow]) -> Vec<(usize, f64)> {
    let mut keys: Vec<(usize, f64)> = rows.iter().map(|r| (r.nodes, r.h_over_w)).collect();
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    keys.dedup();
    keys
}

fn newton_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Newton: iterations per equilibrium",
        "twist step Δα",
        "Newton iterations (largest of a step)",
        true,
        false,
    );
    a.empty_note = r"no quasi-static series over alpha\_step".into();
    let mut b = Panel::new(
        "Newton: onset against the reference",
        "twist step Δα",
        "α_c / α_c(ref) − 1  (%)",
        true,
        false,
    );
    b.empty_note = a.empty_note.clone();
    let mut k = 0;
    for ls in [true, false] {
        let g: Vec<&StudyRow> = s.newton.iter().filter(|r| r.line_search == ls).collect();
        if g.is_empty() {
            continue;
        }
        let label = if ls {
            "line search on"
        } else {
            "line search off (full steps)"
        };
        let it = sorted(
            g.iter()
                .filter(|r| r.state == "done")
                .filter_map(|r| Some((r.alpha_step, r.newton_max? as f64)))
                .collect(),
        );
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.alpha_step, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        a.layers.extend(series(k, label, false, true, it));
        a.layers.extend(failures(&g, k, |r| {
            Some((r.alpha_step, r.newton_max.unwrap_or(0) as f64))
        }));
        b.layers.extend(series(k, label, false, true, err));
        b.layers
            .extend(failures(&g, k, |r| Some((r.alpha_step, 0.0))));
        k += 1;
    }
    vec![a, b]
}

fn thin_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Thin limit: Newton work",
        "thickness ratio h/W",
        "iterations over the sample",
        true,
        false,
    );
    a.empty_note = "no quasi-static series over h/W".into();
    let mut b = Panel::new(
        "Thin limit: conditioning (untwisted)",
        "thickness ratio h/W",
        "λ_{max} / λ_{min} of H v = λ M v",
        true,
        true,
    );
    b.empty_note = "no explicit probe on the thin-limit mesh (λ_{max} comes from it)".into();
    let mut names: Vec<&String> = s.thin.iter().filter_map(|r| r.series.as_ref()).collect();
    names.sort();
    names.dedup();
    for (k, name) in names.into_iter().enumerate() {
        let rows: Vec<&StudyRow> = s
            .thin
            .iter()
            .filter(|r| r.series.as_ref() == Some(name))
            .collect();
        let color = PALETTE[k % PALETTE.len()];
        let total = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.newton_total? as f64)))
                .collect(),
        );
        let reg = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.regularized? as f64)))
                .collect(),
        );
        a.layers.extend(line(color, false, total.clone()));
        a.layers.extend(points(
            format!("Newton, {}", escape(name)),
            marker(k, true),
            total,
        ));
        a.layers.extend(line(color, true, reg.clone()));
        a.layers.extend(points(
            format!("regularised, {}", escape(name)),
            marker(k, false),
            reg,
        ));
        a.layers.extend(failures(&rows, k, |r| {
            Some((r.h_over_w, r.newton_total.unwrap_or(0) as f64))
        }));
        for r in rows
            .iter()
            .filter(|r| r.state == "done" && r.alpha_c.is_none())
        {
            if let Some(n) = r.newton_total {
                a.layers.push(Layer::Text {
                    at: (r.h_over_w, n as f64),
                    text: "unstable at α = 0".into(),
                });
            }
        }
        let cond = sorted(
            rows.iter()
                .filter_map(|r| Some((r.h_over_w, r.condition?)))
                .collect(),
        );
        b.layers.extend(line(color, false, cond.clone()));
        b.layers.extend(points(escape(name), marker(k, true), cond));
    }
    vec![a, b]
}

fn angles_figure(s: &StabilityStudy) -> Vec<Panel> {
    let mut a = Panel::new(
        "Poor angles: onset error",
        "smallest triangle angle (degrees)",
        "α_c / α_c(unjittered) − 1  (%)",
        false,
        false,
    );
    a.empty_note = "no jittered quasi-static jobs".into();
    let mut b = Panel::new(
        "Poor angles: explicit limit",
        "smallest triangle angle (degrees)",
        "largest stable dt (units of t_0)",
        false,
        true,
    );
    b.empty_note = "no jittered explicit-step probes".into();
    let rows: Vec<&StudyRow> = s.angles.iter().collect();
    for (k, ((n, h), g)) in groups(&rows).into_iter().enumerate() {
        let err = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, 100.0 * r.alpha_c_rel_error?)))
                .collect(),
        );
        a.layers.extend(series(
            k,
            format!("{n} nodes, {}", fmt_h(h)),
            false,
            true,
            err,
        ));
        a.layers.extend(failures(&g, k, |r| {
            Some((r.min_angle_deg.unwrap_or(f64::NAN), 0.0))
        }));
    }
    let probes: Vec<&StudyRow> = s
        .explicit
        .iter()
        .filter(|r| r.mesh_jitter.is_some())
        .collect();
    for (k, (n, h)) in series_keys(&probes).into_iter().enumerate() {
        let g: Vec<&&StudyRow> = probes
            .iter()
            .filter(|r| r.nodes == n && r.h_over_w == h)
            .collect();
        let meas = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, r.dt_measured?)))
                .collect(),
        );
        let est = sorted(
            g.iter()
                .filter_map(|r| Some((r.min_angle_deg?, r.dt_estimate?)))
                .collect(),
        );
        b.layers
            .extend(series(k, format!("measured, {n} nodes"), false, true, meas));
        b.layers
            .extend(series(k, format!("estimate, {n} nodes"), true, false, est));
    }
    vec![a, b]
}

/// Draw the study's figures into `out_dir`.
pub fn write_figures(s: &StabilityStudy, out_dir: &Path) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let specs: [(&str, &str, String, Vec<Panel>); 5] = [
        (
            "stability_explicit",
            "Explicit integrator: largest stable time step",
            "Left: the largest stable velocity-Verlet step found by bisection (filled, solid) \
             and the stiffest element's bound min √(m/k) (open, dashed) against the mesh \
             spacing, one colour per h/W (the series coincide: the bending hinges are far \
             softer than stretching and do not move the limit). Right: their ratio. Probes \
             start from the untwisted equilibrium under tension, kicked at random, undamped; \
             probes whose equilibrium failed are in the table, not here."
                .into(),
            explicit_figure(s),
        ),
        (
            "stability_implicit",
            "Implicit integrator at large time steps",
            "Left: the amplitude onset of backward Euler against its time step, relative to \
             the stability onset α_c of the quasi-static job on the same mesh; open markers \
             are failed runs (class written above), “no onset” a run that never crossed the \
             threshold. Right: Newton iterations per time step."
                .into(),
            implicit_figure(s),
        ),
        (
            "stability_newton",
            "Newton with and without the line search",
            "Against the twist step Δα: left, the largest Newton iteration count of a step \
             (failed jobs open, at the largest count stored before the failure, with their \
             class); right, α_c relative to the line-search job with the smallest step."
                .into(),
            newton_figure(s),
        ),
        (
            "stability_thin",
            "The thin limit",
            "Left: Newton iterations and regularised-Hessian iterations over a sample against \
             h/W (failed jobs open, with their class). Right: λ_max / λ_min of H v = λ M v in \
             the untwisted state (λ_max = (2/dt_c)² from the explicit probe of the same mesh)."
                .into(),
            thin_figure(s),
        ),
        (
            "stability_angles",
            "Meshes with poor minimum angles",
            "Left: α_c of jittered meshes relative to the unjittered mesh, against the smallest \
             triangle angle (failed jobs open at 0, with their class). Right: the explicit \
             limit of jittered probes and its estimate."
                .into(),
            angles_figure(s),
        ),
    ];
    let mut out = Vec::new();
    for (name, title, caption, panels) in specs {
        let (png, svg) = render(out_dir, name, &panels)?;
        out.push(FigureFile {
            name: name.into(),
            title: title.into(),
            caption,
            png,
            svg,
        });
    }
    Ok(out)
}
