//! `ribbon campaign list|delete|archive`: housekeeping of the campaigns in a
//! database.
//!
//! A job can belong to several campaigns (overlapping sweeps share jobs), so
//! a campaign *owns* only the jobs no other campaign links to. `delete`
//! removes the campaign, its links, its SLURM submissions and its owned jobs
//! with everything hanging off them (attempts, steps, profiles, stress
//! points, results, checkpoints: the schema's `ON DELETE CASCADE`), in one
//! transaction; shared jobs stay for the other campaigns. `archive` first
//! copies the campaign with *all* its jobs (shared ones too, so the archive
//! is complete) into a new ribbon database, finishes that file, and only then
//! deletes the campaign from the source as `delete` does. A crash in between
//! leaves the data in both files, never in neither.
//!
//! Both refuse while a job the campaign owns holds a live lease (a `ribbon
//! run` is working on it): stop the run first.

use std::io::{BufRead, IsTerminal, Write};
use std::path::{Path, PathBuf};

use rusqlite::{params, Connection, OptionalExtension, ToSql, TransactionBehavior};
use serde::Serialize;

use super::{human_duration, table, DbArg, InputError};
use crate::store::{self, StoreError};

/// Arguments of `ribbon campaign`.
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: CampaignAction,
}

/// `ribbon campaign` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum CampaignAction {
    /// List the campaigns: jobs per state, jobs shared with other campaigns, dates.
    List {
        #[command(flatten)]
        db: DbArg,
        /// Print machine-readable JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Delete a campaign with the jobs no other campaign shares (their steps, results, checkpoints).
    Delete {
        /// Campaign name.
        name: String,
        #[command(flatten)]
        db: DbArg,
        /// Do not ask for confirmation.
        #[arg(long)]
        yes: bool,
    },
    /// Move a campaign (all its jobs and results) into its own database file.
    Archive {
        /// Campaign name.
        name: String,
        #[command(flatten)]
        db: DbArg,
        /// The new database file (must not exist).
        #[arg(long, value_name = "FILE")]
        to: PathBuf,
    },
}

/// One campaign, as `campaign list` shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignInfo {
    /// Name.
    pub name: String,
    /// Description from the sweep file.
    pub description: Option<String>,
    /// Jobs per state.
    pub queued: u64,
    pub running: u64,
    pub done: u64,
    pub failed: u64,
    /// All its jobs.
    pub jobs: u64,
    /// Of those, jobs that another campaign links to too.
    pub shared: u64,
    /// Unix seconds.
    pub created_at: f64,
    pub updated_at: f64,
}

/// Every campaign of the database, by name.
pub fn list(conn: &Connection) -> Result<Vec<CampaignInfo>, StoreError> {
    let mut stmt = conn.prepare(
        "SELECT c.name, c.description, c.created_at, c.updated_at,
                count(j.seq),
                coalesce(sum(j.state = 'queued'), 0), coalesce(sum(j.state = 'running'), 0),
                coalesce(sum(j.state = 'done'), 0), coalesce(sum(j.state = 'failed'), 0),
                coalesce(sum(EXISTS (SELECT 1 FROM campaign_jobs o
                                      WHERE o.job_seq = cj.job_seq
                                        AND o.campaign_id <> c.id)), 0)
           FROM campaigns c
           LEFT JOIN campaign_jobs cj ON cj.campaign_id = c.id
           LEFT JOIN jobs j ON j.seq = cj.job_seq
          GROUP BY c.id ORDER BY c.name",
    )?;
    let rows = stmt.query_map([], |r| {
        Ok(CampaignInfo {
            name: r.get(0)?,
            description: r.get(1)?,
            created_at: r.get(2)?,
            updated_at: r.get(3)?,
            jobs: r.get::<_, i64>(4)? as u64,
            queued: r.get::<_, i64>(5)? as u64,
            running: r.get::<_, i64>(6)? as u64,
            done: r.get::<_, i64>(7)? as u64,
            failed: r.get::<_, i64>(8)? as u64,
            shared: r.get::<_, i64>(9)? as u64,
        })
    })?;
    Ok(rows.collect::<Result<_, _>>()?)
}

/// What deleting a campaign removes (and keeps).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Removal {
    /// Jobs only this campaign links to: removed with their data.
    pub owned_jobs: u64,
    /// Jobs other campaigns link to too: kept.
    pub shared_jobs: u64,
    /// Stored steps, results and checkpoints of the owned jobs.
    pub steps: u64,
    pub results: u64,
    pub checkpoints: u64,
    /// Owned jobs holding a live lease (a run is working on them).
    pub live: u64,
    /// Latest `updated_at` of the owned jobs: with the counts, tells whether
    /// the campaign changed between an archive's copy and its delete.
    pub last_update: Option<u64>,
}

