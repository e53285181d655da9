//! The state of the queue, for `ribbon status`: counts, running and failed
//! jobs, throughput and ETA. Read-only: works on a read-only connection.

use rusqlite::{params, Connection, OptionalExtension};
use serde::Serialize;

use super::QueueError;
use crate::store::{self, JobState};

/// How many recent finished attempts the throughput is measured over.
pub const THROUGHPUT_WINDOW: usize = 50;
/// How many failed jobs a report lists (all are counted).
pub const FAILED_LISTED: usize = 50;

/// Job counts per state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StateCounts {
    /// Waiting.
    pub queued: u64,
    /// Claimed.
    pub running: u64,
    /// Finished.
    pub done: u64,
    /// Given up.
    pub failed: u64,
    /// All of them.
    pub total: u64,
}

impl StateCounts {
    fn add(&mut self, state: &str, n: u64) -> Result<(), QueueError> {
        match state.parse::<JobState>()? {
            JobState::Queued => self.queued += n,
            JobState::Running => self.running += n,
            JobState::Done => self.done += n,
            JobState::Failed => self.failed += n,
        }
        self.total += n;
        Ok(())
    }
}

/// Counts of one campaign.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CampaignCounts {
    /// Campaign name.
    pub name: String,
    /// Its jobs per state.
    pub counts: StateCounts,
}

/// A failed job and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailedJob {
    /// Job id.
    pub id: String,
    /// `h/W`.
    pub h_over_w: f64,
    /// `W` in metres.
    pub width: f64,
    /// `T`.
    pub tension: f64,
    /// `1/eps`.
    pub inv_eps: f64,
    /// Attempts spent.
    pub attempts: u32,
    /// The reason of the last failure.
    pub error: Option<String>,
}

/// A running job and its worker.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunningJob {
    /// Job id.
    pub id: String,
    /// Worker host.
    pub host: Option<String>,
    /// Worker pid.
    pub pid: Option<u32>,
    /// Attempt number.
    pub attempt: Option<u32>,
    /// Claim time (unix seconds).
    pub started_at: Option<f64>,
    /// Lease expiry (unix seconds).
    pub lease_expires_at: f64,
    /// The lease has expired (the worker is probably gone; the next claim reclaims it).
    pub lease_expired: bool,
    /// Last stored step and its confinement.
    pub last_step: Option<u32>,
    /// Confinement of the last stored step.
    pub alpha: Option<f64>,
}

/// What `ribbon status` shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusReport {
    /// The campaign the report is restricted to, if any.
    pub campaign: Option<String>,
    /// When the report was made (unix seconds).
    pub now: f64,
    /// Counts per state.
    pub counts: StateCounts,
    /// Counts per campaign (all campaigns, or the selected one).
    pub campaigns: Vec<CampaignCounts>,
    /// Running jobs.
    pub running: Vec<RunningJob>,
    /// Failed jobs (at most [`FAILED_LISTED`]; `counts.failed` has them all).
    pub failed: Vec<FailedJob>,
    /// Finished attempts measured for the throughput.
    pub throughput_samples: usize,
    /// Finished jobs per hour over the last [`THROUGHPUT_WINDOW`] finished
    /// attempts (wall clock, so it includes the parallelism of the workers).
    pub jobs_per_hour: Option<f64>,
    /// Mean wall time of one finished attempt, in seconds.
    pub mean_job_s: Option<f64>,
    /// Estimated time to finish the queued and running jobs at that rate, in seconds.
    pub eta_s: Option<f64>,
}

/// Build the status report of the store, or of one campaign, from one
/// consistent snapshot (a savepoint around the reads, which also works on a
/// read-only connection and inside a caller's transaction), so that the
/// counts, the running jobs and the throughput agree with each other while
/// a run is writing.
pub fn status(conn: &Connection, campaign: Option<&str>) -> Result<StatusReport, QueueError> {
    conn.execute_batch("SAVEPOINT ribbon_status")?;
    let report = status_in_snapshot(conn, campaign);
    conn.execute_batch("RELEASE ribbon_status")?;
    report
}

