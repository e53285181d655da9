//! Reading the report's input from the store: every finished sample of a
//! database (or of one campaign) as a [`SampleRecord`], with its stress
//! points, in one query.
//!
//! "Finished" means what `results_view` means: a `results` row whose job is
//! `done`. The query reads `jobs` and `results` directly rather than the view
//! (the view's per-row `campaigns` sub-select is not needed here), left-joins
//! `stress_points` and orders by `(jobs.seq, alpha)`, so each sample's rows
//! are consecutive and the samples come out in enqueue order.

use std::path::Path;

use rusqlite::{Connection, OptionalExtension};

use super::{SampleRecord, StressPoint};
use crate::store::{self, StoreError};

/// Why the samples could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A campaign name that is not in the database.
    #[error("no campaign named `{0}` in the database")]
    UnknownCampaign(String),
    /// The store could not be opened or read.
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl From<rusqlite::Error> for LoadError {
    fn from(e: rusqlite::Error) -> Self {
        LoadError::Store(StoreError::Sqlite(e))
    }
}

const QUERY: &str = "
SELECT j.seq, j.id, j.h_over_w, j.width, j.length, j.tension,
       r.inv_eps, r.alpha_c, r.lambda_over_l, r.sigma_c_over_t, r.phase,
       s.alpha, s.sigma0_over_t, s.buckled
  FROM results r
  JOIN jobs j ON j.id = r.job_id
  LEFT JOIN stress_points s ON s.job_id = r.job_id
 WHERE j.state = 'done'
   AND json_extract(r.result_json, '$.probe') IS NULL
   AND (?1 IS NULL OR j.seq IN (SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1))
 ORDER BY j.seq, s.alpha";

/// The id of `campaign` (`None` for the whole database); an unknown name is
/// [`LoadError::UnknownCampaign`].
pub(crate) fn campaign_id(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Option<i64>, LoadError> {
    match campaign {
        None => Ok(None),
        Some(name) => Ok(Some(
            conn.query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
                r.get(0)
            })
            .optional()?
            .ok_or_else(|| LoadError::UnknownCampaign(name.to_string()))?,
        )),
    }
}

/// Every finished sample of `campaign` (or of the whole database), in
/// enqueue order, each with its stress points by confinement.
///
/// An unknown campaign is [`LoadError::UnknownCampaign`]; a known campaign
/// without finished samples gives an empty vector.
pub fn load_samples(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Vec<SampleRecord>, LoadError> {
    let campaign_id = campaign_id(conn, campaign)?;
    let mut stmt = conn.prepare(QUERY)?;
    let mut rows = stmt.query([campaign_id])?;
    let mut out: Vec<SampleRecord> = Vec::new();
    let mut last_seq: Option<i64> = None;
    while let Some(r) = rows.next()? {
        let seq: i64 = r.get(0)?;
        if last_seq != Some(seq) {
            last_seq = Some(seq);
            out.push(SampleRecord {
                job_id: r.get(1)?,
                h_over_w: r.get(2)?,
                width: r.get(3)?,
                length: r.get(4)?,
                tension: r.get(5)?,
                inv_eps: r.get(6)?,
                alpha_c: r.get(7)?,
                lambda_over_l: r.get(8)?,
                sigma_c_over_t: r.get(9)?,
                phase: r.get(10)?,
                stress: Vec::new(),
            });
        }
        let alpha: Option<f64> = r.get(11)?;
        if let Some(alpha) = alpha {
            let sample = out.last_mut().expect("a sample was pushed for this seq");
            sample.stress.push(StressPoint {
                alpha,
                sigma0_over_t: r.get(12)?,
                buckled: r.get::<_, i64>(13)? != 0,
            });
        }
    }
    Ok(out)
}

/// Open `path` read-only and [`load_samples`] from it.
pub fn load_samples_from(
    path: &Path,
    campaign: Option<&str>,
) -> Result<Vec<SampleRecord>, LoadError> {
    let conn = store::open_read_only(path)?;
    load_samples(&conn, campaign)
}
