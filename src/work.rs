//! Work counters: how many of the expensive operations a piece of work
//! did, so a sample's cost can be stated in units of its own mesh (a
//! numeric factorisation) rather than in seconds, which differ between
//! machines by 2x.
//!
//! The counters are per thread: a sample runs on one thread (the assembly's
//! element loops fan out to rayon, but are counted once, by the thread that
//! calls them), so [`WorkCounts::now`] before and after a piece of work,
//! subtracted, is that work's tally even while other workers run. The
//! operations count themselves where they happen (`SparseCholesky`,
//! `Model::assemble`, Newton, Lanczos), so no caller can forget one.

use std::cell::Cell;
use std::ops::{Add, AddAssign, Sub};

/// Tallies of the expensive operations.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WorkCounts {
    /// Equilibria solved (Newton runs, converged or not).
    pub equilibria: u64,
    /// Newton iterations (each has one Hessian, or one reused factorisation).
    pub newton_iterations: u64,
    /// Numeric factorisations attempted (Cholesky or `L D L^T`, failed
    /// attempts included: a failed Cholesky still costs up to a whole one).
    pub factorizations: u64,
    /// Triangular solves with a factor (one right-hand side each).
    pub solves: u64,
    /// Lanczos iterations (each one solve, counted in `solves` too).
    pub lanczos_iterations: u64,
    /// Assemblies of gradient and Hessian.
    pub assemblies: u64,
    /// Assemblies of the gradient alone (a fraction of a full one).
    pub gradient_assemblies: u64,
}

thread_local! {
    static COUNTS: Cell<WorkCounts> = const { Cell::new(WorkCounts::ZERO) };
}

/// Which operation to count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// A Newton run.
    Equilibrium,
    /// A Newton iteration.
    NewtonIteration,
    /// A numeric factorisation.
    Factorization,
    /// A triangular solve.
    Solve,
    /// A Lanczos iteration.
    LanczosIteration,
    /// A gradient and Hessian assembly.
    Assembly,
    /// A gradient-only assembly.
    GradientAssembly,
}

/// Count one `op` on this thread.
pub fn count(op: Op) {
    COUNTS.with(|c| {
        let mut w = c.get();
        match op {
            Op::Equilibrium => w.equilibria += 1,
            Op::NewtonIteration => w.newton_iterations += 1,
            Op::Factorization => w.factorizations += 1,
            Op::Solve => w.solves += 1,
            Op::LanczosIteration => w.lanczos_iterations += 1,
            Op::Assembly => w.assemblies += 1,
            Op::GradientAssembly => w.gradient_assemblies += 1,
        }
        c.set(w);
    });
}

impl WorkCounts {
    /// All zero.
    pub const ZERO: WorkCounts = WorkCounts {
        equilibria: 0,
        newton_iterations: 0,
        factorizations: 0,
        solves: 0,
        lanczos_iterations: 0,
        assemblies: 0,
        gradient_assemblies: 0,
    };

    /// This thread's running totals (subtract two readings for a tally).
    pub fn now() -> WorkCounts {
        COUNTS.with(Cell::get)
    }

    fn zip(self, o: WorkCounts, f: impl Fn(u64, u64) -> u64) -> WorkCounts {
        WorkCounts {
            equilibria: f(self.equilibria, o.equilibria),
            newton_iterations: f(self.newton_iterations, o.newton_iterations),
            factorizations: f(self.factorizations, o.factorizations),
            solves: f(self.solves, o.solves),
            lanczos_iterations: f(self.lanczos_iterations, o.lanczos_iterations),
            assemblies: f(self.assemblies, o.assemblies),
            gradient_assemblies: f(self.gradient_assemblies, o.gradient_assemblies),
        }
    }
}

impl Add for WorkCounts {
    type Output = WorkCounts;
    fn add(self, o: WorkCounts) -> WorkCounts {
        self.zip(o, |a, b| a + b)
    }
}

impl AddAssign for WorkCounts {
    fn add_assign(&mut self, o: WorkCounts) {
        *self = *self + o;
    }
}

impl Sub for WorkCounts {
    type Output = WorkCounts;
    fn sub(self, o: WorkCounts) -> WorkCounts {
        self.zip(o, u64::saturating_sub)
    }
}

/// The work done by `f` on this thread, with its value.
pub fn tally<T>(f: impl FnOnce() -> T) -> (T, WorkCounts) {
    let before = WorkCounts::now();
    let out = f();
    (out, WorkCounts::now() - before)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tallies_are_per_thread_differences() {
        let ((), w) = tally(|| {
            count(Op::Factorization);
            count(Op::Solve);
            count(Op::Solve);
            // Work on another thread is that thread's.
            std::thread::spawn(|| count(Op::Factorization))
                .join()
                .unwrap();
        });
        assert_eq!(w.factorizations, 1);
        assert_eq!(w.solves, 2);
        assert_eq!(w.assemblies, 0);
        assert_eq!(w + w - w, w);
    }
}
