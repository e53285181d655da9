//! Check 2: uniaxial tension of the flat strip measures the effective
//! modulus and Poisson ratio. CST must be exact (1 %). The uncalibrated
//! springs must lie between bounds computed from the mesh's geometry alone
//! ([`spring_bounds`]), which no measurement sets; the samples then scale
//! them by the measured modulus (`spring_scale`, reported), which makes
//! their modulus `E` by construction.

use nalgebra::{Matrix3, Vector3};
use serde_json::json;

use super::CheckReport;
use crate::experiment::calibration::measure_stretch;
use crate::mechanics::ribbon::free_span;
use crate::mechanics::StretchModel;
use crate::mesh::{Mesh, MeshKind};

/// Relative slack of the bounds: the measurement's strain of `1e-4` (its
/// nonlinearity), its gradient tolerance, and on a random mesh the row of
/// triangles cut by a clamp's innermost node (`5e-4` of the area at 2 000
/// nodes).
const BOUND_SLACK: f64 = 1e-3;

/// Bounds on the uniaxial modulus of the uncalibrated Van Gelder network
/// (`E h = 1`) over the free length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringBounds {
    /// Reuss: the uniform uniaxial stress is statically admissible.
    pub lower: f64,
    /// The uniform strain without lateral contraction, kinematically admissible.
    pub upper: f64,
    /// Area of the triangles averaged over, relative to `W` times the free length.
    pub area_fraction: f64,
}

impl SpringBounds {
    /// Whether the triangles averaged over fill the free length (to the slack).
    pub fn covers_free_length(&self) -> bool {
        (self.area_fraction - 1.0).abs() < BOUND_SLACK
    }

    /// Whether `modulus` lies between the bounds (to the slack).
    pub fn admit(&self, modulus: f64) -> bool {
        self.lower * (1.0 - BOUND_SLACK) <= modulus && modulus <= self.upper * (1.0 + BOUND_SLACK)
    }
}

/// Bounds on the springs' modulus from the triangles' own stiffnesses.
/// Triangle `T` gives each of its edges `A_T / l^2`, so its share of the
/// energy is `A_T / 2 sum_i (n_i . eps n_i)^2`: a constant-strain element
/// with stiffness `C_T = sum_i m_i m_i^T`, `m_i = (c^2, s^2, sqrt 2 c s)`
/// (Mandel) from its edge directions. Lower (Reuss): the uniform uniaxial
/// stress is divergence-free and leaves the sides free, so complementary
/// energy gives `E >= 1 / <S_T,yy>` (`S_T = C_T^-1`, area average; two
/// triangles' shares on one spring only lower the network's complementary
/// energy). Upper: the uniform strain with no lateral strain satisfies the
/// clamps, so `E <= <C_T,yyyy>`. On an equilateral lattice the lower bound
/// is 1 and the upper 9/8.
pub fn spring_bounds(mesh: &Mesh) -> SpringBounds {
    let (bottom, top) = free_span(mesh);
    let (mut area, mut compliance, mut stiffness) = (0.0, 0.0, 0.0);
    for (t, nodes) in mesh.triangles.iter().enumerate() {
        let p = nodes.map(|i| mesh.nodes[i]);
        if !(bottom..=top).contains(&((p[0][1] + p[1][1] + p[2][1]) / 3.0)) {
            continue;
        }
        let mut c = Matrix3::zeros();
        for k in 0..3 {
            let (a, b) = (p[k], p[(k + 1) % 3]);
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            let (cs, sn) = ((b[0] - a[0]) / l, (b[1] - a[1]) / l);
            let m = Vector3::new(cs * cs, sn * sn, std::f64::consts::SQRT_2 * cs * sn);
            c += m * m.transpose();
        }
        let Some(s) = c.try_inverse() else { continue };
        let a = mesh.triangle_area(t);
        area += a;
        compliance += a * s[(1, 1)];
        stiffness += a * c[(1, 1)];
    }
    SpringBounds {
        lower: area / compliance,
        upper: stiffness / area,
        area_fraction: area / (mesh.width * (top - bottom)),
    }
}

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let nu = 1.0 / 3.0;
    let mut figures = serde_json::Map::new();
    let mut pass = true;
    for kind in [MeshKind::Random, MeshKind::Structured] {
        let mesh = super::reference_mesh(nodes, kind, 1)?;
        let cst = measure_stretch(&mesh, StretchModel::Cst, nu, 1.0)?;
        let raw = measure_stretch(&mesh, StretchModel::Springs, nu, 1.0)?;
        let bounds = spring_bounds(&mesh);
        let cst_ok = (cst.modulus - 1.0).abs() < 0.01 && (cst.poisson - nu).abs() < 0.01 * nu;
        let springs_ok = bounds.covers_free_length() && bounds.admit(raw.modulus);
        pass &= cst_ok && springs_ok;
        figures.insert(
            kind.to_string(),
            json!({
                "nodes": mesh.nodes.len(),
                "cst": { "modulus_over_e": cst.modulus, "poisson": cst.poisson, "pass": cst_ok },
                "springs_uncalibrated": {
                    "modulus_over_e": raw.modulus,
                    "poisson": raw.poisson,
                    "lower_bound": bounds.lower,
                    "upper_bound": bounds.upper,
                    "pass": springs_ok,
                },
                "spring_scale": 1.0 / raw.modulus,
            }),
        );
    }
    Ok(CheckReport {
        name: "stretch".into(),
        pass,
        criteria: "cst: E and nu within 1 %; uncalibrated springs between the Reuss bound and the laterally constrained Voigt bound of their triangles, within 0.1 % (Poisson ratio and the samples' spring_scale reported)".into(),
        figures: serde_json::Value::Object(figures),
    })
}
