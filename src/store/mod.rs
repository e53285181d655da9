//! The SQLite store: connection set-up, migrations, typed rows, typed reads.
//!
//! Every connection gets `busy_timeout` ([`BUSY_TIMEOUT`]), `foreign_keys = ON`
//! and `synchronous = NORMAL`; the database is in WAL mode, so readers never
//! block the writer and the writer never blocks readers. The schema lives in
//! `migrations/NNNN_*.sql`, embedded in the binary and applied in order by
//! `rusqlite_migration` (which keeps the schema version in `user_version`). A
//! database whose version is newer than this binary knows is refused.
//!
//! Writes from workers go through [`crate::queue`], which fences each one by
//! the job's lease token; this module only defines the rows and reads them.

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
    include_str!("../../migrations/0005_amplitude_units.sql"),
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

/// Why the store could not be opened or used.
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
    /// A read-only open of a database that is not (yet) at this schema version.
    #[error(
        "database {path} has schema version {found}, expected {supported}: it is not a ribbon database, or was made by an older ribbon (any writing command, e.g. `ribbon enqueue`, migrates it)"
    )]
    OlderSchema {
        /// The database file.
        path: PathBuf,
        /// Its `user_version`.
        found: usize,
        /// [`SCHEMA_VERSION`].
        supported: usize,
    },
    /// A read-only open of a file that does not exist.
    #[error("no database at {0}")]
    Missing(PathBuf),
    /// The schema migration failed.
    #[error("migrating database {path}: {source}")]
    Migration {
        /// The database file.
        path: PathBuf,
        /// What failed.
        source: rusqlite_migration::Error,
    },
    /// Any other SQLite error.
    #[error("database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A stored parameter or result that does not parse.
    #[error("database holds bad data: {0}")]
    Corrupt(String),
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

/// Open (creating if needed) a database for reading and writing, in WAL
/// mode, migrated to [`SCHEMA_VERSION`].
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
        StoreError::Migration {
            source: rusqlite_migration::Error::RusqliteError { err, .. },
            ..
        } => busy(err),
        _ => false,
    }
}

fn open_once(path: &Path) -> Result<Connection, StoreError> {
    let mut conn = Connection::open(path)?;
    configure(&conn)?;
    let found = schema_version(&conn)?;
    if found > SCHEMA_VERSION {
        return Err(StoreError::NewerSchema {
            path: path.to_path_buf(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") && !mode.eq_ignore_ascii_case("memory") {
        return Err(StoreError::Corrupt(format!(
            "could not switch {} to WAL mode (journal_mode is {mode})",
            path.display()
        )));
    }
    if found < SCHEMA_VERSION {
        // The write lock is taken up front, so two processes opening a new
        // database at once serialise; the loser of the race finds the schema
        // already at the latest version.
        conn.set_transaction_behavior(TransactionBehavior::Immediate);
        let migrated = migrations().to_latest(&mut conn);
        conn.set_transaction_behavior(TransactionBehavior::Deferred);
        if let Err(source) = migrated {
            if schema_version(&conn)? != SCHEMA_VERSION {
                return Err(StoreError::Migration {
                    path: path.to_path_buf(),
                    source,
                });
            }
        }
    }
    Ok(conn)
}

/// Open an existing database read-only (`SQLITE_OPEN_READ_ONLY` and
/// `PRAGMA query_only`): nothing done through this connection can change it.
pub fn open_read_only(path: &Path) -> Result<Connection, StoreError> {
    if !path.is_file() {
        return Err(StoreError::Missing(path.to_path_buf()));
    }
    let conn = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )?;
    conn.busy_timeout(BUSY_TIMEOUT)?;
    conn.pragma_update(None, "query_only", "ON")?;
    let found = schema_version(&conn)?;
    if found > SCHEMA_VERSION {
        return Err(StoreError::NewerSchema {
            path: path.to_path_buf(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    if found < SCHEMA_VERSION {
        return Err(StoreError::OlderSchema {
            path: path.to_path_buf(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    Ok(conn)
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
