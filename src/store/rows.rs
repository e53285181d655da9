//! Typed rows of the store, their (crate-internal) writes and their reads.

use rusqlite::{params, Connection, OptionalExtension, Row};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::StoreError;

/// State of a job in the queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Waiting to be claimed.
    Queued,
    /// Claimed by a worker holding a lease.
    Running,
    /// Finished; its result is stored.
    Done,
    /// Gave up after `max_attempts` (see `last_error`).
    Failed,
}

impl JobState {
    /// All states, in queue order.
    pub const ALL: [JobState; 4] = [
        JobState::Queued,
        JobState::Running,
        JobState::Done,
        JobState::Failed,
    ];

    /// The spelling in the `state` column.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Done => "done",
            JobState::Failed => "failed",
        }
    }
}

impl std::fmt::Display for JobState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for JobState {
    type Err = StoreError;
    fn from_str(s: &str) -> Result<Self, StoreError> {
        JobState::ALL
            .into_iter()
            .find(|st| st.as_str() == s)
            .ok_or_else(|| StoreError::Corrupt(format!("unknown job state `{s}`")))
    }
}

/// One stored twist step of a sample (`samples` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRow {
    /// Step index, from 0.
    pub step: u32,
    /// Geometric strain of twist `eta = theta W / L`.
    pub eta: f64,
    /// Confinement `alpha = eta^2 / T`.
    pub alpha: f64,
    /// Stretching energy (scaled units, `E h W^2`).
    pub energy_stretch: f64,
    /// Bending energy.
    pub energy_bend: f64,
    /// Total energy including the work of the pulling force.
    pub energy_total: f64,
    /// Smallest eigenvalue of the constrained Hessian, if computed at this step.
    pub min_eigenvalue: Option<f64>,
    /// Wrinkle amplitude against the helicoid, in units of the width `W`
    /// (`simulate --json` gives it over `h`), if measured.
    pub amplitude_over_w: Option<f64>,
    /// End-to-end contraction (in units of `L`), if measured.
    pub contraction: Option<f64>,
    /// Centreline stress `sigma_yy(0) / T`, if measured.
    pub sigma0_over_t: Option<f64>,
    /// Newton iterations of this step.
    pub newton_iterations: u32,
    /// Wall time of this step in seconds.
    pub wall_s: f64,
    /// Which branch the step is on: `helicoid`, `onset` (refinement of the
    /// onset) or `wrinkled`. `None` for steps stored by schema 1.
    pub branch: Option<String>,
    /// Whether the equilibrium was checked stable (Hessian positive definite).
    pub stable: Option<bool>,
    /// Largest gradient component at the end of Newton (scaled units).
    pub gradient_norm: Option<f64>,
    /// Newton iterations that needed the regularised Hessian.
    pub regularized_iterations: Option<u32>,
    /// End-to-end extension `u / L` of the rods (`-contraction`).
    pub extension: Option<f64>,
}

/// The headline result of a finished sample (`results` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Bendability `1/eps = T (W/h)^2` of the sample.
    pub inv_eps: f64,
    /// Critical confinement by the stability criterion (`None` if no onset up to `alpha_max`).
    pub alpha_c: Option<f64>,
    /// Critical confinement by the amplitude criterion.
    pub alpha_c_amplitude: Option<f64>,
    /// Wrinkle wavelength on the wrinkled branch, `lambda_lon / L`.
    pub lambda_over_l: Option<f64>,
    /// Wavelength of the critical mode at onset, `lambda_lon / L`.
    pub lambda_over_l_onset: Option<f64>,
    /// Half-width of the wrinkled zone, `r_wr / W`.
    pub r_wr_over_w: Option<f64>,
    /// Critical centreline stress `sigma_c(0) / T`.
    pub sigma_c_over_t: Option<f64>,
    /// Phase of the first instability (e.g. `longitudinal`, `other`, `none`).
    pub phase: String,
    /// Node count the mesh actually reached.
    pub nodes: usize,
    /// Number of linear solves.
    pub solves: u64,
    /// Wall time of the sample in seconds (summed over attempts).
    pub wall_s: f64,
    /// The experiment's full result as JSON.
    pub result_json: String,
}

