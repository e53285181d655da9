//! The SQLite store: connection set-up, migrations, typed rows, typed reads.
//!
//! Every connection gets `busy_timeout` ([`BUSY_TIMEOUT`]), `foreign_keys = ON`
//! and `synchronous = NORMAL`; the database is in WAL mode, so readers never
//! block the writer and the writer never blocks readers. The schema lives in
//! `migrations/NNNN_*.sql`, embedded in the binary and applied in order by
//! `rusqlite_migration` (which keeps the schema version in `user_version`). A
//! database whose version is newer than this binary knows is refused, and so
//! is any file that is not ribbon's (see [`APPLICATION_ID`]), untouched.
//!
//! Writes from workers go through [`crate::queue`], which fences each one by
//! the job's lease token; this module only defines the rows and reads them.

pub mod checkpoint;
mod rows;

use std::path::{Path, PathBuf};
use std::time::Duration;

use rusqlite::{Connection, OpenFlags, TransactionBehavior};
use rusqlite_migration::{Migrations, M};

pub use rows::*;

/// The migrations, in order; the schema version is their count.
pub const MIGRATIONS: &[&str] = &[
    include_str!("../../migrations/0001_initial.sql"),
    include_str!("../../migrations/0002_interrupted_and_step_columns.sql"),
    include_str!("../../migrations/0003_slurm_shards.sql"),
    include_str!("../../migrations/0004_amplitude_units.sql"),
    include_str!("../../migrations/0005_failure_class.sql"),
    include_str!("../../migrations/0006_stress_onset_ratio.sql"),
];

/// Schema version this binary writes and reads.
pub const SCHEMA_VERSION: usize = MIGRATIONS.len();

/// How long a connection waits for a lock before giving up with SQLITE_BUSY.
pub const BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// Default database file name.
pub const DEFAULT_DB: &str = "ribbon.sqlite";

fn migrations() -> Migrations<'static> {
    Migrations::new(MIGRATIONS.iter().map(|sql| M::up(sql)).collect())
}

/// The application id ribbon writes into its databases (`PRAGMA
/// application_id`, bytes 68..72 of the file header): "RIBN". A database is
/// ribbon's only if it says so, so a foreign file passed as `--db` is
/// refused before anything touches it.
pub const APPLICATION_ID: i32 = 0x5249_424E;

/// Tables migration 0001 creates: a database written before the
/// application id existed (schema 1 to 3, application id 0) is recognised
/// by having every one of them, and gets the id when a writer next opens it.
const LEGACY_TABLES: &[&str] = &[
    "campaigns",
    "jobs",
    "campaign_jobs",
    "attempts",
    "samples",
    "results",
    "stress_points",
    "profiles",
    "checkpoints",
];

/// Why the store could not be opened or used. Each variant is one line
/// with no error source behind it, so `{:#}` prints the cause once.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database was written by a newer `ribbon`.
    #[error(
        "database {path} has schema version {found}, newer than this ribbon binary supports ({supported}); use a newer ribbon or another --db"
    )]
    NewerSchema {
        /// The database file.
        path: PathBuf,
        /// Its `user_version`.
        found: usize,
        /// [`SCHEMA_VERSION`].
        supported: usize,
    },
    /// A read-only open of a ribbon database not yet at this schema version.
    #[error(
        "database {path} has schema version {found}, expected {supported}: it was made by an older ribbon (any writing command, e.g. `ribbon enqueue`, migrates it)"
    )]
    OlderSchema {
        /// The database file.
        path: PathBuf,
        /// Its `user_version`.
        found: usize,
        /// [`SCHEMA_VERSION`].
        supported: usize,
    },
    /// A file that is not a ribbon database (another program's SQLite
    /// database, or not SQLite at all). Nothing was written to it.
    #[error("{} is not a ribbon database: {reason}; it was left untouched (pass another --db)", path.display())]
    NotRibbon {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        reason: String,
    },
    /// A read-only open of a file that does not exist.
    #[error("no database at {}", .0.display())]
    Missing(PathBuf),
    /// The file could not be opened or read (permissions, I/O).
    #[error("cannot open database {}: {cause}", path.display())]
    Open {
        /// The database file.
        path: PathBuf,
        /// What failed.
        cause: String,
    },
    /// The schema migration failed.
    #[error("migrating database {}: {error}", path.display())]
    Migration {
        /// The database file.
        path: PathBuf,
        /// What failed.
        error: rusqlite_migration::Error,
    },
    /// Any other SQLite error.
    #[error("database: {}", sqlite_message(.0))]
    Sqlite(rusqlite::Error),
    /// A stored parameter or result that does not parse.
    #[error("database holds bad data: {0}")]
    Corrupt(String),
}

