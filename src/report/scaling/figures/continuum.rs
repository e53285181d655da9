//! Figure 11: each sample's onset over its infinite strip's, against `1/eps`.

use std::collections::HashMap;

use super::{Ctx, Figure, NT_COLOR};
use crate::report::plot::{range_of, Layer, Panel};
use crate::report::scaling::SampleRecord;

/// `alpha_c / alpha_c(continuum)` against `1/eps`, one marker per ribbon;
/// samples whose phase is not longitudinal in grey, as elsewhere.
pub(super) fn alpha_c_over_continuum(cx: &Ctx<'_>) -> Option<Figure> {
    let ratio: HashMap<&str, f64> = cx
        .inp
        .continuum
        .iter()
        .filter_map(|r| Some((r.job_id.as_str(), r.ratio?)))
        .collect();
    if ratio.is_empty() {
        return None;
    }
    let f = |s: &SampleRecord| Some((s.inv_eps, *ratio.get(s.job_id.as_str())?));
    let mut p = Panel::new(
        "Onset against the infinite strip's",
        "1/ε = T (W/h)^2 (dimensionless)",
        "α_c / α_c(continuum)",
        true,
        false,
    );
    let (mut layers, note) = cx.oth.layers(f, "an α_c");
    layers.extend(cx.rib.layers(cx.inp.used, f, true, |_| true));
    p.layers = layers;
    p.empty_note = cx.oth.empty_note("an α_c");
    let (lo, hi) = range_of(p.xs(), true);
    p.layers.push(Layer::Line {
        label: Some("the strip (ratio 1)".to_string()),
        color: NT_COLOR,
        width: 2,
        dashed: true,
        pts: vec![(lo, 1.0), (hi, 1.0)],
    });
    let disagree = cx.inp.continuum.iter().filter(|r| !r.phase_agrees).count();
    Some(Figure::new(
        "alpha_c_over_continuum",
        "α_c against the continuum",
        format!(
            "Each sample's critical confinement over the onset of its infinite strip (ribbon \
             onset: the same h/W, T, ν and L/W, no clamps), against the bendability. A ratio \
             off 1 on a converged mesh is the finite length and clamps, or the models' \
             difference (docs/model.md); the published random mesh with springs lies some 10 % \
             low. {disagree} of {} samples disagree with the strip on whether the phase is \
             longitudinal.",
            cx.inp.continuum.len()
        ) + &note,
        vec![p],
    ))
}
