//! `nodes = "auto"`: the mesh a sample needs for a target accuracy.
//!
//! A mesh must resolve the shortest length of the critical mode: its
//! wavelength `lambda` along the ribbon or its extent across it, whichever is
//! smaller. The continuum analysis ([`crate::lsa`], milliseconds, no mesh)
//! predicts both before anything is meshed; the accuracy study
//! (`sweeps/accuracy.toml`, `ribbon report --study accuracy`) measured how
//! the relative error of `alpha_c` and of `lambda_lon` falls with the
//! points per resolved length on the structured CST discretisation. This
//! module inverts that law: from a target error to a spacing, from the
//! spacing to a node count.
//!
//! Only discretisations whose error law was measured can be sized this way.
//! The published random mesh with springs converges too slowly and too
//! irregularly (order 0.2 in the spacing: 3.7 % low at 24 000 nodes) for
//! any node count to promise a target; `auto` refuses it and says why.

use serde::Serialize;

use super::params::SampleParams;
use crate::lsa::{self, LsaOnset, LsaSettings, StripSpec};
use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// Target relative error on `alpha_c` and `lambda_lon` when `nodes = "auto"`
/// is given without `target_error`.
pub const DEFAULT_TARGET_ERROR: f64 = 0.01;
/// Smallest mesh `auto` picks: below it the width holds fewer than ~15
/// lattice cells and the clamped ends' boundary layers are not resolved,
/// whatever the mode.
pub const MIN_AUTO_NODES: usize = 1500;
/// Largest mesh `auto` picks (the node limit of a sample).
pub const MAX_AUTO_NODES: usize = 2_000_000;

/// Measured error law `err = coefficient * (l / s)^-order` of one quantity,
/// with `l` the resolved length and `s` the lattice spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorLaw {
    /// Relative error at one point per resolved length.
    pub coefficient: f64,
    /// Order in the spacing.
    pub order: f64,
}

impl ErrorLaw {
    /// Predicted relative error at `points` points per resolved length.
    pub fn error(&self, points: f64) -> f64 {
        self.coefficient * points.powf(-self.order)
    }

    /// Points per resolved length that bring the error down to `target`.
    pub fn points_for(&self, target: f64) -> f64 {
        (self.coefficient / target).powf(1.0 / self.order)
    }
}

/// The error laws of one discretisation (mesh kind and stretch model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorModel {
    /// `alpha_c` (stability criterion).
    pub alpha_c: ErrorLaw,
    /// `lambda_lon` (wavelength of the critical mode).
    pub lambda: ErrorLaw,
}

/// Structured triangular lattice with constant-strain triangles: upper
/// envelopes of the errors the accuracy study measured
/// (`ribbon run sweeps/accuracy.toml`, onset only, each against the
/// Richardson limit of its structured-CST series to 45 000 nodes):
///
/// | points per `l` | 2.7 | 3.7 | 3.9 | 5.3 | 5.3 | 7.5 | 7.6 | 10.8 | 10.9 | 15.7 |
/// |---|---|---|---|---|---|---|---|---|---|---|
/// | sample (1/eps) | 80 | 80 | 20 | 80 | 20 | 80 | 20 | 20 | 80 | 20 |
/// | `alpha_c` error % | 3.73 | 1.80 | 1.06 | 0.70 | 0.32 | 0.25 | 0.06 | 0.11 | 0.06 | 0.08 |
/// | `lambda_lon` error % | 5.51 | 2.74 | 7.07 | 1.21 | 4.12 | 0.44 | 2.11 | 0.95 | 0.14 | 0.41 |
///
/// `alpha_c` follows the thin ribbon (order 2.7); `lambda_lon` converges at
/// order 2 on the 1/eps = 20 ribbon, which sets its envelope. At
/// 1/eps = 2.5 (h/W 0.02) the lattice is not yet in its asymptotic range at
/// 45 000 nodes (`alpha_c` moves 0.25 % per doubling): the law holds there
/// for `lambda_lon` only.
pub const STRUCTURED_CST: ErrorModel = ErrorModel {
    alpha_c: ErrorLaw {
        coefficient: 0.62,
        order: 2.7,
    },
    lambda: ErrorLaw {
        coefficient: 1.10,
        order: 2.0,
    },
};

