//! The report's figures of a campaign, drawn by `report::write_report` into
//! memory and served from there.
//!
//! A drawing is keyed by the campaign's finished samples (how many, and the
//! latest `results.created_at`): a request finds it fresh, or, when samples
//! landed since and the drawing is older than `--figures-every`, draws anew
//! (one drawing per campaign at a time; other requests wait for it). The
//! files of a drawing are kept by name in a map; [`file`] serves only names
//! in that map, so no request can reach any other file.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{Path as UrlPath, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::api::{campaign_id, ApiError};
use super::{AppState, Db};
use crate::report::load::load_samples;
use crate::report::{self, BootstrapOptions, ReportOptions};

/// Bootstrap resamples of the dashboard's fits: enough for the figures'
/// bands, a tenth of `ribbon report`'s default, so a drawing costs the
/// running campaign little CPU.
pub const RESAMPLES: usize = 200;

/// What the campaign's samples were when they were drawn.
type Key = (i64, Option<f64>);

/// One figure of a drawing, with its URLs.
#[derive(Debug, Clone, Serialize)]
pub struct FigureLink {
    pub name: String,
    pub title: String,
    pub caption: String,
    pub png: String,
    pub svg: String,
}

/// What `/api/figures` answers.
#[derive(Debug, Clone, Serialize)]
pub struct Listing {
    pub campaign: String,
    /// `ok`, `empty` (no finished samples yet) or `error`.
    pub state: &'static str,
    /// Why there are no figures (`empty`, `error`).
    pub message: Option<String>,
    /// Finished samples drawn.
    pub samples: i64,
    /// Unix seconds of the drawing.
    pub generated_at: f64,
    /// New samples have landed since; a new drawing is due after `--figures-every`.
    pub stale: bool,
    /// The report page of the drawing (figures with captions and fits).
    pub report: Option<String>,
    pub figures: Vec<FigureLink>,
}

struct Drawing {
    key: Key,
    at: Instant,
    listing: Listing,
    files: HashMap<String, Arc<Vec<u8>>>,
}

/// The drawings, per campaign.
pub struct FigureCache {
    every: Duration,
    slots: Mutex<HashMap<String, Arc<tokio::sync::Mutex<Option<Drawing>>>>>,
}

impl FigureCache {
    /// Redraw a campaign at most every `every`.
    pub fn new(every: Duration) -> Self {
        FigureCache {
            every,
            slots: Mutex::new(HashMap::new()),
        }
    }

    fn slot(&self, campaign: &str) -> Arc<tokio::sync::Mutex<Option<Drawing>>> {
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        slots.entry(campaign.to_string()).or_default().clone()
    }

    /// The campaign's figures, drawn now if due. An unknown campaign is 404
    /// (and takes no slot).
    pub async fn current(&self, db: &Arc<Db>, campaign: &str) -> Result<Listing, ApiError> {
        let name = campaign.to_string();
        let key = db.read(move |conn| sample_key(conn, &name)).await?;
        let slot = self.slot(campaign);
        let mut drawing = slot.lock().await;
        let due = match &*drawing {
            None => true,
            Some(d) => d.key != key && d.at.elapsed() >= self.every,
        };
        if due {
            let name = campaign.to_string();
            let db = db.clone();
            let fresh = tokio::task::spawn_blocking(move || draw(&db, &name, key))
                .await
                .map_err(|e| ApiError::internal(format!("drawing figures: {e}")))??;
            *drawing = Some(fresh);
        }
        let d = drawing.as_ref().expect("a drawing was just made");
        let mut listing = d.listing.clone();
        listing.stale = d.key != key;
        Ok(listing)
    }

    /// A file of the campaign's latest drawing, if it has one by that name.
    pub async fn get(&self, campaign: &str, file: &str) -> Option<Arc<Vec<u8>>> {
        let slot = {
            let slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
            slots.get(campaign)?.clone()
        };
        let drawing = slot.lock().await;
        drawing.as_ref()?.files.get(file).cloned()
    }
}

