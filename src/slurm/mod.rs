//! Campaigns as SLURM job arrays: one SQLite shard per array task, merged
//! back into the campaign database.
//!
//! SQLite must never be written by several hosts at once over a network
//! filesystem, so the campaign database is written only by `ribbon slurm
//! submit` (on the login node) and `ribbon slurm merge` (the merge job, or
//! by hand); every array task writes its own shard, a complete ribbon
//! database (same schema, made by [`store::open`]) holding only that task's
//! jobs, and runs them with the ordinary [`crate::runner`]. Job ids are the
//! content hashes of the parameters, so a job run in a shard has the same id
//! and the same results as in a local `ribbon run`.
//!
//! # The campaign folder
//!
//! Next to the database `DB`, the folder `DB.slurm/` ([`CampaignDir`]):
//!
//! ```text
//! DB.slurm/
//!   sub-0001/array-0.json      the jobs of each task of array 0 (read by the tasks)
//!   sub-0001/array-0.sbatch    its sbatch script; array-1.*, ... when split
//!   sub-0001/merge.sbatch      the merge job (afterany dependency on the arrays)
//!   logs/<arrayjob>_<task>.out task output; logs/merge-<jobid>.out
//!   shards/task-<arrayjob>_<task>.sqlite           finished shards, waiting for a merge
//!   shards/task-<arrayjob>_<task>.sqlite.partial   a task still running (or killed)
//!   shards/merged/                                 shards already merged
//! ```
//!
//! A task writes its shard on node-local scratch (`$SLURM_TMPDIR`, else
//! `$TMPDIR`) when there is one, else directly in `shards/` under a
//! `.partial` name; when done it copies it next to its final name and
//! renames it there atomically. A file without the final name is never
//! merged.
//!
//! # Modules
//!
//! - [`submit`]: enqueue, assign jobs to tasks, write and submit the scripts.
//! - [`task`]: run one task's jobs into its shard.
//! - [`merge`]: fold finished shards into the campaign database.
//! - [`status`]: per-task state from the database, the shard files,
//!   `squeue` and `sacct`.

pub mod merge;
pub mod status;
pub mod submit;
pub mod task;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use crate::experiment::SampleParams;
use crate::store;

/// Version of the assignment file format.
pub const ASSIGNMENT_FORMAT: u32 = 1;

/// The folder of a campaign's SLURM files, next to its database.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CampaignDir {
    /// `DB.slurm`, absolute when the database path could be made absolute.
    pub root: PathBuf,
}

impl CampaignDir {
    /// The folder of the database at `db`: `DB.slurm` next to it.
    pub fn of_db(db: &Path) -> Self {
        let db = absolute(db);
        let mut name = db.file_name().unwrap_or_default().to_os_string();
        name.push(".slurm");
        CampaignDir {
            root: db.with_file_name(name),
        }
    }
    /// A submission's folder, `sub-NNNN`.
    pub fn submission(&self, id: i64) -> PathBuf {
        self.root.join(format!("sub-{id:04}"))
    }
    /// Finished shards waiting for a merge (and `.partial` ones).
    pub fn shards(&self) -> PathBuf {
        self.root.join("shards")
    }
    /// Merged shards.
    pub fn merged(&self) -> PathBuf {
        self.shards().join("merged")
    }
    /// Task and merge-job output.
    pub fn logs(&self) -> PathBuf {
        self.root.join("logs")
    }
}

/// `p` made absolute against the current directory (not resolving links),
/// so the scripts work from any directory.
pub fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    }
}

/// One job handed to a task: its id and parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssignedJob {
    /// Canonical job id.
    pub id: String,
    /// Its parameters (the id is their hash; a task checks it).
    pub params: SampleParams,
}

/// The jobs of every task of one array (`sub-NNNN/array-K.json`): what
/// `ribbon slurm task --assignment FILE --task-index $SLURM_ARRAY_TASK_ID`
/// runs, so the task never reads the campaign database.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArrayAssignment {
    /// [`ASSIGNMENT_FORMAT`].
    pub format: u32,
    /// The campaign.
    pub campaign: String,
    /// The submission number.
    pub submission: i64,
    /// Which array of the submission (0, 1, ... when split by MaxArraySize).
    pub array: usize,
    /// The submission-wide index of this array's task 0.
    pub first_task: usize,
    /// The campaign folder (absolute).
    pub campaign_dir: PathBuf,
    /// The jobs of each array task, by `SLURM_ARRAY_TASK_ID`.
    pub tasks: Vec<Vec<AssignedJob>>,
}

