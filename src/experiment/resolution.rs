//! `nodes = "auto"`: the mesh a sample needs for a target accuracy.
//!
//! A mesh must resolve the shortest length of the critical mode: its
//! wavelength `lambda` along the ribbon or its extent across it, whichever is
//! smaller. The continuum analysis ([`crate::lsa`], milliseconds, no mesh)
//! predicts both before anything is meshed; the accuracy study
//! (`sweeps/accuracy.toml`, `ribbon report --study accuracy`) measured how
//! the relative error of `alpha_c` and of `lambda_lon` falls with the
//! points per resolved length on the structured CST lattice, with each
//! bending element. This module inverts that law: from a target error to a
//! spacing, from the spacing to a node count.
//!
//! Which element: the shell ([`STRUCTURED_CST_SHELL`]) converges
//! monotonically at order 2.5 to 3.4 on every ribbon measured (1/eps 2.5 to
//! 80) and has the plate's bending Poisson ratio; the hinge
//! ([`STRUCTURED_CST_HINGE`]) needs about half the nodes for a target on thin
//! ribbons but converges at order 0.8 at 1/eps = 2.5, so `auto` sizes it
//! only from 1/eps = 20 and refuses below. The shipped sweeps that use
//! `auto` choose the shell.
//!
//! Only discretisations whose error law was measured can be sized this way.
//! The published random mesh with springs converges too slowly and too
//! irregularly (order 0.2 in the spacing: 3.7 % low at 24 000 nodes) for
//! any node count to promise a target; `auto` refuses it and says why.

use serde::Serialize;

use super::params::SampleParams;
use crate::lsa::{self, LsaOnset, LsaSettings, StripSpec};
use crate::mechanics::{BendModel, StretchModel};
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

/// The error laws of one discretisation (mesh kind, stretch and bending model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorModel {
    /// `alpha_c` of a longitudinal mode (stability criterion).
    pub alpha_c: ErrorLaw,
    /// `lambda_lon` (wavelength of the critical mode).
    pub lambda: ErrorLaw,
    /// `alpha_c` of a transverse mode, whose resolved length is the width.
    pub transverse: ErrorLaw,
    /// Smallest `1/eps` the laws hold at: below it `auto` refuses, saying
    /// [`ErrorModel::below_range`].
    pub min_inv_eps: f64,
    /// Why the laws do not hold below `min_inv_eps`, and what does.
    pub below_range: &'static str,
}

/// A predicted *transverse* mode (the cross-sections bow): `alpha_c`
/// converges at order 1.7 in the spacing over the width, far slower than the
/// longitudinal onset, from above. Measured at h/W 0.005, T 0.01 (1/eps 400),
/// onset only, structured CST, on 1 586 / 2 887 / 5 862 / 11 784 / 25 169
/// nodes: hinge 9.31 / 8.13 / 7.20 / 6.71 / 6.43 (errors 52 / 33 / 17 / 9.5
/// / 4.9 % from the Richardson limit 6.13 of the three finest), shell 9.09 /
/// 7.97 / 7.11 / 6.66 / 6.41 (49 / 31 / 16.5 / 9.0 / 5.0 % from 6.11). The
/// envelope covers both elements.
const TRANSVERSE: ErrorLaw = ErrorLaw {
    coefficient: 24.0,
    order: 1.74,
};

/// Structured lattice, constant-strain triangles, hinge bending (the unbiased
/// calibration): upper envelopes of the errors of the accuracy study
/// (`ribbon run sweeps/accuracy.toml`, onset only, each against the
/// Richardson limit of its series to 45 552 nodes, or its finest where the
/// series is not monotone), points per resolved length `l`:
///
/// | 1/eps | points | 2.7 | 3.7 | 5.3 | 7.5 | 10.9 | 14.7 |
/// |---|---|---|---|---|---|---|---|
/// | 80 | `alpha_c` % | -3.72 | -1.79 | -0.69 | -0.24 | -0.05 | -0.01 |
/// | 80 | `lambda_lon` % | -5.53 | -2.79 | -1.25 | -0.48 | -0.18 | -0.08 |
///
/// | 1/eps | points | 4.0 | 5.3 | 7.6 | 10.8 | 15.7 | 21.1 |
/// |---|---|---|---|---|---|---|---|
/// | 20 | `alpha_c` % | -1.06 | -0.32 | +0.06 | +0.11 | +0.08 | 0 |
/// | 20 | `lambda_lon` % | -7.04 | -4.09 | -2.08 | -0.90 | -0.36 | -0.16 |
///
/// `alpha_c` converges at order 2.7 on the thin ribbon; on the 1/eps = 20
/// one it overshoots by 0.1 % and comes back (not monotone below 0.2 %).
/// `lambda_lon` converges at order 2, the 1/eps = 20 ribbon setting its
/// envelope. At 1/eps = 2.5 (h/W 0.02) the hinge converges at order 0.8
/// (+3.4 % at 1 586 nodes, +0.87 % at 45 552 from a Richardson limit 1.2 %
/// below the continuum): no node count promises a target there, so these
/// laws hold from 1/eps = 20.
pub const STRUCTURED_CST_HINGE: ErrorModel = ErrorModel {
    alpha_c: ErrorLaw {
        coefficient: 0.62,
        order: 2.7,
    },
    lambda: ErrorLaw {
        coefficient: 1.2,
        order: 2.0,
    },
    transverse: TRANSVERSE,
    min_inv_eps: 20.0,
    below_range: "below it the hinge converges at order 0.8 and no node count promises a target: use bend = \"shell\", whose laws hold from 1/eps = 2.5",
};

