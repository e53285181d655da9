//! Constant-strain triangles with the plane-stress Saint Venant–Kirchhoff law.
//!
//! `W = A [ lambda/2 (tr G)^2 + mu G:G ]` with `G = (F^T F - I)/2` the Green
//! strain of the 3x2 deformation gradient `F` and the plane-stress Lamé
//! constants `lambda = Y nu / (1 - nu^2)`, `mu = Y / (2 (1 + nu))`. This
//! reproduces `E` and `nu` exactly in the small-strain limit on any mesh.

use nalgebra::{Matrix2, Matrix3x2, SMatrix, SVector, Vector3};

use super::kernel::LocalDerivatives;

/// Plane-stress material constants in scaled units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneStress {
    /// First Lamé constant of plane stress.
    pub lambda: f64,
    /// Shear modulus.
    pub mu: f64,
}

impl PlaneStress {
    /// From the 2D Young's modulus `Y = E h` and Poisson's ratio.
    pub fn new(modulus: f64, poisson: f64) -> Self {
        PlaneStress {
            lambda: modulus * poisson / (1.0 - poisson * poisson),
            mu: modulus / (2.0 * (1.0 + poisson)),
        }
    }

    /// Second Piola–Kirchhoff stress of Green strain `g` (the continuum law).
    pub fn stress(&self, g: &Matrix2<f64>) -> Matrix2<f64> {
        Matrix2::identity() * (self.lambda * g.trace()) + g * (2.0 * self.mu)
    }
}

/// Rest data of one triangle: reference area and the shape-function
/// gradients `b[n] = d(lambda_n)/dX` so that `F = sum_n x_n b[n]^T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleRest {
    /// Reference area.
    pub area: f64,
    /// Shape-function gradients of the three corners.
    pub b: [[f64; 2]; 3],
}

impl TriangleRest {
    /// From the reference positions of a counter-clockwise triangle.
    pub fn new(p: [[f64; 2]; 3]) -> Self {
        let dm = Matrix2::new(
            p[1][0] - p[0][0],
            p[2][0] - p[0][0],
            p[1][1] - p[0][1],
            p[2][1] - p[0][1],
        );
        let det = dm.determinant();
        let inv = dm.try_inverse().expect("degenerate reference triangle");
        let b1 = [inv[(0, 0)], inv[(0, 1)]];
        let b2 = [inv[(1, 0)], inv[(1, 1)]];
        TriangleRest {
            area: 0.5 * det.abs(),
            b: [[-b1[0] - b2[0], -b1[1] - b2[1]], b1, b2],
        }
    }

    /// Deformation gradient of the current positions.
    pub fn deformation_gradient(&self, x: [&Vector3<f64>; 3]) -> Matrix3x2<f64> {
        let mut f = Matrix3x2::zeros();
        for n in 0..3 {
            for a in 0..2 {
                for i in 0..3 {
                    f[(i, a)] += x[n][i] * self.b[n][a];
                }
            }
        }
        f
    }
}

/// Green strain `(F^T F - I) / 2`.
pub fn green_strain(f: &Matrix3x2<f64>) -> Matrix2<f64> {
    (f.transpose() * f - Matrix2::identity()) * 0.5
}

/// Energy alone.
#[inline]
pub fn energy(x: [&Vector3<f64>; 3], rest: &TriangleRest, mat: &PlaneStress) -> f64 {
    let g = green_strain(&rest.deformation_gradient(x));
    let tr = g.trace();
    rest.area * (0.5 * mat.lambda * tr * tr + mat.mu * g.component_mul(&g).sum())
}

/// Energy and gradient with respect to `[x0, x1, x2]` (no Hessian):
/// `d/dx_{n,i} = A sum_a b[n][a] P_ia`, `P = F S` the first Piola–Kirchhoff stress.
pub fn gradient(
    x: [&Vector3<f64>; 3],
    rest: &TriangleRest,
    mat: &PlaneStress,
) -> (f64, SVector<f64, 9>) {
    let f = rest.deformation_gradient(x);
    let g = green_strain(&f);
    let s = mat.stress(&g);
    let tr = g.trace();
    let energy = rest.area * (0.5 * mat.lambda * tr * tr + mat.mu * g.component_mul(&g).sum());
    let p = f * s;
    let mut gradient = SVector::<f64, 9>::zeros();
    for n in 0..3 {
        for i in 0..3 {
            gradient[3 * n + i] = rest.area * (rest.b[n][0] * p[(i, 0)] + rest.b[n][1] * p[(i, 1)]);
        }
    }
    (energy, gradient)
}

