//! Stability of an equilibrium: the smallest eigenvalues of the Hessian
//! (clamped coordinates are not unknowns, so they are already removed),
//! in the metric of the lumped mass `M`, `H v = lambda M v`, so that the
//! eigenvalues do not depend on how finely the mesh resolves a mode.
//!
//! Method: shift-invert Lanczos on the Cholesky factor of `H + s M`, with
//! `s = 0` when `H` is positive definite (then the factorisation itself is
//! the inertia test: it succeeds exactly when the equilibrium is stable)
//! and the smallest `s` of a geometric sequence that makes the factorisation
//! succeed otherwise. The operator `M^{1/2} (H + s M)^{-1} M^{1/2}` has
//! eigenvalues `1 / (lambda + s)`; the lowest `lambda` are the best
//! separated, so 10-30 Lanczos steps (full reorthogonalisation) give them.
//! Chosen over an `LDL^T` inertia count because it reuses the Newton
//! solver's Cholesky and also yields the critical mode.

use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::linear::SparseCholesky;
use crate::mechanics::assembly::Model;
use crate::work::{count, Op};

/// Lanczos settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LanczosSettings {
    /// Largest Krylov dimension.
    pub max_steps: usize,
    /// Stop when the lowest Ritz pair's relative residual is below this.
    pub tolerance: f64,
    /// Seed of the random part of the start vector.
    pub seed: u64,
}

impl Default for LanczosSettings {
    fn default() -> Self {
        LanczosSettings {
            max_steps: 40,
            tolerance: 1e-8,
            seed: 17,
        }
    }
}

/// The lowest eigenpair found.
#[derive(Debug, Clone)]
pub struct Eigenpair {
    /// Smallest eigenvalue of `H v = lambda M v`.
    pub value: f64,
    /// Its eigenvector (in unknowns), `M`-normalised.
    pub vector: Vec<f64>,
    /// Second smallest eigenvalue (the gap tells how isolated the mode is).
    pub second: f64,
    /// Shift `s` used.
    pub shift: f64,
    /// Lanczos steps (= linear solves) taken.
    pub steps: usize,
    /// Whether `H` itself factorised (the equilibrium is stable).
    pub positive_definite: bool,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The generalised eigenproblem `H v = lambda M v`: Hessian values on the
/// model's pattern, and lumped masses.
#[derive(Debug, Clone, Copy)]
pub struct Pencil<'a> {
    /// Whose pattern `hess` is on.
    pub model: &'a Model,
    /// `H`, lower triangle.
    pub hess: &'a [f64],
    /// `M`, diagonal.
    pub mass: &'a [f64],
}

/// Where the shift of a shift-invert starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShiftStart {
    /// `H` itself first (the stability test), then this shift and up if
    /// `H` is not positive definite.
    Unshifted(f64),
    /// `H` is known to be indefinite: start at this shift.
    At(f64),
}

/// Factorise `H + s M`, growing `s` until it succeeds; returns `s`.
pub fn factorize_shifted(
    pencil: Pencil,
    chol: &mut SparseCholesky,
    start: ShiftStart,
) -> Option<f64> {
    let Pencil { model, hess, mass } = pencil;
    let pattern = model.pattern();
    let mut shifted = hess.to_vec();
    let first_shift = match start {
        ShiftStart::Unshifted(first) => {
            if chol.factorize(&shifted).is_ok() {
                return Some(0.0);
            }
            first
        }
        ShiftStart::At(first) => first,
    };
    let mut s = first_shift.max(1e-300);
    for _ in 0..60 {
        for (i, &slot) in pattern.diag.iter().enumerate() {
            shifted[slot] = hess[slot] + s * mass[i];
        }
        if chol.factorize(&shifted).is_ok() {
            return Some(s);
        }
        s *= 4.0;
    }
    None
}

/// Lowest eigenpair of the pencil. `guess` (e.g. the previous critical
/// mode) seeds the start vector; `start` says where the shift starts (see
/// [`factorize_shifted`]).
pub fn lowest_eigenpair(
    pencil: Pencil,
    chol: &mut SparseCholesky,
    guess: Option<&[f64]>,
    start: ShiftStart,
    settings: &LanczosSettings,
) -> Option<Eigenpair> {
    let shift = factorize_shifted(pencil, chol, start)?;
    lanczos(pencil.mass, chol, shift, guess, settings)
}

