//! `ribbon serve`: a live dashboard of a campaign database, over HTTP.
//!
//! # Shape
//!
//! - **Reads only.** Every request reads through a read-only connection
//!   ([`db::Db`]: `SQLITE_OPEN_READ_ONLY` and `query_only`), on tokio's
//!   blocking pool, in short statements: in WAL mode a reader never blocks
//!   the writer of a running `ribbon run`, nor is blocked by it, and holds
//!   no snapshot between requests (so checkpoints of the WAL are not held
//!   back).
//! - **One small runtime.** A current-thread tokio runtime runs axum (HTTP/1);
//!   SQLite work and figure drawing go to the blocking pool, so a slow query
//!   never stalls the other requests.
//! - **Pages** (`/`, `/campaign/NAME`) are static HTML shells; their script
//!   (`assets/dashboard.js`) polls the JSON API ([`api`]) and redraws the
//!   tables without reloading the page.
//! - **Figures** are the report's own (`report::write_report`), drawn for a
//!   campaign into memory when a page asks for them and new samples have
//!   landed since the last drawing, at most every `--figures-every` seconds
//!   ([`figures`]). Only files of that drawing are ever served: no route
//!   reads a path from the request.
//!
//! It binds 127.0.0.1:8080 unless `--bind` says otherwise, and has no
//! authentication: bind another address only on a network you trust.

mod api;
mod db;
mod figures;
mod pages;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::routing::get;
use axum::Router;

pub use api::ApiError;
pub use db::Db;

/// How to serve.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The database to show.
    pub db: PathBuf,
    /// Address to listen on.
    pub bind: SocketAddr,
    /// Least time between two drawings of one campaign's figures.
    pub figures_every: Duration,
}

/// What every handler shares.
pub struct AppState {
    /// Read-only connections to the database.
    pub db: Arc<Db>,
    /// Drawn figures, per campaign.
    pub figures: figures::FigureCache,
}

/// The dashboard's routes: pages, assets, the JSON API, figure files.
pub fn router(state: Arc<AppState>) -> Router {
    Router::new()
        .route("/", get(pages::index))
        .route("/campaign/{name}", get(pages::campaign))
        .route("/assets/{file}", get(pages::asset))
        .route("/api/campaigns", get(api::campaigns))
        .route("/api/status", get(api::status))
        .route("/api/jobs", get(api::jobs))
        .route("/api/results", get(api::results))
        .route("/api/figures", get(api::figures))
        .route("/figures/{campaign}/{file}", get(figures::file))
        .fallback(pages::not_found)
        .with_state(state)
}

/// Serve the dashboard on `listener` (bound by the caller, which has
/// checked the database exists) until the process is interrupted.
pub fn run(opts: &ServeOptions, listener: std::net::TcpListener) -> anyhow::Result<()> {
    listener.set_nonblocking(true)?;
    let addr = listener.local_addr()?;
    if !addr.ip().is_loopback() {
        eprintln!(
            "warning: serving on {addr}, not a loopback address: the dashboard has no authentication"
        );
    }
    let state = Arc::new(AppState {
        db: Arc::new(Db::new(opts.db.clone())),
        figures: figures::FigureCache::new(opts.figures_every),
    });
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .max_blocking_threads(4)
        .build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        println!(
            "serving http://{addr}/ (database {}, read-only); Ctrl-C to stop",
            opts.db.display()
        );
        use std::io::Write;
        std::io::stdout().flush()?;
        axum::serve(listener, router(state)).await?;
        Ok::<(), anyhow::Error>(())
    })
}
