//! The `ribbon` binary: parse the command line, dispatch, map errors to exit
//! codes (2: bad input, nothing touched; 1: runtime failure; clap's own usage
//! errors are 2 too).

use std::process::ExitCode;

use ribbon::cli::{self, Command};

fn main() -> ExitCode {
    let args = cli::parse();
    let ok = |r: anyhow::Result<()>| r.map(|()| ExitCode::SUCCESS);
    let result = match &args.command {
        Command::Simulate(a) => ok(cli::simulate::run(a)),
        Command::Validate(a) => cli::validate::run(a),
        Command::Onset(a) => ok(cli::onset::run(a)),
        Command::Bench(a) => cli::bench::run(a),
        Command::Plan(a) => ok(cli::plan::run(a)),
        Command::Enqueue(a) => ok(cli::enqueue::run(a)),
        Command::Run(a) => cli::run::run(a),
        Command::Status(a) => ok(cli::status::run(a)),
        Command::Sql(a) => ok(cli::sql::run(a)),
        Command::Report(a) => ok(cli::report::run(a)),
        Command::Slurm(a) => cli::slurm::run(a),
        Command::Campaign(a) => ok(cli::campaigns::run(a)),
        Command::Serve(a) => ok(cli::serve::run(a)),
        Command::Completions(a) => ok(cli::completions::run(a)),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
