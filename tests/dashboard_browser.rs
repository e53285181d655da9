//! The dashboard in a real browser: `scripts/dashboard-screenshot.sh` runs a
//! small campaign, serves it, and has headless Chromium save a screenshot and
//! the DOM of the overview and of the campaign's page. The DOMs must show
//! what the page's script drew from the JSON API (the campaign in the
//! overview, the finished samples in the results table, a fresh "updated"
//! stamp), and the screenshots must be PNGs of the requested window sizes.
//!
//! Skipped, with a message, when `chromium` is not on PATH, unless
//! `RIBBON_REQUIRE_CHROMIUM` is set (then it fails); `.ci/run` installs
//! Debian's `chromium` and sets it.

mod common;

use std::path::Path;
use std::process::Command;

use common::{on_path, three_quick_jobs, write_sweep};

/// Whether to run the test (panics when it is required and impossible).
fn browser_available() -> bool {
    let required = std::env::var_os("RIBBON_REQUIRE_CHROMIUM").is_some_and(|v| !v.is_empty());
    let found = on_path("chromium") || on_path("chromium-browser");
    assert!(
        found || !required,
        "RIBBON_REQUIRE_CHROMIUM is set but chromium is not on PATH"
    );
    if !found {
        eprintln!("skipped: chromium is not on PATH (apt-get install -y chromium; RIBBON_REQUIRE_CHROMIUM=1 makes this a failure)");
    }
    found
}

/// Width and height from a PNG's IHDR chunk (panics if it is not a PNG).
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

/// HTML elements without a closing tag.
const VOID: [&str; 6] = ["img", "input", "br", "hr", "meta", "link"];

/// The text of the element with `id` in a DOM dump, tags stripped.
fn text_of(dom: &str, id: &str) -> String {
    let start = dom
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no element #{id}"));
    let open_end = start + dom[start..].find('>').unwrap() + 1;
    let rest = &dom[open_end..];
    let mut text = String::new();
    let mut in_tag = false;
    let mut depth = 0usize;
    for (i, c) in rest.char_indices() {
        match c {
            '<' if rest[i..].starts_with("</") => {
                if depth == 0 {
                    break;
                }
                depth -= 1;
                in_tag = true;
            }
            '<' => {
                let name: String = rest[i + 1..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric())
                    .collect();
                if !VOID.contains(&name.as_str()) {
                    depth += 1;
                }
                in_tag = true;
            }
            '>' if in_tag => in_tag = false,
            c if !in_tag => text.push(c),
            _ => {}
        }
    }
    text
}

#[test]
fn the_dashboard_draws_a_running_campaign_in_chromium() {
    if !browser_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // One job finishes before the screenshots; the others are still queued
    // or running while the browser looks.
    let sweep = write_sweep(dir.path(), "browsed.toml", &three_quick_jobs("browsed"));
    let out_dir = dir.path().join("shots");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/dashboard-screenshot.sh");
    let out = Command::new("bash")
        .arg(&script)
        .arg(&out_dir)
        .arg(&sweep)
        .env("RIBBON", env!("CARGO_BIN_EXE_ribbon"))
        .env("WAIT_DONE", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "script failed:\n{stdout}\n{stderr}");

    assert_eq!(png_size(&out_dir.join("dashboard.png")), (1400, 900));
    assert_eq!(
        png_size(&out_dir.join("dashboard-campaign.png")),
        (1400, 2400)
    );

    let index = std::fs::read_to_string(out_dir.join("dashboard.html")).unwrap();
    let updated = text_of(&index, "updated");
    assert!(
        updated.starts_with("updated "),
        "the overview's script did not poll the API: {updated:?}"
    );
    assert!(
        index.contains(r#"<a href="/campaign/browsed">browsed</a>"#),
        "the overview does not list the campaign:\n{}",
        text_of(&index, "campaigns")
    );

    let page = std::fs::read_to_string(out_dir.join("dashboard-campaign.html")).unwrap();
    let count = text_of(&page, "results-count");
    let numbers: Vec<usize> = count
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(
        numbers.len(),
        2,
        "results count {count:?} is not 'K of N finished samples'"
    );
    let (shown, finished) = (numbers[0], numbers[1]);
    assert_eq!(shown, finished, "no filter is set, so every row shows");
    assert!(
        (1..=3).contains(&finished),
        "the script waited for one finished sample of three; the page shows {finished}"
    );
    let summary = text_of(&page, "summary");
    assert!(
        summary.contains("of 3 jobs"),
        "the campaign's summary does not count its 3 jobs: {summary:?}"
    );
}
