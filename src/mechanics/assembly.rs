//! Local-to-global assembly: degrees-of-freedom map, the sparsity pattern
//! (computed once per mesh), and refilling energy, gradient and Hessian
//! values for a configuration.
//!
//! Every coordinate of every node is either an unknown, fixed, or driven by
//! a rigid rod (`base + weight * q[rod]`). Clamped nodes of the ribbon are
//! fixed across the width and out of plane and follow their rod along `y`;
//! the calibration strips use the same machinery with other choices.

use nalgebra::{SVector, Vector3};
use rayon::prelude::*;

use super::cst::{self, PlaneStress, TriangleRest};
use super::kernel::LocalDerivatives;
use super::scatter::{stored_pairs, ScatterTable, NONE};
use super::shell::{self, ShellRest};
use super::{hinge, spring};

/// How one coordinate of one node is determined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dof {
    /// The unknown with this index.
    Free(usize),
    /// Held at the base position.
    Fixed,
    /// `base + weight * q[index]`: a coordinate carried by a rigid rod.
    Rod {
        /// Index of the rod's unknown.
        index: usize,
        /// How far this coordinate moves per unit of the rod unknown.
        weight: f64,
    },
}

/// A spring element.
#[derive(Debug, Clone, Copy)]
pub struct SpringElement {
    /// End nodes.
    pub nodes: [usize; 2],
    /// Rest length.
    pub rest: f64,
    /// Stiffness.
    pub k: f64,
}

/// A constant-strain triangle.
#[derive(Debug, Clone, Copy)]
pub struct CstElement {
    /// Corner nodes, counter-clockwise in the reference.
    pub nodes: [usize; 3],
    /// Rest data.
    pub rest: TriangleRest,
}

/// A bending hinge `[a, b, c, d]` (see `hinge`).
#[derive(Debug, Clone, Copy)]
pub struct HingeElement {
    /// Stencil nodes.
    pub nodes: [usize; 4],
    /// Stiffness `k` of `k theta^2`.
    pub k: f64,
}

/// A shell bending element (see `shell`): the triangle, then
/// each edge's far neighbour node (the triangle's own opposite corner
/// where the edge has none, which the kernel then leaves out).
#[derive(Debug, Clone, Copy)]
pub struct ShellElement {
    /// Stencil nodes `[v0, v1, v2, o0, o1, o2]`.
    pub nodes: [usize; 6],
    /// Rest data.
    pub rest: ShellRest,
}

/// The parts of the total energy.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyParts {
    /// Stretching energy.
    pub stretch: f64,
    /// Bending energy.
    pub bend: f64,
    /// Potential of the applied loads (minus their work).
    pub load: f64,
}

impl EnergyParts {
    /// Total potential energy.
    pub fn total(&self) -> f64 {
        self.stretch + self.bend + self.load
    }
}

/// Lower-triangular compressed-column sparsity pattern of the Hessian.
#[derive(Debug, Clone)]
pub struct Pattern {
    /// Column pointers (length `n + 1`).
    pub col_ptr: Vec<usize>,
    /// Row indices, sorted within each column; the diagonal comes first.
    pub row_idx: Vec<usize>,
    /// Slot of each diagonal entry.
    pub diag: Vec<usize>,
}

impl Pattern {
    /// Number of rows and columns.
    pub fn n(&self) -> usize {
        self.col_ptr.len() - 1
    }

    /// Number of stored (lower-triangle) entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Slot of the stored entry `(row, col)`, `row >= col`.
    pub(super) fn slot(&self, row: usize, col: usize) -> usize {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        let rows = &self.row_idx[range.clone()];
        range.start
            + rows
                .binary_search(&row)
                .expect("entry outside the sparsity pattern")
    }

    /// `y = H x` for the symmetric matrix whose lower triangle is `values`.
    pub fn sym_mul(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for col in 0..self.n() {
            for s in self.col_ptr[col]..self.col_ptr[col + 1] {
                let row = self.row_idx[s];
                y[row] += values[s] * x[col];
                if row != col {
                    y[col] += values[s] * x[row];
                }
            }
        }
    }
}

/// Elements per chunk of [`ordered_sum`].
const SUM_CHUNK: usize = 1024;

/// `sum f(item)` in parallel, bit for bit the same on every run and thread
/// count: fixed chunks summed in order, then the chunk sums in order.
/// (rayon's `sum` splits where its scheduler happens to, so the last bits
/// of an energy changed from run to run, and with them, rarely, a line
/// search's decision.)
fn ordered_sum<T: Sync>(items: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    let chunks: Vec<f64> = items
        .par_chunks(SUM_CHUNK)
        .map(|c| c.iter().map(&f).sum::<f64>())
        .collect();
    chunks.iter().sum()
}

