//! `ribbon status`: counts per state, running and failed jobs, throughput and
//! ETA. Opens the database read-only, so it never blocks the workers.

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
    /// Print machine-readable JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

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
    let path = &args.db.db;
    let conn = store::open_read_only(path).map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "no database at {} (create one with `ribbon enqueue SWEEP` or `ribbon run SWEEP`, or pass --db PATH)",
            path.display()
        ))),
        e => e.into(),
    })?;
    let report = queue::status(&conn, args.campaign.as_deref()).map_err(|e| match e {
        queue::QueueError::UnknownCampaign(_) => anyhow::Error::new(InputError(e.to_string())),
        e => e.into(),
    })?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", render(&report, &path.display().to_string()));
    }
    Ok(())
}
