//! The `ribbon` binary: parse the command line, dispatch, map errors to exit codes
//! (2: bad input, nothing touched; 1: runtime failure).

use std::process::ExitCode;

use clap::Parser;
use ribbon::cli::{self, Cli, Command, UsageError};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => cli::simulate::run(a).map(|()| ExitCode::SUCCESS),
        Command::Validate(a) => cli::validate::run(a),
        Command::Bench(a) => cli::bench::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