impl From<rusqlite::Error> for StoreError {
    fn from(e: rusqlite::Error) -> Self {
        StoreError::Sqlite(e)
    }
}

/// SQLite's message for an error, once (rusqlite's `Display` and its
/// source repeat it).
pub fn sqlite_message(e: &rusqlite::Error) -> String {
    match e {
        rusqlite::Error::SqliteFailure(_, Some(msg)) => msg.clone(),
        rusqlite::Error::SqliteFailure(code, None) => code.to_string(),
        e => e.to_string(),
    }
}

/// Set the per-connection pragmas every connection needs.
pub fn configure(conn: &Connection) -> Result<(), StoreError> {
    conn.busy_timeout(BUSY_TIMEOUT)?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    conn.pragma_update(None, "synchronous", "NORMAL")?;
    Ok(())
}

/// The schema version recorded in a database (`PRAGMA user_version`).
pub fn schema_version(conn: &Connection) -> Result<usize, StoreError> {
    let v: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    usize::try_from(v).map_err(|_| StoreError::Corrupt(format!("negative user_version {v}")))
}

/// What is at a database path.
enum Found {
    /// No file: a writer creates it.
    Missing,
    /// An SQLite database with no tables and no ids (or an empty file): a
    /// writer makes it ribbon's.
    Empty,
    /// A ribbon database at this schema version (it may lack the
    /// application id, if written before it existed).
    Ribbon { version: usize },
}

/// Look at `path` without changing a byte: the SQLite header, then (on a
/// read-only connection, returned for reuse) the application id, the
/// schema version and the tables. Foreign files are [`StoreError::NotRibbon`],
/// schemas newer than this binary [`StoreError::NewerSchema`].
fn inspect(path: &Path, snapshot: Snapshot) -> Result<(Found, Option<Connection>), StoreError> {
    let io = |e: std::io::Error| StoreError::Open {
        path: path.to_path_buf(),
        cause: e.to_string(),
    };
    let not_ribbon = |reason: String| StoreError::NotRibbon {
        path: path.to_path_buf(),
        reason,
    };
    let meta = match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Found::Missing, None)),
        other => other.map_err(io)?,
    };
    if meta.is_dir() {
        return Err(not_ribbon("it is a directory".into()));
    }
    if meta.len() == 0 {
        return Ok((Found::Empty, None));
    }
    let mut header = [0u8; 100];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(io)?;
        let mut n = 0;
        while n < header.len() {
            match f.read(&mut header[n..]).map_err(io)? {
                0 => break,
                k => n += k,
            }
        }
        n
    };
    if n < header.len() || &header[..16] != b"SQLite format 3\0" {
        return Err(not_ribbon("not an SQLite database file".into()));
    }
    let conn = connect_read_only(path, header[18] == 2 && snapshot == Snapshot::Allowed)?;
    let found = identify(&conn).map_err(|e| match e {
        rusqlite::Error::SqliteFailure(f, _) if f.code == rusqlite::ErrorCode::NotADatabase => {
            not_ribbon(format!("SQLite cannot read it ({})", sqlite_message(&e)))
        }
        e => open_error(path, e),
    })?;
    let (app, version, tables) = found;
    let newer = |found: usize| StoreError::NewerSchema {
        path: path.to_path_buf(),
        found,
        supported: SCHEMA_VERSION,
    };
    let found = if app == APPLICATION_ID {
        if version > SCHEMA_VERSION {
            return Err(newer(version));
        }
        Found::Ribbon { version }
    } else if app != 0 {
        return Err(not_ribbon(format!(
            "its application id is {app:#010x}, not ribbon's {APPLICATION_ID:#010x}"
        )));
    } else if tables.is_empty() && version == 0 {
        Found::Empty
    } else if version > 0 && LEGACY_TABLES.iter().all(|t| tables.iter().any(|x| x == t)) {
        if version > SCHEMA_VERSION {
            return Err(newer(version));
        }
        Found::Ribbon { version }
    } else {
        let shown: Vec<&str> = tables.iter().take(5).map(String::as_str).collect();
        let more = if tables.len() > 5 { ", ..." } else { "" };
        return Err(not_ribbon(if tables.is_empty() {
            format!("it has user_version {version} but no tables and no ribbon application id")
        } else {
            format!(
                "it has no ribbon application id, and its tables ({}{more}) are not ribbon's",
                shown.join(", ")
            )
        }));
    };
    Ok((found, Some(conn)))
}