/// Centreline stress at one chosen confinement (`stress_points` table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StressRow {
    /// Confinement.
    pub alpha: f64,
    /// `<sigma_yy(0)>_y / T`.
    pub sigma0_over_t: f64,
    /// Whether the ribbon had wrinkled (`alpha > alpha_c`).
    pub buckled: bool,
    /// The multiple of the onset it was asked as; `None`: a fixed confinement.
    pub onset_ratio: Option<f64>,
}

/// One bin of a stress profile across the width (`profiles` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileRow {
    /// The step it belongs to.
    pub step: u32,
    /// Bin index across the width, from 0.
    pub bin: u32,
    /// Bin centre `x / W` (in `-1/2 .. 1/2`).
    pub x_over_w: f64,
    /// `<sigma_yy(x)>_y / T` in the bin.
    pub sigma_yy_over_t: f64,
}

/// A resumable state (`checkpoints` table): the latest one per job.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The last step whose rows were written before this state was saved.
    pub step: u32,
    /// Its confinement.
    pub alpha: f64,
    /// Opaque serialised solver state.
    pub state: Vec<u8>,
}

/// A job as stored (`jobs` table, without lease secrets).
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    /// Canonical job id.
    pub id: String,
    /// Its parameters, as stored (`jobs.params_json`; see [`JobRow::params`]).
    pub params_json: String,
    /// Queue state.
    pub state: JobState,
    /// Attempts spent since the job was last (re)queued by a user.
    pub attempts: u32,
    /// Attempts allowed before the job is marked failed.
    pub max_attempts: u32,
    /// The last failure reason, if any.
    pub last_error: Option<String>,
    /// Lease expiry (unix seconds) while running.
    pub lease_expires_at: Option<f64>,
    /// When first enqueued (unix seconds).
    pub created_at: f64,
    /// Last state change (unix seconds).
    pub updated_at: f64,
}

/// One attempt at a job (`attempts` table): provenance.
#[derive(Debug, Clone, PartialEq)]
pub struct AttemptRow {
    /// The job.
    pub job_id: String,
    /// Attempt number, from 1, over the job's whole history.
    pub attempt: u32,
    /// `ribbon` version.
    pub version: String,
    /// Git commit of the build, if known.
    pub git_commit: Option<String>,
    /// Host name.
    pub host: String,
    /// Worker process id.
    pub pid: u32,
    /// Claim time (unix seconds).
    pub started_at: f64,
    /// End time, once ended.
    pub ended_at: Option<f64>,
    /// `done`, `failed`, `lease_expired` or `interrupted`, once ended.
    pub outcome: Option<String>,
    /// Failure reason, if any.
    pub error: Option<String>,
}

/// A finished sample: its id, parameters and result.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedSample {
    /// Canonical job id.
    pub job_id: String,
    /// Its parameters, as stored (`jobs.params_json`; see
    /// [`FinishedSample::params`]).
    pub params_json: String,
    /// Its result row.
    pub result: ResultRow,
}

/// The stored parameters read as `P` (the store keeps them as JSON and
/// does not interpret them).
fn parse_params<P: DeserializeOwned>(json: &str) -> Result<P, StoreError> {
    serde_json::from_str(json).map_err(|e| StoreError::Corrupt(format!("params_json: {e}")))
}

impl JobRow {
    /// Its parameters read as `P` (the experiment's `SampleParams`);
    /// [`StoreError::Corrupt`] if they do not parse as one.
    pub fn params<P: DeserializeOwned>(&self) -> Result<P, StoreError> {
        parse_params(&self.params_json)
    }
}

impl FinishedSample {
    /// Its parameters read as `P`, as [`JobRow::params`].
    pub fn params<P: DeserializeOwned>(&self) -> Result<P, StoreError> {
        parse_params(&self.params_json)
    }
}

const JOB_COLUMNS: &str = "id, params_json, state, attempts, max_attempts, last_error, \
                           lease_expires_at, created_at, updated_at";

