//! Check 3: bending energies of prescribed shapes against the plate's.
//!
//! The flat mesh is mapped onto cylinders (isometric) whose curvature makes
//! 0, 45 and 90 degrees with `x`, and onto a helicoid of small twist (a
//! pure twist, zero mean curvature). The plate stores `B/2 kappa^2` per
//! unit area in a cylinder and `(1 - nu) B tau^2` in a twist, so the ratios
//! of the discrete energies to those give the effective modulus `B_eff/B`
//! per direction and the bending Poisson ratio
//! `nu_b = 1 - (1 - nu) R_twist / R_cyl` (`R_cyl` the mean of the 0 and 90
//! degree ratios).
//!
//! Every triangle whose three edges are interior enters with its own area,
//! so no window decides which edges count: a hinge's energy is split
//! between its two triangles in proportion to their areas, and a triangle
//! then holds one share of each of its three edges (on a lattice, one edge
//! of each orientation). The old calibration window (hinges two spacings
//! from the sides, `experiment::calibration`) is reported beside it: on a
//! narrow lattice it cut the edges along `x` unevenly and inflated `c_y`.
//!
//! Elements: the hinge at the constant the samples use (`c` measured by
//! the window), and the shell element (`mechanics::shell`, no constant).
//! Pass, from the methods' errors: on the structured lattice (congruent
//! triangles, where the hinge is isotropic) the unbiased hinge constant of
//! the wrinkle direction `c_y` within 0.5 % of the equilateral `1/2`; on
//! both meshes the shell's cylinders within 1 % and its `nu_b` within 2 %
//! of `nu` (the element is exact for quadratic surfaces to second order in
//! the angles: `kappa W = 0.2` leaves about `1e-4`). The hinge's `nu_b`
//! (-1/3 on a lattice, whatever `nu`) and its `c_x` (which tends to 1/2
//! under refinement: the lattice's columns at the free sides are not those
//! of an equilateral lattice) are reported, not judged.

use nalgebra::Vector3;
use serde_json::json;

use super::CheckReport;
use crate::experiment::calibration::{cylinder, measure_bending};
use crate::experiment::SampleParams;
use crate::mechanics::ribbon::{hinge_elements, shell_elements, Elasticity};
use crate::mechanics::{hinge, shell, BendModel};
use crate::mesh::{Mesh, MeshKind};

/// Curvature of the cylinders, `kappa W`.
const KAPPA_W: f64 = 0.2;
/// Twist of the helicoid, `tau W` (small: its energy density varies by
/// `(tau x)^2` across the width).
const TAU_W: f64 = 0.02;

/// A prescribed shape and the plate's energy density in it (per unit `B`).
struct Shape {
    name: String,
    map: Box<dyn Fn([f64; 2]) -> Vector3<f64>>,
    density: f64,
}

fn shapes(width: f64, nu: f64) -> Vec<Shape> {
    let kappa = KAPPA_W / width;
    let tau = TAU_W / width;
    let mut out: Vec<Shape> = [0.0f64, 45.0, 90.0]
        .iter()
        .map(|&deg| Shape {
            name: format!("cylinder_{deg}"),
            map: Box::new(move |p| cylinder(p, kappa, deg.to_radians())),
            density: 0.5 * kappa * kappa,
        })
        .collect();
    out.push(Shape {
        name: "twist".into(),
        map: Box::new(move |p| {
            let (s, c) = (tau * p[1]).sin_cos();
            Vector3::new(p[0] * c, p[1], p[0] * s)
        }),
        density: (1.0 - nu) * tau * tau,
    });
    out
}

/// Triangles whose three edges are interior.
fn full_triangles(mesh: &Mesh) -> Vec<usize> {
    let mut interior_edges = vec![0u8; mesh.triangles.len()];
    for t in mesh.edge_triangles.iter().filter(|t| t[1].is_some()) {
        for &tri in t.iter().flatten() {
            interior_edges[tri] += 1;
        }
    }
    (0..mesh.triangles.len())
        .filter(|&t| interior_edges[t] == 3)
        .collect()
}

