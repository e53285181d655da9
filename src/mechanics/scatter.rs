//! Where the local derivatives of one kind of element go in the global
//! gradient and Hessian: built once per mesh, used by every assembly.
//!
//! The table is flat (one allocation per kind, not two per element) and
//! keeps only the local pairs that land in the stored lower triangle, in
//! the element's row-major local order. A Hessian assembly visits about
//! half of each element's `N x N` pairs and never tests for a missing
//! slot, while every slot receives the same terms in the same order as a
//! loop over all pairs would give it: the sums are the same to the bit.

use nalgebra::{SMatrix, SVector};

use super::assembly::Pattern;

/// Marks a local coordinate that is not an unknown (held fixed).
pub(super) const NONE: u32 = u32::MAX;

/// The local pairs `(l1, l2)` of an element with local coordinates `d`
/// whose Hessian term is stored, with their global `(row, col)`: both
/// coordinates unknowns, `row >= col` (the lower triangle), in row-major
/// local order. The pattern and the scatter tables are both built from it.
pub(super) fn stored_pairs(
    d: &[(u32, f64)],
) -> impl Iterator<Item = (usize, usize, usize, usize)> + '_ {
    d.iter().enumerate().flat_map(move |(l1, &(r, _))| {
        d.iter()
            .enumerate()
            .filter(move |&(_, &(c, _))| r != NONE && c != NONE && r >= c)
            .map(move |(l2, &(c, _))| (l1, l2, r as usize, c as usize))
    })
}

/// One stored Hessian entry of an element: its slot in the pattern and
/// the local pair `(l1, l2)` whose value it receives.
#[derive(Debug, Clone, Copy)]
struct Entry {
    slot: u32,
    l1: u16,
    l2: u16,
}

/// Scatter map of every element of one kind, with `N` local coordinates each.
#[derive(Debug, Clone)]
pub(super) struct ScatterTable<const N: usize> {
    /// Global unknown and weight of each local coordinate, `N` per element
    /// (`(NONE, 0)` where the coordinate is fixed).
    dofs: Vec<(u32, f64)>,
    /// The stored Hessian entries of all elements, element after element.
    entries: Vec<Entry>,
    /// Element `e`'s entries are `entries[start[e]..start[e + 1]]`.
    start: Vec<usize>,
}

impl<const N: usize> ScatterTable<N> {
    /// The table of elements whose local coordinates map to `local`
    /// (`N` per element), with slots in `pattern`.
    pub(super) fn new(local: &[Vec<(u32, f64)>], pattern: &Pattern) -> Self {
        let mut dofs = Vec::with_capacity(N * local.len());
        let mut entries = Vec::new();
        let mut start = Vec::with_capacity(local.len() + 1);
        start.push(0);
        for d in local {
            assert_eq!(
                d.len(),
                N,
                "an element with {} coordinates, not {N}",
                d.len()
            );
            dofs.extend_from_slice(d);
            entries.extend(stored_pairs(d).map(|(l1, l2, row, col)| Entry {
                slot: pattern.slot(row, col) as u32,
                l1: l1 as u16,
                l2: l2 as u16,
            }));
            start.push(entries.len());
        }
        ScatterTable {
            dofs,
            entries,
            start,
        }
    }

    /// Number of elements.
    pub(super) fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Add element `e`'s weighted gradient `g` into `grad`.
    #[inline]
    pub(super) fn add_gradient(&self, e: usize, g: &SVector<f64, N>, grad: &mut [f64]) {
        for (l, &(i, w)) in self.dofs[N * e..N * (e + 1)].iter().enumerate() {
            if i != NONE {
                grad[i as usize] += w * g[l];
            }
        }
    }

    /// Add element `e`'s weighted gradient `g` and Hessian `h` into `grad`
    /// and the lower-triangle values `hess`.
    #[inline]
    pub(super) fn add(
        &self,
        e: usize,
        g: &SVector<f64, N>,
        h: &SMatrix<f64, N, N>,
        grad: &mut [f64],
        hess: &mut [f64],
    ) {
        self.add_gradient(e, g, grad);
        let dofs = &self.dofs[N * e..N * (e + 1)];
        for en in &self.entries[self.start[e]..self.start[e + 1]] {
            let (l1, l2) = (en.l1 as usize, en.l2 as usize);
            hess[en.slot as usize] += dofs[l1].1 * dofs[l2].1 * h[(l1, l2)];
        }
    }
}