impl ArrayAssignment {
    /// Read an assignment file.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the assignment {}", path.display()))?;
        let a: ArrayAssignment = serde_json::from_str(&text)
            .with_context(|| format!("parsing the assignment {}", path.display()))?;
        if a.format != ASSIGNMENT_FORMAT {
            bail!(
                "assignment {} has format {}, this ribbon reads format {ASSIGNMENT_FORMAT}",
                path.display(),
                a.format
            );
        }
        Ok(a)
    }
}

/// Split `jobs` (in queue order) into tasks of `per_task` jobs and the tasks
/// into arrays of at most `max_array_size` tasks: the deterministic
/// assignment of a submission. Returns, per array, its tasks.
pub fn assign<T: Clone>(jobs: &[T], per_task: usize, max_array_size: usize) -> Vec<Vec<Vec<T>>> {
    let tasks: Vec<Vec<T>> = jobs.chunks(per_task.max(1)).map(<[T]>::to_vec).collect();
    tasks
        .chunks(max_array_size.max(1))
        .map(<[Vec<T>]>::to_vec)
        .collect()
}

/// The file name of a task's shard: `task-<arrayjob>_<task>.sqlite` under
/// SLURM, `task-sNNNN-<index>.sqlite` when run by hand (no SLURM variables).
pub fn shard_name(
    array_job_id: Option<&str>,
    array_task_id: Option<u32>,
    submission: i64,
    task: usize,
) -> String {
    match (array_job_id, array_task_id) {
        (Some(a), Some(t)) => format!("task-{a}_{t}.sqlite"),
        _ => format!("task-s{submission:04}-{task}.sqlite"),
    }
}

/// `(array job id, task id)` from a shard file name `task-A_T.sqlite`.
pub fn parse_shard_name(name: &str) -> Option<(String, u32)> {
    let stem = name.strip_prefix("task-")?.strip_suffix(".sqlite")?;
    let (a, t) = stem.split_once('_')?;
    if a.is_empty() || !a.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((a.to_string(), t.parse().ok()?))
}

/// A SLURM client command. `RIBBON_SLURM_BIN` (a folder) overrides where
/// `sbatch`, `squeue`, `sacct`, `scontrol` and `scancel` are looked up.
pub fn slurm_command(name: &str) -> Command {
    match std::env::var_os("RIBBON_SLURM_BIN") {
        Some(dir) if !dir.is_empty() => Command::new(Path::new(&dir).join(name)),
        _ => Command::new(name),
    }
}

