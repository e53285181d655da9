//! Discrete-shell bending hinges, `E = k theta^2`, on every interior edge.
//!
//! Stencil `[a, b, c, d]`: edge `a -> b`, wing `c` of triangle `(a, b, c)`,
//! wing `d` of triangle `(b, a, d)` (both counter-clockwise in the flat
//! reference). `theta` is the signed angle between the two face normals,
//! computed with `atan2` (never `acos`), zero in the flat reference.
//! Stiffness `k = c B |e|^2 / (A_1 + A_2)` with the calibration constant `c`
//! (`1/2` on an equilateral lattice; measured on random meshes).
//!
//! Gradient: moving a wing along its face normal by `s` rotates that face by
//! `s / h` (h = the wing's height over the edge), so
//! `dtheta/dc = -|e| N1 / |N1|^2`, `dtheta/dd = -|e| N2 / |N2|^2`, and the
//! edge nodes follow from translation and rotation invariance with the
//! projections `t_c, t_d` of the wings onto the edge. The Hessian is the
//! exact Jacobian of that gradient (checked against finite differences).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::kernel::{cross_matrix, LocalDerivatives};

/// Hinge stiffness `k = c B |e|^2 / (A_1 + A_2)`.
pub fn stiffness(calibration: f64, bending_modulus: f64, edge_len: f64, area_sum: f64) -> f64 {
    calibration * bending_modulus * edge_len * edge_len / area_sum
}

/// Signed dihedral angle of the hinge `[a, b, c, d]`.
#[inline]
pub fn angle(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let e = b - a;
    let n1 = e.cross(&(c - a));
    let n2 = (d - a).cross(&e);
    let sin = n1.cross(&n2).dot(&e) / e.norm();
    let cos = n1.dot(&n2);
    sin.atan2(cos)
}

/// Energy alone.
#[inline]
pub fn energy(x: [&Vector3<f64>; 4], k: f64) -> f64 {
    let t = angle(x[0], x[1], x[2], x[3]);
    k * t * t
}

/// Angle and its gradient with respect to `[a, b, c, d]` (the first half
/// of [`angle_derivatives`]).
pub fn angle_gradient(x: [&Vector3<f64>; 4]) -> (f64, SVector<f64, 12>) {
    let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
    let e = b - a;
    let u = c - a;
    let v = d - a;
    let e2 = e.norm_squared();
    let el = e2.sqrt();
    let n1 = e.cross(&u);
    let n2 = v.cross(&e);
    let theta = (n1.cross(&n2).dot(&(e / el))).atan2(n1.dot(&n2));
    let gc = -n1 * (el / n1.norm_squared());
    let gd = -n2 * (el / n2.norm_squared());
    let tc = u.dot(&e) / e2;
    let td = v.dot(&e) / e2;
    let mut grad = SVector::<f64, 12>::zeros();
    grad.fixed_rows_mut::<3>(0)
        .copy_from(&(-gc * (1.0 - tc) - gd * (1.0 - td)));
    grad.fixed_rows_mut::<3>(3).copy_from(&(-gc * tc - gd * td));
    grad.fixed_rows_mut::<3>(6).copy_from(&gc);
    grad.fixed_rows_mut::<3>(9).copy_from(&gd);
    (theta, grad)
}

/// Energy and gradient of `k theta^2` (no Hessian).
pub fn gradient(x: [&Vector3<f64>; 4], k: f64) -> (f64, SVector<f64, 12>) {
    let (theta, g) = angle_gradient(x);
    (k * theta * theta, g * (2.0 * k * theta))
}

/// Angle, its gradient and its Hessian with respect to `[a, b, c, d]`.
pub fn angle_derivatives(x: [&Vector3<f64>; 4]) -> (f64, SVector<f64, 12>, SMatrix<f64, 12, 12>) {
    let (theta, grad, j) = angle_jacobian(x);
    (theta, grad, (j + j.transpose()) * 0.5)
}

