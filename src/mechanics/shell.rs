//! Shell bending: one element per triangle, a discrete shape operator
//! fitted to the dihedral angles of its three edges, and the plate's energy
//! `B/2 [nu (tr K)^2 + (1 - nu) tr K^2]` per unit area, so the bending
//! Poisson ratio is the material's (a hinge lattice's is -1/3).
//!
//! Stencil `[v0, v1, v2, o0, o1, o2]`: the triangle, counter-clockwise in
//! the flat reference, and across each edge `i` (the one opposite `v_i`)
//! the neighbour's far node `o_i`. Edge `i`'s dihedral angle `theta_i` is
//! the hinge angle of `[v_{i+1}, v_{i+2}, v_i, o_i]` (`hinge::angle`, this
//! triangle first, so one bending sense gives one sign on all three edges).
//!
//! The shape operator `K` (constant on the triangle, in the reference
//! plane) is the one whose surface `z = 1/2 r^T K r`, interpolated
//! linearly on the triangle and each neighbour, has exactly the three
//! angles: the angle across an edge is the jump of the interpolated slope
//! across it, `theta_i = nu_i . (grad z_neighbour - grad z_triangle)`, linear
//! in `K`, a 3 x 3 system `theta = F k` from the reference geometry alone.
//! So the element is exact (to first order in the angles) for every
//! quadratic surface on every mesh, irregular ones included. On a lattice of
//! congruent triangles (each neighbour the point reflection through the
//! shared edge's midpoint) it is the mid-edge-average shape operator of
//! libshell's `MidedgeAverageFormulation` and Grinspun et al. 2006
//! ("Computing discrete shape operators on general meshes"), which on
//! irregular meshes is biased (its mid-edge normal sits off the midpoint:
//! +13 to +16 % stiffer on our random meshes, measured before this fit).
//!
//! With `k = F^-1 theta` the energy is `1/2 theta^T Q theta`, a constant
//! `Q` per triangle; its derivatives follow from those of the hinge angles
//! (already checked against finite differences):
//! `grad E = sum_i (Q theta)_i grad theta_i`,
//! `hess E = sum_ij Q_ij grad theta_i grad theta_j^T + sum_i (Q theta)_i hess theta_i`.
//!
//! A free edge has no neighbour: its angle is whatever makes the triangle's
//! energy least (the bending moment across a free edge vanishes), which
//! condenses `Q` onto the edges that have one (a Schur complement). A
//! triangle with no neighbour at all bends freely.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

use super::hinge;
use super::kernel::LocalDerivatives;

/// The hinge stencil of each edge as local node indices into
/// `[v0, v1, v2, o0, o1, o2]`.
const EDGE_STENCIL: [[usize; 4]; 3] = [[1, 2, 0, 3], [2, 0, 1, 4], [0, 1, 2, 5]];

/// Rest data of one triangle: the energy's quadratic form in the three
/// edge angles (rows and columns of edges without a neighbour are zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellRest {
    /// `E = 1/2 theta^T q theta`.
    pub q: Matrix3<f64>,
    /// Which edges have a neighbour (and so a dihedral angle).
    pub edges: [bool; 3],
}