/// A discretised elastic sheet with its boundary conditions: everything
/// needed to evaluate energy, gradient and Hessian for a vector of unknowns.
#[derive(Debug, Clone)]
pub struct Model {
    /// How each node's coordinates are determined.
    pub dofs: Vec<[Dof; 3]>,
    /// Number of unknowns.
    pub n_unknowns: usize,
    /// Base positions: the value of fixed coordinates and the origin of rod-driven ones.
    pub base: Vec<Vector3<f64>>,
    /// Springs (empty for the CST model).
    pub springs: Vec<SpringElement>,
    /// Constant-strain triangles (empty for the spring model).
    pub triangles: Vec<CstElement>,
    /// Material of the triangles.
    pub material: PlaneStress,
    /// Bending hinges (empty with shell bending).
    pub hinges: Vec<HingeElement>,
    /// Shell bending elements (empty with hinge bending).
    pub shells: Vec<ShellElement>,
    /// Generalised forces on unknowns: the load potential is `-sum f q`.
    pub loads: Vec<(usize, f64)>,
    pattern: Pattern,
    spring_scatter: ScatterTable<6>,
    triangle_scatter: ScatterTable<9>,
    hinge_scatter: ScatterTable<12>,
    shell_scatter: ScatterTable<18>,
}

/// How the nodes' coordinates follow the unknowns.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// How each node's coordinates are determined.
    pub dofs: Vec<[Dof; 3]>,
    /// Number of unknowns.
    pub n_unknowns: usize,
    /// Base positions: the value of fixed coordinates and the origin of rod-driven ones.
    pub base: Vec<Vector3<f64>>,
}

/// The elements of a sheet: stretching (springs or triangles) and bending.
#[derive(Debug, Clone)]
pub struct Elements {
    /// Springs (empty for the CST model).
    pub springs: Vec<SpringElement>,
    /// Constant-strain triangles (empty for the spring model).
    pub triangles: Vec<CstElement>,
    /// Material of the triangles.
    pub material: PlaneStress,
    /// Bending hinges (empty with shell bending).
    pub hinges: Vec<HingeElement>,
    /// Shell bending elements (empty with hinge bending).
    pub shells: Vec<ShellElement>,
}

impl Model {
    /// Build the model and its sparsity pattern; `loads` are generalised
    /// forces on unknowns (the load potential is `-sum f q`).
    pub fn new(kinematics: Kinematics, elements: Elements, loads: Vec<(usize, f64)>) -> Model {
        let Kinematics {
            dofs,
            n_unknowns,
            base,
        } = kinematics;
        let Elements {
            springs,
            triangles,
            material,
            hinges,
            shells,
        } = elements;
        let local = |nodes: &[usize]| -> Vec<(u32, f64)> {
            let mut out = Vec::with_capacity(3 * nodes.len());
            for &n in nodes {
                for c in 0..3 {
                    out.push(match dofs[n][c] {
                        Dof::Free(i) => (i as u32, 1.0),
                        Dof::Rod { index, weight } => (index as u32, weight),
                        Dof::Fixed => (NONE, 0.0),
                    });
                }
            }
            out
        };
        let spring_dofs: Vec<_> = springs.iter().map(|e| local(&e.nodes)).collect();
        let triangle_dofs: Vec<_> = triangles.iter().map(|e| local(&e.nodes)).collect();
        let hinge_dofs: Vec<_> = hinges.iter().map(|e| local(&e.nodes)).collect();
        let shell_dofs: Vec<_> = shells.iter().map(|e| local(&e.nodes)).collect();

        // Pattern: every (row >= col) pair coupled by some element, plus the diagonal.
        let mut columns: Vec<Vec<usize>> = (0..n_unknowns).map(|i| vec![i]).collect();
        let all = spring_dofs.iter().chain(&triangle_dofs);
        for d in all.chain(&hinge_dofs).chain(&shell_dofs) {
            for (_, _, row, col) in stored_pairs(d) {
                columns[col].push(row);
            }
        }
        let mut col_ptr = Vec::with_capacity(n_unknowns + 1);
        let mut row_idx = Vec::new();
        let mut diag = Vec::with_capacity(n_unknowns);
        col_ptr.push(0);
        for (c, rows) in columns.iter_mut().enumerate() {
            rows.sort_unstable();
            rows.dedup();
            diag.push(row_idx.len());
            debug_assert_eq!(rows[0], c);
            row_idx.extend_from_slice(rows);
            col_ptr.push(row_idx.len());
        }
        let pattern = Pattern {
            col_ptr,
            row_idx,
            diag,
        };
        let spring_scatter = ScatterTable::new(&spring_dofs, &pattern);
        let triangle_scatter = ScatterTable::new(&triangle_dofs, &pattern);
        let hinge_scatter = ScatterTable::new(&hinge_dofs, &pattern);
        let shell_scatter = ScatterTable::new(&shell_dofs, &pattern);
        Model {
            dofs,
            n_unknowns,
            base,
            springs,
            triangles,
            material,
            hinges,
            shells,
            loads,
            pattern,
            spring_scatter,
            triangle_scatter,
            hinge_scatter,
            shell_scatter,
        }
    }