/// Structured CST, a predicted *transverse* mode (the cross-sections bow):
/// `alpha_c` converges at order 1.7 in the spacing over the width, far
/// slower than the longitudinal onset, from above. Measured at h/W 0.005,
/// T 0.01 (1/eps 400), onset only, against the Richardson limit 6.13 of the
/// three finest: 1 586 / 2 887 / 5 862 / 11 784 / 25 169 nodes give 9.31 /
/// 8.13 / 7.20 / 6.71 / 6.43 (errors 52 / 33 / 17 / 9.5 / 4.9 %). The resolved
/// length of a transverse mode is the width.
pub const STRUCTURED_CST_TRANSVERSE: ErrorLaw = ErrorLaw {
    coefficient: 24.0,
    order: 1.74,
};

/// The measured error model of a discretisation, or why there is none.
pub fn error_model(mesh: MeshKind, stretch: StretchModel) -> Result<ErrorModel, String> {
    match (mesh, stretch) {
        (MeshKind::Structured, StretchModel::Cst) => Ok(STRUCTURED_CST),
        (mesh, stretch) => Err(format!(
            "nodes = \"auto\" needs a discretisation whose error law was measured: mesh = \"structured\" with stretch = \"cst\" (got mesh = \"{mesh}\", stretch = \"{stretch}\"; random meshes and springs converge too slowly and irregularly for a node count to promise an accuracy)"
        )),
    }
}

/// Lattice spacing (in `W`) of a structured mesh of `nodes` nodes on an
/// `aspect`:1 ribbon: equilateral cells of side `s` hold `sqrt(3)/2 s^2`
/// of area per node.
pub fn lattice_spacing(nodes: usize, aspect: f64) -> f64 {
    (2.0 * aspect / (3f64.sqrt() * nodes as f64)).sqrt()
}

/// Node count of a structured mesh of spacing `spacing` (in `W`).
pub fn lattice_nodes(spacing: f64, aspect: f64) -> f64 {
    2.0 * aspect / (3f64.sqrt() * spacing * spacing)
}

/// The continuum settings used to predict the mode: coarser than the
/// reference (16 elements, 16 scan points) because only ~1 % on the
/// lengths is needed, and it runs for every `auto` job at expansion.
fn prediction_settings() -> LsaSettings {
    LsaSettings {
        elements: 16,
        scan_points: 16,
        k_tolerance: 1e-3,
        ..LsaSettings::default()
    }
}

/// The mode `auto` sizes a mesh for, as the continuum predicts it.
pub fn predict_mode(p: &SampleParams) -> Result<LsaOnset, String> {
    let spec = StripSpec {
        h_over_w: p.h_over_w,
        tension: p.tension,
        poisson: p.poisson,
        aspect: p.length / p.width,
    };
    lsa::onset(&spec, &prediction_settings()).map_err(|e| e.to_string())
}

/// What `auto` chose for one sample, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AutoResolution {
    /// Node count (the mesh's target).
    pub nodes: usize,
    /// Lattice spacing in `W`.
    pub spacing: f64,
    /// Resolved length in `W`: for a longitudinal mode the smaller of the
    /// predicted wavelength and the mode's full width at half maximum
    /// across the ribbon; for a transverse one the width.
    pub resolved_length: f64,
    /// Points per resolved length at that spacing.
    pub points: f64,
    /// Predicted relative error on `alpha_c` and on `lambda_lon` at that
    /// spacing (below the target unless the node floor or ceiling bound;
    /// `lambda_lon` NaN for a transverse mode).
    pub predicted_alpha_error: f64,
    pub predicted_lambda_error: f64,
    /// The continuum prediction: `alpha_c`, `lambda/W`, phase.
    pub predicted_alpha_c: f64,
    pub predicted_wavelength: f64,
    pub predicted_phase: &'static str,
}

/// The resolved length (in `W`) of a predicted mode.
pub fn resolved_length(mode: &LsaOnset) -> f64 {
    if mode.phase == "transverse" {
        1.0
    } else {
        mode.wavelength_over_w.min(2.0 * mode.half_width)
    }
}

