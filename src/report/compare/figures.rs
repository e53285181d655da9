//! The comparison's figure: each matched sample's `alpha_c`, `lambda / L`
//! and `sigma_c(0)/T` over the continuum strip's, against `1/eps`, A and B
//! in two markers, so a reader sees where and how each discretisation
//! drifts.

use std::path::Path;

use super::{Comparison, SampleRow};
use crate::report::plot::{
    ensure_font, escape, range_of, render, Layer, Marker, Panel, Shape, PALETTE,
};
use crate::report::scaling::continuum::ContinuumRow;
use crate::report::{FigureFile, ReportError};

/// One panel: `ratio(row)` of A and of B against `1/eps`, and the line 1.
fn panel(cmp: &Comparison, title: &str, y: &str, ratio: fn(&ContinuumRow) -> Option<f64>) -> Panel {
    let mut p = Panel::new(title, "1/ε = T (W/h)^2 (dimensionless)", y, true, false);
    let side = |pick: fn(&SampleRow) -> &ContinuumRow| -> Vec<(f64, f64)> {
        cmp.matched
            .iter()
            .filter_map(|m| {
                let r = pick(m);
                let v = ratio(r).filter(|v| v.is_finite())?;
                (r.phase == "longitudinal").then_some((m.inv_eps, v))
            })
            .collect()
    };
    for (k, (label, pts)) in [(&cmp.a, side(|m| &m.a)), (&cmp.b, side(|m| &m.b))]
        .into_iter()
        .enumerate()
    {
        p.layers.push(Layer::Points {
            label: Some(format!("{} ({} samples)", escape(label), pts.len())),
            marker: Marker {
                shape: if k == 0 {
                    Shape::Circle
                } else {
                    Shape::Triangle
                },
                color: PALETTE[k],
                filled: k == 1,
                size: 4,
            },
            pts,
        });
    }
    let (lo, hi) = range_of(p.xs(), true);
    p.layers.push(Layer::Line {
        label: Some("the continuum strip".into()),
        color: PALETTE[5],
        width: 2,
        dashed: true,
        pts: vec![(lo, 1.0), (hi, 1.0)],
    });
    p.empty_note = "no matched longitudinal sample".into();
    p
}

/// Draw the comparison figure into `out_dir`.
pub(super) fn write_figures(
    cmp: &Comparison,
    out_dir: &Path,
) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let panels = [
        panel(cmp, "Onset", "α_c / α_c(continuum)", |r| r.ratio),
        panel(cmp, "Wavelength", "λ / λ(continuum)", |r| r.lambda_ratio),
        panel(cmp, "Critical stress", "σ_c(0) / σ_c(continuum)", |r| {
            r.sigma_c_ratio
        }),
    ];
    let name = "compare_vs_continuum";
    let (png, svg) = render(out_dir, name, &panels)?;
    Ok(vec![FigureFile {
        name: name.into(),
        title: format!("{} and {} against the continuum", cmp.a, cmp.b),
        caption: format!(
            "Each sample in both campaigns (same ribbon and tension, longitudinal in its own \
             campaign), its α_c, λ/L and σ_c(0)/T over the continuum strip's (ribbon onset: the \
             same h/W, T, ν and L/W, no clamps; σ_c(continuum)/T = 1 − α_c(continuum)/24, the \
             helicoid's centre stress at the strip's onset), against 1/ε; λ only where the strip \
             is longitudinal too (a transverse strip has no wave along the ribbon). {}: open \
             circles; {}: filled triangles.",
            cmp.a, cmp.b
        ),
        png,
        svg,
    }])
}
