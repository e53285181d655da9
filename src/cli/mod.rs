//! The command line: one file per subcommand (clap derive), and what they
//! share: the input-error types that map to exit status 2, plain-text tables.

pub mod bench;
pub mod campaign;
pub mod campaigns;
pub mod completions;
pub mod enqueue;
pub mod onset;
pub mod plan;
pub mod report;
pub mod report_compare;
pub mod run;
pub mod serve;
pub mod simulate;
pub mod slurm;
pub mod sql;
pub mod status;
pub mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The text helpers are the report's; the subcommands print with them too.
pub(crate) use crate::report::text::{sig, table};

/// Twisted-ribbon wrinkling: simulate one sample, validate the physics, plan, run and query campaigns.
#[derive(Debug, Parser)]
#[command(name = "ribbon", version = env!("RIBBON_VERSION"), about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Measure one sample: twist one ribbon at one tension through its wrinkling onset.
    Simulate(simulate::SimulateArgs),
    /// The continuum onset of the infinite strip (linear stability, no mesh): alpha_c, wavelength, phase.
    Onset(onset::OnsetArgs),
    /// Run named physics checks (derivatives, stretch, bend, helicoid, thin-limit, convergence, all).
    Validate(validate::ValidateArgs),
    /// Time the parts of the solver.
    Bench(bench::BenchArgs),
    /// Show the jobs a sweep expands to and their estimated cost; runs nothing.
    Plan(plan::PlanArgs),
    /// Check a sweep and add its jobs to the database without running them.
    Enqueue(enqueue::EnqueueArgs),
    /// Enqueue a sweep and run its jobs until none is left; run again to resume.
    Run(run::RunArgs),
    /// Counts per state, running and failed jobs, throughput and ETA.
    Status(status::StatusArgs),
    /// Run one read-only SQL query on the database.
    Sql(sql::SqlArgs),
    /// List, delete or archive the campaigns of a database.
    Campaign(campaigns::CampaignArgs),
    /// Serve a live dashboard of the database (read-only) over HTTP, with a JSON API.
    Serve(serve::ServeArgs),
    /// Fit the scaling laws of the finished samples; write fits.json, figures and report.html.
    Report(report::ReportArgs),
    /// Run a campaign as SLURM job arrays: submit, task, merge, status (one SQLite shard per task).
    Slurm(slurm::SlurmArgs),
    /// Print a shell completion script (bash, zsh, fish, ...).
    Completions(completions::CompletionsArgs),
}

/// Parse the command line (exit status 2 on a usage error). Every option
/// that takes a value accepts a negative number in the `--flag -0.001` form
/// as well as `--flag=-0.001`, so the value meets the option's own check
/// and its error names the flag and the range; unsigned options refuse a
/// negative number with their range.
pub fn parse() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let mut matches = negative_numbers(Cli::command()).get_matches();
    Cli::from_arg_matches_mut(&mut matches).unwrap_or_else(|e| e.exit())
}

/// [`parse`]'s command: negative numbers allowed as values, unsigned
/// parsers that say their range, in every subcommand.
pub fn negative_numbers(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| {
        if !a.get_action().takes_values() {
            return a;
        }
        let parser = a.get_value_parser().type_id();
        let a = a.allow_negative_numbers(true);
        if parser == std::any::TypeId::of::<u64>() {
            a.value_parser(Unsigned::<u64>::new(u64::MAX))
        } else if parser == std::any::TypeId::of::<usize>() {
            a.value_parser(Unsigned::<usize>::new(usize::MAX))
        } else if parser == std::any::TypeId::of::<u32>() {
            a.value_parser(Unsigned::<u32>::new(u32::MAX))
        } else {
            a
        }
    })
    .mut_subcommands(negative_numbers)
}

/// An unsigned integer option: a value that does not parse (a negative
/// number, a fraction) is refused with the option's name and range.
#[derive(Debug, Clone)]
struct Unsigned<T> {
    max: T,
}

impl<T> Unsigned<T> {
    fn new(max: T) -> Self {
        Unsigned { max }
    }
}

