//! Sparse symmetric solves: faer's sparse Cholesky with the symbolic
//! analysis (AMD ordering, elimination tree, supernodes) computed once per
//! pattern and only the numeric factorisation redone per Newton iteration.
//!
//! The matrix is handed to faer already in faer's own AMD order: the slots
//! of the permuted pattern are computed once, so each factorisation gathers
//! the values in one pass instead of faer permuting the whole matrix,
//! structure included, every time (6 % of a sample, measured with `perf` on
//! the 11 171-node bench sample). Solves permute the right-hand side in and
//! out. Analysing the pre-ordered pattern also lets faer count the
//! factorisation's flops exactly when it chooses between its simplicial and
//! supernodal factorisations; from AMD's estimate it chose the simplicial
//! one for the demo's 3 000-node meshes, 3.4 times slower there (measured
//! with `ribbon bench newton --nodes 3000`).
//!
//! The same symbolic analysis serves an `LDL^T` factorisation without
//! pivoting for mildly indefinite matrices (a saddle of the energy, such as
//! the helicoid past its onset): it fails only on an exactly zero pivot, and
//! every solve is checked by its residual by the caller.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, simplicial::SimplicialLdltRef, supernodal::SupernodalLdltRef,
    LdltRef, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::mechanics::assembly::Pattern;
use crate::work::{count, Op};

/// Why a factorisation failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive: the matrix is not (numerically) positive
    /// definite. The column is faer's, in the factorisation's order.
    #[error("matrix is not positive definite (non-positive pivot at column {0})")]
    NotPositiveDefinite(usize),
    /// An `LDL^T` pivot was exactly zero (singular matrix); column as above.
    #[error("matrix is singular (zero pivot at column {0})")]
    ZeroPivot(usize),
    /// faer reported an internal error (e.g. out of memory).
    #[error("sparse factorisation failed: {0}")]
    Internal(String),
}

/// A reusable sparse Cholesky factorisation for one sparsity pattern.
pub struct SparseCholesky {
    /// The triangle of `P A P^T` that faer factorises (see `side`).
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// For each slot of the permuted pattern, the caller's slot it holds.
    source_slot: Vec<usize>,
    /// `forward[k]`: the caller's unknown at position `k` of the ordering.
    forward: Vec<usize>,
    /// The values in the permuted pattern.
    permuted: Vec<f64>,
    /// A right-hand side in the permuted order.
    rhs: Vec<f64>,
    /// Which triangle the permuted pattern holds (the one faer's numeric
    /// factorisation reads without copying).
    side: Side,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
    par: Par,
    factored: Option<Factor>,
}

/// Which factorisation the values hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factor {
    /// `L L^T` (positive definite).
    Llt,
    /// `L D L^T` without pivoting (symmetric, possibly indefinite).
    Ldlt,
}