/// Owned jobs of campaign `cid`, as a sub-select over `jobs.seq`.
const OWNED: &str = "SELECT cj.job_seq FROM campaign_jobs cj WHERE cj.campaign_id = ?1
       AND NOT EXISTS (SELECT 1 FROM campaign_jobs o
                        WHERE o.job_seq = cj.job_seq AND o.campaign_id <> ?1)";

/// The id of campaign `name`; an unknown name is bad input naming the known ones.
fn campaign_id(conn: &Connection, name: &str) -> anyhow::Result<i64> {
    let id: Option<i64> = conn
        .query_row("SELECT id FROM campaigns WHERE name = ?1", [name], |r| {
            r.get(0)
        })
        .optional()?;
    match id {
        Some(id) => Ok(id),
        None => {
            let known: Vec<String> = list(conn)?.into_iter().map(|c| c.name).collect();
            Err(InputError(format!(
                "no campaign named `{name}` in the database (campaigns: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ))
            .into())
        }
    }
}

/// Run `sql` with `?1 = cid` and, when the statement has a second
/// parameter, `?2 = extra`; the first column of its first row.
fn query_u64(conn: &Connection, sql: &str, cid: i64, extra: &dyn ToSql) -> Result<u64, StoreError> {
    let mut stmt = conn.prepare(sql)?;
    let n: i64 = if stmt.parameter_count() == 2 {
        stmt.query_row(params![cid, extra], |r| r.get(0))?
    } else {
        stmt.query_row([cid], |r| r.get(0))?
    };
    Ok(n as u64)
}

/// What deleting campaign `cid` would remove, now.
pub fn removal(conn: &Connection, cid: i64) -> Result<Removal, StoreError> {
    let now = store::now();
    let count = |sql: &str| query_u64(conn, sql, cid, &now);
    let owned = format!("(SELECT j.id FROM jobs j WHERE j.seq IN ({OWNED}))");
    let last_update: Option<f64> = conn.query_row(
        &format!("SELECT max(updated_at) FROM jobs WHERE seq IN ({OWNED})"),
        [cid],
        |r| r.get(0),
    )?;
    Ok(Removal {
        owned_jobs: count(&format!("SELECT count(*) FROM ({OWNED})"))?,
        shared_jobs: count(
            "SELECT count(*) FROM campaign_jobs cj WHERE cj.campaign_id = ?1
               AND EXISTS (SELECT 1 FROM campaign_jobs o
                            WHERE o.job_seq = cj.job_seq AND o.campaign_id <> ?1)",
        )?,
        steps: count(&format!(
            "SELECT count(*) FROM samples WHERE job_id IN {owned}"
        ))?,
        results: count(&format!(
            "SELECT count(*) FROM results WHERE job_id IN {owned}"
        ))?,
        checkpoints: count(&format!(
            "SELECT count(*) FROM checkpoints WHERE job_id IN {owned}"
        ))?,
        live: count(&format!(
            "SELECT count(*) FROM jobs WHERE seq IN ({OWNED})
                AND state = 'running' AND lease_expires_at > ?2"
        ))?,
        last_update: last_update.map(f64::to_bits),
    })
}

/// Refuse to touch a campaign a run is working on.
fn refuse_live(name: &str, r: &Removal) -> anyhow::Result<()> {
    if r.live > 0 {
        anyhow::bail!(
            "campaign `{name}` has {} running job(s) with a live lease: stop its `ribbon run` \
             (Ctrl-C) first, or wait until the leases expire; nothing changed",
            r.live
        );
    }
    Ok(())
}

/// Delete campaign `cid` and its owned jobs in one transaction. The caller
/// checked the [`Removal`]; if the campaign changed since (`expected`), nothing
/// is deleted and the error says so.
fn delete_in_tx(
    conn: &mut Connection,
    cid: i64,
    name: &str,
    expected: &Removal,
) -> anyhow::Result<()> {
    let tx = conn.transaction_with_behavior(TransactionBehavior::Immediate)?;
    let now = removal(&tx, cid)?;
    if now != *expected {
        anyhow::bail!("campaign `{name}` changed while being removed (a run is writing to it?); nothing deleted, try again");
    }
    tx.execute(&format!("DELETE FROM jobs WHERE seq IN ({OWNED})"), [cid])?;
    tx.execute("DELETE FROM campaigns WHERE id = ?1", [cid])?;
    // Shard provenance of this campaign that no remaining job points at.
    tx.execute(
        "DELETE FROM shards WHERE campaign = ?1
            AND NOT EXISTS (SELECT 1 FROM shard_jobs sj WHERE sj.shard_id = shards.id)",
        [name],
    )?;
    tx.commit()?;
    Ok(())
}

/// The tables copied into an archive, in foreign-key order, each with the
/// rows of campaign `?1` (`name` is `?2`).
const ARCHIVE_COPY: &[(&str, &str)] = &[
    ("campaigns", "id = ?1"),
    (
        "jobs",
        "seq IN (SELECT job_seq FROM main.campaign_jobs WHERE campaign_id = ?1)",
    ),
    ("campaign_jobs", "campaign_id = ?1"),
    ("attempts", "job_id IN (SELECT id FROM arch.jobs)"),
    ("samples", "job_id IN (SELECT id FROM arch.jobs)"),
    ("results", "job_id IN (SELECT id FROM arch.jobs)"),
    ("stress_points", "job_id IN (SELECT id FROM arch.jobs)"),
    ("profiles", "job_id IN (SELECT id FROM arch.jobs)"),
    ("checkpoints", "job_id IN (SELECT id FROM arch.jobs)"),
    ("slurm_submissions", "campaign_id = ?1"),
    (
        "slurm_tasks",
        "submission_id IN (SELECT id FROM arch.slurm_submissions)",
    ),
    (
        "slurm_task_jobs",
        "submission_id IN (SELECT id FROM arch.slurm_submissions)",
    ),
    (
        "shards",
        "id IN (SELECT shard_id FROM main.shard_jobs WHERE job_id IN (SELECT id FROM arch.jobs))
         OR campaign = ?2",
    ),
    ("shard_jobs", "job_id IN (SELECT id FROM arch.jobs)"),
];

/// Copy campaign `cid` with all its jobs into the new database `dest`
/// (created and migrated here), in one read snapshot of the source. Jobs
/// that are running in the source (shared ones, leased by another campaign's
/// run) are queued in the archive, their open attempt closed as
/// `interrupted`. Returns the [`Removal`] seen in the snapshot.
fn copy_to(conn: &Connection, cid: i64, name: &str, dest: &Path) -> anyhow::Result<Removal> {
    drop(store::open(dest)?);
    conn.execute("ATTACH DATABASE ?1 AS arch", [dest.to_string_lossy()])?;
    let copied = (|| -> anyhow::Result<Removal> {
        conn.execute_batch("BEGIN")?;
        let snapshot = removal(conn, cid)?;
        for (table, filter) in ARCHIVE_COPY {
            let sql = format!("INSERT INTO arch.{table} SELECT * FROM main.{table} WHERE {filter}");
            let mut stmt = conn.prepare(&sql)?;
            match stmt.parameter_count() {
                0 => stmt.execute([])?,
                1 => stmt.execute([cid])?,
                _ => stmt.execute(params![cid, name])?,
            };
        }
        conn.execute(
            "UPDATE arch.attempts SET ended_at = ?1, outcome = 'interrupted',
                    error = 'archived while running in the source database'
              WHERE ended_at IS NULL",
            [store::now()],
        )?;
        conn.execute(
            "UPDATE arch.jobs SET state = 'queued', lease_token = NULL, lease_expires_at = NULL
              WHERE state = 'running'",
            [],
        )?;
        conn.execute_batch("COMMIT")?;
        Ok(snapshot)
    })();
    if copied.is_err() && !conn.is_autocommit() {
        let _ = conn.execute_batch("ROLLBACK");
    }
    conn.execute_batch("DETACH DATABASE arch")?;
    copied
}

/// Fold the WAL of the closed database at `path` into the file itself, so
/// the file alone holds everything (it is about to be renamed without its
/// `-wal`). An error if a non-empty WAL is left.
fn fold_wal(path: &Path) -> anyhow::Result<()> {
    let conn = Connection::open(path)?;
    conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
    conn.close().map_err(|(_, e)| e)?;
    let mut wal = path.as_os_str().to_owned();
    wal.push("-wal");
    match std::fs::metadata(PathBuf::from(wal)) {
        Ok(m) if m.len() > 0 => anyhow::bail!("{}: its WAL could not be folded in", path.display()),
        _ => Ok(()),
    }
}

/// Open the writable source, mapping a missing file to bad input.
fn open_source(path: &Path) -> anyhow::Result<Connection> {
    if !path.is_file() {
        return Err(InputError(format!(
            "--db {}: no database there (pass --db PATH)",
            path.display()
        ))
        .into());
    }
    Ok(store::open(path)?)
}

/// Ask on stderr, read the answer from stdin: only `y` or `yes` agrees.
fn confirm(question: &str) -> anyhow::Result<bool> {
    eprint!("{question} [y/N] ");
    std::io::stderr().flush()?;
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    Ok(matches!(
        line.trim().to_ascii_lowercase().as_str(),
        "y" | "yes"
    ))
}

fn describe(r: &Removal) -> String {
    format!(
        "{} job(s) with {} step(s), {} result(s), {} checkpoint(s); {} job(s) shared with other campaigns are kept",
        r.owned_jobs, r.steps, r.results, r.checkpoints, r.shared_jobs
    )
}

fn run_delete(name: &str, db: &Path, yes: bool) -> anyhow::Result<()> {
    let mut conn = open_source(db)?;
    let cid = campaign_id(&conn, name)?;
    let r = removal(&conn, cid)?;
    refuse_live(name, &r)?;
    let what = describe(&r);
    if !yes {
        if !std::io::stdin().is_terminal() {
            eprintln!("(reading the answer from standard input; pass --yes to skip the question)");
        }
        if !confirm(&format!(
            "delete campaign `{name}` from {}: {what}?",
            db.display()
        ))? {
            anyhow::bail!("not confirmed: nothing deleted");
        }
    }
    delete_in_tx(&mut conn, cid, name, &r)?;
    println!("deleted campaign `{name}`: {what}");
    Ok(())
}

fn run_archive(name: &str, db: &Path, to: &Path) -> anyhow::Result<()> {
    if to.exists() {
        return Err(InputError(format!(
            "--to {}: the file exists; archive into a new file",
            to.display()
        ))
        .into());
    }
    let mut conn = open_source(db)?;
    let cid = campaign_id(&conn, name)?;
    refuse_live(name, &removal(&conn, cid)?)?;
    let mut partial = to.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    let remove_partial = || {
        for suffix in ["", "-wal", "-shm"] {
            let mut p = partial.as_os_str().to_owned();
            p.push(suffix);
            let _ = std::fs::remove_file(PathBuf::from(p));
        }
    };
    remove_partial();
    let snapshot = match copy_to(&conn, cid, name, &partial) {
        Ok(s) => s,
        Err(e) => {
            remove_partial();
            return Err(e.context(format!("archiving `{name}` into {}", to.display())));
        }
    };
    // The copy is complete and its WAL folded back before it gets its name.
    if let Err(e) = fold_wal(&partial) {
        remove_partial();
        return Err(e.context(format!("archiving `{name}` into {}", to.display())));
    }
    std::fs::rename(&partial, to)
        .map_err(|e| anyhow::anyhow!("renaming {} to {}: {e}", partial.display(), to.display()))?;
    delete_in_tx(&mut conn, cid, name, &snapshot).map_err(|e| {
        e.context(format!(
            "campaign `{name}` was copied to {} but is still in {}",
            to.display(),
            db.display()
        ))
    })?;
    println!(
        "archived campaign `{name}` to {}: {} job(s) copied; removed from {}: {}",
        to.display(),
        snapshot.owned_jobs + snapshot.shared_jobs,
        db.display(),
        describe(&snapshot)
    );
    Ok(())
}

fn run_list(db: &Path, json: bool) -> anyhow::Result<()> {
    let conn = store::open_read_only(db).map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "--db {}: no database there (pass --db PATH)",
            db.display()
        ))),
        e => e.into(),
    })?;
    let campaigns = list(&conn)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&campaigns)?);
        return Ok(());
    }
    let now = store::now();
    let rows: Vec<Vec<String>> = campaigns
        .iter()
        .map(|c| {
            vec![
                c.name.clone(),
                c.jobs.to_string(),
                c.queued.to_string(),
                c.running.to_string(),
                c.done.to_string(),
                c.failed.to_string(),
                c.shared.to_string(),
                format!("{} ago", human_duration(now - c.updated_at)),
                c.description.clone().unwrap_or_default(),
            ]
        })
        .collect();
    print!(
        "{}",
        table(
            &[
                "name",
                "jobs",
                "queued",
                "running",
                "done",
                "failed",
                "shared",
                "updated",
                "description"
            ],
            &rows,
            &[false, true, true, true, true, true, true, true, false],
        )
    );
    Ok(())
}

/// Run `ribbon campaign`.
pub fn run(args: &CampaignArgs) -> anyhow::Result<()> {
    match &args.action {
        CampaignAction::List { db, json } => run_list(&db.db, *json),
        CampaignAction::Delete { name, db, yes } => run_delete(name, &db.db, *yes),
        CampaignAction::Archive { name, db, to } => run_archive(name, &db.db, to),
    }
}
