//! `ribbon serve` against a database a real `ribbon run` is writing: the
//! JSON API equals `ribbon status --json` on the live campaign, the pages
//! load, figures are drawn and redrawn, bad requests get 4xx and no file
//! outside the drawn report is ever served.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{ribbon, run, three_quick_jobs, write_sweep};
use serde_json::Value;

struct Reply {
    status: u16,
    content_type: String,
    body: Vec<u8>,
}

impl Reply {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.body)))
    }
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// One HTTP/1.1 GET of a raw request target (sent as is, not normalised).
fn get(addr: &str, target: &str) -> Reply {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    write!(
        s,
        "GET {target} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let mut body = raw[split + 4..].to_vec();
    let status: u16 = head.split(' ').nth(1).unwrap().parse().unwrap();
    let header = |name: &str| {
        head.lines()
            .find_map(|l| {
                let (k, v) = l.split_once(':')?;
                k.eq_ignore_ascii_case(name).then(|| v.trim().to_string())
            })
            .unwrap_or_default()
    };
    if header("transfer-encoding").eq_ignore_ascii_case("chunked") {
        body = dechunk(&body);
    }
    Reply {
        status,
        content_type: header("content-type"),
        body,
    }
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let eol = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..eol]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + n]);
        b = &b[eol + 4 + n..];
    }
}

/// `ribbon status --json` (of one campaign, or of the whole database).
fn status_json(dir: &Path, campaign: Option<&str>) -> Value {
    let mut args = vec!["status", "--db", "live.sqlite", "--json"];
    if let Some(c) = campaign {
        args.extend(["--campaign", c]);
    }
    let out = run(&args, dir);
    assert_eq!(out.code, 0, "{}", out.stderr);
    serde_json::from_str(&out.stdout).unwrap()
}

/// A status report without what depends on the clock rather than the data.
fn timeless(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("now");
    for j in v["running"].as_array_mut().unwrap() {
        j.as_object_mut().unwrap().remove("lease_expired");
    }
    v
}

/// Start `ribbon serve` on a free port; its address.
fn serve(dir: &Path) -> (Child, String) {
    let mut child = ribbon()
        .args([
            "serve",
            "--db",
            "live.sqlite",
            "--bind",
            "127.0.0.1:0",
            "--figures-every",
            "1",
        ])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|s| s.split('/').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    (child, addr)
}

