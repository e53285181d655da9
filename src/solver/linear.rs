//! Sparse symmetric solves: faer's sparse Cholesky with the symbolic
//! analysis (AMD ordering, elimination tree, supernodes) computed once per
//! pattern and only the numeric factorisation redone per Newton iteration.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::mechanics::assembly::Pattern;

/// Why a factorisation failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive: the matrix is not (numerically) positive definite.
    #[error("matrix is not positive definite (non-positive pivot at column {0})")]
    NotPositiveDefinite(usize),
    /// faer reported an internal error (e.g. out of memory).
    #[error("sparse factorisation failed: {0}")]
    Internal(String),
}

/// A reusable sparse Cholesky factorisation for one sparsity pattern.
pub struct SparseCholesky {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
    par: Par,
    factored: bool,
}

impl SparseCholesky {
    /// Symbolic analysis of a lower-triangular pattern.
    pub fn analyze(pattern: &Pattern, par: Par) -> Result<Self, FactorError> {
        let n = pattern.n();
        let col_ptr = pattern.col_ptr.clone();
        let row_idx = pattern.row_idx.clone();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Lower, Default::default(), Default::default())
                .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        let l_values = vec![0.0; symbolic.len_val()];
        let factor_buf = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        let solve_buf = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, par))
            .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        Ok(SparseCholesky {
            col_ptr,
            row_idx,
            symbolic,
            l_values,
            factor_buf,
            solve_buf,
            par,
            factored: false,
        })
    }

    /// Number of non-zeros in the factor `L`.
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Numeric factorisation of the matrix with the analysed pattern and these values.
    pub fn factorize(&mut self, values: &[f64]) -> Result<(), FactorError> {
        let n = self.col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        self.factored = false;
        let result = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.l_values,
            mat,
            Side::Lower,
            Default::default(),
            self.par,
            MemStack::new(&mut self.factor_buf),
            Default::default(),
        );
        match result {
            Ok(_) => {
                self.factored = true;
                Ok(())
            }
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                Err(FactorError::NotPositiveDefinite(index))
            }
        }
    }

    /// Solve `A x = rhs` in place with the last successful factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve without a successful factorisation");
        let n = rhs.len();
        let llt = LltRef::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, self.par, MemStack::new(&mut self.solve_buf));
    }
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
    fn indefinite_matrix_is_reported() {
        let (pattern, values) = laplacian(50, -1.0);
        let mut chol = SparseCholesky::analyze(&pattern, Par::Seq).unwrap();
        assert!(matches!(
            chol.factorize(&values),
            Err(FactorError::NotPositiveDefinite(_))
        ));
    }
}