/// Angle, its gradient, and the Jacobian of that gradient as the chain
/// rule gives it (symmetric up to round-off; its symmetric part is the
/// Hessian).
fn angle_jacobian(x: [&Vector3<f64>; 4]) -> (f64, SVector<f64, 12>, SMatrix<f64, 12, 12>) {
    let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
    let e = b - a;
    let u = c - a;
    let v = d - a;
    let e2 = e.norm_squared();
    let el = e2.sqrt();
    let eh = e / el;
    let n1 = e.cross(&u);
    let n2 = v.cross(&e);
    let n1sq = n1.norm_squared();
    let n2sq = n2.norm_squared();
    let theta = (n1.cross(&n2).dot(&eh)).atan2(n1.dot(&n2));

    let f1 = n1 / n1sq;
    let f2 = n2 / n2sq;
    let gc = -f1 * el;
    let gd = -f2 * el;
    let tc = u.dot(&e) / e2;
    let td = v.dot(&e) / e2;
    let ga = -gc * (1.0 - tc) - gd * (1.0 - td);
    let gb = -gc * tc - gd * td;

    // d(N/|N|^2) = M dN with M = (I - 2 n n^T) / |N|^2.
    let m1 = (Matrix3::identity() - n1 * n1.transpose() * (2.0 / n1sq)) / n1sq;
    let m2 = (Matrix3::identity() - n2 * n2.transpose() * (2.0 / n2sq)) / n2sq;
    let ex = cross_matrix(&e);
    // Jacobians of g_c and g_d with respect to a, b, c, d.
    let jc = [
        f1 * eh.transpose() - m1 * cross_matrix(&(c - b)) * el,
        -f1 * eh.transpose() + m1 * cross_matrix(&u) * el,
        -m1 * ex * el,
        Matrix3::zeros(),
    ];
    let jd = [
        f2 * eh.transpose() - m2 * cross_matrix(&(b - d)) * el,
        -f2 * eh.transpose() - m2 * cross_matrix(&v) * el,
        Matrix3::zeros(),
        m2 * ex * el,
    ];
    // Gradients of the projections t_c, t_d.
    let dtc = [
        ((e + u) * -1.0 + e * (2.0 * tc)) / e2,
        (u - e * (2.0 * tc)) / e2,
        e / e2,
        Vector3::zeros(),
    ];
    let dtd = [
        ((e + v) * -1.0 + e * (2.0 * td)) / e2,
        (v - e * (2.0 * td)) / e2,
        Vector3::zeros(),
        e / e2,
    ];

    let mut grad = SVector::<f64, 12>::zeros();
    grad.fixed_rows_mut::<3>(0).copy_from(&ga);
    grad.fixed_rows_mut::<3>(3).copy_from(&gb);
    grad.fixed_rows_mut::<3>(6).copy_from(&gc);
    grad.fixed_rows_mut::<3>(9).copy_from(&gd);

    let mut j = SMatrix::<f64, 12, 12>::zeros();
    for col in 0..4 {
        let ja = -jc[col] * (1.0 - tc) + gc * dtc[col].transpose() - jd[col] * (1.0 - td)
            + gd * dtd[col].transpose();
        let jb =
            -jc[col] * tc - gc * dtc[col].transpose() - jd[col] * td - gd * dtd[col].transpose();
        j.fixed_view_mut::<3, 3>(0, 3 * col).copy_from(&ja);
        j.fixed_view_mut::<3, 3>(3, 3 * col).copy_from(&jb);
        j.fixed_view_mut::<3, 3>(6, 3 * col).copy_from(&jc[col]);
        j.fixed_view_mut::<3, 3>(9, 3 * col).copy_from(&jd[col]);
    }
    (theta, grad, j)
}

