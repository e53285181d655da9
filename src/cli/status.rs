//! `ribbon status`: counts per state, running and failed jobs, throughput and
//! ETA. Opens the database read-only, so it never blocks the workers.

use std::io::{IsTerminal, Write};

use super::{human_duration, sig, table, DbArg, InputError};
use crate::queue::{self, StatusReport};
use crate::store::{self, StoreError};

/// Arguments of `ribbon status`.
#[derive(Debug, Clone, clap::Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// Only this campaign's jobs.
    #[arg(long, value_name = "NAME")]
    pub campaign: Option<String>,
    /// Print machine-readable JSON instead of text (with --watch: one compact object per line).
    #[arg(long)]
    pub json: bool,
    /// Repeat every SECONDS (default 2, in 0.1..=3600) until interrupted (Ctrl-C).
    #[arg(long, value_name = "SECONDS", num_args = 0..=1, default_missing_value = "2")]
    pub watch: Option<f64>,
}

/// The range `--watch` accepts, in seconds.
pub const WATCH_RANGE: std::ops::RangeInclusive<f64> = 0.1..=3600.0;

/// The report as text.
pub fn render(r: &StatusReport, db: &str) -> String {
    let c = &r.counts;
    let mut out = format!("database {db}");
    if let Some(name) = &r.campaign {
        out.push_str(&format!(", campaign `{name}`"));
    }
    out.push_str(&format!(
        "\njobs: {} total, {} queued, {} running, {} done, {} failed\n",
        c.total, c.queued, c.running, c.done, c.failed
    ));
    if !r.campaigns.is_empty() {
        out.push_str("\ncampaigns:\n");
        let rows: Vec<Vec<String>> = r
            .campaigns
            .iter()
            .map(|k| {
                let n = &k.counts;
                vec![
                    k.name.clone(),
                    n.total.to_string(),
                    n.queued.to_string(),
                    n.running.to_string(),
                    n.done.to_string(),
                    n.failed.to_string(),
                ]
            })
            .collect();
        out.push_str(&table(
            &["name", "total", "queued", "running", "done", "failed"],
            &rows,
            &[false, true, true, true, true, true],
        ));
    }
    if !r.running.is_empty() {
        out.push_str("\nrunning:\n");
        let rows: Vec<Vec<String>> = r
            .running
            .iter()
            .map(|j| {
                vec![
                    j.id[..12.min(j.id.len())].to_string(),
                    j.host.clone().unwrap_or_default(),
                    j.pid.map(|p| p.to_string()).unwrap_or_default(),
                    j.attempt.map(|a| a.to_string()).unwrap_or_default(),
                    j.started_at
                        .map(|t| human_duration(r.now - t))
                        .unwrap_or_default(),
                    j.last_step.map(|s| s.to_string()).unwrap_or_default(),
                    j.alpha.map(|a| sig(a, 4)).unwrap_or_default(),
                    if j.lease_expired {
                        "expired".to_string()
                    } else {
                        format!("{} left", human_duration(j.lease_expires_at - r.now))
                    },
                ]
            })
            .collect();
        out.push_str(&table(
            &[
                "id", "host", "pid", "attempt", "running", "step", "alpha", "lease",
            ],
            &rows,
            &[false, false, true, true, true, true, true, false],
        ));
    }
    if c.failed > 0 {
        let shown = if (r.failed.len() as u64) < c.failed {
            format!(" (latest {} shown)", r.failed.len())
        } else {
            String::new()
        };
        out.push_str(&format!("\nfailed{shown}:\n"));
        let rows: Vec<Vec<String>> = r
            .failed
            .iter()
            .map(|j| {
                vec![
                    j.id[..12.min(j.id.len())].to_string(),
                    sig(j.h_over_w, 4),
                    sig(j.width, 4),
                    sig(j.tension, 4),
                    sig(j.inv_eps, 4),
                    j.attempts.to_string(),
                    j.error.clone().unwrap_or_default(),
                ]
            })
            .collect();
        out.push_str(&table(
            &["id", "h/W", "W [m]", "T", "1/eps", "attempts", "reason"],
            &rows,
            &[false, true, true, true, true, true, false],
        ));
    }
    out.push('\n');
    match (r.jobs_per_hour, r.mean_job_s) {
        (Some(rate), Some(mean)) => out.push_str(&format!(
            "throughput: {} jobs/h over the last {} finished jobs (mean {} per job)\n",
            sig(rate, 3),
            r.throughput_samples,
            human_duration(mean)
        )),
        _ => out.push_str("throughput: no finished jobs yet\n"),
    }
    match r.eta_s {
        Some(0.0) => out.push_str("ETA: nothing left to run\n"),
        Some(eta) => out.push_str(&format!(
            "ETA: {} for {} queued and running jobs\n",
            human_duration(eta),
            c.queued + c.running
        )),
        None => out.push_str("ETA: unknown until a job finishes\n"),
    }
    out
}

/// Run `ribbon status`.
pub fn run(args: &StatusArgs) -> anyhow::Result<()> {
    let every = match args.watch {
        Some(s) if !WATCH_RANGE.contains(&s) => {
            return Err(InputError(format!(
                "invalid value for --watch: expected seconds in 0.1..=3600, got {s}"
            ))
            .into())
        }
        other => other.map(std::time::Duration::from_secs_f64),
    };
    let path = &args.db.db;
    // A watching connection outlives the moment: it must see later commits.
    let open = if every.is_some() {
        store::open_read_only_live
    } else {
        store::open_read_only
    };
    let conn = open(path).map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "no database at {} (create one with `ribbon enqueue SWEEP` or `ribbon run SWEEP`, or pass --db PATH)",
            path.display()
        ))),
        e => e.into(),
    })?;
    let Some(every) = every else {
        return show(&conn, args, false);
    };
    let clear = !args.json && std::io::stdout().is_terminal();
    loop {
        show(&conn, args, clear)?;
        std::thread::sleep(every);
    }
}

/// Print one report (`clear`: redraw the terminal first, with a header).
fn show(conn: &rusqlite::Connection, args: &StatusArgs, clear: bool) -> anyhow::Result<()> {
    let report = queue::status(conn, args.campaign.as_deref()).map_err(|e| match e {
        queue::QueueError::UnknownCampaign(_) => anyhow::Error::new(InputError(e.to_string())),
        e => e.into(),
    })?;
    let mut out = std::io::stdout().lock();
    if args.json && args.watch.is_some() {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        if clear {
            write!(out, "\x1b[2J\x1b[H")?;
        }
        if let Some(s) = args.watch {
            writeln!(
                out,
                "{}  (every {s} s; Ctrl-C to stop)",
                store::iso8601(report.now)
            )?;
        }
        write!(
            out,
            "{}",
            render(&report, &args.db.db.display().to_string())
        )?;
    }
    out.flush()?;
    Ok(())
}
