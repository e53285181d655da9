//! `ribbon slurm submit`: assign the campaign's pending jobs to array tasks,
//! write the sbatch scripts and submit them, then the merge job.
//!
//! The jobs submitted are the campaign's `queued` jobs, in queue order,
//! that no earlier submission was given (so submitting twice submits
//! nothing new); with `--resubmit-failed`, also those of earlier tasks that
//! ended without finishing them (failed, timed out, cancelled: see
//! [`super::status`]), but never those of a live task. They are cut into
//! tasks of `jobs_per_task` jobs and the tasks into arrays of at most
//! `MaxArraySize` tasks (read from `scontrol show config` unless given).
//! Each array gets `sub-NNNN/array-K.json` (its tasks' jobs) and
//! `array-K.sbatch`; `merge.sbatch` is submitted last with an `afterany`
//! dependency on every array, so it runs once they all ended, however they
//! ended. The submission and its tasks are recorded in the database as each
//! array is accepted by sbatch.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use rusqlite::{params, Connection};

use super::status::slurm_status;
use super::{
    assign, max_array_size, now, sbatch, ArrayAssignment, AssignedJob, CampaignDir,
    ASSIGNMENT_FORMAT,
};
use crate::experiment::SampleParams;
use crate::store::StoreError;
use crate::sweep;

/// How to submit.
#[derive(Debug, Clone)]
pub struct SubmitOptions {
    /// The campaign database.
    pub db: PathBuf,
    /// The campaign (already enqueued).
    pub campaign: String,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time`.
    pub time: Option<String>,
    /// `--cpus-per-task`: also the task's worker threads.
    pub cpus_per_task: u32,
    /// Most tasks per array; `None`: MaxArraySize from scontrol.
    pub max_array_size: Option<usize>,
    /// `%N`: most tasks of one array running at once.
    pub concurrent: Option<usize>,
    /// Jobs per array task.
    pub jobs_per_task: usize,
    /// Write and print the scripts; submit nothing, record nothing.
    pub dry_run: bool,
    /// Also resubmit the jobs of tasks that ended without finishing them.
    pub resubmit_failed: bool,
    /// The `ribbon` binary the scripts run.
    pub ribbon: PathBuf,
}

/// One array of a submission.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SubmittedArray {
    /// Its script.
    pub script: PathBuf,
    /// Tasks in it.
    pub tasks: usize,
    /// Jobs in it.
    pub jobs: usize,
    /// SLURM array job id (None on a dry run).
    pub job_id: Option<String>,
}

/// What [`submit`] did.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SubmitReport {
    /// Submission number (on a dry run: the number it would get).
    pub submission: i64,
    /// Its folder.
    pub dir: PathBuf,
    /// Jobs assigned.
    pub jobs: usize,
    /// The arrays.
    pub arrays: Vec<SubmittedArray>,
    /// The merge job's script.
    pub merge_script: PathBuf,
    /// The merge job's id.
    pub merge_job_id: Option<String>,
    /// Queued jobs left out because a live task holds them.
    pub held_by_live_tasks: usize,
    /// Queued jobs left out because an earlier, ended task had them (see
    /// `--resubmit-failed`).
    pub in_ended_tasks: usize,
    /// The commands run (or, on a dry run, that would be run).
    pub commands: Vec<String>,
}

/// POSIX shell single-quoting.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A SLURM time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`,
/// `D-HH:MM:SS`.
pub fn check_time(t: &str) -> bool {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let num = |s: &str| !s.is_empty() && s.len() <= 4 && s.bytes().all(|b| b.is_ascii_digit());
    if days.is_some_and(|d| !num(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    !parts.is_empty() && parts.len() <= 3 && parts.iter().all(|p| num(p))
}

fn queued_jobs(conn: &Connection, campaign: &str) -> anyhow::Result<Vec<AssignedJob>> {
    let mut stmt = conn.prepare(
        "SELECT j.id, j.params_json FROM campaign_jobs cj
           JOIN campaigns c ON c.id = cj.campaign_id
           JOIN jobs j ON j.seq = cj.job_seq
          WHERE c.name = ?1 AND j.state = 'queued' ORDER BY j.seq",
    )?;
    let rows = stmt.query_map([campaign], |r| {
        Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?))
    })?;
    let mut jobs = Vec::new();
    for row in rows {
        let (id, json) = row?;
        let params: SampleParams = serde_json::from_str(&json)
            .map_err(|e| StoreError::Corrupt(format!("params_json of job {id}: {e}")))?;
        if sweep::job_id(&params) != id {
            return Err(StoreError::Corrupt(format!(
                "job {id}: its params_json hashes to another id"
            ))
            .into());
        }
        jobs.push(AssignedJob { id, params });
    }
    Ok(jobs)
}

fn ids_of(
    conn: &Connection,
    sql: &str,
    p: impl rusqlite::Params,
) -> anyhow::Result<HashSet<String>> {
    let mut stmt = conn.prepare(sql)?;
    let rows = stmt.query_map(p, |r| r.get::<_, String>(0))?;
    Ok(rows.collect::<Result<_, _>>()?)
}

fn array_script(
    o: &SubmitOptions,
    dir: &CampaignDir,
    assignment: &Path,
    tasks: usize,
    label: &str,
) -> String {
    let conc = o.concurrent.map(|c| format!("%{c}")).unwrap_or_default();
    let mut s = sbatch_header(
        o,
        &format!("ribbon-{}", o.campaign),
        Some(&format!("0-{}{conc}", tasks - 1)),
        o.cpus_per_task,
        &dir.logs().join("%A_%a.out"),
    );
    let _ = writeln!(s, "# {label}");
    let _ = writeln!(
        s,
        "# Each task runs its jobs into shards/task-$SLURM_ARRAY_JOB_ID_$SLURM_ARRAY_TASK_ID.sqlite"
    );
    let _ = writeln!(
        s,
        "# (on $SLURM_TMPDIR or $TMPDIR first when set); the merge job folds them in."
    );
    let _ = writeln!(
        s,
        "exec {} slurm task --assignment {} --task-index \"$SLURM_ARRAY_TASK_ID\" --workers \"${{SLURM_CPUS_PER_TASK:-1}}\"",
        sh_quote(&o.ribbon.to_string_lossy()),
        sh_quote(&assignment.to_string_lossy())
    );
    s
}

/// The `#SBATCH` lines both scripts share: job name, array range (array
/// jobs only), CPUs, one task, the time limit and partition when given, and
/// the log file.
fn sbatch_header(
    o: &SubmitOptions,
    job_name: &str,
    array: Option<&str>,
    cpus: u32,
    output: &Path,
) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "#SBATCH --job-name={}", sh_quote(job_name));
    if let Some(range) = array {
        let _ = writeln!(s, "#SBATCH --array={range}");
    }
    let _ = writeln!(s, "#SBATCH --cpus-per-task={cpus}");
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    if let Some(t) = &o.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    if let Some(p) = &o.partition {
        let _ = writeln!(s, "#SBATCH --partition={}", sh_quote(p));
    }
    let _ = writeln!(
        s,
        "#SBATCH --output={}",
        sh_quote(&output.to_string_lossy())
    );
    s
}

