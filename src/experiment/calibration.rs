//! Calibration of the discrete models on the actual mesh.
//!
//! * Stretching: uniaxial tension of the flat strip, ends on rollers (the
//!   rods carry `y`, `x` is free, `z` held flat), gives the mesh's effective
//!   2D modulus and Poisson ratio. CST is exact; a spring network has its own
//!   modulus (corrected by scaling the springs) and Poisson ratio (which it
//!   cannot choose, so it is recorded).
//! * Bending: the flat mesh mapped onto cylinders of known curvature; the
//!   hinge energy of interior hinges (two spacings away from every edge)
//!   against `B/2 kappa^2` per unit area gives the calibration constant `c`.
//!   Hinge energy on a mesh is anisotropic (triangles inscribed in a curved
//!   surface tilt across their own edges: about +-5 % between 0 and 90
//!   degrees on the triangular lattice, +-1.5 % on blue-noise meshes), so
//!   `c` is calibrated on the curvature that matters here: along the ribbon
//!   (`y`), the direction of the longitudinal wrinkles. Both orientations
//!   are recorded.

use nalgebra::Vector3;

use crate::mechanics::ribbon::{build, Elasticity, Grip};

use crate::mechanics::{hinge, BendModel, StretchModel};
use crate::mesh::Mesh;
use crate::solver::newton::{minimize, NewtonSettings, NewtonWorkspace};

/// What uniaxial tension measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StretchCalibration {
    /// Effective 2D modulus relative to `E h` (1 = exact).
    pub modulus: f64,
    /// Effective Poisson ratio.
    pub poisson: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Measure the effective modulus and Poisson ratio of `stretch` on `mesh`
/// with springs scaled by `spring_scale`.
pub fn measure_stretch(
    mesh: &Mesh,
    stretch: StretchModel,
    poisson: f64,
    spring_scale: f64,
) -> Result<StretchCalibration, String> {
    let el = Elasticity {
        poisson,
        bending_modulus: 0.0,
        spring_scale,
        hinge_calibration: 0.0,
        bending: BendModel::Hinge,
    };
    // Small enough that the response is linear to ~1e-4, large enough that the
    // gradient tolerance sits well above round-off.
    let tension = 1e-4;
    let model = build(mesh, stretch, &el, Grip::Rollers, tension, true);
    let rod = model.n_unknowns - 1;
    let x0: Vec<Vector3<f64>> = model.base.clone();
    let mut q = model.unknowns_from_positions(&x0, &[(rod, 0.0)]);
    let mut ws = NewtonWorkspace::new(&model, faer::Par::Seq).map_err(|e| e.to_string())?;
    let settings =
        NewtonSettings::default().gradient_tolerance(gradient_tolerance(tension, mesh.spacing));
    let report = minimize(&model, &mut q, &settings, &mut ws);
    if !report.converged() {
        return Err(format!(
            "uniaxial calibration did not converge: {:?}, |grad| = {:e}, {} iterations",
            report.termination, report.gradient_norm, report.iterations
        ));
    }
    // The clamp strips are rigid: strain lives on the free length between them.
    let free = crate::mechanics::ribbon::free_length(mesh);
    let strain = q[rod] / free;
    let x = model.positions(&q);
    // Lateral strain from the side edges over the middle third.
    let (mut right, mut nr, mut left, mut nl) = (0.0, 0, 0.0, 0);
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[1].abs() < free / 6.0 {
            if (p[0] - 0.5 * mesh.width).abs() < 1e-12 {
                right += x[i].x - p[0];
                nr += 1;
            } else if (p[0] + 0.5 * mesh.width).abs() < 1e-12 {
                left += x[i].x - p[0];
                nl += 1;
            }
        }
    }
    if nr == 0 || nl == 0 {
        return Err("no side-edge nodes in the middle third".into());
    }
    let lateral = (right / nr as f64 - left / nl as f64) / mesh.width;
    Ok(StretchCalibration {
        modulus: tension / mesh.width / strain,
        poisson: -lateral / strain,
        iterations: report.iterations,
    })
}