    /// The Hessian's sparsity pattern.
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// Current node positions for the unknowns `q`.
    pub fn positions(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        self.dofs
            .iter()
            .zip(&self.base)
            .map(|(d, b)| {
                Vector3::from_fn(|c, _| match d[c] {
                    Dof::Free(i) => q[i],
                    Dof::Fixed => b[c],
                    Dof::Rod { index, weight } => b[c] + weight * q[index],
                })
            })
            .collect()
    }

    /// Unknowns that reproduce the given positions (rods keep `rods`).
    pub fn unknowns_from_positions(&self, x: &[Vector3<f64>], rods: &[(usize, f64)]) -> Vec<f64> {
        let mut q = vec![0.0; self.n_unknowns];
        for (d, p) in self.dofs.iter().zip(x) {
            for c in 0..3 {
                if let Dof::Free(i) = d[c] {
                    q[i] = p[c];
                }
            }
        }
        for &(i, v) in rods {
            q[i] = v;
        }
        q
    }

    fn load_potential(&self, q: &[f64]) -> f64 {
        -self.loads.iter().map(|&(i, f)| f * q[i]).sum::<f64>()
    }

    /// Energy parts at `q` (no derivatives; used by line searches).
    pub fn energy(&self, q: &[f64]) -> EnergyParts {
        let x = self.positions(q);
        let stretch = ordered_sum(&self.springs, |e| {
            spring::energy(&x[e.nodes[0]], &x[e.nodes[1]], e.rest, e.k)
        }) + ordered_sum(&self.triangles, |e| {
            cst::energy(
                [&x[e.nodes[0]], &x[e.nodes[1]], &x[e.nodes[2]]],
                &e.rest,
                &self.material,
            )
        });
        let bend = ordered_sum(&self.hinges, |e| {
            hinge::energy(
                [
                    &x[e.nodes[0]],
                    &x[e.nodes[1]],
                    &x[e.nodes[2]],
                    &x[e.nodes[3]],
                ],
                e.k,
            )
        }) + ordered_sum(&self.shells, |e| {
            shell::energy(e.nodes.map(|n| &x[n]), &e.rest)
        });
        EnergyParts {
            stretch,
            bend,
            load: self.load_potential(q),
        }
    }

    /// Energy, gradient (into `grad`) and Hessian values (lower triangle in
    /// the pattern's order, into `hess`) at `q`. With `project`, element
    /// Hessians are replaced by positive semi-definite approximations.
    pub fn assemble(
        &self,
        q: &[f64],
        project: bool,
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> EnergyParts {
        crate::work::count(crate::work::Op::Assembly);
        let x = self.positions(q);
        grad.iter_mut().for_each(|g| *g = 0.0);
        hess.iter_mut().for_each(|h| *h = 0.0);
        let mut parts = EnergyParts {
            load: self.load_potential(q),
            ..Default::default()
        };
        for &(i, f) in &self.loads {
            grad[i] -= f;
        }
        parts.stretch += assemble_kind(&self.springs, &self.spring_scatter, grad, hess, |e| {
            spring::derivatives(&x[e.nodes[0]], &x[e.nodes[1]], e.rest, e.k, project)
        });
        parts.stretch += assemble_kind(&self.triangles, &self.triangle_scatter, grad, hess, |e| {
            cst::derivatives(
                [&x[e.nodes[0]], &x[e.nodes[1]], &x[e.nodes[2]]],
                &e.rest,
                &self.material,
            )
        });
        parts.bend += assemble_kind(&self.hinges, &self.hinge_scatter, grad, hess, |e| {
            hinge::derivatives(
                [
                    &x[e.nodes[0]],
                    &x[e.nodes[1]],
                    &x[e.nodes[2]],
                    &x[e.nodes[3]],
                ],
                e.k,
                project,
            )
        });
        parts.bend += assemble_kind(&self.shells, &self.shell_scatter, grad, hess, |e| {
            shell::derivatives(e.nodes.map(|n| &x[n]), &e.rest, project)
        });
        parts
    }

    /// Gradient alone.
    pub fn gradient(&self, q: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; self.n_unknowns];
        self.gradient_into(q, &mut g);
        g
    }