impl ShellRest {
    /// Rest data of the flat triangle `corners` (counter-clockwise) with
    /// bending modulus `bending_modulus` and Poisson ratio `poisson`;
    /// `far[i]` is the reference position of the neighbour's far node across
    /// edge `i` (opposite corner `i`), `None` on the boundary.
    pub fn new(
        corners: [[f64; 2]; 3],
        far: [Option<[f64; 2]>; 3],
        bending_modulus: f64,
        poisson: f64,
    ) -> Self {
        let edges = far.map(|f| f.is_some());
        let v = corners.map(|c| Vector2::new(c[0], c[1]));
        let origin = (v[0] + v[1] + v[2]) / 3.0;
        let local = |p: Vector2<f64>| p - origin;
        let slope_t = slope_map([local(v[0]), local(v[1]), local(v[2])]);
        // Row i: the angle across edge i per unit curvature component.
        let mut fit = Matrix3::zeros();
        for i in 0..3 {
            let (a, b) = (v[(i + 1) % 3], v[(i + 2) % 3]);
            let t = b - a;
            let outward = Vector2::new(t.y, -t.x) / t.norm();
            // Without a neighbour any non-degenerate row will do: the
            // condensation below minimises over that edge's angle.
            let o = far[i].map_or(a + b - v[i], |f| Vector2::new(f[0], f[1]));
            let slope_n = slope_map([local(b), local(a), local(o)]);
            let row = outward.transpose() * (slope_n - slope_t);
            fit.set_row(i, &row);
        }
        let area = 0.5 * ((v[1] - v[0]).perp(&(v[2] - v[0])));
        let plate = Matrix3::new(
            1.0,
            0.0,
            poisson,
            0.0,
            2.0 * (1.0 - poisson),
            0.0,
            poisson,
            0.0,
            1.0,
        );
        let q = match fit.try_inverse() {
            Some(inv) => inv.transpose() * plate * inv * (bending_modulus * area),
            None => Matrix3::zeros(),
        };
        ShellRest {
            q: condense(q, edges),
            edges,
        }
    }
}

/// The slope `grad z` of the linear interpolant on the triangle `v` of
/// `z = 1/2 r^T K r`, as a linear map of `(K_xx, K_xy, K_yy)`.
fn slope_map(v: [Vector2<f64>; 3]) -> nalgebra::Matrix2x3<f64> {
    let twice_area = (v[1] - v[0]).perp(&(v[2] - v[0]));
    let mut out = nalgebra::Matrix2x3::zeros();
    for a in 0..3 {
        let (b, c) = (v[(a + 1) % 3], v[(a + 2) % 3]);
        let grad = Vector2::new(b.y - c.y, c.x - b.x) / twice_area;
        let p = v[a];
        let z = nalgebra::RowVector3::new(0.5 * p.x * p.x, p.x * p.y, 0.5 * p.y * p.y);
        out += grad * z;
    }
    out
}

/// The least energy over the angles of the edges without a neighbour, as a
/// form in the others (the Schur complement of the missing block).
fn condense(q: Matrix3<f64>, edges: [bool; 3]) -> Matrix3<f64> {
    let present: Vec<usize> = (0..3).filter(|&i| edges[i]).collect();
    let missing: Vec<usize> = (0..3).filter(|&i| !edges[i]).collect();
    let mut out = Matrix3::zeros();
    if present.is_empty() {
        return out;
    }
    if missing.is_empty() {
        return q;
    }
    let qmm = nalgebra::DMatrix::from_fn(missing.len(), missing.len(), |a, b| {
        q[(missing[a], missing[b])]
    });
    let size = qmm.nrows();
    let solve = qmm
        .pseudo_inverse(1e-14 * q.abs().max())
        .unwrap_or_else(|_| nalgebra::DMatrix::zeros(size, size));
    for &r in &present {
        for &c in &present {
            let mut v = q[(r, c)];
            for (a, &ma) in missing.iter().enumerate() {
                for (b, &mb) in missing.iter().enumerate() {
                    v -= q[(r, ma)] * solve[(a, b)] * q[(mb, c)];
                }
            }
            out[(r, c)] = v;
        }
    }
    (out + out.transpose()) * 0.5
}

/// The four stencil nodes of edge `i`'s hinge.
fn edge_nodes<'a>(x: &[&'a Vector3<f64>; 6], i: usize) -> [&'a Vector3<f64>; 4] {
    EDGE_STENCIL[i].map(|l| x[l])
}

/// The three edge angles (0 without a neighbour).
fn angles(x: &[&Vector3<f64>; 6], rest: &ShellRest) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        if rest.edges[i] {
            let n = edge_nodes(x, i);
            hinge::angle(n[0], n[1], n[2], n[3])
        } else {
            0.0
        }
    })
}

