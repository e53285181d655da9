//! Shared types of the element kernels.

use nalgebra::{SMatrix, SVector, Vector3};

/// What a kernel is asked for: energy alone (line searches), or energy,
/// gradient and Hessian (Newton steps). Mirrors libshell's optional outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivatives {
    /// Energy only.
    Energy,
    /// Energy, gradient and Hessian.
    Hessian,
}

/// Energy, gradient and Hessian of one element with respect to the
/// positions of its `N / 3` stencil nodes, stacked `[x0, y0, z0, x1, ...]`.
#[derive(Debug, Clone, Copy)]
pub struct LocalDerivatives<const N: usize> {
    /// Element energy.
    pub energy: f64,
    /// Gradient of the energy.
    pub gradient: SVector<f64, N>,
    /// Hessian of the energy (symmetric).
    pub hessian: SMatrix<f64, N, N>,
}

impl<const N: usize> LocalDerivatives<N> {
    /// An element that contributes nothing.
    pub fn zero() -> Self {
        LocalDerivatives {
            energy: 0.0,
            gradient: SVector::zeros(),
            hessian: SMatrix::zeros(),
        }
    }
}

/// Skew-symmetric cross-product matrix: `cross(v) * w == v x w`.
#[inline]
pub fn cross_matrix(v: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

pub mod fd {
    //! Central finite-difference checks shared by the kernel tests.
    use nalgebra::{SMatrix, SVector};

    /// Largest error of an analytic gradient (a gradient-only kernel)
    /// against central differences of the energy, relative to its largest entry.
    pub fn gradient_error<const N: usize>(
        x: &SVector<f64, N>,
        energy: impl Fn(&SVector<f64, N>) -> f64,
        gradient: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
        step: f64,
    ) -> f64 {
        let g = gradient(x);
        let g_fd = SVector::<f64, N>::from_fn(|i, _| {
            let (mut xp, mut xm) = (*x, *x);
            xp[i] += step;
            xm[i] -= step;
            (energy(&xp) - energy(&xm)) / (2.0 * step)
        });
        (g - g_fd).abs().max() / g.abs().max().max(1e-300)
    }

    /// Largest error of an analytic gradient and Hessian against central
    /// differences of the energy and of the gradient, relative to the
    /// largest entry of each.
    pub fn check<const N: usize>(
        x: &SVector<f64, N>,
        energy: impl Fn(&SVector<f64, N>) -> f64,
        grad_hess: impl Fn(&SVector<f64, N>) -> (SVector<f64, N>, SMatrix<f64, N, N>),
        step: f64,
    ) -> (f64, f64) {
        let (g, h) = grad_hess(x);
        let mut g_fd = SVector::<f64, N>::zeros();
        let mut h_fd = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            let mut xp = *x;
            let mut xm = *x;
            xp[i] += step;
            xm[i] -= step;
            g_fd[i] = (energy(&xp) - energy(&xm)) / (2.0 * step);
            let (gp, _) = grad_hess(&xp);
            let (gm, _) = grad_hess(&xm);
            h_fd.set_column(i, &((gp - gm) / (2.0 * step)));
        }
        let g_scale = g.abs().max().max(1e-300);
        let h_scale = h.abs().max().max(1e-300);
        (
            (g - g_fd).abs().max() / g_scale,
            (h - h_fd).abs().max() / h_scale,
        )
    }
}