    /// Energy and gradient (into `grad`) at `q`, without the Hessian: the
    /// element kernels' gradient-only forms, a small fraction of a full
    /// assembly (tangents along the branch, explicit time steps, checks).
    pub fn gradient_into(&self, q: &[f64], grad: &mut [f64]) -> EnergyParts {
        crate::work::count(crate::work::Op::GradientAssembly);
        let x = self.positions(q);
        grad.iter_mut().for_each(|g| *g = 0.0);
        for &(i, f) in &self.loads {
            grad[i] -= f;
        }
        let mut parts = EnergyParts {
            load: self.load_potential(q),
            ..Default::default()
        };
        parts.stretch += gradient_kind(&self.springs, &self.spring_scatter, grad, |e| {
            spring::gradient(&x[e.nodes[0]], &x[e.nodes[1]], e.rest, e.k)
        });
        parts.stretch += gradient_kind(&self.triangles, &self.triangle_scatter, grad, |e| {
            cst::gradient(
                [&x[e.nodes[0]], &x[e.nodes[1]], &x[e.nodes[2]]],
                &e.rest,
                &self.material,
            )
        });
        parts.bend += gradient_kind(&self.hinges, &self.hinge_scatter, grad, |e| {
            hinge::gradient(
                [
                    &x[e.nodes[0]],
                    &x[e.nodes[1]],
                    &x[e.nodes[2]],
                    &x[e.nodes[3]],
                ],
                e.k,
            )
        });
        parts.bend += gradient_kind(&self.shells, &self.shell_scatter, grad, |e| {
            shell::gradient(e.nodes.map(|n| &x[n]), &e.rest)
        });
        parts
    }
}

/// Elements per parallel chunk: large enough to amortise the hand-off,
/// small enough to keep the local buffers in cache.
const CHUNK: usize = 1024;

/// Evaluate `kernel` on every element and hand each result to `sink` in
/// element order, so that sums are deterministic without atomics. On one
/// thread (a campaign's workers) each element goes to `sink` as it is
/// evaluated; on more, chunks are evaluated in parallel into a buffer and
/// handed on serially. Both add the same terms in the same order.
fn in_element_order<E: Sync, T: Send>(
    elements: &[E],
    kernel: impl Fn(&E) -> T + Sync,
    mut sink: impl FnMut(usize, &T),
) {
    if rayon::current_num_threads() == 1 {
        for (e, element) in elements.iter().enumerate() {
            sink(e, &kernel(element));
        }
        return;
    }
    let mut buffer: Vec<T> = Vec::with_capacity(CHUNK);
    for (c, chunk) in elements.chunks(CHUNK).enumerate() {
        buffer.clear();
        chunk.par_iter().map(&kernel).collect_into_vec(&mut buffer);
        for (i, out) in buffer.iter().enumerate() {
            sink(c * CHUNK + i, out);
        }
    }
}

/// Evaluate one kind of element and scatter its derivatives; returns its energy.
fn assemble_kind<E: Sync, const N: usize>(
    elements: &[E],
    table: &ScatterTable<N>,
    grad: &mut [f64],
    hess: &mut [f64],
    kernel: impl Fn(&E) -> LocalDerivatives<N> + Sync,
) -> f64 {
    debug_assert_eq!(elements.len(), table.len());
    let mut energy = 0.0;
    in_element_order(elements, kernel, |e, local| {
        energy += local.energy;
        table.add(e, &local.gradient, &local.hessian, grad, hess);
    });
    energy
}

/// [`assemble_kind`] for the gradient alone.
fn gradient_kind<E: Sync, const N: usize>(
    elements: &[E],
    table: &ScatterTable<N>,
    grad: &mut [f64],
    kernel: impl Fn(&E) -> (f64, SVector<f64, N>) + Sync,
) -> f64 {
    debug_assert_eq!(elements.len(), table.len());
    let mut energy = 0.0;
    in_element_order(elements, kernel, |e, (en, g)| {
        energy += en;
        table.add_gradient(e, g, grad);
    });
    energy
}