impl SparseCholesky {
    /// Symbolic analysis of a lower-triangular pattern.
    pub fn analyze(pattern: &Pattern, par: Par) -> Result<Self, FactorError> {
        let n = pattern.n();
        let internal = |e| FactorError::Internal(format!("{e:?}"));
        let sym =
            SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        // faer's analysis with its AMD ordering, for the ordering alone.
        let ordered =
            factorize_symbolic_cholesky(sym, Side::Lower, Default::default(), Default::default())
                .map_err(internal)?;
        let (forward, inverse) = match ordered.perm() {
            Some(p) => (p.arrays().0.to_vec(), p.arrays().1.to_vec()),
            None => ((0..n).collect(), (0..n).collect()),
        };
        // faer's analysis without reordering reads the upper triangle; its
        // numeric factorisation reads the lower one for a supernodal factor
        // and the upper one for a simplicial one (and copies otherwise).
        let upper = permute(pattern, &inverse, Side::Upper);
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &upper.col_ptr, None, &upper.row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            faer::sparse::linalg::cholesky::SymmetricOrdering::Identity,
            Default::default(),
        )
        .map_err(internal)?;
        let side = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(_) => Side::Lower,
            SymbolicCholeskyRaw::Simplicial(_) => Side::Upper,
        };
        let Permuted {
            col_ptr,
            row_idx,
            source_slot,
        } = match side {
            Side::Upper => upper,
            Side::Lower => permute(pattern, &inverse, Side::Lower),
        };
        let l_values = vec![0.0; symbolic.len_val()];
        let factor_buf = MemBuffer::try_new(faer::dyn_stack::StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        ]))
        .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        let solve_buf = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, par))
            .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        Ok(SparseCholesky {
            permuted: vec![0.0; row_idx.len()],
            rhs: vec![0.0; n],
            col_ptr,
            row_idx,
            source_slot,
            forward,
            side,
            symbolic,
            l_values,
            factor_buf,
            solve_buf,
            par,
            factored: None,
        })
    }

    /// Number of non-zeros in the factor `L`.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric factorisation of the matrix with the analysed pattern and these values.
    pub fn factorize(&mut self, values: &[f64]) -> Result<(), FactorError> {
        self.gather(values);
        let n = self.col_ptr.len() - 1;
        // SAFETY: the same pattern passed `new_checked` in `analyze`.
        let sym = unsafe {
            SymbolicSparseColMatRef::new_unchecked(n, n, &self.col_ptr, None, &self.row_idx)
        };
        let mat = SparseColMatRef::new(sym, &self.permuted);
        self.factored = None;
        count(Op::Factorization);
        let result = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_values,
            mat,
            self.side,
            Default::default(),
            self.par,
            MemStack::new(&mut self.factor_buf),
            Default::default(),
        );
        match result {
            Ok(_) => {
                self.factored = Some(Factor::Llt);
                Ok(())
            }
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Err(FactorError::NotPositiveDefinite(index))
            }
        }
    }

    /// Numeric `L D L^T` factorisation (no pivoting, no regularisation) of a
    /// symmetric, possibly indefinite matrix. Fails on a zero pivot only; a
    /// tiny pivot gives an inaccurate solve, which the caller's residual
    /// check catches.
    pub fn factorize_indefinite(&mut self, values: &[f64]) -> Result<(), FactorError> {
        self.gather(values);
        let n = self.col_ptr.len() - 1;
        // SAFETY: the same pattern passed `new_checked` in `analyze`.
        let sym = unsafe {
            SymbolicSparseColMatRef::new_unchecked(n, n, &self.col_ptr, None, &self.row_idx)
        };
        let mat = SparseColMatRef::new(sym, &self.permuted);
        self.factored = None;
        count(Op::Factorization);
        let result = self.symbolic.factorize_numeric_ldlt::<f64>(
            &mut self.l_values,
            mat,
            self.side,
            faer::linalg::cholesky::ldlt::factor::LdltRegularization::default(),
            self.par,
            MemStack::new(&mut self.factor_buf),
            Default::default(),
        );
        match result {
            Ok(_) => {
                self.factored = Some(Factor::Ldlt);
                Ok(())
            }
            Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) => {
                Err(FactorError::ZeroPivot(index))
            }
        }
    }

    /// The factorisation held, if the last one succeeded.
    pub fn factor(&self) -> Option<Factor> {
        self.factored
    }

    /// Negative eigenvalues of the factorised matrix (Sylvester's law of
    /// inertia: the negative pivots of `D` in `L D L^T`; none for `L L^T`),
    /// or `None` without a successful factorisation. The stability test of
    /// an equilibrium from the factorisation its Newton step needed anyway.
    pub fn negative_pivots(&self) -> Option<usize> {
        match self.factored? {
            Factor::Llt => Some(0),
            Factor::Ldlt => Some(match self.symbolic.raw() {
                SymbolicCholeskyRaw::Supernodal(sym) => {
                    let f = SupernodalLdltRef::new(sym, &self.l_values);
                    (0..sym.n_supernodes())
                        .map(|k| {
                            let block = f.supernode(k).val();
                            (0..block.ncols()).filter(|&j| block[(j, j)] < 0.0).count()
                        })
                        .sum()
                }
                SymbolicCholeskyRaw::Simplicial(sym) => {
                    let f = SimplicialLdltRef::new(sym, &self.l_values);
                    // Each column of the simplicial factor starts with its diagonal.
                    sym.col_ptr()[..sym.ncols()]
                        .iter()
                        .filter(|&&start| f.values()[start] < 0.0)
                        .count()
                }
            }),
        }
    }

    /// Solve `A x = rhs` in place with the last successful factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        count(Op::Solve);
        for (r, &i) in self.rhs.iter_mut().zip(&self.forward) {
            *r = rhs[i];
        }
        let x = MatMut::from_column_major_slice_mut(&mut self.rhs, n, 1);
        let stack = MemStack::new(&mut self.solve_buf);
        match self.factored {
            Some(Factor::Llt) => LltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, x, self.par, stack),
            Some(Factor::Ldlt) => LdltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, x, self.par, stack),
            None => panic!("solve without a successful factorisation"),
        }
        for (r, &i) in self.rhs.iter().zip(&self.forward) {
            rhs[i] = *r;
        }
    }

    /// Copy the caller's values into the permuted pattern.
    fn gather(&mut self, values: &[f64]) {
        for (p, &k) in self.permuted.iter_mut().zip(&self.source_slot) {
            *p = values[k];
        }
    }
}

