//! `ribbon`: twisted-ribbon wrinkling, from one elastic sample to whole campaigns.
//!
//! Data flows one way: `sweep -> queue -> runner -> experiment -> solver ->
//! mechanics -> mesh`. The simulation core (`mesh`, `mechanics`, `solver`,
//! `experiment`) does no I/O.

// Numerical kernels index several arrays with one loop variable; iterators would hide the maths.
#![allow(clippy::needless_range_loop)]

mod cli;
pub mod experiment;
pub mod lsa;
pub mod mechanics;
pub mod mesh;
pub mod queue;
pub mod report;
pub mod runner;
pub mod serve;
pub mod slurm;
pub mod solver;
pub mod store;
pub mod sweep;
pub mod units;
pub mod validate;
pub mod work;

pub use cli::main;