fn job_from_row(r: &Row<'_>) -> rusqlite::Result<(JobRowRaw, String)> {
    Ok((
        JobRowRaw {
            id: r.get(0)?,
            state: r.get(2)?,
            attempts: r.get(3)?,
            max_attempts: r.get(4)?,
            last_error: r.get(5)?,
            lease_expires_at: r.get(6)?,
            created_at: r.get(7)?,
            updated_at: r.get(8)?,
        },
        r.get(1)?,
    ))
}

struct JobRowRaw {
    id: String,
    state: String,
    attempts: u32,
    max_attempts: u32,
    last_error: Option<String>,
    lease_expires_at: Option<f64>,
    created_at: f64,
    updated_at: f64,
}

impl JobRowRaw {
    fn finish(self, params_json: String) -> Result<JobRow, StoreError> {
        Ok(JobRow {
            params_json,
            state: self.state.parse()?,
            id: self.id,
            attempts: self.attempts,
            max_attempts: self.max_attempts,
            last_error: self.last_error,
            lease_expires_at: self.lease_expires_at,
            created_at: self.created_at,
            updated_at: self.updated_at,
        })
    }
}

/// One job by id.
pub fn read_job(conn: &Connection, id: &str) -> Result<Option<JobRow>, StoreError> {
    let raw = conn
        .query_row(
            &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?1"),
            [id],
            job_from_row,
        )
        .optional()?;
    raw.map(|(r, json)| r.finish(json)).transpose()
}

/// The jobs of a campaign (or all jobs), in enqueue order.
pub fn read_jobs(conn: &Connection, campaign: Option<&str>) -> Result<Vec<JobRow>, StoreError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT {JOB_COLUMNS} FROM jobs j WHERE ?1 IS NULL OR EXISTS (
             SELECT 1 FROM campaign_jobs cj JOIN campaigns c ON c.id = cj.campaign_id
              WHERE cj.job_seq = j.seq AND c.name = ?1)
         ORDER BY j.seq"
    ))?;
    let rows = stmt.query_map([campaign], job_from_row)?;
    let mut out = Vec::new();
    for r in rows {
        let (raw, json) = r?;
        out.push(raw.finish(json)?);
    }
    Ok(out)
}

