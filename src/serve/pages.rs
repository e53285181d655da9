//! The dashboard's pages: HTML shells that `assets/dashboard.js` fills from
//! the JSON API and keeps up to date, and the two embedded assets.

use std::sync::Arc;

use axum::extract::{Path as UrlPath, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};

use super::api::campaign_id;
use super::AppState;

const SCRIPT: &str = include_str!("assets/dashboard.js");
const STYLE: &str = include_str!("assets/style.css");

/// Escape text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A page: `view` tells the script what to draw, `campaign` for which.
fn page(title: &str, db: &str, view: &str, campaign: Option<&str>, body: &str) -> String {
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title><link rel="stylesheet" href="/assets/style.css"></head>
<body data-view="{view}" data-campaign="{campaign}">
<header><a href="/">ribbon</a> <span class="db">{db}</span>
<span id="updated" class="updated">loading…</span></header>
<main>{body}</main>
<noscript><p class="error">This dashboard draws its tables with JavaScript; the same data is at
<a href="/api/campaigns">/api/campaigns</a>, <a href="/api/jobs">/api/jobs</a> and
<a href="/api/results">/api/results</a>.</p></noscript>
<script src="/assets/dashboard.js"></script>
</body></html>
"#,
        title = escape(title),
        db = escape(db),
        view = view,
        campaign = escape(campaign.unwrap_or("")),
    )
}

/// `GET /`: campaigns, running jobs, failed jobs.
pub async fn index(State(st): State<Arc<AppState>>) -> Html<String> {
    let db = st.db.path().display().to_string();
    Html(page(
        "ribbon dashboard",
        &db,
        "index",
        None,
        r#"<section><h2>Campaigns</h2><div id="campaigns"></div></section>
<section><h2>Running jobs</h2><div id="running"></div></section>
<section><h2>Failed jobs</h2><div id="failed"></div></section>"#,
    ))
}

/// `GET /campaign/{name}`: one campaign's counts, results table and figures.
pub async fn campaign(State(st): State<Arc<AppState>>, UrlPath(name): UrlPath<String>) -> Response {
    let n = name.clone();
    if let Err(e) = st.db.read(move |conn| campaign_id(conn, &n)).await {
        let body = format!(r#"<p class="error">{}</p>"#, escape(&e.message));
        let db = st.db.path().display().to_string();
        return (
            e.status,
            Html(page("ribbon: not found", &db, "none", None, &body)),
        )
            .into_response();
    }
    let db = st.db.path().display().to_string();
    let body = format!(
        r#"<h1>Campaign <code>{}</code></h1>
<section><div id="summary"></div></section>
<section><h2>Running jobs</h2><div id="running"></div></section>
<section><h2>Failed jobs</h2><div id="failed"></div></section>
<section><h2>Results</h2><p class="hint">Click a heading to sort; filter a column with
<code>0.01</code>, <code>&gt;0.005</code>, <code>&lt;=40</code> or text.</p><div id="results"></div></section>
<section><h2>Report figures</h2><div id="figures"></div></section>"#,
        escape(&name)
    );
    Html(page(
        &format!("ribbon: {name}"),
        &db,
        "campaign",
        Some(&name),
        &body,
    ))
    .into_response()
}

/// `GET /assets/{file}`: the script and the style sheet (embedded).
pub async fn asset(UrlPath(file): UrlPath<String>) -> Response {
    match file.as_str() {
        "dashboard.js" => (
            [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
            SCRIPT,
        )
            .into_response(),
        "style.css" => ([(header::CONTENT_TYPE, "text/css; charset=utf-8")], STYLE).into_response(),
        _ => not_found().await.into_response(),
    }
}

/// Any other path: 404, with the list of routes.
pub async fn not_found() -> (StatusCode, &'static str) {
    (
        StatusCode::NOT_FOUND,
        "not found: the dashboard has /, /campaign/NAME, /api/campaigns, /api/status, /api/jobs, /api/results, /api/figures\n",
    )
}