/// One triangle of a pattern renumbered by a permutation, with the slot
/// each entry came from.
struct Permuted {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    source_slot: Vec<usize>,
}

/// One triangle of `P A P^T` from the lower triangle of `A` (`inverse[i]`:
/// the new index of unknown `i`), rows sorted within each column.
fn permute(pattern: &Pattern, inverse: &[usize], side: Side) -> Permuted {
    let n = pattern.n();
    let mut columns: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for col in 0..n {
        for slot in pattern.col_ptr[col]..pattern.col_ptr[col + 1] {
            let (a, b) = (inverse[pattern.row_idx[slot]], inverse[col]);
            let (row, column) = match side {
                Side::Lower => (a.max(b), a.min(b)),
                Side::Upper => (a.min(b), a.max(b)),
            };
            columns[column].push((row, slot));
        }
    }
    let mut out = Permuted {
        col_ptr: Vec::with_capacity(n + 1),
        row_idx: Vec::with_capacity(pattern.nnz()),
        source_slot: Vec::with_capacity(pattern.nnz()),
    };
    out.col_ptr.push(0);
    for mut c in columns {
        c.sort_unstable();
        for (row, slot) in c {
            out.row_idx.push(row);
            out.source_slot.push(slot);
        }
        out.col_ptr.push(out.row_idx.len());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tridiagonal 1D Laplacian plus a shift, as a lower-triangular pattern.
    fn laplacian(n: usize, shift: f64) -> (Pattern, Vec<f64>) {
        let mut col_ptr = vec![0];
        let mut row_idx = vec![];
        let mut diag = vec![];
        let mut values = vec![];
        for c in 0..n {
            diag.push(row_idx.len());
            row_idx.push(c);
            values.push(2.0 + shift);
            if c + 1 < n {
                row_idx.push(c + 1);
                values.push(-1.0);
            }
            col_ptr.push(row_idx.len());
        }
        (
            Pattern {
                col_ptr,
                row_idx,
                diag,
            },
            values,
        )
    }

    #[test]
    fn solves_and_reuses_symbolic_analysis() {
        let (pattern, values) = laplacian(200, 0.01);
        let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        for scale in [1.0, 3.0] {
            let scaled: Vec<f64> = values.iter().map(|v| v * scale).collect();
            chol.factorize(&scaled).unwrap();
            let b: Vec<f64> = (0..200).map(|i| (i as f64 * 0.1).sin()).collect();
            let mut x = b.clone();
            chol.solve_in_place(&mut x);
            let mut ax = vec![0.0; 200];
            pattern.sym_mul(&scaled, &x, &mut ax);
            let err: f64 = ax
                .iter()
                .zip(&b)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-10, "residual {err}");
        }
    }

    #[test]
    fn indefinite_matrix_solves_with_ldlt() {
        // 2 - 2 cos(k pi / 51) - 1 < 0 for the lowest modes: indefinite, not singular.
        let (pattern, values) = laplacian(50, -0.5);
        let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        assert!(chol.factorize(&values).is_err());
        chol.factorize_indefinite(&values).unwrap();
        assert_eq!(chol.factor(), Some(Factor::Ldlt));
        let b: Vec<f64> = (0..50).map(|i| (i as f64 * 0.3).cos()).collect();
        let mut x = b.clone();
        chol.solve_in_place(&mut x);
        let mut ax = vec![0.0; 50];
        pattern.sym_mul(&values, &x, &mut ax);
        let err = ax
            .iter()
            .zip(&b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "residual {err}");
    }

    /// 2D Laplacian on a `k x k` grid (5-point stencil) plus `shift`: large
    /// enough for a supernodal factorisation. Eigenvalues
    /// `4 - 2 cos(i pi/(k+1)) - 2 cos(j pi/(k+1)) + shift`.
    fn laplacian_2d(k: usize, shift: f64) -> (Pattern, Vec<f64>) {
        let mut col_ptr = vec![0];
        let (mut row_idx, mut diag, mut values) = (vec![], vec![], vec![]);
        for c in 0..k * k {
            diag.push(row_idx.len());
            row_idx.push(c);
            values.push(4.0 + shift);
            if (c + 1) % k != 0 {
                row_idx.push(c + 1);
                values.push(-1.0);
            }
            if c + k < k * k {
                row_idx.push(c + k);
                values.push(-1.0);
            }
            col_ptr.push(row_idx.len());
        }
        let pattern = Pattern {
            col_ptr,
            row_idx,
            diag,
        };
        (pattern, values)
    }

    /// Eigenvalues of [`laplacian_2d`] below zero.
    fn negative_eigenvalues_2d(k: usize, shift: f64) -> usize {
        let h = std::f64::consts::PI / (k + 1) as f64;
        let mut n = 0;
        for i in 1..=k {
            for j in 1..=k {
                let l = 4.0 - 2.0 * (i as f64 * h).cos() - 2.0 * (j as f64 * h).cos() + shift;
                n += usize::from(l < 0.0);
            }
        }
        n
    }

    #[test]
    fn ldlt_pivots_count_the_negative_eigenvalues() {
        // 2D grids of 150^2 (a supernodal factor) and 40^2 (simplicial), and 1D
        // (simplicial), positive definite and indefinite.
        for (k, shift) in [(150, -0.05), (150, 0.0), (150, -0.2), (40, -0.6)] {
            let (pattern, values) = laplacian_2d(k, shift);
            let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
            chol.factorize_indefinite(&values).unwrap();
            let expected = negative_eigenvalues_2d(k, shift);
            assert_eq!(
                chol.negative_pivots(),
                Some(expected),
                "k {k}, shift {shift}"
            );
        }
        let supernodal = {
            let (pattern, _) = laplacian_2d(150, 0.0);
            let chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
            matches!(chol.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
        };
        assert!(supernodal, "the 2D case exercises the supernodal factor");
        for shift in [-0.5, -0.01, 0.3] {
            let (pattern, values) = laplacian(50, shift);
            let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
            chol.factorize_indefinite(&values).unwrap();
            let h = std::f64::consts::PI / 51.0;
            let expected = (1..=50)
                .filter(|&i| 2.0 - 2.0 * (i as f64 * h).cos() + shift < 0.0)
                .count();
            assert!(matches!(
                chol.symbolic.raw(),
                SymbolicCholeskyRaw::Simplicial(_)
            ));
            assert_eq!(chol.negative_pivots(), Some(expected), "1D shift {shift}");
        }
        let (pattern, values) = laplacian(50, 0.1);
        let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        assert_eq!(chol.negative_pivots(), None);
        chol.factorize(&values).unwrap();
        assert_eq!(chol.negative_pivots(), Some(0));
    }

    #[test]
    fn the_pre_ordered_pattern_fills_as_faer_s_own_amd_analysis() {
        // A supernodal case: the same ordering must give the same factor.
        let (pattern, _) = laplacian_2d(150, 0.0);
        let chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        let n = pattern.n();
        let sym =
            SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
        let own =
            factorize_symbolic_cholesky(sym, Side::Lower, Default::default(), Default::default())
                .unwrap();
        assert!(matches!(own.raw(), SymbolicCholeskyRaw::Supernodal(_)));
        assert_eq!(chol.factor_nnz(), own.len_val());
        assert_eq!(chol.side, Side::Lower);
    }

    #[test]
    fn indefinite_matrix_is_reported() {
        let (pattern, values) = laplacian(50, -1.0);
        let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        assert!(matches!(
            chol.factorize(&values),
            Err(FactorError::NotPositiveDefinite(_))
        ));
        // Supernodal too, where the first pivot to fail can be anywhere.
        for shift in [-0.05, -8.0] {
            let (pattern, values) = laplacian_2d(150, shift);
            let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
            assert!(matches!(
                chol.factorize(&values),
                Err(FactorError::NotPositiveDefinite(_))
            ));
        }
    }
}