/// The campaign's finished samples: how many, and the latest.
fn sample_key(conn: &rusqlite::Connection, campaign: &str) -> Result<Key, ApiError> {
    let cid = campaign_id(conn, campaign)?;
    Ok(conn.query_row(
        "SELECT count(*), max(r.created_at) FROM results r JOIN jobs j ON j.id = r.job_id
          WHERE j.state = 'done'
            AND j.seq IN (SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?1)",
        [cid],
        |r| Ok((r.get(0)?, r.get(1)?)),
    )?)
}

/// A scratch directory for one drawing, removed when dropped.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch() -> Scratch {
    static N: AtomicU64 = AtomicU64::new(0);
    Scratch(std::env::temp_dir().join(format!(
        "ribbon-serve-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )))
}

/// Draw the campaign's report into a scratch directory and keep its files.
fn draw(db: &Arc<Db>, campaign: &str, key: Key) -> Result<Drawing, ApiError> {
    let samples = {
        let conn = crate::store::open_read_only(db.path())
            .map_err(|e| ApiError::internal(format!("opening the database: {e}")))?;
        load_samples(&conn, Some(campaign)).map_err(|e| ApiError::internal(e.to_string()))?
    };
    let mut listing = Listing {
        campaign: campaign.to_string(),
        state: "ok",
        message: None,
        samples: key.0,
        generated_at: crate::store::now(),
        stale: false,
        report: None,
        figures: Vec::new(),
    };
    let mut files = HashMap::new();
    if samples.is_empty() {
        listing.state = "empty";
        listing.message = Some("no finished samples yet".to_string());
    } else {
        let dir = scratch();
        let opts = ReportOptions {
            bootstrap: BootstrapOptions {
                resamples: RESAMPLES,
                ..BootstrapOptions::default()
            },
            title: format!("ribbon report: {campaign}"),
            ..ReportOptions::default()
        };
        match report::write_report(&samples, &dir.0, &opts) {
            Ok(summary) => {
                files = read_files(&dir.0)?;
                let url = |f: &str| format!("/figures/{}/{f}", url_segment(campaign));
                listing.report = Some(url("report.html"));
                listing.figures = summary
                    .figures
                    .iter()
                    .map(|f| FigureLink {
                        name: f.name.clone(),
                        title: f.title.clone(),
                        caption: f.caption.clone(),
                        png: url(&format!("{}.png", f.name)),
                        svg: url(&format!("{}.svg", f.name)),
                    })
                    .collect();
            }
            Err(e) => {
                listing.state = "error";
                listing.message = Some(e.to_string());
            }
        }
    }
    Ok(Drawing {
        key,
        at: Instant::now(),
        listing,
        files,
    })
}

/// The regular files directly in `dir`, by name.
fn read_files(dir: &Path) -> Result<HashMap<String, Arc<Vec<u8>>>, ApiError> {
    let io = |e: std::io::Error| ApiError::internal(format!("reading the drawn figures: {e}"));
    let mut out = HashMap::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        if entry.file_type().map_err(io)?.is_file() {
            if let Some(name) = entry.file_name().to_str() {
                out.insert(
                    name.to_string(),
                    Arc::new(std::fs::read(entry.path()).map_err(io)?),
                );
            }
        }
    }
    Ok(out)
}

/// Percent-encode a path segment (everything but unreserved characters).
pub fn url_segment(s: &str) -> String {
    let mut out = String::new();
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

fn content_type(file: &str) -> &'static str {
    match file.rsplit_once('.').map(|(_, e)| e) {
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("html") => "text/html; charset=utf-8",
        Some("json") => "application/json",
        Some("csv") => "text/csv; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// `GET /figures/{campaign}/{file}`: a file of the campaign's latest drawing.
pub async fn file(
    State(st): State<Arc<AppState>>,
    UrlPath((campaign, file)): UrlPath<(String, String)>,
) -> Response {
    match st.figures.get(&campaign, &file).await {
        Some(bytes) => (
            [
                (header::CONTENT_TYPE, content_type(&file)),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            bytes.as_ref().clone(),
        )
            .into_response(),
        None => ApiError::not_found(format!(
            "no figure `{file}` drawn for campaign `{campaign}` (GET /api/figures?campaign=NAME lists them)"
        ))
        .into_response(),
    }
}
