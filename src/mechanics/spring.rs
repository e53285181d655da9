//! Edge springs, `E = 1/2 k (|x1 - x0| - l)^2`.
//!
//! Stiffness follows Van Gelder (1998): `k = Y * sum_T A_T / l^2` over the
//! one or two triangles sharing the edge, with `Y` the 2D modulus (`E h`,
//! 1 in scaled units). On an equilateral lattice this reproduces `Y` exactly
//! with Poisson ratio 1/3; on random meshes the effective modulus differs and
//! is calibrated (`validate stretch`).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::kernel::LocalDerivatives;

/// Van Gelder stiffness of an edge of rest length `rest` shared by triangles
/// of total area `area_sum`, for 2D modulus `modulus`.
pub fn van_gelder_stiffness(modulus: f64, area_sum: f64, rest: f64) -> f64 {
    modulus * area_sum / (rest * rest)
}

/// Spring energy alone.
#[inline]
pub fn energy(x0: &Vector3<f64>, x1: &Vector3<f64>, rest: f64, k: f64) -> f64 {
    let s = (x1 - x0).norm() - rest;
    0.5 * k * s * s
}

/// Energy and gradient with respect to `[x0, x1]` (no Hessian: the
/// gradient-only assembly of tangents and checks).
#[inline]
pub fn gradient(x0: &Vector3<f64>, x1: &Vector3<f64>, rest: f64, k: f64) -> (f64, SVector<f64, 6>) {
    let d = x1 - x0;
    let len = d.norm();
    let stretch = len - rest;
    let g = d * (k * stretch / len);
    let mut gradient = SVector::<f64, 6>::zeros();
    gradient.fixed_rows_mut::<3>(0).copy_from(&(-g));
    gradient.fixed_rows_mut::<3>(3).copy_from(&g);
    (0.5 * k * stretch * stretch, gradient)
}

/// Energy, gradient and Hessian with respect to `[x0, x1]`.
///
/// With `project`, the transverse term is clamped at zero for compressed
/// springs, which makes the Hessian positive semi-definite (used by the
/// projected-Newton fallback).
#[inline]
pub fn derivatives(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    rest: f64,
    k: f64,
    project: bool,
) -> LocalDerivatives<6> {
    let d = x1 - x0;
    let len = d.norm();
    let n = d / len;
    let stretch = len - rest;
    let g = n * (k * stretch);
    let nn = n * n.transpose();
    let mut transverse = 1.0 - rest / len;
    if project && transverse < 0.0 {
        transverse = 0.0;
    }
    let block: Matrix3<f64> = (nn + (Matrix3::identity() - nn) * transverse) * k;
    let mut gradient = SVector::<f64, 6>::zeros();
    gradient.fixed_rows_mut::<3>(0).copy_from(&(-g));
    gradient.fixed_rows_mut::<3>(3).copy_from(&g);
    let mut hessian = SMatrix::<f64, 6, 6>::zeros();
    hessian.fixed_view_mut::<3, 3>(0, 0).copy_from(&block);
    hessian.fixed_view_mut::<3, 3>(3, 3).copy_from(&block);
    hessian.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-block));
    hessian.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-block));
    LocalDerivatives {
        energy: 0.5 * k * stretch * stretch,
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

    fn split(x: &SVector<f64, 6>) -> (Vector3<f64>, Vector3<f64>) {
        (
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
        )
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let x = SVector::<f64, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let rest = rng.random_range(0.2..1.5);
            let k = rng.random_range(0.5..2.0);
            let (eg, eh) = fd::check(
                &x,
                |x| {
                    let (a, b) = split(x);
                    energy(&a, &b, rest, k)
                },
                |x| {
                    let (a, b) = split(x);
                    let d = derivatives(&a, &b, rest, k, false);
                    (d.gradient, d.hessian)
                },
                1e-6,
            );
            assert!(eg < 1e-6 && eh < 1e-6, "gradient {eg:e}, hessian {eh:e}");
        }
    }

    #[test]
    fn gradient_only_form_matches_finite_differences_and_the_full_kernel() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for _ in 0..50 {
            let x = SVector::<f64, 6>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let rest = rng.random_range(0.2..1.5);
            let k = rng.random_range(0.5..2.0);
            let e = |x: &SVector<f64, 6>| {
                let (a, b) = split(x);
                energy(&a, &b, rest, k)
            };
            let g = |x: &SVector<f64, 6>| {
                let (a, b) = split(x);
                gradient(&a, &b, rest, k).1
            };
            assert!(fd::gradient_error(&x, e, g, 1e-6) < 1e-6);
            let (a, b) = split(&x);
            let full = derivatives(&a, &b, rest, k, false);
            assert!((full.gradient - g(&x)).abs().max() <= 1e-13 * full.gradient.abs().max());
        }
    }

    #[test]
    fn projected_hessian_is_positive_semidefinite() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        let b = Vector3::new(0.5, 0.1, 0.0);
        let d = derivatives(&a, &b, 1.0, 1.0, true);
        let min = d.hessian.symmetric_eigenvalues().min();
        assert!(min > -1e-12, "min eigenvalue {min}");
        let exact = derivatives(&a, &b, 1.0, 1.0, false);
        assert!(exact.hessian.symmetric_eigenvalues().min() < -0.1);
    }

    #[test]
    fn equilateral_normalisation() {
        // Two equilateral triangles of side a share an edge: k = Y * (2 * sqrt(3)/4 a^2) / a^2.
        let a: f64 = 0.3;
        let area = 3f64.sqrt() / 4.0 * a * a;
        let k = van_gelder_stiffness(1.0, 2.0 * area, a);
        assert!((k - 3f64.sqrt() / 2.0).abs() < 1e-12);
    }
}
