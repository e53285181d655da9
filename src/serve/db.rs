//! Read-only connections for the dashboard, reused across requests and run
//! on tokio's blocking pool.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use rusqlite::Connection;

use super::ApiError;
use crate::store;

/// Idle connections kept for reuse (the blocking pool runs at most four).
const KEEP: usize = 4;

/// The database, opened read-only on demand.
pub struct Db {
    path: PathBuf,
    idle: Mutex<Vec<Connection>>,
}

impl Db {
    /// Connections to `path` (opened on first use).
    pub fn new(path: PathBuf) -> Self {
        Db {
            path,
            idle: Mutex::new(Vec::new()),
        }
    }

    /// The database file.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// Run `f` on a read-only connection, off the async threads. Every
    /// statement `f` runs is its own short read (no transaction is left
    /// open), so a running campaign's writer is never held up.
    pub async fn read<T, F>(self: &Arc<Self>, f: F) -> Result<T, ApiError>
    where
        T: Send + 'static,
        F: FnOnce(&Connection) -> Result<T, ApiError> + Send + 'static,
    {
        let db = self.clone();
        tokio::task::spawn_blocking(move || {
            let conn = db.take()?;
            let out = f(&conn);
            if conn.is_autocommit() {
                db.give(conn);
            }
            out
        })
        .await
        .map_err(|e| ApiError::internal(format!("database task failed: {e}")))?
    }

    fn take(&self) -> Result<Connection, ApiError> {
        let pooled = self.idle.lock().ok().and_then(|mut v| v.pop());
        match pooled {
            Some(c) => Ok(c),
            None => store::open_read_only_live(&self.path)
                .map_err(|e| ApiError::internal(format!("opening the database: {e}"))),
        }
    }

    fn give(&self, conn: Connection) {
        if let Ok(mut v) = self.idle.lock() {
            if v.len() < KEEP {
                v.push(conn);
            }
        }
    }
}