fn status_in_snapshot(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<StatusReport, QueueError> {
    let now = store::now();
    let cid = campaign_id(conn, campaign)?;
    let counts = state_counts(conn, cid)?;
    let campaigns = campaign_counts(conn, cid)?;
    let running = running_jobs(conn, cid, now)?;
    let failed = failed_jobs(conn, cid)?;
    let spans = finished_spans(conn, cid)?;
    let t = Throughput::of(&spans, counts.queued + counts.running);
    Ok(StatusReport {
        campaign: campaign.map(str::to_string),
        now,
        counts,
        campaigns,
        running,
        failed,
        throughput_samples: t.samples,
        jobs_per_hour: t.jobs_per_hour,
        mean_job_s: t.mean_job_s,
        eta_s: t.eta_s,
    })
}

/// The SQL condition "job `j` is in campaign `?1`" (every job when `?1` is
/// NULL), shared by the per-job queries of the report.
const IN_CAMPAIGN: &str =
    "(?1 IS NULL OR j.seq IN (SELECT job_seq FROM campaign_jobs WHERE campaign_id = ?1))";

/// The id of the named campaign (None: all of them); an error naming it
/// when there is no such campaign.
fn campaign_id(conn: &Connection, campaign: Option<&str>) -> Result<Option<i64>, QueueError> {
    let Some(name) = campaign else {
        return Ok(None);
    };
    conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
        r.get(0)
    })
    .optional()?
    .ok_or_else(|| QueueError::UnknownCampaign(name.to_string()))
    .map(Some)
}

/// Jobs per state, of campaign `cid` or all.
fn state_counts(conn: &Connection, cid: Option<i64>) -> Result<StateCounts, QueueError> {
    let mut counts = StateCounts::default();
    let mut stmt = conn.prepare(&format!(
        "SELECT j.state, count(*) FROM jobs j WHERE {IN_CAMPAIGN} GROUP BY j.state"
    ))?;
    let rows = stmt.query_map([cid], |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?)))?;
    for row in rows {
        let (s, n) = row?;
        counts.add(&s, n as u64)?;
    }
    Ok(counts)
}

/// Jobs per state of each campaign (`cid`, or all), by name; a campaign
/// without jobs is listed with zero counts.
fn campaign_counts(conn: &Connection, cid: Option<i64>) -> Result<Vec<CampaignCounts>, QueueError> {
    let mut campaigns: Vec<CampaignCounts> = Vec::new();
    let mut stmt = conn.prepare(
        "SELECT c.name, j.state, count(j.id) FROM campaigns c
           LEFT JOIN campaign_jobs cj ON cj.campaign_id = c.id
           LEFT JOIN jobs j ON j.seq = cj.job_seq
          WHERE ?1 IS NULL OR c.id = ?1
          GROUP BY c.name, j.state ORDER BY c.name",
    )?;
    let rows = stmt.query_map([cid], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, Option<String>>(1)?,
            r.get::<_, i64>(2)?,
        ))
    })?;
    for row in rows {
        let (name, state, n) = row?;
        if campaigns.last().is_none_or(|c| c.name != name) {
            campaigns.push(CampaignCounts {
                name,
                counts: StateCounts::default(),
            });
        }
        if let (Some(state), Some(c)) = (state, campaigns.last_mut()) {
            c.counts.add(&state, n as u64)?;
        }
    }
    Ok(campaigns)
}