/// Newton gradient tolerance for a sheet under tension `tension` with node
/// spacing `spacing` (scaled units): `1e-8` of the nodal force of the tension
/// field, and never below `1e-14`, above the round-off floor of the gradient
/// (about `1e-15` on ribbons with `L/W ~ 20`, measured).
pub fn gradient_tolerance(tension: f64, spacing: f64) -> f64 {
    (1e-8 * tension * spacing).max(1e-14)
}

/// What the cylinders measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BendCalibration {
    /// Ratio of exact to hinge energy (with `c = 1`), cylinder axis along `y` (curvature across the width).
    pub c_curvature_x: f64,
    /// Same, cylinder axis along `x` (curvature along the length).
    pub c_curvature_y: f64,
    /// The calibration constant used: `c_curvature_y` (longitudinal wrinkles bend along `y`).
    pub c: f64,
    /// Hinges in the interior region that entered.
    pub hinges: usize,
}

/// Map the reference node `p` onto a cylinder of curvature `kappa` whose
/// curvature direction makes angle `phi` with `x`.
pub fn cylinder(p: [f64; 2], kappa: f64, phi: f64) -> Vector3<f64> {
    let (s, c) = phi.sin_cos();
    let along = p[0] * c + p[1] * s; // curved coordinate
    let across = -p[0] * s + p[1] * c; // straight (axis) coordinate
    let a = (kappa * along).sin() / kappa;
    let z = (1.0 - (kappa * along).cos()) / kappa;
    Vector3::new(a * c - across * s, a * s + across * c, z)
}

/// Interior hinges: edge midpoint at least two spacings from every boundary.
pub fn interior_hinges(mesh: &Mesh) -> Vec<usize> {
    let margin = 2.0 * mesh.spacing;
    (0..mesh.hinges.len())
        .filter(|&h| {
            let [a, b] = mesh.hinges[h].edge;
            let m = [
                (mesh.nodes[a][0] + mesh.nodes[b][0]) / 2.0,
                (mesh.nodes[a][1] + mesh.nodes[b][1]) / 2.0,
            ];
            m[0].abs() < 0.5 * mesh.width - margin && m[1].abs() < 0.5 * mesh.length - margin
        })
        .collect()
}

/// Ratio of the exact cylinder energy `B/2 kappa^2 A` to the hinge energy
/// with `c = 1` over `hinges` (each hinge owns a third of its two triangles).
pub fn cylinder_ratio(
    mesh: &Mesh,
    hinges: &[usize],
    kappa: f64,
    phi: f64,
    calibration: f64,
) -> f64 {
    let x: Vec<Vector3<f64>> = mesh
        .nodes
        .iter()
        .map(|&p| cylinder(p, kappa, phi))
        .collect();
    let tri_area = |a: usize, b: usize, c: usize| {
        let (p, q, r) = (mesh.nodes[a], mesh.nodes[b], mesh.nodes[c]);
        0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1])).abs()
    };
    let (mut energy, mut area) = (0.0, 0.0);
    for &h in hinges {
        let [a, b] = mesh.hinges[h].edge;
        let [c, d] = mesh.hinges[h].wings;
        let area_sum = tri_area(a, b, c) + tri_area(b, a, d);
        let e = ((mesh.nodes[a][0] - mesh.nodes[b][0]).powi(2)
            + (mesh.nodes[a][1] - mesh.nodes[b][1]).powi(2))
        .sqrt();
        let k = hinge::stiffness(calibration, 1.0, e, area_sum);
        energy += hinge::energy([&x[a], &x[b], &x[c], &x[d]], k);
        area += area_sum / 3.0;
    }
    0.5 * kappa * kappa * area / energy
}

/// Measure the hinge calibration constant on the mesh.
pub fn measure_bending(mesh: &Mesh) -> BendCalibration {
    let hinges = interior_hinges(mesh);
    let kappa = 0.05 / mesh.width;
    let cx = cylinder_ratio(mesh, &hinges, kappa, 0.0, 1.0);
    let cy = cylinder_ratio(mesh, &hinges, kappa, std::f64::consts::FRAC_PI_2, 1.0);
    BendCalibration {
        c_curvature_x: cx,
        c_curvature_y: cy,
        c: cy,
        hinges: hinges.len(),
    }
}