/// [`lowest_eigenpair`] with `chol` already holding a positive definite
/// factor of `H + shift M` (`shift = 0`: a stable state's own Hessian).
pub fn lanczos(
    mass: &[f64],
    chol: &mut SparseCholesky,
    shift: f64,
    guess: Option<&[f64]>,
    settings: &LanczosSettings,
) -> Option<Eigenpair> {
    let n = mass.len();
    let sqrt_m: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let mut q: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    if let Some(g) = guess {
        let gm: Vec<f64> = g.iter().zip(&sqrt_m).map(|(a, b)| a * b).collect();
        let (ng, nq) = (dot(&gm, &gm).sqrt(), dot(&q, &q).sqrt());
        if ng > 0.0 {
            for (qi, gi) in q.iter_mut().zip(&gm) {
                *qi = gi / ng + 1e-3 * *qi / nq;
            }
        }
    }
    let norm = dot(&q, &q).sqrt();
    q.iter_mut().for_each(|x| *x /= norm);
    let mut basis: Vec<Vec<f64>> = vec![q];
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut best: Option<Ritz> = None;
    let mut steps = 0;
    for j in 0..settings.max_steps.min(n) {
        // w = M^{1/2} (H + sM)^{-1} M^{1/2} q_j
        let mut w: Vec<f64> = basis[j].iter().zip(&sqrt_m).map(|(a, b)| a * b).collect();
        chol.solve_in_place(&mut w);
        w.iter_mut().zip(&sqrt_m).for_each(|(a, b)| *a *= b);
        steps += 1;
        count(Op::LanczosIteration);
        let a = dot(&w, &basis[j]);
        alphas.push(a);
        // Full reorthogonalisation (twice is enough).
        for _ in 0..2 {
            for b in &basis {
                let c = dot(&w, b);
                w.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
            }
        }
        let beta = dot(&w, &w).sqrt();
        let ritz = Ritz::of(&alphas, &betas, beta);
        // Converged: a small residual. Not when the value alone has settled:
        // near the onset the wrinkle mode has a close neighbour (the string
        // mode), its vector converges more slowly than its value, and the
        // onset wavelength is read from the vector (stopping at a settled
        // value moved `lambda_over_l_onset` by 1.4e-3 on a 12 000-node
        // structured lattice; 81 against 121 Lanczos steps).
        let done = ritz.residual < settings.tolerance || beta <= 1e-14 * ritz.top.abs();
        best = Some(ritz);
        if done {
            break;
        }
        betas.push(beta);
        w.iter_mut().for_each(|x| *x /= beta);
        basis.push(w);
    }
    let ritz = best?;
    // v = M^{-1/2} (basis y), M-normalised.
    let lift = |y: &[f64]| -> Vec<f64> {
        let mut u = vec![0.0; n];
        for (b, c) in basis.iter().zip(y) {
            u.iter_mut().zip(b).for_each(|(x, v)| *x += c * v);
        }
        let mut v: Vec<f64> = u.iter().zip(&sqrt_m).map(|(a, b)| a / b).collect();
        let mn = v
            .iter()
            .zip(mass)
            .map(|(a, m)| a * a * m)
            .sum::<f64>()
            .sqrt();
        v.iter_mut().for_each(|x| *x /= mn);
        v
    };
    let v = lift(&ritz.vector);
    let (theta, second) = (ritz.top, ritz.second);
    let to_lambda = |t: f64| {
        if t.abs() > 0.0 {
            1.0 / t - shift
        } else {
            f64::INFINITY
        }
    };
    Some(Eigenpair {
        value: to_lambda(theta),
        vector: v,
        second: to_lambda(second),
        shift,
        steps,
        positive_definite: shift == 0.0,
    })
}