/// Ratio of the discrete bending energy of `model` on the full triangles
/// to the plate's, in `shape`.
fn energy_ratio(mesh: &Mesh, el: &Elasticity, shape: &Shape, full: &[usize]) -> f64 {
    let x: Vec<Vector3<f64>> = mesh.nodes.iter().map(|&p| (shape.map)(p)).collect();
    let area: Vec<f64> = (0..mesh.triangles.len())
        .map(|t| mesh.triangle_area(t))
        .collect();
    let exact: f64 =
        full.iter().map(|&t| area[t]).sum::<f64>() * shape.density * el.bending_modulus;
    let discrete = match el.bending {
        BendModel::Shell => {
            let shells = shell_elements(mesh, el);
            full.iter()
                .map(|&t| shell::energy(shells[t].nodes.map(|n| &x[n]), &shells[t].rest))
                .sum::<f64>()
        }
        BendModel::Hinge => {
            let hinges = hinge_elements(mesh, el);
            let in_full = {
                let mut f = vec![false; mesh.triangles.len()];
                full.iter().for_each(|&t| f[t] = true);
                f
            };
            // Hinges follow the interior edges in edge order.
            let interior = mesh.edge_triangles.iter().filter(|t| t[1].is_some());
            interior
                .zip(&hinges)
                .map(|(tris, h)| {
                    let n = h.nodes;
                    let e = hinge::energy([&x[n[0]], &x[n[1]], &x[n[2]], &x[n[3]]], h.k);
                    let (a, b) = (tris[0].unwrap(), tris[1].unwrap());
                    let share = |t: usize| if in_full[t] { area[t] } else { 0.0 };
                    e * (share(a) + share(b)) / (area[a] + area[b])
                })
                .sum::<f64>()
        }
    };
    discrete / exact
}

/// The ratios of one element on one mesh, with `B_eff/B` and `nu_b`.
fn element_figures(mesh: &Mesh, el: &Elasticity, full: &[usize]) -> serde_json::Value {
    let mut ratios = serde_json::Map::new();
    let mut by_name = std::collections::HashMap::new();
    for shape in shapes(mesh.width, el.poisson) {
        let r = energy_ratio(mesh, el, &shape, full);
        ratios.insert(shape.name.clone(), json!(r));
        by_name.insert(shape.name, r);
    }
    let cyl = 0.5 * (by_name["cylinder_0"] + by_name["cylinder_90"]);
    let nu_b = 1.0 - (1.0 - el.poisson) * by_name["twist"] / cyl;
    json!({ "energy_over_plate": ratios, "b_eff_over_b": cyl, "nu_b": nu_b })
}

/// The unbiased hinge constants: `c` that makes the cylinder curved along
/// `x` and along `y` exact, every full triangle counted.
fn unbiased_hinge_constants(mesh: &Mesh, el: &Elasticity, full: &[usize]) -> (f64, f64) {
    let unit = Elasticity {
        hinge_calibration: 1.0,
        bending: BendModel::Hinge,
        ..*el
    };
    let s = shapes(mesh.width, el.poisson);
    (
        1.0 / energy_ratio(mesh, &unit, &s[0], full),
        1.0 / energy_ratio(mesh, &unit, &s[2], full),
    )
}

/// Run the check.
pub fn run(nodes: usize) -> Result<CheckReport, String> {
    let p = SampleParams::default();
    let mut figures = serde_json::Map::new();
    let mut pass = true;
    for kind in [MeshKind::Random, MeshKind::Structured] {
        let mesh = super::reference_mesh(nodes, kind, 1)?;
        let full = full_triangles(&mesh);
        let window = measure_bending(&mesh);
        let hinge_el = Elasticity {
            poisson: p.poisson,
            bending_modulus: 1.0,
            spring_scale: 1.0,
            hinge_calibration: window.c,
            bending: BendModel::Hinge,
        };
        let (cx, cy) = unbiased_hinge_constants(&mesh, &hinge_el, &full);
        let shell_el = Elasticity {
            bending: BendModel::Shell,
            ..hinge_el
        };
        let hinge = element_figures(&mesh, &hinge_el, &full);
        let shell = element_figures(&mesh, &shell_el, &full);
        let (cyl_tol, nu_tol) = (0.01, 0.02 * p.poisson);
        let cylinders_ok = ["cylinder_0", "cylinder_45", "cylinder_90"]
            .iter()
            .all(|k| (shell["energy_over_plate"][k].as_f64().unwrap() - 1.0).abs() < cyl_tol);
        let nu_ok = (shell["nu_b"].as_f64().unwrap() - p.poisson).abs() < nu_tol;
        pass &= cylinders_ok && nu_ok;
        if kind == MeshKind::Structured {
            pass &= (cy - 0.5).abs() < 0.0025;
        }
        figures.insert(
            kind.to_string(),
            json!({
                "nodes": mesh.nodes.len(),
                "full_triangles": full.len(),
                "hinge_constant": {
                    "unbiased_c_curvature_x": cx,
                    "unbiased_c_curvature_y": cy,
                    "window_c_curvature_x": window.c_curvature_x,
                    "window_c_curvature_y": window.c_curvature_y,
                    "window_hinges": window.hinges,
                },
                "hinge": hinge,
                "shell": shell,
            }),
        );
    }
    Ok(CheckReport {
        name: "bend".into(),
        pass,
        criteria: format!(
            "cylinders (kappa W = {KAPPA_W}) at 0, 45, 90 deg and a twist (tau W = {TAU_W}) against the plate, every triangle with three interior edges: shell cylinders within 1 % and nu_b within 2 % of nu on both meshes; structured lattice, unbiased hinge c_y (the wrinkle direction) within 0.5 % of 1/2; the hinge's nu_b and c_x reported"
        ),
        figures: serde_json::Value::Object(figures),
    })
}