/// Size the mesh of `p` for a relative error `target` on `alpha_c` and
/// `lambda_lon`.
pub fn auto_nodes(p: &SampleParams, target: f64) -> Result<AutoResolution, String> {
    if !(target > 1e-4 && target < 0.5) {
        return Err(format!(
            "target_error must be a relative error in (1e-4, 0.5), got {target}"
        ));
    }
    let model = error_model(p.mesh, p.stretch)?;
    let mode = predict_mode(p)?;
    let aspect = p.length / p.width;
    let length = resolved_length(&mode);
    // A transverse mode has no wrinkle wavelength to resolve: only its
    // onset's (slower) law applies.
    let transverse = mode.phase == "transverse";
    let alpha_law = if transverse {
        STRUCTURED_CST_TRANSVERSE
    } else {
        model.alpha_c
    };
    let mut points = alpha_law.points_for(target);
    if !transverse {
        points = points.max(model.lambda.points_for(target));
    }
    let wanted = lattice_nodes(length / points, aspect);
    let nodes = (wanted.ceil().min(MAX_AUTO_NODES as f64) as usize).max(MIN_AUTO_NODES);
    let spacing = lattice_spacing(nodes, aspect);
    let points = length / spacing;
    Ok(AutoResolution {
        nodes,
        spacing,
        resolved_length: length,
        points,
        predicted_alpha_error: alpha_law.error(points),
        predicted_lambda_error: if transverse {
            f64::NAN
        } else {
            model.lambda.error(points)
        },
        predicted_alpha_c: mode.alpha_c,
        predicted_wavelength: mode.wavelength_over_w,
        predicted_phase: mode.phase,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thin() -> SampleParams {
        SampleParams {
            h_over_w: 0.005,
            tension: 0.002,
            mesh: MeshKind::Structured,
            stretch: StretchModel::Cst,
            ..SampleParams::default()
        }
    }

    #[test]
    fn spacing_and_nodes_invert() {
        for n in [1500usize, 11250, 45000] {
            let s = lattice_spacing(n, 18.0);
            assert!((lattice_nodes(s, 18.0) - n as f64).abs() < 1e-6 * n as f64);
        }
    }

    #[test]
    fn law_inverts() {
        let law = STRUCTURED_CST.alpha_c;
        for target in [0.02, 0.005, 0.001] {
            let pts = law.points_for(target);
            assert!((law.error(pts) / target - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn tighter_targets_need_more_nodes_and_meet_the_prediction() {
        let p = thin();
        let mut last = 0;
        for target in [0.03, 0.01, 0.003, 0.001] {
            let a = auto_nodes(&p, target).unwrap();
            assert!(a.nodes >= last, "{target}: {} after {last}", a.nodes);
            last = a.nodes;
            if a.nodes > MIN_AUTO_NODES {
                assert!(a.predicted_alpha_error <= target * (1.0 + 1e-9));
                assert!(a.predicted_lambda_error <= target * (1.0 + 1e-9));
            }
            assert_eq!(a.predicted_phase, "longitudinal");
        }
        assert!(
            last > 20_000,
            "0.1 % at h/W 0.005 needs a fine mesh: {last}"
        );
    }

    #[test]
    fn thinner_ribbons_need_finer_meshes() {
        let thick = SampleParams {
            h_over_w: 0.02,
            tension: 0.001,
            ..thin()
        };
        let a = auto_nodes(&thin(), 0.003).unwrap();
        let b = auto_nodes(&thick, 0.003).unwrap();
        assert!(a.resolved_length < b.resolved_length);
        assert!(a.nodes > b.nodes);
    }

    #[test]
    fn transverse_modes_are_sized_by_their_slower_law() {
        let transverse = SampleParams {
            tension: 0.01,
            ..thin()
        };
        let a = auto_nodes(&transverse, 0.05).unwrap();
        assert_eq!(a.predicted_phase, "transverse");
        assert_eq!(a.resolved_length, 1.0);
        assert!(a.predicted_alpha_error <= 0.05 * (1.0 + 1e-9));
        // 5 % on a transverse onset takes ~25 000 nodes (measured 4.9 % at 25 169).
        assert!((20_000..30_000).contains(&a.nodes), "{}", a.nodes);
    }

    #[test]
    fn unmeasured_discretisations_and_bad_targets_are_refused() {
        let p = SampleParams {
            mesh: MeshKind::Random,
            ..thin()
        };
        let e = auto_nodes(&p, 0.01).unwrap_err();
        assert!(e.contains("structured") && e.contains("random"), "{e}");
        for bad in [0.0, -0.1, 0.5, f64::NAN] {
            assert!(auto_nodes(&thin(), bad).is_err(), "{bad}");
        }
    }
}