/// Application id, schema version and table names of a database.
fn identify(conn: &Connection) -> rusqlite::Result<(i32, usize, Vec<String>)> {
    let app: i32 = conn.query_row("PRAGMA application_id", [], |r| r.get(0))?;
    let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    let mut stmt = conn
        .prepare("SELECT name FROM sqlite_master WHERE type IN ('table', 'view') ORDER BY name")?;
    let tables = stmt
        .query_map([], |r| r.get(0))?
        .collect::<rusqlite::Result<Vec<String>>>()?;
    Ok((app, usize::try_from(version).unwrap_or(usize::MAX), tables))
}

/// A failure to open or read `path`, as one line naming it. A WAL database
/// whose `-shm` index cannot be created (a read-only directory) says so.
fn open_error(path: &Path, e: rusqlite::Error) -> StoreError {
    let mut cause = sqlite_message(&e);
    let code = e.sqlite_error_code();
    if matches!(
        code,
        Some(rusqlite::ErrorCode::ReadOnly | rusqlite::ErrorCode::CannotOpen)
    ) && wal_pending(path)
    {
        cause = format!(
            "{cause} (its write-ahead log {} needs an index file beside it, which cannot be created here: checkpoint it with `PRAGMA wal_checkpoint(TRUNCATE)` where the directory is writable, or copy the files elsewhere)",
            sidecar(path, "-wal").display()
        );
    }
    StoreError::Open {
        path: path.to_path_buf(),
        cause,
    }
}

/// `path` with `suffix` appended (`-wal`, `-shm`).
fn sidecar(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Whether `path` has a non-empty write-ahead log beside it.
fn wal_pending(path: &Path) -> bool {
    std::fs::metadata(sidecar(path, "-wal")).is_ok_and(|m| m.len() > 0)
}

/// Whether a read-only connection may be an `immutable` snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Snapshot {
    /// Yes, when no writer has the database open: right for one-shot
    /// readers (`status`, `sql`), which then create no file.
    Allowed,
    /// No: the connection outlives the moment (a pooled dashboard
    /// connection) and must see what a writer started later commits.
    Never,
}

/// A read-only connection that creates no file. A WAL database with no
/// pending log (no writer has it open) is opened `immutable` when `wal` is
/// set: SQLite then needs no `-shm` index, so nothing is created beside it
/// and a read-only directory works. Otherwise the log is read through the
/// index. An immutable connection never sees later writes.
fn connect_read_only(path: &Path, wal: bool) -> Result<Connection, StoreError> {
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_URI
        | OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let immutable = wal && !wal_pending(path);
    let conn = if immutable {
        let abs = std::path::absolute(path).map_err(|e| StoreError::Open {
            path: path.to_path_buf(),
            cause: e.to_string(),
        })?;
        Connection::open_with_flags(format!("{}?immutable=1", file_uri(&abs)), flags)
    } else {
        Connection::open_with_flags(path, flags & !OpenFlags::SQLITE_OPEN_URI)
    }
    .map_err(|e| open_error(path, e))?;
    conn.busy_timeout(BUSY_TIMEOUT)?;
    Ok(conn)
}

/// `file:` URI of an absolute path, every byte outside `A-Z a-z 0-9 - . _ ~ /`
/// percent-encoded.
fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file:");
    for &b in path.as_os_str().as_encoded_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// Open (creating if needed) a database for reading and writing, in WAL
