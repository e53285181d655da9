//! `ribbon serve`: the live dashboard (see `src/serve/` and docs/dashboard.md).

use std::net::SocketAddr;
use std::time::Duration;

use super::{DbArg, InputError};
use crate::serve::{self, ServeOptions};

/// Arguments of `ribbon serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// Address to listen on (loopback unless told otherwise; port 0: any free port, printed).
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// Redraw a campaign's report figures at most every SECONDS, when new samples landed (1..=86400).
    #[arg(long, value_name = "SECONDS", default_value_t = 30)]
    pub figures_every: u64,
}

/// Run `ribbon serve` until interrupted.
pub fn run(args: &ServeArgs) -> anyhow::Result<()> {
    if !(1..=86_400).contains(&args.figures_every) {
        return Err(InputError(format!(
            "invalid value for --figures-every: expected seconds in 1..=86400, got {}",
            args.figures_every
        ))
        .into());
    }
    serve::run(&ServeOptions {
        db: args.db.db.clone(),
        bind: args.bind,
        figures_every: Duration::from_secs(args.figures_every),
    })
}
