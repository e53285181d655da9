//! `ribbon serve`: the live dashboard (see `src/serve/` and docs/dashboard.md).

use std::net::SocketAddr;
use std::time::Duration;

use super::{DbArg, InputError};
use crate::serve::{self, ServeOptions};
use crate::store::{self, StoreError};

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
    let db = &args.db.db;
    drop(store::open_read_only(db).map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "--db {}: no database there (create one with `ribbon enqueue SWEEP` or `ribbon run SWEEP`)",
            db.display()
        ))),
        e => e.into(),
    })?);
    let listener = std::net::TcpListener::bind(args.bind).map_err(|e| {
        anyhow::Error::new(InputError(format!(
            "--bind {}: cannot listen there: {e}",
            args.bind
        )))
    })?;
    let opts = ServeOptions {
        db: db.clone(),
        bind: args.bind,
        figures_every: Duration::from_secs(args.figures_every),
    };
    serve::run(&opts, listener)
}