/// The running jobs with their open attempt and last stored step, oldest
/// claim first; a lease before `now` is flagged expired.
fn running_jobs(
    conn: &Connection,
    cid: Option<i64>,
    now: f64,
) -> Result<Vec<RunningJob>, QueueError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT j.id, j.lease_expires_at, a.host, a.pid, a.attempt, a.started_at,
                (SELECT s.step FROM samples s WHERE s.job_id = j.id ORDER BY s.step DESC LIMIT 1),
                (SELECT s.alpha FROM samples s WHERE s.job_id = j.id ORDER BY s.step DESC LIMIT 1)
           FROM jobs j
           LEFT JOIN attempts a ON a.job_id = j.id AND a.ended_at IS NULL
          WHERE j.state = 'running' AND {IN_CAMPAIGN}
          ORDER BY a.started_at"
    ))?;
    let rows = stmt.query_map([cid], |r| {
        let expires: f64 = r.get(1)?;
        Ok(RunningJob {
            id: r.get(0)?,
            lease_expires_at: expires,
            lease_expired: expires < now,
            host: r.get(2)?,
            pid: r.get(3)?,
            attempt: r.get(4)?,
            started_at: r.get(5)?,
            last_step: r.get(6)?,
            alpha: r.get(7)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// The [`FAILED_LISTED`] most recently failed jobs.
fn failed_jobs(conn: &Connection, cid: Option<i64>) -> Result<Vec<FailedJob>, QueueError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT j.id, j.h_over_w, j.width, j.tension, j.inv_eps, j.attempts, j.last_error
           FROM jobs j WHERE j.state = 'failed' AND {IN_CAMPAIGN}
          ORDER BY j.updated_at DESC LIMIT ?2"
    ))?;
    let rows = stmt.query_map(params![cid, FAILED_LISTED as i64], |r| {
        Ok(FailedJob {
            id: r.get(0)?,
            h_over_w: r.get(1)?,
            width: r.get(2)?,
            tension: r.get(3)?,
            inv_eps: r.get(4)?,
            attempts: r.get(5)?,
            error: r.get(6)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// `(started_at, ended_at)` of the [`THROUGHPUT_WINDOW`] most recent
/// finished (done) attempts.
fn finished_spans(conn: &Connection, cid: Option<i64>) -> Result<Vec<(f64, f64)>, QueueError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT a.started_at, a.ended_at FROM attempts a JOIN jobs j ON j.id = a.job_id
          WHERE a.outcome = 'done' AND {IN_CAMPAIGN}
          ORDER BY a.ended_at DESC LIMIT ?2"
    ))?;
    let rows = stmt.query_map(params![cid, THROUGHPUT_WINDOW as i64], |r| {
        Ok((r.get(0)?, r.get(1)?))
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// Throughput and ETA of [`StatusReport`], measured over finished attempts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Throughput {
    samples: usize,
    jobs_per_hour: Option<f64>,
    mean_job_s: Option<f64>,
    eta_s: Option<f64>,
}

impl Throughput {
    /// From the spans of finished attempts and the jobs `remaining` (queued
    /// or running): the rate is over the wall clock from the first start to
    /// the last end (at least 1 ms), so it includes the workers'
    /// parallelism; nothing remaining is an ETA of zero even without a rate.
    fn of(spans: &[(f64, f64)], remaining: u64) -> Self {
        let n = spans.len();
        let (jobs_per_hour, mean_job_s) = if n == 0 {
            (None, None)
        } else {
            let first_start = spans.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
            let last_end = spans.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
            let mean = spans.iter().map(|s| s.1 - s.0).sum::<f64>() / n as f64;
            let window = (last_end - first_start).max(1e-3);
            (Some(n as f64 / window * 3600.0), Some(mean))
        };
        let eta_s = match jobs_per_hour {
            Some(r) if r > 0.0 => Some(remaining as f64 / r * 3600.0),
            _ if remaining == 0 => Some(0.0),
            _ => None,
        };
        Throughput {
            samples: n,
            jobs_per_hour,
            mean_job_s,
            eta_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Throughput;

    #[test]
    fn throughput_is_over_the_wall_clock_of_the_window() {
        // Two 10 s attempts side by side (two workers), then one more: 3
        // jobs in 20 s of wall clock.
        let t = Throughput::of(&[(100.0, 110.0), (100.0, 110.0), (110.0, 120.0)], 6);
        assert_eq!(t.samples, 3);
        assert_eq!(t.jobs_per_hour, Some(3.0 / 20.0 * 3600.0));
        assert_eq!(t.mean_job_s, Some(10.0));
        assert_eq!(t.eta_s, Some(6.0 / (3.0 / 20.0 * 3600.0) * 3600.0));
        // A zero-length window counts as 1 ms.
        let t = Throughput::of(&[(5.0, 5.0)], 1);
        assert_eq!(t.jobs_per_hour, Some(1.0 / 1e-3 * 3600.0));
        assert_eq!(t.mean_job_s, Some(0.0));
    }

    #[test]
    fn eta_without_a_rate() {
        let none = Throughput::of(&[], 3);
        assert_eq!(
            (
                none.samples,
                none.jobs_per_hour,
                none.mean_job_s,
                none.eta_s
            ),
            (0, None, None, None)
        );
        assert_eq!(Throughput::of(&[], 0).eta_s, Some(0.0), "nothing left");
    }
}
