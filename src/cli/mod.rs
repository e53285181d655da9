//! The command line: one file per subcommand (clap derive).

use clap::{Parser, Subcommand};

pub mod bench;
pub mod simulate;
pub mod validate;

/// Twisted-ribbon wrinkling: simulate one sample, validate the physics, run and report campaigns.
#[derive(Debug, Parser)]
#[command(name = "ribbon", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Twist one ribbon at one tension and print every step.
    Simulate(simulate::SimulateArgs),
    /// Run named physics checks (derivatives, stretch, bend, helicoid, all).
    Validate(validate::ValidateArgs),
    /// Time the parts of the solver.
    Bench(bench::BenchArgs),
}

/// A command-line input that is refused: exit status 2, nothing touched.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Map a parameter error onto the flag that carries it.
pub fn flag_error(e: crate::experiment::params::ParamError) -> anyhow::Error {
    UsageError(format!(
        "invalid value for --{}: {}",
        e.name.replace('_', "-"),
        e.message
    ))
    .into()
}