/// Compare the API with `ribbon status` while the run goes: a snapshot
/// counts when two `status` calls around the API calls agree. Returns how
/// many agreeing snapshots had a running job, and the figures drawn once
/// the first sample had landed.
fn compare_while_running(dir: &Path, addr: &str, run: &mut Child) -> (usize, Option<Value>) {
    let mut live = 0;
    let mut first_figures = None;
    let deadline = Instant::now() + Duration::from_secs(600);
    while run.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the run did not finish");
        let before = timeless(status_json(dir, Some("live")));
        let api = get(addr, "/api/status?campaign=live");
        let all = get(addr, "/api/campaigns");
        let jobs = get(addr, "/api/jobs?state=running&campaign=live");
        let after = timeless(status_json(dir, Some("live")));
        if before != after {
            continue;
        }
        assert_eq!((api.status, all.status, jobs.status), (200, 200, 200));
        assert_eq!(timeless(api.json()), before);
        let c = &all.json()["campaigns"][0];
        assert_eq!(c["name"], "live");
        for k in [
            "counts",
            "jobs_per_hour",
            "mean_job_s",
            "eta_s",
            "throughput_samples",
        ] {
            assert_eq!(c[k], before[k], "{k}");
        }
        let jobs = jobs.json();
        let running = before["running"].as_array().unwrap();
        let listed = jobs["jobs"].as_array().unwrap();
        assert_eq!(listed.len(), running.len());
        for (j, s) in listed.iter().zip(running) {
            assert_eq!(j["id"], s["id"]);
            let r = &j["running"];
            assert_eq!(r["step"], s["last_step"]);
            assert_eq!(r["alpha"], s["alpha"]);
            assert_eq!(r["pid"], s["pid"]);
            assert_eq!(
                r["worker"],
                format!("{}:{}", s["host"].as_str().unwrap(), s["pid"])
            );
            if !r["step"].is_null() {
                let p = r["progress"].as_f64().unwrap();
                assert!(p > 0.0 && p <= 1.0, "{r}");
                assert!(["helicoid", "onset", "wrinkled"].contains(&r["branch"].as_str().unwrap()));
            }
        }
        if !running.is_empty() {
            live += 1;
        }
        if first_figures.is_none() && before["counts"]["done"].as_u64() >= Some(1) {
            first_figures = Some(get(addr, "/api/figures?campaign=live").json());
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    (live, first_figures)
}

#[test]
fn the_api_follows_a_running_campaign_and_refuses_bad_requests() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Three jobs of a few seconds each, run on one worker.
    let sweep = write_sweep(d, "live.toml", &three_quick_jobs("live"));
    let out = run(
        &["enqueue", sweep.to_str().unwrap(), "--db", "live.sqlite"],
        d,
    );
    assert_eq!(out.code, 0, "{}", out.stderr);
    let (mut server, addr) = serve(d);
    let mut campaign = ribbon()
        .args(["run", "live.toml", "--db", "live.sqlite", "--workers", "1"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let (live, first_figures) = compare_while_running(d, &addr, &mut campaign);
    let mut err = String::new();
    campaign
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(campaign.wait().unwrap().success(), "{err}");
    assert!(!err.contains("locked"), "{err}");
    assert!(live >= 1, "no agreeing snapshot caught a running job");

    // Finished: the whole database too, and the results equal `ribbon sql`.
    assert_eq!(
        timeless(get(&addr, "/api/status").json()),
        timeless(status_json(d, None))
    );
    let results = get(&addr, "/api/results?campaign=live").json();
    let sql = run(
        &[
            "sql",
            "--db",
            "live.sqlite",
            "--format",
            "json",
            "SELECT v.* FROM results_view v JOIN jobs j ON j.id = v.job_id ORDER BY j.seq",
        ],
        d,
    );
    assert_eq!(sql.code, 0, "{}", sql.stderr);
    let sql: Value = serde_json::from_str(&sql.stdout).unwrap();
    assert_eq!(results["rows"], sql);
    assert_eq!(results["rows"].as_array().unwrap().len(), 3);
    let done = get(&addr, "/api/jobs?state=done").json();
    assert_eq!(done["total"], 3);

    std::thread::sleep(Duration::from_millis(1100)); // past --figures-every 1
    check_figures(&addr, first_figures);
    check_pages_and_bad_requests(&addr);
    server.kill().unwrap();
    let _ = server.wait();
}

/// Figures: drawn on request, served from memory, redrawn when samples land.
fn check_figures(addr: &str, first: Option<Value>) {
    let f = get(addr, "/api/figures?campaign=live");
    assert_eq!(f.status, 200, "{}", f.text());
    let f = f.json();
    assert_eq!(f["samples"], 3);
    assert!(
        ["ok", "error"].contains(&f["state"].as_str().unwrap()),
        "{f}"
    );
    if f["state"] == "ok" {
        let figs = f["figures"].as_array().unwrap();
        assert!(!figs.is_empty());
        for fig in figs {
            let png = get(addr, fig["png"].as_str().unwrap());
            assert_eq!((png.status, png.content_type.as_str()), (200, "image/png"));
            assert_eq!(&png.body[..4], b"\x89PNG");
            let svg = get(addr, fig["svg"].as_str().unwrap());
            assert_eq!(svg.status, 200);
            assert!(svg.text().contains("<svg"));
        }
        let page = get(addr, f["report"].as_str().unwrap());
        assert_eq!(page.status, 200);
        assert!(page.text().contains("<html"));
    } else {
        assert!(!f["message"].as_str().unwrap().is_empty());
    }
    // Drawn again since the drawing made while samples were still landing.
    if let Some(first) = first.filter(|v| v["samples"].as_i64() < Some(3)) {
        assert!(
            f["generated_at"].as_f64() > first["generated_at"].as_f64(),
            "{first} / {f}"
        );
    }
    // Cached: the same drawing while nothing new lands.
    let again = get(addr, "/api/figures?campaign=live").json();
    assert_eq!(again["generated_at"], f["generated_at"]);
}

fn check_pages_and_bad_requests(addr: &str) {
    let index = get(addr, "/");
    assert_eq!(index.status, 200);
    assert!(index.content_type.starts_with("text/html"));
    assert!(index.text().contains("/assets/dashboard.js"));
    let page = get(addr, "/campaign/live");
    assert_eq!(page.status, 200);
    assert!(page.text().contains(r#"data-campaign="live""#));
    let js = get(addr, "/assets/dashboard.js");
    assert_eq!(js.status, 200);
    assert!(js.text().contains("/api/jobs"));
    assert_eq!(get(addr, "/assets/style.css").status, 200);

    let error = |target: &str, status: u16, says: &str| {
        let r = get(addr, target);
        assert_eq!(r.status, status, "{target}: {}", r.text());
        assert!(r.text().contains(says), "{target}: {}", r.text());
    };
    error("/campaign/nope", 404, "no campaign named `nope`");
    error("/api/jobs?campaign=nope", 404, "no campaign named `nope`");
    error(
        "/api/results?campaign=nope",
        404,
        "no campaign named `nope`",
    );
    error("/api/status?campaign=nope", 404, "no campaign named `nope`");
    error(
        "/api/figures?campaign=nope",
        404,
        "no campaign named `nope`",
    );
    error(
        "/api/jobs?state=bogus",
        400,
        "expected one of queued, running, done, failed",
    );
    error(
        "/api/jobs?limit=0",
        400,
        "limit: expected an integer in 1..=10000",
    );
    error("/api/jobs?limit=ten", 400, "limit");
    error("/api/jobs?sort=id", 400, "unknown query parameter `sort`");
    error("/api/campaigns?x=1", 400, "unknown query parameter `x`");
    error("/api/figures", 400, "campaign: required");
    error("/api/jobs?limit=1e3", 400, "limit");
    error("/api/nope", 404, "not found");

    // No route reads a path from the request: traversal finds nothing.
    for target in [
        "/figures/live/..%2F..%2FCargo.toml",
        "/figures/live/%2e%2e%2f%2e%2e%2fCargo.toml",
        "/figures/live/..%5C..%5CCargo.toml",
        "/figures/..%2F..%2F/Cargo.toml",
        "/figures/live/%2Fetc%2Fpasswd",
        "/figures/live/../../Cargo.toml",
        "/../../Cargo.toml",
        "/assets/..%2F..%2F..%2FCargo.toml",
        "/assets/../../../Cargo.toml",
        "/figures/live/fits.json%00.png",
    ] {
        let r = get(addr, target);
        assert!((400..500).contains(&r.status), "{target}: {}", r.status);
        let body = r.text();
        assert!(
            !body.contains("[package]") && !body.contains("root:"),
            "{target}: {body}"
        );
    }
}