fn merge_script(o: &SubmitOptions, dir: &CampaignDir, db: &Path) -> String {
    let mut s = sbatch_header(
        o,
        &format!("ribbon-{}-merge", o.campaign),
        None,
        1,
        &dir.logs().join("merge-%j.out"),
    );
    let _ = writeln!(
        s,
        "# Submitted with --dependency=afterany on the arrays: runs once they all ended."
    );
    let _ = writeln!(
        s,
        "exec {} slurm merge --db {}",
        sh_quote(&o.ribbon.to_string_lossy()),
        sh_quote(&db.to_string_lossy())
    );
    s
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Assign, write, submit (see the module docs). `conn` is the campaign
/// database, where the campaign is already enqueued.
pub fn submit(conn: &Connection, o: &SubmitOptions) -> anyhow::Result<SubmitReport> {
    let db = super::absolute(&o.db);
    let dir = CampaignDir::of_db(&db);
    let chosen = jobs_to_submit(conn, &db, o)?;
    let next: i64 = conn.query_row(
        "SELECT COALESCE(max(id), 0) + 1 FROM slurm_submissions",
        [],
        |r| r.get(0),
    )?;
    let sub_dir = dir.submission(next);
    let mut report = SubmitReport {
        submission: next,
        dir: sub_dir.clone(),
        jobs: chosen.jobs.len(),
        arrays: Vec::new(),
        merge_script: sub_dir.join("merge.sbatch"),
        merge_job_id: None,
        held_by_live_tasks: chosen.held_by_live_tasks,
        in_ended_tasks: chosen.in_ended_tasks,
        commands: Vec::new(),
    };
    if chosen.jobs.is_empty() {
        return Ok(report);
    }
    let arrays = assign(&chosen.jobs, o.jobs_per_task, array_size_limit(o)?);
    for d in [&sub_dir, &dir.logs(), &dir.shards()] {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let planned = write_arrays(o, &dir, &db, next, &arrays)?;
    write_file(&report.merge_script, &merge_script(o, &dir, &db))?;
    if o.dry_run {
        record_dry_run(&mut report, &planned);
    } else {
        submit_planned(conn, o, &mut report, &planned)?;
    }
    Ok(report)
}

/// The queued jobs this submission takes, and how many it leaves out.
struct Chosen {
    jobs: Vec<AssignedJob>,
    held_by_live_tasks: usize,
    in_ended_tasks: usize,
}

/// The campaign's queued jobs, less those no submission may take: with
/// `--resubmit-failed`, those a live task holds; without, those any earlier
/// task was given (so submitting twice submits nothing new).
fn jobs_to_submit(conn: &Connection, db: &Path, o: &SubmitOptions) -> anyhow::Result<Chosen> {
    let queued = queued_jobs(conn, &o.campaign)?;
    let ever_assigned = ids_of(conn, "SELECT job_id FROM slurm_task_jobs", [])?;
    let held = if o.resubmit_failed && !queued.is_empty() {
        live_task_jobs(conn, db, &o.campaign)?
    } else {
        HashSet::new()
    };
    let (mut held_n, mut ended_n) = (0usize, 0usize);
    let jobs: Vec<AssignedJob> = queued
        .into_iter()
        .filter(|j| {
            if o.resubmit_failed {
                let keep = !held.contains(&j.id);
                held_n += usize::from(!keep);
                keep
            } else {
                let keep = !ever_assigned.contains(&j.id);
                ended_n += usize::from(!keep);
                keep
            }
        })
        .collect();
    Ok(Chosen {
        jobs,
        held_by_live_tasks: held_n,
        in_ended_tasks: ended_n,
    })
}

/// The jobs of the campaign's live tasks (see [`super::status`]), which
/// `--resubmit-failed` must not take; an error when squeue cannot tell
/// live tasks from ended ones.
fn live_task_jobs(conn: &Connection, db: &Path, campaign: &str) -> anyhow::Result<HashSet<String>> {
    let st = slurm_status(conn, db, Some(campaign))?;
    if let Some(e) = &st.squeue_error {
        bail!("--resubmit-failed needs squeue to tell live tasks from ended ones: {e}");
    }
    let mut held = HashSet::new();
    for t in st.tasks.iter().filter(|t| t.live) {
        held.extend(ids_of(
            conn,
            "SELECT job_id FROM slurm_task_jobs WHERE submission_id = ?1 AND task = ?2",
            params![t.submission, t.task],
        )?);
    }
    Ok(held)
}

/// The most tasks per array: `--max-array-size`, else MaxArraySize from
/// scontrol (on a dry run, 1001 when scontrol cannot be asked), at least 1.
fn array_size_limit(o: &SubmitOptions) -> anyhow::Result<usize> {
    let max = match o.max_array_size {
        Some(n) => n,
        None if o.dry_run => max_array_size().unwrap_or(1001),
        None => max_array_size()
            .context("reading MaxArraySize (give --max-array-size to skip asking scontrol)")?,
    };
    Ok(max.max(1))
}

/// One array written to disk, waiting for sbatch.
struct PlannedArray<'a> {
    /// Its `array-K.sbatch`.
    script: PathBuf,
    /// The submission-wide index of its task 0.
    first_task: usize,
    /// The jobs of each of its tasks.
    tasks: &'a [Vec<AssignedJob>],
}

impl PlannedArray<'_> {
    /// The sbatch command that submits it.
    fn command(&self) -> String {
        format!("sbatch --parsable {}", self.script.display())
    }

    /// Its line of the report, with its SLURM id once submitted.
    fn submitted(&self, job_id: Option<String>) -> SubmittedArray {
        SubmittedArray {
            script: self.script.clone(),
            tasks: self.tasks.len(),
            jobs: self.tasks.iter().map(Vec::len).sum(),
            job_id,
        }
    }
}

