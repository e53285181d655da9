-- ribbon campaign store, schema version 3: campaigns run as SLURM job
-- arrays (`ribbon slurm`), one shard database per array task, merged back.
--
-- In a campaign database:
--   slurm_submissions  one row per `ribbon slurm submit` that reached sbatch
--   slurm_tasks        its array tasks (SLURM array job id + task id)
--   slurm_task_jobs    which jobs each task was given
--   shards             one row per merged shard file (provenance)
--   shard_jobs         which shard produced each result merged from a shard
-- In a shard database (the same schema), `shard_info` says what the shard is.
-- Nothing here changes the existing tables: a local `ribbon run` is unaffected.

CREATE TABLE slurm_submissions (
    id           INTEGER PRIMARY KEY,          -- 1, 2, ...: the folder sub-NNNN
    campaign_id  INTEGER NOT NULL REFERENCES campaigns (id) ON DELETE CASCADE,
    dir          TEXT NOT NULL,                -- the submission folder (absolute)
    merge_job_id TEXT,                         -- SLURM job id of the merge job
    created_at   REAL NOT NULL
) STRICT;

CREATE TABLE slurm_tasks (
    submission_id INTEGER NOT NULL REFERENCES slurm_submissions (id) ON DELETE CASCADE,
    task          INTEGER NOT NULL CHECK (task >= 0),      -- index over the submission's tasks
    array_job_id  TEXT NOT NULL,                           -- SLURM_ARRAY_JOB_ID of its array
    array_task_id INTEGER NOT NULL CHECK (array_task_id >= 0), -- SLURM_ARRAY_TASK_ID
    jobs          INTEGER NOT NULL CHECK (jobs >= 1),
    PRIMARY KEY (submission_id, task)
) STRICT;

CREATE INDEX slurm_tasks_array ON slurm_tasks (array_job_id, array_task_id);

CREATE TABLE slurm_task_jobs (
    submission_id INTEGER NOT NULL,
    task          INTEGER NOT NULL,
    job_id        TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    PRIMARY KEY (submission_id, task, job_id),
    FOREIGN KEY (submission_id, task) REFERENCES slurm_tasks (submission_id, task) ON DELETE CASCADE
) STRICT, WITHOUT ROWID;

CREATE INDEX slurm_task_jobs_job ON slurm_task_jobs (job_id);

CREATE TABLE shards (
    id            INTEGER PRIMARY KEY,
    file          TEXT NOT NULL,               -- file name when merged (task-<array job>_<task id>.sqlite)
    sha256        TEXT NOT NULL UNIQUE,        -- of the file's bytes: a shard is merged once
    size          INTEGER NOT NULL,
    campaign      TEXT NOT NULL,
    submission_id INTEGER,                     -- from the shard's shard_info
    task          INTEGER,
    slurm_job_id  TEXT,                        -- SLURM_JOB_ID of the task
    array_job_id  TEXT,                        -- SLURM_ARRAY_JOB_ID
    array_task_id INTEGER,                     -- SLURM_ARRAY_TASK_ID
    host          TEXT,
    interrupted   INTEGER NOT NULL CHECK (interrupted IN (0, 1)),
    jobs          INTEGER NOT NULL,            -- jobs in the shard
    jobs_done     INTEGER NOT NULL,            -- done in the shard
    jobs_merged   INTEGER NOT NULL,            -- of those, newly done in this database
    jobs_failed   INTEGER NOT NULL,            -- failed in the shard (simulation errors)
    started_at    REAL,
    finished_at   REAL,
    merged_at     REAL NOT NULL
) STRICT;

CREATE TABLE shard_jobs (
    job_id   TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    shard_id INTEGER NOT NULL REFERENCES shards (id)
) STRICT;

CREATE INDEX shard_jobs_shard ON shard_jobs (shard_id);

CREATE TABLE shard_info (
    id            INTEGER PRIMARY KEY CHECK (id = 1),
    campaign      TEXT NOT NULL,
    submission_id INTEGER NOT NULL,
    task          INTEGER NOT NULL,
    slurm_job_id  TEXT,
    array_job_id  TEXT,
    array_task_id INTEGER,
    host          TEXT NOT NULL,
    started_at    REAL NOT NULL,
    finished_at   REAL,
    interrupted   INTEGER NOT NULL DEFAULT 0 CHECK (interrupted IN (0, 1))
) STRICT;
