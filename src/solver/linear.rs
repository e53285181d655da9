//! Sparse symmetric solves: faer's sparse Cholesky with the symbolic
//! analysis (AMD ordering, elimination tree, supernodes) computed once per
//! pattern and only the numeric factorisation redone per Newton iteration.
//!
//! The same symbolic analysis serves an `LDL^T` factorisation without
//! pivoting for mildly indefinite matrices (a saddle of the energy, such as
//! the helicoid past its onset): it fails only on an exactly zero pivot, and
//! every solve is checked by its residual by the caller.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LdltRef, LltRef, SymbolicCholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::mechanics::assembly::Pattern;
use crate::work::{count, Op};

/// Why a factorisation failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum FactorError {
    /// A pivot was not positive: the matrix is not (numerically) positive definite.
    #[error("matrix is not positive definite (non-positive pivot at column {0})")]
    NotPositiveDefinite(usize),
    /// An `LDL^T` pivot was exactly zero (singular matrix).
    #[error("matrix is singular (zero pivot at column {0})")]
    ZeroPivot(usize),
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
        let col_ptr = pattern.col_ptr.clone();
        let row_idx = pattern.row_idx.clone();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Lower, Default::default(), Default::default())
                .map_err(|e| FactorError::Internal(format!("{e:?}")))?;
        let l_values = vec![0.0; symbolic.len_val()];
        let factor_buf = MemBuffer::try_new(faer::dyn_stack::StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        ]))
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
            factored: None,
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
        self.factored = None;
        count(Op::Factorization);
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
        let n = self.col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        self.factored = None;
        count(Op::Factorization);
        let result = self.symbolic.factorize_numeric_ldlt::<f64>(
            &mut self.l_values,
            mat,
            Side::Lower,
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

    /// Solve `A x = rhs` in place with the last successful factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        count(Op::Solve);
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.solve_buf);
        match self.factored {
            Some(Factor::Llt) => LltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, rhs, self.par, stack),
            Some(Factor::Ldlt) => LdltRef::new(&self.symbolic, &self.l_values)
                .solve_in_place_with_conj(Conj::No, rhs, self.par, stack),
            None => panic!("solve without a successful factorisation"),
        }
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