/// Run a SLURM command; its stdout, or an error naming it with its stderr.
pub fn run_slurm(cmd: &mut Command) -> anyhow::Result<String> {
    let shown = format!("{cmd:?}");
    let out = cmd
        .output()
        .with_context(|| format!("running {shown} (is SLURM installed and on PATH?)"))?;
    if !out.status.success() {
        bail!(
            "{shown} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// `MaxArraySize` from `scontrol show config`: array task ids run from 0 to
/// `MaxArraySize - 1`, so that is the most tasks one array can hold.
pub fn max_array_size() -> anyhow::Result<usize> {
    let out = run_slurm(slurm_command("scontrol").args(["show", "config"]))?;
    parse_max_array_size(&out).context("`scontrol show config` does not show MaxArraySize")
}

/// The `MaxArraySize = N` line of `scontrol show config`.
pub fn parse_max_array_size(config: &str) -> Option<usize> {
    config.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize")
            .then(|| v.trim().parse().ok())
            .flatten()
    })
}

/// Submit a script with `sbatch --parsable`; returns the job id.
pub fn sbatch(script: &Path, extra: &[String]) -> anyhow::Result<String> {
    let out = run_slurm(
        slurm_command("sbatch")
            .arg("--parsable")
            .args(extra)
            .arg(script),
    )?;
    parse_parsable(&out).with_context(|| format!("sbatch printed no job id: {out:?}"))
}

/// The job id of `sbatch --parsable` output (`ID` or `ID;CLUSTER`).
pub fn parse_parsable(out: &str) -> Option<String> {
    let id = out.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

/// The key of an array task in [`squeue`] and [`sacct`] maps: `ARRAYJOB_TASK`.
pub fn task_key(array_job_id: &str, array_task_id: u32) -> String {
    format!("{array_job_id}_{array_task_id}")
}

/// The user's jobs and array tasks known to `squeue` (pending, running,
/// completing, ...), keyed `ARRAYJOB_TASK` (or the plain job id), with their
/// state as squeue prints it (`PENDING`, `RUNNING`).
pub fn squeue() -> anyhow::Result<HashMap<String, String>> {
    let user = std::env::var("USER").ok().filter(|u| !u.is_empty());
    let mut cmd = slurm_command("squeue");
    cmd.args(["-h", "-r", "-o", "%i|%T"]);
    match user {
        Some(u) => cmd.args(["-u", &u]),
        None => cmd.arg("--me"),
    };
    Ok(parse_job_states(&run_slurm(&mut cmd)?))
}

/// Final states of the tasks of these arrays from `sacct`, or `None` when
/// `sacct` fails (it exits non-zero when accounting is disabled, the default
/// of a small cluster): ended tasks are then judged by their shards alone.
pub fn sacct(array_job_ids: &[String]) -> Option<HashMap<String, String>> {
    if array_job_ids.is_empty() {
        return Some(HashMap::new());
    }
    let out = run_slurm(slurm_command("sacct").args([
        "-n",
        "-P",
        "-X",
        "-o",
        "JobID,State",
        "-j",
        &array_job_ids.join(","),
    ]))
    .ok()?;
    Some(parse_job_states(&out))
}

/// Lines `ID|STATE` (squeue `-r -o %i|%T`, sacct `-P -o JobID,State`), `ID`
/// an array task `ARRAYJOB_TASK` or a job id; ranges like `12_[3-5]` are
/// skipped, and a state like `CANCELLED by 0` keeps its first word.
pub fn parse_job_states(out: &str) -> HashMap<String, String> {
    out.lines()
        .filter_map(|l| {
            let (id, state) = l.trim().split_once('|')?;
            let id = id.trim();
            let ok = !id.is_empty()
                && id.bytes().all(|b| b.is_ascii_digit() || b == b'_')
                && !id.starts_with('_')
                && !id.ends_with('_');
            let state = state.split_whitespace().next()?.to_string();
            ok.then(|| (id.to_string(), state))
        })
        .collect()
}

/// Remove a database file and its `-wal`, `-shm` and `-journal` companions.
pub fn remove_db_files(path: &Path) {
    for suffix in ["", "-wal", "-shm", "-journal"] {
        let mut p = path.as_os_str().to_os_string();
        p.push(suffix);
        let _ = std::fs::remove_file(PathBuf::from(p));
    }
}

/// The host name recorded with shards (as in attempts).
pub fn host() -> String {
    crate::queue::Provenance::current().host
}

/// Seconds since the epoch, re-exported for the submodules.
fn now() -> f64 {
    store::now()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_splits_tasks_and_arrays() {
        let jobs: Vec<u32> = (0..7).collect();
        let a = assign(&jobs, 2, 3);
        assert_eq!(
            a,
            vec![vec![vec![0, 1], vec![2, 3], vec![4, 5]], vec![vec![6]],]
        );
        assert_eq!(
            assign(&jobs, 1, 4).iter().map(Vec::len).collect::<Vec<_>>(),
            [4, 3]
        );
        assert!(assign::<u32>(&[], 1, 4).is_empty());
    }

    #[test]
    fn shard_names_round_trip() {
        let n = shard_name(Some("1234"), Some(7), 1, 9);
        assert_eq!(n, "task-1234_7.sqlite");
        assert_eq!(parse_shard_name(&n), Some(("1234".into(), 7)));
        assert_eq!(shard_name(None, None, 2, 9), "task-s0002-9.sqlite");
        assert_eq!(parse_shard_name("task-s0002-9.sqlite"), None);
        assert_eq!(parse_shard_name("task-12_3.sqlite.partial"), None);
    }

    #[test]
    fn slurm_outputs_parse() {
        assert_eq!(parse_parsable("42\n"), Some("42".into()));
        assert_eq!(parse_parsable("42;cluster\n"), Some("42".into()));
        assert_eq!(parse_parsable("error\n"), None);
        assert_eq!(
            parse_max_array_size("MaxArraySize            = 1001\nMaxJobCount = 10000\n"),
            Some(1001)
        );
        let s = parse_job_states("5_0|RUNNING\n5_[1-3]|PENDING\n6|PENDING\n7_2|CANCELLED by 0\n");
        assert_eq!(s.len(), 3);
        assert_eq!(s[&task_key("5", 0)], "RUNNING");
        assert_eq!(s["6"], "PENDING");
        assert_eq!(s[&task_key("7", 2)], "CANCELLED");
    }

    #[test]
    fn campaign_dir_is_next_to_the_db() {
        let d = CampaignDir::of_db(Path::new("/data/x/ribbon.sqlite"));
        assert_eq!(d.root, Path::new("/data/x/ribbon.sqlite.slurm"));
        assert_eq!(
            d.submission(3),
            Path::new("/data/x/ribbon.sqlite.slurm/sub-0003")
        );
        assert_eq!(
            d.merged(),
            Path::new("/data/x/ribbon.sqlite.slurm/shards/merged")
        );
    }
}
