//! The `ribbon` command line: parse, dispatch, map errors to exit codes
//! (bad input 2, runtime failure 1; clap's own usage errors are 2 too).

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ribbon::cli;

#[derive(Debug, Parser)]
#[command(name = "ribbon", version, about = "Twisted-ribbon wrinkling campaigns")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Show the jobs a sweep expands to and their estimated cost; runs nothing.
    Plan(cli::plan::PlanArgs),
    /// Check a sweep and add its jobs to the database without running them.
    Enqueue(cli::enqueue::EnqueueArgs),
    /// Counts per state, running and failed jobs, throughput and ETA.
    Status(cli::status::StatusArgs),
    /// Run one read-only SQL query on the database.
    Sql(cli::sql::SqlArgs),
}

fn main() -> ExitCode {
    let args = Cli::parse();
    let result = match &args.command {
        Command::Plan(a) => cli::plan::run(a),
        Command::Enqueue(a) => cli::enqueue::run(a),
        Command::Status(a) => cli::status::run(a),
        Command::Sql(a) => cli::sql::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