/// mode, migrated to [`SCHEMA_VERSION`], with ribbon's application id.
/// A file that is not a ribbon database (see [`APPLICATION_ID`]) is refused
/// before it is opened for writing, so not a byte of it changes.
///
/// Several processes may open a new database at once. SQLite answers some
/// lock conflicts of that first moment (switching a fresh file to WAL, racing
/// migrations) with SQLITE_BUSY at once, without waiting for `busy_timeout`,
/// so the set-up is retried a few times before giving up.
pub fn open(path: &Path) -> Result<Connection, StoreError> {
    let mut attempt = 0u64;
    loop {
        match open_once(path) {
            Err(e) if attempt < 20 && is_busy(&e) => {
                attempt += 1;
                std::thread::sleep(Duration::from_millis(10 * attempt));
            }
            other => return other,
        }
    }
}

/// SQLITE_BUSY or SQLITE_LOCKED, directly or inside a migration error.
fn is_busy(e: &StoreError) -> bool {
    let busy = |e: &rusqlite::Error| {
        matches!(
            e.sqlite_error_code(),
            Some(rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked)
        )
    };
    match e {
        StoreError::Sqlite(e) => busy(e),
        StoreError::Open { cause, .. } => cause.contains("database is locked"),
        StoreError::Migration {
            error: rusqlite_migration::Error::RusqliteError { err, .. },
            ..
        } => busy(err),
        _ => false,
    }
}