/// Energy alone.
pub fn energy(x: [&Vector3<f64>; 6], rest: &ShellRest) -> f64 {
    let t = angles(&x, rest);
    0.5 * t.dot(&(rest.q * t))
}

/// Add `w * g` (a 12-entry hinge gradient of edge `i`) into the element's 18.
fn add_edge(out: &mut SVector<f64, 18>, i: usize, g: &SVector<f64, 12>, w: f64) {
    for (a, &l) in EDGE_STENCIL[i].iter().enumerate() {
        for c in 0..3 {
            out[3 * l + c] += w * g[3 * a + c];
        }
    }
}

/// The 18-entry gradient of edge `i`'s angle from its 12-entry one.
fn spread(i: usize, g: &SVector<f64, 12>) -> SVector<f64, 18> {
    let mut out = SVector::<f64, 18>::zeros();
    add_edge(&mut out, i, g, 1.0);
    out
}

/// Energy and gradient (no Hessian).
pub fn gradient(x: [&Vector3<f64>; 6], rest: &ShellRest) -> (f64, SVector<f64, 18>) {
    let mut theta = Vector3::zeros();
    let mut grads = [SVector::<f64, 12>::zeros(); 3];
    for i in (0..3).filter(|&i| rest.edges[i]) {
        let (t, g) = hinge::angle_gradient(edge_nodes(&x, i));
        theta[i] = t;
        grads[i] = g;
    }
    let moment = rest.q * theta;
    let mut out = SVector::<f64, 18>::zeros();
    for i in (0..3).filter(|&i| rest.edges[i]) {
        add_edge(&mut out, i, &grads[i], moment[i]);
    }
    (0.5 * theta.dot(&moment), out)
}