impl<T> clap::builder::TypedValueParser for Unsigned<T>
where
    T: std::str::FromStr + std::fmt::Display + Clone + Send + Sync + 'static,
{
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        text.parse::<T>().map_err(|_| {
            let flag = arg.map_or_else(|| "...".to_string(), ToString::to_string);
            clap::Error::raw(
                clap::error::ErrorKind::ValueValidation,
                format!(
                    "invalid value '{text}' for '{flag}': expected a whole number in 0..={}\n",
                    self.max
                ),
            )
            .with_cmd(cmd)
        })
    }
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

use crate::store::StoreError;
use crate::sweep::SweepError;

/// Bad input from the user (a malformed sweep, a missing database, bad SQL):
/// exit status 2. Everything else that fails is a runtime error: exit status 1.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Exit status for an error: 2 for bad input, 1 for runtime failures.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    let input = err.chain().any(|e| {
        e.downcast_ref::<InputError>().is_some()
            || e.downcast_ref::<UsageError>().is_some()
            || e.downcast_ref::<SweepError>().is_some()
            || matches!(
                e.downcast_ref::<StoreError>(),
                Some(
                    StoreError::Missing(_)
                        | StoreError::NotRibbon { .. }
                        | StoreError::NewerSchema { .. }
                        | StoreError::OlderSchema { .. }
                )
            )
    });
    if input {
        2
    } else {
        1
    }
}

/// The `--db` option shared by the subcommands that use the store.
#[derive(Debug, Clone, clap::Args)]
pub struct DbArg {
    /// SQLite database file.
    #[arg(long, value_name = "PATH", default_value = crate::store::DEFAULT_DB)]
    pub db: PathBuf,
}

/// A duration in seconds as `1h 02m`, `3m 05s` or `4.2 s`.
pub fn human_duration(s: f64) -> String {
    if !s.is_finite() {
        return "unknown".to_string();
    }
    if s < 60.0 {
        return format!("{s:.1} s");
    }
    let total = s.round() as u64;
    let (h, m, sec) = (total / 3600, (total / 60) % 60, total % 60);
    if h >= 24 {
        format!("{}d {:02}h", h / 24, h % 24)
    } else if h > 0 {
        format!("{h}h {m:02}m")
    } else {
        format!("{m}m {sec:02}s")
    }
}

/// The `ribbon` command line: parse, dispatch, map errors to exit codes
/// (2: bad input, nothing touched; 1: runtime failure; clap's own usage
/// errors are 2 too). The binary's `main` is this.
pub fn main() -> ExitCode {
    let args = parse();
    let ok = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match &args.command {
        Command::Simulate(a) => ok(simulate::run(a)),
        Command::Validate(a) => validate::run(a),
        Command::Onset(a) => ok(onset::run(a)),
        Command::Bench(a) => bench::run(a),
        Command::Plan(a) => ok(plan::run(a)),
        Command::Enqueue(a) => ok(enqueue::run(a)),
        Command::Run(a) => run::run(a),
        Command::Status(a) => ok(status::run(a)),
        Command::Sql(a) => ok(sql::run(a)),
        Command::Report(a) => ok(report::run(a)),
        Command::Slurm(a) => slurm::run(a),
        Command::Campaign(a) => ok(campaigns::run(a)),
        Command::Serve(a) => ok(serve::run(a)),
        Command::Completions(a) => ok(completions::run(a)),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(human_duration(4.24), "4.2 s");
        assert_eq!(human_duration(185.0), "3m 05s");
        assert_eq!(human_duration(3720.0), "1h 02m");
        assert_eq!(human_duration(90000.0), "1d 01h");
    }

    #[test]
    fn exit_codes() {
        assert_eq!(exit_code(&anyhow::Error::new(InputError("x".into()))), 2);
        assert_eq!(
            exit_code(&anyhow::Error::new(StoreError::Missing("p".into()))),
            2
        );
        assert_eq!(exit_code(&anyhow::anyhow!("disk full")), 1);
        let wrapped = anyhow::Error::new(InputError("x".into())).context("while planning");
        assert_eq!(exit_code(&wrapped), 2);
    }
}