fn open_once(path: &Path) -> Result<Connection, StoreError> {
    drop(inspect(path, Snapshot::Allowed)?);
    let mut conn = Connection::open(path).map_err(|e| open_error(path, e))?;
    configure(&conn).map_err(|e| match e {
        StoreError::Sqlite(e) => open_error(path, e),
        e => e,
    })?;
    let found = schema_version(&conn)?;
    if found > SCHEMA_VERSION {
        return Err(StoreError::NewerSchema {
            path: path.to_path_buf(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    let mode: String = conn
        .query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))
        .map_err(|e| open_error(path, e))?;
    if !mode.eq_ignore_ascii_case("wal") && !mode.eq_ignore_ascii_case("memory") {
        return Err(StoreError::Open {
            path: path.to_path_buf(),
            cause: format!("could not switch it to WAL mode (journal_mode is {mode})"),
        });
    }
    if found < SCHEMA_VERSION {
        // The write lock is taken up front, so two processes opening a new
        // database at once serialise; the loser of the race finds the schema
        // already at the latest version.
        conn.set_transaction_behavior(TransactionBehavior::Immediate);
        let migrated = migrations().to_latest(&mut conn);
        conn.set_transaction_behavior(TransactionBehavior::Deferred);
        if let Err(error) = migrated {
            if schema_version(&conn)? != SCHEMA_VERSION {
                return Err(StoreError::Migration {
                    path: path.to_path_buf(),
                    error,
                });
            }
        }
    }
    let app: i32 = conn.query_row("PRAGMA application_id", [], |r| r.get(0))?;
    if app != APPLICATION_ID {
        conn.pragma_update(None, "application_id", APPLICATION_ID)?;
    }
    Ok(conn)
}

/// Open an existing ribbon database read-only: nothing done through this
/// connection can create or change a file (see [`open_read_only_with`]).
pub fn open_read_only(path: &Path) -> Result<Connection, StoreError> {
    open_read_only_with(path, |_| Ok(()))
}

/// [`open_read_only`] for a connection kept open while campaigns may run
/// (the dashboard's pool): never an `immutable` snapshot, so it sees every
/// later commit. In a directory where SQLite cannot create the WAL index
/// (read-only, and no writer has the database open), the snapshot is all
/// there is, and that is what it returns.
pub fn open_read_only_live(path: &Path) -> Result<Connection, StoreError> {
    open_read_only_inner(path, Snapshot::Never, |_| Ok(()))
        .or_else(|_| open_read_only_with(path, |_| Ok(())))
}

/// [`open_read_only`], running `setup` (e.g. defining temporary views)
/// before the connection is locked down: `SQLITE_OPEN_READ_ONLY` (and
/// `immutable` when no writer has the database open), `PRAGMA query_only`,
/// temporary storage in memory and no attached databases (`ATTACH` and
/// `VACUUM INTO` could otherwise create files).
pub fn open_read_only_with(
    path: &Path,
    setup: impl FnOnce(&Connection) -> rusqlite::Result<()>,
) -> Result<Connection, StoreError> {
    open_read_only_inner(path, Snapshot::Allowed, setup)
}

fn open_read_only_inner(
    path: &Path,
    snapshot: Snapshot,
    setup: impl FnOnce(&Connection) -> rusqlite::Result<()>,
) -> Result<Connection, StoreError> {
    let (found, conn) = inspect(path, snapshot)?;
    let conn = match (found, conn) {
        (Found::Missing, _) => return Err(StoreError::Missing(path.to_path_buf())),
        (Found::Ribbon { version }, Some(conn)) if version == SCHEMA_VERSION => conn,
        (Found::Ribbon { version }, _) => {
            return Err(StoreError::OlderSchema {
                path: path.to_path_buf(),
                found: version,
                supported: SCHEMA_VERSION,
            })
        }
        (Found::Empty, _) => {
            return Err(StoreError::NotRibbon {
                path: path.to_path_buf(),
                reason:
                    "it is empty (no tables yet: `ribbon enqueue SWEEP --db PATH` creates them)"
                        .into(),
            })
        }
    };
    conn.pragma_update(None, "temp_store", "MEMORY")?;
    conn.set_limit(rusqlite::limits::Limit::SQLITE_LIMIT_ATTACHED, 0)?;
    setup(&conn)?;
    conn.pragma_update(None, "query_only", "ON")?;
    let mut conn = conn;
    conn.authorizer(Some(read_only_authorizer))?;
    Ok(conn)
}

/// Pragmas a read-only connection may run with an argument: they only
/// read (`PRAGMA table_info(jobs)`). Any other pragma given a value would
/// change the connection (`query_only`, `temp_store`, ...), so it is denied.
const READING_PRAGMAS: &[&str] = &[
    "table_info",
    "table_xinfo",
    "table_list",
    "index_info",
    "index_xinfo",
    "index_list",
    "foreign_key_list",
    "foreign_key_check",
    "integrity_check",
    "quick_check",
    "pragma_list",
    "function_list",
    "collation_list",
    "module_list",
];

/// The authorizer of read-only connections: no attaching or detaching
/// (files), no pragma settings (`query_only = OFF`, `temp_store = FILE`,
/// ...). Writes to the database itself are refused by the read-only
/// connection and `query_only`, with SQLite's own message.
fn read_only_authorizer(ctx: rusqlite::hooks::AuthContext<'_>) -> rusqlite::hooks::Authorization {
    use rusqlite::hooks::{AuthAction as A, Authorization};
    match ctx.action {
        A::Attach { .. } | A::Detach { .. } => Authorization::Deny,
        A::Pragma {
            pragma_name,
            pragma_value: Some(_),
        } if !READING_PRAGMAS.contains(&pragma_name.to_ascii_lowercase().as_str()) => {
            Authorization::Deny
        }
        _ => Authorization::Allow,
    }
}

/// Record how a failed job's method failed, in `jobs.failure_class`: the
/// class word of the solver's failure (`diverged`, `nan`, `stalled`,
/// `factorization_failed`), or `None` when the failure was not the method's.
/// The runner calls it right after `queue::fail`, so the column holds the
/// enum's word, not one read back from the message. Only a job in state
/// `failed` is changed; returns whether it was.
pub fn record_failure_class(
    conn: &Connection,
    job_id: &str,
    class: Option<&str>,
) -> Result<bool, StoreError> {
    let n = conn.execute(
        "UPDATE jobs SET failure_class = ?2 WHERE id = ?1 AND state = 'failed'",
        rusqlite::params![job_id, class],
    )?;
    Ok(n > 0)
}

/// Current time in unix seconds.
pub fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// A unix time as an ISO 8601 UTC string (`2026-12-14T16:58:25Z`).
pub fn iso8601(unix_s: f64) -> String {
    let secs = unix_s.floor() as i64;
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        (sod / 60) % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests;