/// Energy, gradient and Hessian of `k theta^2`.
///
/// With `project`, the curvature term `theta * d2theta` is dropped, leaving
/// the positive semi-definite Gauss–Newton part `2 k grad theta grad theta^T`
/// (used by the projected-Newton fallback).
///
/// Each entry is computed once for both halves of the symmetric matrix, as
/// `(g_a g_b + theta (J_ab + J_ba) / 2) 2k`: the same operations, in the
/// same order, as forming `angle_derivatives`'s Hessian and then
/// `(g g^T + theta H) 2k` matrix by matrix, so the values are the same to
/// the bit, without five passes over 12 x 12 matrices (the hinges were
/// half of a Hessian assembly, which cost about half a factorisation).
pub fn derivatives(x: [&Vector3<f64>; 4], k: f64, project: bool) -> LocalDerivatives<12> {
    let (theta, g, j) = angle_jacobian(x);
    let two_k = 2.0 * k;
    let mut hessian = SMatrix::<f64, 12, 12>::zeros();
    for col in 0..12 {
        for row in col..12 {
            let gg = g[row] * g[col];
            let value = if project {
                gg * two_k
            } else {
                (gg + (j[(row, col)] + j[(col, row)]) * 0.5 * theta) * two_k
            };
            hessian[(row, col)] = value;
            hessian[(col, row)] = value;
        }
    }
    LocalDerivatives {
        energy: k * theta * theta,
        gradient: g * (two_k * theta),
        hessian,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::kernel::fd;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn nodes(x: &SVector<f64, 12>) -> [Vector3<f64>; 4] {
        std::array::from_fn(|n| Vector3::new(x[3 * n], x[3 * n + 1], x[3 * n + 2]))
    }

    /// A random, non-degenerate hinge: edge along roughly x, wings on either side.
    fn random_hinge(rng: &mut ChaCha8Rng) -> SVector<f64, 12> {
        let mut p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(rng.random_range(0.1..0.9), rng.random_range(0.4..1.0), 0.0),
            Vector3::new(
                rng.random_range(0.1..0.9),
                rng.random_range(-1.0..-0.4),
                0.0,
            ),
        ];
        // Fold the wings by random angles and jitter everything.
        let fold = rng.random_range(-2.5..2.5);
        p[3] = Vector3::new(p[3].x, p[3].y * f64::cos(fold), p[3].y * f64::sin(fold));
        let mut x = SVector::<f64, 12>::zeros();
        for n in 0..4 {
            for i in 0..3 {
                x[3 * n + i] = p[n][i] + rng.random_range(-0.1..0.1);
            }
        }
        x
    }

    #[test]
    fn angle_is_zero_flat_and_signed() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        let b = Vector3::new(1.0, 0.0, 0.0);
        let c = Vector3::new(0.5, 1.0, 0.0);
        let d = Vector3::new(0.5, -1.0, 0.0);
        assert!(angle(&a, &b, &c, &d).abs() < 1e-15);
        let up = Vector3::new(0.5, -1.0, 1.0);
        let down = Vector3::new(0.5, -1.0, -1.0);
        let (t_up, t_down) = (angle(&a, &b, &c, &up), angle(&a, &b, &c, &down));
        assert!(
            (t_up + t_down).abs() < 1e-14
                && (t_up.abs() - std::f64::consts::FRAC_PI_4).abs() < 1e-14
        );
    }

    #[test]
    fn angle_derivatives_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100 {
            let x = random_hinge(&mut rng);
            let (eg, eh) = fd::check(
                &x,
                |x| {
                    let n = nodes(x);
                    angle(&n[0], &n[1], &n[2], &n[3])
                },
                |x| {
                    let n = nodes(x);
                    let (_, g, h) = angle_derivatives([&n[0], &n[1], &n[2], &n[3]]);
                    (g, h)
                },
                1e-6,
            );
            assert!(eg < 1e-6 && eh < 1e-5, "gradient {eg:e}, hessian {eh:e}");
        }
    }

    #[test]
    fn energy_derivatives_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            let x = random_hinge(&mut rng);
            let k = rng.random_range(0.1..3.0);
            let (eg, eh) = fd::check(
                &x,
                |x| {
                    let n = nodes(x);
                    energy([&n[0], &n[1], &n[2], &n[3]], k)
                },
                |x| {
                    let n = nodes(x);
                    let d = derivatives([&n[0], &n[1], &n[2], &n[3]], k, false);
                    (d.gradient, d.hessian)
                },
                1e-6,
            );
            assert!(eg < 1e-6 && eh < 1e-5, "gradient {eg:e}, hessian {eh:e}");
        }
    }

    #[test]
    fn gradient_only_form_matches_finite_differences_and_the_full_kernel() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for _ in 0..50 {
            let x = random_hinge(&mut rng);
            let k = rng.random_range(0.1..3.0);
            let e = |x: &SVector<f64, 12>| {
                let n = nodes(x);
                energy([&n[0], &n[1], &n[2], &n[3]], k)
            };
            let g = |x: &SVector<f64, 12>| {
                let n = nodes(x);
                gradient([&n[0], &n[1], &n[2], &n[3]], k).1
            };
            assert!(fd::gradient_error(&x, e, g, 1e-6) < 1e-6);
            let n = nodes(&x);
            let full = derivatives([&n[0], &n[1], &n[2], &n[3]], k, false);
            let (energy_only, grad_only) = gradient([&n[0], &n[1], &n[2], &n[3]], k);
            assert!((full.gradient - grad_only).abs().max() <= 1e-13 * full.gradient.abs().max());
            assert!((full.energy - energy_only).abs() <= 1e-14 * full.energy.abs());
        }
    }

    /// The energy's Hessian as the matrix formula gives it, from
    /// `angle_derivatives`: `(g g^T + theta H) 2k`.
    fn hessian_by_matrices(x: [&Vector3<f64>; 4], k: f64, project: bool) -> SMatrix<f64, 12, 12> {
        let (theta, g, h) = angle_derivatives(x);
        let gg = g * g.transpose();
        if project {
            gg * (2.0 * k)
        } else {
            (gg + h * theta) * (2.0 * k)
        }
    }

    #[test]
    fn entrywise_hessian_is_the_matrix_formula_to_the_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for _ in 0..200 {
            let x = random_hinge(&mut rng);
            let n = nodes(&x);
            let k = rng.random_range(0.1..3.0);
            for project in [false, true] {
                let d = derivatives([&n[0], &n[1], &n[2], &n[3]], k, project);
                let reference = hessian_by_matrices([&n[0], &n[1], &n[2], &n[3]], k, project);
                assert_eq!(d.hessian, reference, "project {project}");
            }
        }
    }

    #[test]
    fn rigid_motions_are_in_the_hessian_kernel() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let x = random_hinge(&mut rng);
        let n = nodes(&x);
        let (_, g, h) = angle_derivatives([&n[0], &n[1], &n[2], &n[3]]);
        for axis in 0..3 {
            let t = SVector::<f64, 12>::from_fn(|r, _| if r % 3 == axis { 1.0 } else { 0.0 });
            assert!(g.dot(&t).abs() < 1e-12);
            assert!((h * t).abs().max() < 1e-10);
        }
    }
}