/// The stored steps of a job, by step.
pub fn read_steps(conn: &Connection, job_id: &str) -> Result<Vec<StepRow>, StoreError> {
    let mut stmt = conn.prepare(
        "SELECT step, eta, alpha, energy_stretch, energy_bend, energy_total, min_eigenvalue,
                amplitude_over_w, contraction, sigma0_over_t, newton_iterations, wall_s, branch, stable,
                gradient_norm, regularized_iterations, extension
           FROM samples WHERE job_id = ?1 ORDER BY step",
    )?;
    let rows = stmt.query_map([job_id], |r| {
        Ok(StepRow {
            step: r.get(0)?,
            eta: r.get(1)?,
            alpha: r.get(2)?,
            energy_stretch: r.get(3)?,
            energy_bend: r.get(4)?,
            energy_total: r.get(5)?,
            min_eigenvalue: r.get(6)?,
            amplitude_over_w: r.get(7)?,
            contraction: r.get(8)?,
            sigma0_over_t: r.get(9)?,
            newton_iterations: r.get(10)?,
            wall_s: r.get(11)?,
            branch: r.get(12)?,
            stable: r.get(13)?,
            gradient_norm: r.get(14)?,
            regularized_iterations: r.get(15)?,
            extension: r.get(16)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

fn result_from_row(r: &Row<'_>, o: usize) -> rusqlite::Result<ResultRow> {
    Ok(ResultRow {
        inv_eps: r.get(o)?,
        alpha_c: r.get(o + 1)?,
        alpha_c_amplitude: r.get(o + 2)?,
        lambda_over_l: r.get(o + 3)?,
        lambda_over_l_onset: r.get(o + 4)?,
        r_wr_over_w: r.get(o + 5)?,
        sigma_c_over_t: r.get(o + 6)?,
        phase: r.get(o + 7)?,
        nodes: r.get::<_, i64>(o + 8)? as usize,
        solves: r.get::<_, i64>(o + 9)? as u64,
        wall_s: r.get(o + 10)?,
        result_json: r.get(o + 11)?,
    })
}

const RESULT_COLUMNS: &str = "r.inv_eps, r.alpha_c, r.alpha_c_amplitude, r.lambda_over_l, \
     r.lambda_over_l_onset, r.r_wr_over_w, r.sigma_c_over_t, r.phase, r.nodes, r.solves, \
     r.wall_s, r.result_json";

/// The result of a job, if it is finished.
pub fn read_result(conn: &Connection, job_id: &str) -> Result<Option<ResultRow>, StoreError> {
    Ok(conn
        .query_row(
            &format!("SELECT {RESULT_COLUMNS} FROM results r WHERE r.job_id = ?1"),
            [job_id],
            |r| result_from_row(r, 0),
        )
        .optional()?)
}

/// Every finished sample of a campaign (or of the whole store), in enqueue order.
pub fn read_results(
    conn: &Connection,
    campaign: Option<&str>,
) -> Result<Vec<FinishedSample>, StoreError> {
    let mut stmt = conn.prepare(&format!(
        "SELECT j.id, j.params_json, {RESULT_COLUMNS}
           FROM results r JOIN jobs j ON j.id = r.job_id
          WHERE j.state = 'done' AND (?1 IS NULL OR EXISTS (
                SELECT 1 FROM campaign_jobs cj JOIN campaigns c ON c.id = cj.campaign_id
                 WHERE cj.job_seq = j.seq AND c.name = ?1))
          ORDER BY j.seq"
    ))?;
    let rows = stmt.query_map([campaign], |r| {
        Ok((
            r.get::<_, String>(0)?,
            r.get::<_, String>(1)?,
            result_from_row(r, 2)?,
        ))
    })?;
    let mut out = Vec::new();
    for row in rows {
        let (job_id, json, result) = row?;
        out.push(FinishedSample {
            job_id,
            params_json: json,
            result,
        });
    }
    Ok(out)
}

/// The stress points of a job, by confinement.
pub fn read_stress_points(conn: &Connection, job_id: &str) -> Result<Vec<StressRow>, StoreError> {
    let mut stmt = conn.prepare(
        "SELECT alpha, sigma0_over_t, buckled, onset_ratio FROM stress_points WHERE job_id = ?1 ORDER BY alpha",
    )?;
    let rows = stmt.query_map([job_id], |r| {
        Ok(StressRow {
            alpha: r.get(0)?,
            sigma0_over_t: r.get(1)?,
            buckled: r.get(2)?,
            onset_ratio: r.get(3)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// The stress profiles of a job (one step, or all), by step and bin.
pub fn read_profiles(
    conn: &Connection,
    job_id: &str,
    step: Option<u32>,
) -> Result<Vec<ProfileRow>, StoreError> {
    let mut stmt = conn.prepare(
        "SELECT step, bin, x_over_w, sigma_yy_over_t FROM profiles
          WHERE job_id = ?1 AND (?2 IS NULL OR step = ?2) ORDER BY step, bin",
    )?;
    let rows = stmt.query_map(params![job_id, step], |r| {
        Ok(ProfileRow {
            step: r.get(0)?,
            bin: r.get(1)?,
            x_over_w: r.get(2)?,
            sigma_yy_over_t: r.get(3)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// The latest checkpoint of a job, if any.
pub fn read_checkpoint(conn: &Connection, job_id: &str) -> Result<Option<Checkpoint>, StoreError> {
    Ok(conn
        .query_row(
            "SELECT step, alpha, state FROM checkpoints WHERE job_id = ?1",
            [job_id],
            |r| {
                Ok(Checkpoint {
                    step: r.get(0)?,
                    alpha: r.get(1)?,
                    state: r.get(2)?,
                })
            },
        )
        .optional()?)
}

/// The attempts at a job, oldest first.
pub fn read_attempts(conn: &Connection, job_id: &str) -> Result<Vec<AttemptRow>, StoreError> {
    let mut stmt = conn.prepare(
        "SELECT job_id, attempt, version, git_commit, host, pid, started_at, ended_at, outcome,
                error
           FROM attempts WHERE job_id = ?1 ORDER BY attempt",
    )?;
    let rows = stmt.query_map([job_id], |r| {
        Ok(AttemptRow {
            job_id: r.get(0)?,
            attempt: r.get(1)?,
            version: r.get(2)?,
            git_commit: r.get(3)?,
            host: r.get(4)?,
            pid: r.get(5)?,
            started_at: r.get(6)?,
            ended_at: r.get(7)?,
            outcome: r.get(8)?,
            error: r.get(9)?,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

// ---- unfenced writes: the queue calls these inside its fenced transactions ----

pub(crate) fn insert_steps(
    conn: &Connection,
    job_id: &str,
    rows: &[StepRow],
) -> Result<(), StoreError> {
    let mut stmt = conn.prepare_cached(
        "INSERT OR REPLACE INTO samples (job_id, step, eta, alpha, energy_stretch, energy_bend,
             energy_total, min_eigenvalue, amplitude_over_w, contraction, sigma0_over_t,
             newton_iterations, wall_s, branch, stable, gradient_norm, regularized_iterations,
             extension)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17,
             ?18)",
    )?;
    for s in rows {
        stmt.execute(params![
            job_id,
            s.step,
            s.eta,
            s.alpha,
            s.energy_stretch,
            s.energy_bend,
            s.energy_total,
            s.min_eigenvalue,
            s.amplitude_over_w,
            s.contraction,
            s.sigma0_over_t,
            s.newton_iterations,
            s.wall_s,
            s.branch,
            s.stable,
            s.gradient_norm,
            s.regularized_iterations,
            s.extension
        ])?;
    }
    Ok(())
}

pub(crate) fn insert_profiles(
    conn: &Connection,
    job_id: &str,
    rows: &[ProfileRow],
) -> Result<(), StoreError> {
    let mut stmt = conn.prepare_cached(
        "INSERT OR REPLACE INTO profiles (job_id, step, bin, x_over_w, sigma_yy_over_t)
         VALUES (?1, ?2, ?3, ?4, ?5)",
    )?;
    for p in rows {
        stmt.execute(params![
            job_id,
            p.step,
            p.bin,
            p.x_over_w,
            p.sigma_yy_over_t
        ])?;
    }
    Ok(())
}

pub(crate) fn upsert_checkpoint(
    conn: &Connection,
    job_id: &str,
    token: &str,
    c: &Checkpoint,
) -> Result<(), StoreError> {
    conn.execute(
        "INSERT OR REPLACE INTO checkpoints (job_id, step, alpha, state, created_at, lease_token)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![job_id, c.step, c.alpha, c.state, super::now(), token],
    )?;
    Ok(())
}

pub(crate) fn insert_result(
    conn: &Connection,
    job_id: &str,
    r: &ResultRow,
    stress: &[StressRow],
) -> Result<(), StoreError> {
    conn.execute(
        "INSERT OR REPLACE INTO results (job_id, inv_eps, alpha_c, alpha_c_amplitude,
             lambda_over_l, lambda_over_l_onset, r_wr_over_w, sigma_c_over_t, phase, nodes,
             solves, wall_s, result_json, created_at)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)",
        params![
            job_id,
            r.inv_eps,
            r.alpha_c,
            r.alpha_c_amplitude,
            r.lambda_over_l,
            r.lambda_over_l_onset,
            r.r_wr_over_w,
            r.sigma_c_over_t,
            r.phase,
            r.nodes as i64,
            r.solves as i64,
            r.wall_s,
            r.result_json,
            super::now()
        ],
    )?;
    conn.execute("DELETE FROM stress_points WHERE job_id = ?1", [job_id])?;
    let mut stmt = conn.prepare_cached(
        "INSERT INTO stress_points (job_id, alpha, sigma0_over_t, buckled, onset_ratio)
         VALUES (?1, ?2, ?3, ?4, ?5)",
    )?;
    for s in stress {
        stmt.execute(params![
            job_id,
            s.alpha,
            s.sigma0_over_t,
            s.buckled,
            s.onset_ratio
        ])?;
    }
    Ok(())
}