/// Energy, gradient and Hessian with respect to `[x0, x1, x2]`.
pub fn derivatives(
    x: [&Vector3<f64>; 3],
    rest: &TriangleRest,
    mat: &PlaneStress,
) -> LocalDerivatives<9> {
    let f = rest.deformation_gradient(x);
    let g = green_strain(&f);
    let s = mat.stress(&g);
    let tr = g.trace();
    let energy = rest.area * (0.5 * mat.lambda * tr * tr + mat.mu * g.component_mul(&g).sum());
    let p = f * s; // first Piola-Kirchhoff stress, 3x2
    let fft = f * f.transpose();

    // dP_ia / dF_je = delta_ij S_ea + lambda F_ia F_je + mu F_ie F_ja + mu delta_ae (F F^T)_ij
    let mut k = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        for a in 0..2 {
            for j in 0..3 {
                for e in 0..2 {
                    let mut v = mat.lambda * f[(i, a)] * f[(j, e)] + mat.mu * f[(i, e)] * f[(j, a)];
                    if i == j {
                        v += s[(e, a)];
                    }
                    if a == e {
                        v += mat.mu * fft[(i, j)];
                    }
                    k[(3 * a + i, 3 * e + j)] = v;
                }
            }
        }
    }
    // Map F-space to node space: d/dx_{n,i} = sum_a b[n][a] d/dF_ia.
    let mut bmap = SMatrix::<f64, 9, 6>::zeros();
    for n in 0..3 {
        for a in 0..2 {
            for i in 0..3 {
                bmap[(3 * n + i, 3 * a + i)] = rest.b[n][a];
            }
        }
    }
    let mut pvec = SVector::<f64, 6>::zeros();
    for a in 0..2 {
        for i in 0..3 {
            pvec[3 * a + i] = p[(i, a)];
        }
    }
    let gradient = bmap * pvec * rest.area;
    let mut hessian = bmap * k * bmap.transpose() * rest.area;
    hessian = (hessian + hessian.transpose()) * 0.5;
    LocalDerivatives {
        energy,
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

    fn nodes(x: &SVector<f64, 9>) -> [Vector3<f64>; 3] {
        [
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
            Vector3::new(x[6], x[7], x[8]),
        ]
    }

    /// A random well-shaped rest triangle and a random deformed position.
    fn random_triangle(rng: &mut ChaCha8Rng) -> (TriangleRest, SVector<f64, 9>) {
        let rest = TriangleRest::new([
            [0.0, 0.0],
            [rng.random_range(0.5..1.5), rng.random_range(-0.2..0.2)],
            [rng.random_range(-0.3..0.6), rng.random_range(0.5..1.5)],
        ]);
        let x = SVector::<f64, 9>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        (rest, x)
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mat = PlaneStress::new(1.0, 1.0 / 3.0);
        for _ in 0..50 {
            let (rest, x) = random_triangle(&mut rng);
            let (eg, eh) = fd::check(
                &x,
                |x| {
                    let n = nodes(x);
                    energy([&n[0], &n[1], &n[2]], &rest, &mat)
                },
                |x| {
                    let n = nodes(x);
                    let d = derivatives([&n[0], &n[1], &n[2]], &rest, &mat);
                    (d.gradient, d.hessian)
                },
                1e-6,
            );
            assert!(eg < 1e-6 && eh < 1e-6, "gradient {eg:e}, hessian {eh:e}");
        }
    }

    #[test]
    fn gradient_only_form_matches_finite_differences_and_the_full_kernel() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let mat = PlaneStress::new(1.0, 1.0 / 3.0);
        for _ in 0..50 {
            let (rest, x) = random_triangle(&mut rng);
            let e = |x: &SVector<f64, 9>| {
                let n = nodes(x);
                energy([&n[0], &n[1], &n[2]], &rest, &mat)
            };
            let g = |x: &SVector<f64, 9>| {
                let n = nodes(x);
                gradient([&n[0], &n[1], &n[2]], &rest, &mat).1
            };
            assert!(fd::gradient_error(&x, e, g, 1e-6) < 1e-6);
            let n = nodes(&x);
            let full = derivatives([&n[0], &n[1], &n[2]], &rest, &mat);
            assert!((full.gradient - g(&x)).abs().max() <= 1e-13 * full.gradient.abs().max());
        }
    }

    #[test]
    fn rigid_motion_is_free_and_uniaxial_stress_is_exact() {
        let mat = PlaneStress::new(1.0, 0.3);
        let p = [[0.0, 0.0], [1.0, 0.1], [0.2, 0.9]];
        let rest = TriangleRest::new(p);
        // Rotate and translate: zero energy.
        let (c, s) = (0.6f64, 0.8f64);
        let rot = |q: [f64; 2]| {
            Vector3::new(c * q[0] + 1.0, 0.3, s * q[0]) + Vector3::new(0.0, q[1], 0.0)
        };
        let x = [rot(p[0]), rot(p[1]), rot(p[2])];
        assert!(energy([&x[0], &x[1], &x[2]], &rest, &mat).abs() < 1e-14);
        // Uniaxial Green strain G_yy = e with lateral G_xx = -nu e gives S_xx = 0, S_yy = Y e.
        let e = 1e-3;
        let g = Matrix2::new(-0.3 * e, 0.0, 0.0, e);
        let st = mat.stress(&g);
        assert!(st[(0, 0)].abs() < 1e-15);
        assert!((st[(1, 1)] - e).abs() < 1e-15);
    }
}