/// Structured lattice, constant-strain triangles, shell bending: the same
/// study. Every series converges monotonically from below at order 2.5 to
/// 3.4, on all three ribbons:
///
/// | 1/eps | points | | | | | | |
/// |---|---|---|---|---|---|---|---|
/// | 80 | | 2.7 | 3.7 | 5.3 | 7.5 | 10.9 | 14.7 |
/// | 80 | `alpha_c` % | -7.75 | -3.77 | -1.66 | -0.72 | -0.28 | -0.12 |
/// | 80 | `lambda_lon` % | -16.9 | -7.47 | -3.37 | -1.55 | -0.65 | -0.30 |
/// | 20 | | 4.0 | 5.3 | 7.6 | 10.8 | 15.7 | 21.1 |
/// | 20 | `alpha_c` % | -5.85 | -2.63 | -1.04 | -0.41 | -0.14 | -0.05 |
/// | 20 | `lambda_lon` % | -14.7 | -8.20 | -4.16 | -1.92 | -0.82 | -0.40 |
/// | 2.5 | | 6.5 | 8.7 | 12.4 | 17.6 | 25.7 | 34.6 |
/// | 2.5 | `alpha_c` % | -3.41 | -1.58 | -0.62 | -0.23 | -0.07 | -0.03 |
/// | 2.5 | `lambda_lon` % | +0.02 | +0.04 | +0.08 | +0.04 | +0.02 | 0 |
///
/// The thick ribbon sets the `alpha_c` envelope (order 2.5). The
/// `lambda_lon` envelope (order 2) of these three, `2.4 p^-2`, left the
/// demo's two `1/eps = 10` ribbons 2.8 and 2.9 % off at a 2 % target
/// (against their own series to 45 000 nodes); at 3.5 one of them was still
/// 2.01 % off, and at 3.6 all nine demo ribbons are within 2 % (lambda
/// at most 1.84 %, `alpha_c` 0.24 %; README "Automatic meshes"). The shell
/// needs about twice the nodes of the hinge for a target and costs 1.4
/// times as much per node, but its law holds over the whole range.
pub const STRUCTURED_CST_SHELL: ErrorModel = ErrorModel {
    alpha_c: ErrorLaw {
        coefficient: 3.6,
        order: 2.5,
    },
    lambda: ErrorLaw {
        coefficient: 3.6,
        order: 2.0,
    },
    transverse: TRANSVERSE,
    // Measured from 1/eps = 2.5 to 80 without a failure of the law.
    min_inv_eps: 0.0,
    below_range: "",
};

/// The measured error model of a discretisation, or why there is none.
pub fn error_model(
    mesh: MeshKind,
    stretch: StretchModel,
    bend: BendModel,
) -> Result<ErrorModel, String> {
    match (mesh, stretch, bend) {
        (MeshKind::Structured, StretchModel::Cst, BendModel::Hinge) => Ok(STRUCTURED_CST_HINGE),
        (MeshKind::Structured, StretchModel::Cst, BendModel::Shell) => Ok(STRUCTURED_CST_SHELL),
        (mesh, stretch, _) => Err(format!(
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
    let model = error_model(p.mesh, p.stretch, p.bend)?;
    let inv_eps = crate::units::inv_eps(p.h_over_w, p.tension);
    if inv_eps < model.min_inv_eps * (1.0 - 1e-9) {
        return Err(format!(
            "nodes = \"auto\" with bend = \"{}\" is sized by error laws measured from 1/eps = {} (this sample: 1/eps = {inv_eps:.3}); {}",
            p.bend, model.min_inv_eps, model.below_range
        ));
    }
    let mode = predict_mode(p)?;
    let aspect = p.length / p.width;
    let length = resolved_length(&mode);
    // A transverse mode has no wrinkle wavelength to resolve: only its
    // onset's (slower) law applies.
    let transverse = mode.phase == "transverse";
    let alpha_law = if transverse {
        model.transverse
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
        let shell = SampleParams {
            bend: BendModel::Shell,
            ..thin()
        };
        let thick = SampleParams {
            h_over_w: 0.02,
            tension: 0.001,
            ..shell.clone()
        };
        let a = auto_nodes(&shell, 0.003).unwrap();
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

    #[test]
    fn the_hinge_is_refused_below_the_bendability_its_law_was_measured_at() {
        let thick = SampleParams {
            h_over_w: 0.02,
            tension: 0.001,
            ..thin()
        };
        let e = auto_nodes(&thick, 0.02).unwrap_err();
        assert!(e.contains("shell") && e.contains("2.5"), "{e}");
        let shell = SampleParams {
            bend: BendModel::Shell,
            ..thick
        };
        assert!(auto_nodes(&shell, 0.02).is_ok());
    }
}