/// The largest Ritz pair of a Lanczos tridiagonal matrix (diagonal
/// `alphas`, off-diagonal `betas`) whose next off-diagonal would be `beta`.
struct Ritz {
    /// Largest Ritz value.
    top: f64,
    /// Second largest (0 with one step).
    second: f64,
    /// Relative residual `|beta y_m| / |top|` of the top pair.
    residual: f64,
    /// Its eigenvector in the Lanczos basis.
    vector: Vec<f64>,
}

impl Ritz {
    fn of(alphas: &[f64], betas: &[f64], beta: f64) -> Ritz {
        let m = alphas.len();
        let mut t = DMatrix::<f64>::zeros(m, m);
        for i in 0..m {
            t[(i, i)] = alphas[i];
            if i + 1 < m {
                t[(i, i + 1)] = betas[i];
                t[(i + 1, i)] = betas[i];
            }
        }
        let eig = SymmetricEigen::new(t);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
        let top = eig.eigenvalues[order[0]];
        Ritz {
            top,
            second: if m > 1 {
                eig.eigenvalues[order[1]]
            } else {
                0.0
            },
            residual: (beta * eig.eigenvectors[(m - 1, order[0])]).abs()
                / top.abs().max(f64::MIN_POSITIVE),
            vector: eig.eigenvectors.column(order[0]).iter().copied().collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::assembly::{Dof, Elements, Kinematics, Model, SpringElement};
    use crate::mechanics::cst::PlaneStress;
    use nalgebra::Vector3;

    /// A chain of springs along x with both ends fixed: known spectrum.
    fn chain(n: usize) -> Model {
        let mut dofs = Vec::new();
        let mut next = 0;
        for i in 0..n {
            if i == 0 || i == n - 1 {
                dofs.push([Dof::Fixed, Dof::Fixed, Dof::Fixed]);
            } else {
                dofs.push([Dof::Free(next), Dof::Fixed, Dof::Fixed]);
                next += 1;
            }
        }
        let base = (0..n).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        let springs = (0..n - 1)
            .map(|i| SpringElement {
                nodes: [i, i + 1],
                rest: 1.0,
                k: 1.0,
            })
            .collect();
        Model::new(
            Kinematics {
                dofs,
                n_unknowns: next,
                base,
            },
            Elements {
                springs,
                triangles: vec![],
                material: PlaneStress::new(1.0, 0.3),
                hinges: vec![],
                shells: Vec::new(),
            },
            vec![],
        )
    }

    #[test]
    fn lowest_eigenvalue_of_a_fixed_chain() {
        let n = 60;
        let model = chain(n);
        let q: Vec<f64> = (1..n - 1).map(|i| i as f64).collect();
        let mut g = vec![0.0; model.n_unknowns];
        let mut h = vec![0.0; model.pattern().nnz()];
        model.assemble(&q, false, &mut g, &mut h);
        let mass = vec![1.0; model.n_unknowns];
        let mut chol = SparseCholesky::analyze(model.pattern(), faer::Par::Seq).unwrap();
        let pair = lowest_eigenpair(
            Pencil {
                model: &model,
                hess: &h,
                mass: &mass,
            },
            &mut chol,
            None,
            ShiftStart::Unshifted(1e-3),
            &LanczosSettings::default(),
        )
        .unwrap();
        let m = (n - 1) as f64;
        let exact = 2.0 - 2.0 * (std::f64::consts::PI / m).cos();
        assert!(
            (pair.value - exact).abs() < 1e-8 * exact,
            "{} vs {exact}",
            pair.value
        );
        assert!(pair.positive_definite);
        // Shift the spectrum down: H - 2 lambda_1 I is indefinite; the shifted solve still finds lambda_1 - 2 lambda_1.
        for (i, &slot) in model.pattern().diag.iter().enumerate() {
            h[slot] -= 2.0 * exact * mass[i];
        }
        let pair = lowest_eigenpair(
            Pencil {
                model: &model,
                hess: &h,
                mass: &mass,
            },
            &mut chol,
            None,
            ShiftStart::Unshifted(1e-3),
            &LanczosSettings::default(),
        )
        .unwrap();
        assert!(!pair.positive_definite);
        assert!(
            (pair.value + exact).abs() < 1e-6 * exact,
            "{} vs {}",
            pair.value,
            -exact
        );
    }
}
