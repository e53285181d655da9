-- ribbon campaign store, schema version 1.
-- Times are unix seconds (REAL); use datetime(x, 'unixepoch') to read them.

CREATE TABLE campaigns (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL UNIQUE,
    description TEXT,
    sweep_path  TEXT,
    sweep_toml  TEXT,
    created_at  REAL NOT NULL,
    updated_at  REAL NOT NULL
) STRICT;

CREATE TABLE jobs (
    seq             INTEGER PRIMARY KEY,          -- enqueue order (claims take the lowest)
    id              TEXT NOT NULL UNIQUE,         -- canonical job id (hash of params_json)
    params_json     TEXT NOT NULL,                -- canonical JSON of the parameters
    state           TEXT NOT NULL DEFAULT 'queued'
                    CHECK (state IN ('queued', 'running', 'done', 'failed')),
    h_over_w        REAL NOT NULL,
    width           REAL NOT NULL,
    length          REAL NOT NULL,
    tension         REAL NOT NULL,
    inv_eps         REAL NOT NULL,
    youngs_modulus  REAL NOT NULL,
    poisson         REAL NOT NULL,
    nodes           INTEGER NOT NULL,
    mesh            TEXT NOT NULL,
    stretch         TEXT NOT NULL,
    seed            INTEGER NOT NULL,
    attempts        INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
    max_attempts    INTEGER NOT NULL DEFAULT 3 CHECK (max_attempts >= 1),
    lease_token     TEXT,
    lease_expires_at REAL,
    last_error      TEXT,
    created_at      REAL NOT NULL,
    updated_at      REAL NOT NULL,
    CHECK ((state = 'running') = (lease_token IS NOT NULL AND lease_expires_at IS NOT NULL))
) STRICT;

CREATE INDEX jobs_state ON jobs (state);
CREATE INDEX jobs_lease ON jobs (state, lease_expires_at);
CREATE INDEX jobs_h_over_w ON jobs (h_over_w);
CREATE INDEX jobs_width ON jobs (width);
CREATE INDEX jobs_length ON jobs (length);
CREATE INDEX jobs_tension ON jobs (tension);
CREATE INDEX jobs_inv_eps ON jobs (inv_eps);

-- A job can belong to several campaigns: overlapping sweeps share jobs.
-- Keyed by jobs.seq (an integer) so that counting a large campaign is cheap;
-- join with `JOIN jobs j ON j.seq = cj.job_seq`.
CREATE TABLE campaign_jobs (
    campaign_id INTEGER NOT NULL REFERENCES campaigns (id) ON DELETE CASCADE,
    job_seq     INTEGER NOT NULL REFERENCES jobs (seq) ON DELETE CASCADE,
    PRIMARY KEY (campaign_id, job_seq)
) STRICT, WITHOUT ROWID;

CREATE INDEX campaign_jobs_job ON campaign_jobs (job_seq);

-- Provenance: one row per claim of a job.
CREATE TABLE attempts (
    job_id      TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    attempt     INTEGER NOT NULL CHECK (attempt >= 1),
    version     TEXT NOT NULL,
    git_commit  TEXT,
    host        TEXT NOT NULL,
    pid         INTEGER NOT NULL,
    started_at  REAL NOT NULL,
    ended_at    REAL,
    outcome     TEXT CHECK (outcome IS NULL OR outcome IN ('done', 'failed', 'lease_expired')),
    error       TEXT,
    PRIMARY KEY (job_id, attempt)
) STRICT;

CREATE INDEX attempts_ended ON attempts (outcome, ended_at);

-- One row per stored twist step of a sample.
CREATE TABLE samples (
    job_id            TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    step              INTEGER NOT NULL CHECK (step >= 0),
    eta               REAL NOT NULL,
    alpha             REAL NOT NULL,
    energy_stretch    REAL NOT NULL,
    energy_bend       REAL NOT NULL,
    energy_total      REAL NOT NULL,
    min_eigenvalue    REAL,
    amplitude         REAL,
    contraction       REAL,
    sigma0_over_t     REAL,
    newton_iterations INTEGER NOT NULL,
    wall_s            REAL NOT NULL,
    PRIMARY KEY (job_id, step)
) STRICT, WITHOUT ROWID;

-- One row per finished sample.
CREATE TABLE results (
    job_id              TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    inv_eps             REAL NOT NULL,
    alpha_c             REAL,
    alpha_c_amplitude   REAL,
    lambda_over_l       REAL,
    lambda_over_l_onset REAL,
    r_wr_over_w         REAL,
    sigma_c_over_t      REAL,
    phase               TEXT NOT NULL,
    nodes               INTEGER NOT NULL,
    solves              INTEGER NOT NULL,
    wall_s              REAL NOT NULL,
    result_json         TEXT NOT NULL,
    created_at          REAL NOT NULL
) STRICT;

-- Centreline stress sigma_yy(0)/T at the job's chosen confinements.
CREATE TABLE stress_points (
    job_id        TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    alpha         REAL NOT NULL,
    sigma0_over_t REAL NOT NULL,
    buckled       INTEGER NOT NULL CHECK (buckled IN (0, 1)),
    PRIMARY KEY (job_id, alpha)
) STRICT, WITHOUT ROWID;

-- Stress profiles <sigma_yy(x)>_y / T across the width, per stored step.
CREATE TABLE profiles (
    job_id          TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    step            INTEGER NOT NULL,
    bin             INTEGER NOT NULL CHECK (bin >= 0),
    x_over_w        REAL NOT NULL,
    sigma_yy_over_t REAL NOT NULL,
    PRIMARY KEY (job_id, step, bin)
) STRICT, WITHOUT ROWID;

-- The latest resumable state of a running job.
CREATE TABLE checkpoints (
    job_id      TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    step        INTEGER NOT NULL,
    alpha       REAL NOT NULL,
    state       BLOB NOT NULL,
    created_at  REAL NOT NULL,
    lease_token TEXT NOT NULL
) STRICT;

-- One row per finished sample: its inputs and headline results.
CREATE VIEW results_view AS
SELECT
    j.id AS job_id,
    j.h_over_w,
    j.width,
    j.length,
    j.tension,
    j.youngs_modulus,
    j.poisson,
    j.nodes,
    j.mesh,
    j.stretch,
    j.seed,
    r.inv_eps,
    r.alpha_c,
    r.alpha_c_amplitude,
    r.lambda_over_l,
    r.r_wr_over_w,
    r.sigma_c_over_t,
    r.phase,
    r.nodes AS mesh_nodes,
    r.wall_s,
    (SELECT group_concat(c.name, ',')
       FROM campaign_jobs cj JOIN campaigns c ON c.id = cj.campaign_id
      WHERE cj.job_seq = j.seq) AS campaigns
FROM results r
JOIN jobs j ON j.id = r.job_id
WHERE j.state = 'done';