/// Energy, gradient and Hessian. With `project`, the angles' own curvature
/// (`sum_i (Q theta)_i hess theta_i`) is dropped, leaving the positive
/// semi-definite Gauss–Newton part (the projected-Newton fallback).
pub fn derivatives(x: [&Vector3<f64>; 6], rest: &ShellRest, project: bool) -> LocalDerivatives<18> {
    let mut theta = Vector3::zeros();
    let mut grads = [SVector::<f64, 18>::zeros(); 3];
    let mut hessians = [SMatrix::<f64, 12, 12>::zeros(); 3];
    for i in (0..3).filter(|&i| rest.edges[i]) {
        let (t, g, h) = hinge::angle_derivatives(edge_nodes(&x, i));
        theta[i] = t;
        grads[i] = spread(i, &g);
        hessians[i] = h;
    }
    let moment = rest.q * theta;
    let mut gradient = SVector::<f64, 18>::zeros();
    let mut hessian = SMatrix::<f64, 18, 18>::zeros();
    for i in 0..3 {
        gradient += grads[i] * moment[i];
        for j in 0..3 {
            if rest.q[(i, j)] != 0.0 {
                hessian += grads[i] * grads[j].transpose() * rest.q[(i, j)];
            }
        }
    }
    if !project {
        for i in (0..3).filter(|&i| rest.edges[i]) {
            let s = &EDGE_STENCIL[i];
            for (a, &la) in s.iter().enumerate() {
                for (b, &lb) in s.iter().enumerate() {
                    let block = hessians[i].fixed_view::<3, 3>(3 * a, 3 * b) * moment[i];
                    let mut target = hessian.fixed_view_mut::<3, 3>(3 * la, 3 * lb);
                    target += block;
                }
            }
        }
    }
    LocalDerivatives {
        energy: 0.5 * theta.dot(&moment),
        gradient,
        hessian,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::kernel::fd;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn nodes(x: &SVector<f64, 18>) -> [Vector3<f64>; 6] {
        std::array::from_fn(|n| Vector3::new(x[3 * n], x[3 * n + 1], x[3 * n + 2]))
    }

    fn refs(n: &[Vector3<f64>; 6]) -> [&Vector3<f64>; 6] {
        std::array::from_fn(|i| &n[i])
    }

    /// A flat triangle with its three neighbours' far nodes (each the
    /// reflection of the opposite corner through the edge, jittered).
    fn flat_stencil(rng: &mut ChaCha8Rng) -> [[f64; 2]; 6] {
        let v = [
            [0.0, 0.0],
            [
                1.0 + rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
            ],
            [
                rng.random_range(0.2..0.8),
                0.9 + rng.random_range(-0.2..0.2),
            ],
        ];
        let mut out = [[0.0; 2]; 6];
        out[..3].copy_from_slice(&v);
        for i in 0..3 {
            let (a, b, c) = (v[(i + 1) % 3], v[(i + 2) % 3], v[i]);
            out[3 + i] = [
                a[0] + b[0] - c[0] + rng.random_range(-0.1..0.1),
                a[1] + b[1] - c[1] + rng.random_range(-0.1..0.1),
            ];
        }
        out
    }

    /// The stencil folded out of plane and jittered: a bent configuration.
    fn bent(flat: &[[f64; 2]; 6], rng: &mut ChaCha8Rng) -> SVector<f64, 18> {
        SVector::<f64, 18>::from_fn(|r, _| {
            let (n, c) = (r / 3, r % 3);
            let base = if c < 2 {
                flat[n][c]
            } else {
                0.3 * flat[n][0] * flat[n][1]
            };
            base + rng.random_range(-0.15..0.15)
        })
    }

    fn rest_of(flat: &[[f64; 2]; 6], edges: [bool; 3], b: f64, nu: f64) -> ShellRest {
        let far = std::array::from_fn(|i| edges[i].then_some(flat[3 + i]));
        ShellRest::new([flat[0], flat[1], flat[2]], far, b, nu)
    }

    #[test]
    fn derivatives_match_finite_differences_with_and_without_neighbours() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for trial in 0..60 {
            let flat = flat_stencil(&mut rng);
            let edges = [trial % 4 != 1, trial % 4 != 2, trial % 5 != 3];
            let rest = rest_of(&flat, edges, rng.random_range(0.1..2.0), 0.3);
            let x = bent(&flat, &mut rng);
            let (eg, eh) = fd::check(
                &x,
                |x| energy(refs(&nodes(x)), &rest),
                |x| {
                    let d = derivatives(refs(&nodes(x)), &rest, false);
                    (d.gradient, d.hessian)
                },
                1e-6,
            );
            assert!(
                eg < 1e-6 && eh < 1e-5,
                "trial {trial}: gradient {eg:e}, hessian {eh:e}"
            );
            let n = nodes(&x);
            let full = derivatives(refs(&n), &rest, false);
            let (e, g) = gradient(refs(&n), &rest);
            assert!((full.gradient - g).abs().max() <= 1e-13 * g.abs().max());
            assert!((full.energy - e).abs() <= 1e-14 * e.abs());
        }
    }

    #[test]
    fn projected_hessian_is_positive_semidefinite() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for _ in 0..20 {
            let flat = flat_stencil(&mut rng);
            let rest = rest_of(&flat, [true; 3], 1.0, 0.3);
            let x = bent(&flat, &mut rng);
            let h = derivatives(refs(&nodes(&x)), &rest, true).hessian;
            let min = h.symmetric_eigenvalues().min();
            assert!(min > -1e-12 * h.abs().max(), "{min:e}");
        }
    }

    #[test]
    fn rigid_motions_cost_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let flat = flat_stencil(&mut rng);
        let rest = rest_of(&flat, [true; 3], 1.0, 0.3);
        let x = bent(&flat, &mut rng);
        let d = derivatives(refs(&nodes(&x)), &rest, false);
        for axis in 0..3 {
            let t = SVector::<f64, 18>::from_fn(|r, _| if r % 3 == axis { 1.0 } else { 0.0 });
            assert!(d.gradient.dot(&t).abs() < 1e-12 * d.gradient.norm());
            assert!((d.hessian * t).abs().max() < 1e-10 * d.hessian.abs().max());
        }
    }

    /// The stencil `flat` mapped onto `z = 1/2 r^T k r` (constant
    /// curvature tensor `k`): the element's energy, and the plate's.
    fn curved_energy(flat: &[[f64; 2]; 6], k: nalgebra::Matrix2<f64>, nu: f64) -> (f64, f64) {
        let rest = rest_of(flat, [true; 3], 1.0, nu);
        let lift = |p: [f64; 2]| {
            let r = Vector2::new(p[0], p[1]);
            Vector3::new(p[0], p[1], 0.5 * r.dot(&(k * r)))
        };
        let x: [Vector3<f64>; 6] = flat.map(lift);
        let (a, b, c) = (flat[0], flat[1], flat[2]);
        let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
        let plate = 0.5 * (nu * k.trace().powi(2) + (1.0 - nu) * (k * k).trace()) * area;
        (energy(refs(&x), &rest), plate)
    }

    #[test]
    fn quadratic_surfaces_give_the_plate_energy_on_irregular_stencils() {
        // Cylinders in any direction, a pure twist and a saddle, on random
        // (irregular) stencils: the plate's energy with the material's
        // Poisson ratio, to the second order of the angles (1e-3 here).
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let nu = 0.3;
        let small = 1e-2;
        for _ in 0..40 {
            let unit = flat_stencil(&mut rng);
            let flat = unit.map(|p| [0.01 * p[0], 0.01 * p[1]]);
            let deg: f64 = rng.random_range(0.0..180.0);
            let d = Vector2::new(deg.to_radians().cos(), deg.to_radians().sin());
            let shapes = [
                d * d.transpose() * small,
                nalgebra::Matrix2::new(0.0, small, small, 0.0),
                nalgebra::Matrix2::new(small, 0.3 * small, 0.3 * small, -0.6 * small),
            ];
            for k in shapes {
                let (e, plate) = curved_energy(&flat, k, nu);
                assert!((e / plate - 1.0).abs() < 1e-3, "{k}: {}", e / plate);
            }
        }
    }

    #[test]
    fn a_twist_costs_one_minus_nu_not_the_hinges_four_thirds() {
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let flat = flat_stencil(&mut rng).map(|p| [0.01 * p[0], 0.01 * p[1]]);
        for nu in [0.0, 1.0 / 3.0, 0.45] {
            let tau = 1e-2;
            let (e, _) = curved_energy(&flat, nalgebra::Matrix2::new(0.0, tau, tau, 0.0), nu);
            let (a, b, c) = (flat[0], flat[1], flat[2]);
            let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
            let exact = (1.0 - nu) * tau * tau * area;
            assert!((e / exact - 1.0).abs() < 1e-3, "nu {nu}: {}", e / exact);
        }
    }

    #[test]
    fn a_free_edge_carries_no_moment() {
        // With edge 0 free, bending the triangle across it (a cylinder whose
        // axis runs along edge 0) costs nothing more than the other two
        // edges demand: the condensed form is the least energy over the
        // free angle.
        let flat = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.3, 0.8],
            [1.3, 0.8],
            [-0.7, 0.8],
            [0.7, -0.8],
        ];
        let full = rest_of(&flat, [true; 3], 1.0, 0.3);
        let free = rest_of(&flat, [false, true, true], 1.0, 0.3);
        assert!(free.q.row(0).abs().max() == 0.0 && free.q.column(0).abs().max() == 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        for _ in 0..20 {
            let t = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let condensed = 0.5 * t.dot(&(free.q * t));
            // The full form's least value over t[0], directly.
            let q = &full.q;
            let t0 = -(q[(0, 1)] * t[1] + q[(0, 2)] * t[2]) / q[(0, 0)];
            let u = Vector3::new(t0, t[1], t[2]);
            let least = 0.5 * u.dot(&(q * u));
            assert!(
                (condensed - least).abs() <= 1e-12 * q.abs().max(),
                "{condensed} vs {least}"
            );
        }
    }
}