/// Write each array's assignment (`array-K.json`) and script
/// (`array-K.sbatch`) into submission `next`'s folder, numbering the tasks
/// across arrays.
fn write_arrays<'a>(
    o: &SubmitOptions,
    dir: &CampaignDir,
    db: &Path,
    next: i64,
    arrays: &'a [Vec<Vec<AssignedJob>>],
) -> anyhow::Result<Vec<PlannedArray<'a>>> {
    let sub_dir = dir.submission(next);
    let mut first_task = 0usize;
    let mut planned = Vec::new();
    for (k, tasks) in arrays.iter().enumerate() {
        let json_path = sub_dir.join(format!("array-{k}.json"));
        let script_path = sub_dir.join(format!("array-{k}.sbatch"));
        let a = ArrayAssignment {
            format: ASSIGNMENT_FORMAT,
            campaign: o.campaign.clone(),
            submission: next,
            array: k,
            first_task,
            campaign_dir: dir.root.clone(),
            tasks: tasks.clone(),
        };
        write_file(&json_path, &serde_json::to_string(&a)?)?;
        let n_jobs: usize = tasks.iter().map(Vec::len).sum();
        let label = format!(
            "ribbon slurm submission {next}, array {k}: tasks {first_task}..{} ({n_jobs} jobs) of campaign `{}`, database {}",
            first_task + tasks.len() - 1,
            o.campaign,
            db.display()
        );
        write_file(
            &script_path,
            &array_script(o, dir, &json_path, tasks.len(), &label),
        )?;
        planned.push(PlannedArray {
            script: script_path,
            first_task,
            tasks,
        });
        first_task += tasks.len();
    }
    Ok(planned)
}

