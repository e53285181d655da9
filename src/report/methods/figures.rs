//! The figure `onset_lag_vs_eps`: each group's onset over the reference's,
//! minus one, against `1/eps`, so a reader sees where and by how much a
//! protocol's onset lags the quasi-static one.

use std::path::Path;

use super::lag::LagRow;
use super::Methods;
use crate::report::plot::{
    ensure_font, escape, fmt_num, range_of, render, Layer, Marker, Panel, GREY, PALETTE, SHAPES,
};

/// `0.02` as `2 %`.
fn pct(x: f64) -> String {
    format!("{} %", fmt_num(100.0 * x))
}
use crate::report::{FigureFile, ReportError};

/// One group's lags as a marker series (labelled) and a line per ribbon
/// (a ribbon's lag varies smoothly with the tension; joining ribbons would
/// zigzag).
fn series(label: &str, rows: &[LagRow], k: usize) -> Vec<Layer> {
    let color = PALETTE[k % (PALETTE.len() - 1)];
    let mut ribbons: Vec<(f64, f64, f64)> = Vec::new();
    for r in rows {
        let key = (r.h_over_w, r.width, r.length);
        if !ribbons.contains(&key) {
            ribbons.push(key);
        }
    }
    let mut layers: Vec<Layer> = ribbons
        .iter()
        .map(|&key| Layer::Line {
            label: None,
            color,
            width: 1,
            dashed: false,
            pts: rows
                .iter()
                .filter(|r| (r.h_over_w, r.width, r.length) == key)
                .map(|r| (r.inv_eps, r.lag))
                .collect(),
        })
        .collect();
    layers.push(Layer::Points {
        label: Some(format!("{} ({} samples)", escape(label), rows.len())),
        marker: Marker {
            shape: SHAPES[k % SHAPES.len()],
            color,
            filled: k % 2 == 1,
            size: 4,
        },
        pts: rows.iter().map(|r| (r.inv_eps, r.lag)).collect(),
    });
    layers
}

/// Draw `onset_lag_vs_eps` into `out_dir`.
pub(super) fn write_figures(m: &Methods, out_dir: &Path) -> Result<Vec<FigureFile>, ReportError> {
    ensure_font()?;
    let mut p = Panel::new(
        "Onset lag behind the reference",
        "1/ε = T (W/h)^2 (dimensionless)",
        &format!("α_c / α_c({}) − 1", escape(&m.reference)),
        true,
        false,
    );
    for (k, g) in m.groups.iter().filter(|g| !g.is_reference).enumerate() {
        p.layers.extend(series(&g.label, &g.lag, k));
    }
    let (lo, hi) = range_of(p.xs(), true);
    p.layers.push(Layer::Line {
        label: Some("no lag".into()),
        color: PALETTE[6],
        width: 2,
        dashed: true,
        pts: vec![(lo, 0.0), (hi, 0.0)],
    });
    for (sign, label) in [
        (
            1.0,
            Some(format!("±{} (--lag-tolerance)", pct(m.lag_tolerance))),
        ),
        (-1.0, None),
    ] {
        p.layers.push(Layer::Line {
            label,
            color: GREY,
            width: 1,
            dashed: true,
            pts: vec![(lo, sign * m.lag_tolerance), (hi, sign * m.lag_tolerance)],
        });
    }
    p.empty_note = "no sample matched the reference by ribbon and tension".into();
    let name = "onset_lag_vs_eps";
    let (png, svg) = render(out_dir, name, &[p])?;
    Ok(vec![FigureFile {
        name: name.into(),
        title: format!("Onset lag of each method behind {}", m.reference),
        caption: format!(
            "Each longitudinal sample's α_c over the mean α_c of the “{}” samples at the same \
             ribbon (h/W, W, L) and tension, minus one, against 1/ε (log axis); one marker \
             series per group, a thin line joining each ribbon's samples, the dashed line at \
             zero, the grey dashed lines at ± the lag tolerance ({}). Dynamic groups' α_c is their amplitude onset, seen while the rods turn at \
             the rate ω of the label (rad per t0 = W √(ρ/E)).",
            m.reference,
            pct(m.lag_tolerance)
        ),
        png,
        svg,
    }])
}