/// A dry run's report: the arrays without ids, and the commands that would
/// be run, the merge job's with placeholders for the arrays' ids.
fn record_dry_run(report: &mut SubmitReport, planned: &[PlannedArray]) {
    for p in planned {
        report.commands.push(p.command());
        report.arrays.push(p.submitted(None));
    }
    let deps: Vec<String> = (0..planned.len()).map(|k| format!("<array-{k}>")).collect();
    report.commands.push(format!(
        "sbatch --parsable --dependency=afterany:{} {}",
        deps.join(":"),
        report.merge_script.display()
    ));
}

/// Record the submission, submit each array and record its tasks as sbatch
/// accepts it (so a failure part way leaves the database true to what
/// SLURM has), then the merge job depending on them all.
fn submit_planned(
    conn: &Connection,
    o: &SubmitOptions,
    report: &mut SubmitReport,
    planned: &[PlannedArray],
) -> anyhow::Result<()> {
    let next = report.submission;
    conn.execute(
        "INSERT INTO slurm_submissions (id, campaign_id, dir, created_at)
         VALUES (?1, (SELECT id FROM campaigns WHERE name = ?2), ?3, ?4)",
        params![next, o.campaign, report.dir.to_string_lossy(), now()],
    )?;
    let mut ids = Vec::new();
    for p in planned {
        report.commands.push(p.command());
        let id = sbatch(&p.script, &[]).with_context(|| {
            format!(
                "submitting {} ({} arrays of this submission were submitted before it)",
                p.script.display(),
                ids.len()
            )
        })?;
        record_tasks(conn, next, &id, p)?;
        report.arrays.push(p.submitted(Some(id.clone())));
        ids.push(id);
    }
    let dep = format!("--dependency=afterany:{}", ids.join(":"));
    report.commands.push(format!(
        "sbatch --parsable {dep} {}",
        report.merge_script.display()
    ));
    let merge_id = sbatch(&report.merge_script, &[dep])
        .context("submitting the merge job (the arrays are submitted; run `ribbon slurm merge` by hand once they end)")?;
    conn.execute(
        "UPDATE slurm_submissions SET merge_job_id = ?1 WHERE id = ?2",
        params![merge_id, next],
    )?;
    report.merge_job_id = Some(merge_id);
    Ok(())
}

/// The `slurm_tasks` and `slurm_task_jobs` rows of one submitted array
/// (SLURM id `array_job_id`), in one transaction.
fn record_tasks(
    conn: &Connection,
    submission: i64,
    array_job_id: &str,
    p: &PlannedArray,
) -> anyhow::Result<()> {
    let tx = conn.unchecked_transaction()?;
    {
        let mut task_row = tx.prepare(
            "INSERT INTO slurm_tasks (submission_id, task, array_job_id, array_task_id, jobs)
             VALUES (?1, ?2, ?3, ?4, ?5)",
        )?;
        let mut job_row = tx.prepare(
            "INSERT INTO slurm_task_jobs (submission_id, task, job_id) VALUES (?1, ?2, ?3)",
        )?;
        for (i, jobs) in p.tasks.iter().enumerate() {
            let task = (p.first_task + i) as i64;
            task_row.execute(params![
                submission,
                task,
                array_job_id,
                i as i64,
                jobs.len() as i64
            ])?;
            for j in jobs {
                job_row.execute(params![submission, task, j.id])?;
            }
        }
    }
    tx.commit()?;
    Ok(())
}
