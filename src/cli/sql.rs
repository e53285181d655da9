//! `ribbon sql "QUERY"`: run one SQL statement on a read-only connection
//! ([`store::open_read_only_with`]: no statement can create or change a
//! file, `VACUUM INTO` and `ATTACH` included) and print the rows as an
//! aligned table, CSV or JSON. `--campaign NAME` shadows the tables with
//! temporary views of that campaign's rows.

use std::fmt::Write as _;

use rusqlite::types::ValueRef;
use rusqlite::Connection;

use super::{table, DbArg, InputError};
use crate::report::text::csv_field;
use crate::store::{self, StoreError};

/// Output formats of `ribbon sql`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns (NULL shown as `NULL`, blobs as `<N bytes>`).
    Table,
    /// RFC 4180 CSV with a header line (NULL empty, blobs as hex).
    Csv,
    /// A JSON array of objects, keys in column order (blobs as hex strings).
    Json,
}

/// Arguments of `ribbon sql`.
#[derive(Debug, Clone, clap::Args)]
pub struct SqlArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// One SQL statement (read-only), e.g. "SELECT * FROM results_view".
    pub query: String,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Significant digits of floating-point values in table and CSV output,
    /// 1 to 17 [default: shortest exact form]; JSON keeps every digit.
    #[arg(long, value_name = "N")]
    pub precision: Option<usize>,
    /// Only this campaign's rows: the unqualified tables and views (jobs,
    /// results, results_view, samples, attempts, ...) become temporary views
    /// of its jobs (`main.jobs` still reads every row).
    #[arg(long, value_name = "NAME")]
    pub campaign: Option<String>,
}

/// Largest `--precision`: 17 significant digits print any `f64` exactly.
pub const MAX_PRECISION: usize = 17;

/// Hex digits of a job id (and of a lease token) as stored.
const ID_LEN: usize = 32;

/// How a table cell shows a stored id: its first 12 characters, as
/// `ribbon status` and the runner print them.
fn short_id(t: &str) -> Option<&str> {
    (t.len() == ID_LEN && t.bytes().all(|b| b.is_ascii_hexdigit()))
        .then(|| crate::runner::short_id(t))
}

/// One cell of a result.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// SQL NULL.
    Null,
    /// An integer.
    Integer(i64),
    /// A float.
    Real(f64),
    /// Text.
    Text(String),
    /// A blob.
    Blob(Vec<u8>),
}

/// A query's column names and rows.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryResult {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<Cell>>,
}

/// Run one statement. SQL errors (syntax, unknown table, an attempt to write)
/// are [`InputError`]s.
pub fn query(conn: &Connection, sql: &str) -> anyhow::Result<QueryResult> {
    let bad = |e: rusqlite::Error| {
        let msg = match e.sqlite_error_code() {
            Some(rusqlite::ErrorCode::AuthorizationForStatementDenied) => {
                "not allowed: `ribbon sql` attaches no database and changes no setting".to_string()
            }
            _ => store::sqlite_message(&e),
        };
        anyhow::Error::new(InputError(format!("SQL error: {msg}")))
    };
    let mut stmt = conn.prepare(sql).map_err(bad)?;
    let columns: Vec<String> = stmt.column_names().map(|s| s.to_string()).collect();
    let n = columns.len();
    let mut rows_iter = stmt.query([]).map_err(bad)?;
    let mut rows = Vec::new();
    while let Some(row) = rows_iter.next().map_err(bad)? {
        let mut cells = Vec::with_capacity(n);
        for i in 0..n {
            cells.push(match row.get_ref(i)? {
                ValueRef::Null => Cell::Null,
                ValueRef::Integer(v) => Cell::Integer(v),
                ValueRef::Real(v) => Cell::Real(v),
                ValueRef::Text(t) => Cell::Text(String::from_utf8_lossy(t).into_owned()),
                ValueRef::Blob(b) => Cell::Blob(b.to_vec()),
            });
        }
        rows.push(cells);
    }
    Ok(QueryResult { columns, rows })
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .fold(String::with_capacity(2 * b.len()), |mut s, x| {
            let _ = write!(s, "{x:02x}");
            s
        })
}

/// A float in shortest round-trip form that still reads as a float (`80.0`,
/// `0.1`, `1e-7`), as `serde_json` writes it.
fn real(v: f64) -> String {
    serde_json::Number::from_f64(v).map_or_else(|| v.to_string(), |n| n.to_string())
}

fn plain(c: &Cell) -> String {
    match c {
        Cell::Null => String::new(),
        Cell::Integer(v) => v.to_string(),
        Cell::Real(v) => real(*v),
        Cell::Text(t) => t.clone(),
        Cell::Blob(b) => hex(b),
    }
}

/// Format a result: reals with `precision` significant digits in table
/// and CSV output (`None`: shortest exact form), ids shortened in tables.
pub fn render(r: &QueryResult, format: Format, precision: Option<usize>) -> String {
    let text = |c: &Cell| match (c, precision) {
        (Cell::Real(v), Some(n)) => super::sig(*v, n),
        (c, _) => plain(c),
    };
    match format {
        Format::Table => {
            let mut shortened = false;
            let rows: Vec<Vec<String>> = r
                .rows
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|c| match c {
                            Cell::Null => "NULL".to_string(),
                            Cell::Blob(b) => format!("<{} bytes>", b.len()),
                            Cell::Text(t) => match short_id(t) {
                                Some(id) => {
                                    shortened = true;
                                    id.to_string()
                                }
                                None => t.clone(),
                            },
                            c => text(c),
                        })
                        .collect()
                })
                .collect();
            let right: Vec<bool> = (0..r.columns.len())
                .map(|i| {
                    r.rows
                        .iter()
                        .any(|row| matches!(row[i], Cell::Integer(_) | Cell::Real(_)))
                })
                .collect();
            let headers: Vec<&str> = r.columns.iter().map(String::as_str).collect();
            let mut out = table(&headers, &rows, &right);
            let _ = writeln!(
                out,
                "({} row{}{})",
                r.rows.len(),
                if r.rows.len() == 1 { "" } else { "s" },
                if shortened {
                    "; ids shortened to 12 characters, --format csv or json prints them whole"
                } else {
                    ""
                }
            );
            out
        }
        Format::Csv => {
            let mut out = String::new();
            let line = |cells: Vec<String>| cells.join(",") + "\r\n";
            out.push_str(&line(r.columns.iter().map(|c| csv_field(c)).collect()));
            for row in &r.rows {
                out.push_str(&line(row.iter().map(|c| csv_field(&text(c))).collect()));
            }
            out
        }
        Format::Json => {
            let mut out = String::from("[");
            for (k, row) in r.rows.iter().enumerate() {
                out.push_str(if k == 0 { "\n  {" } else { ",\n  {" });
                for (i, (name, cell)) in r.columns.iter().zip(row).enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    let v = match cell {
                        Cell::Null => serde_json::Value::Null,
                        Cell::Integer(v) => (*v).into(),
                        Cell::Real(v) => serde_json::Number::from_f64(*v)
                            .map_or(serde_json::Value::Null, serde_json::Value::Number),
                        Cell::Text(t) => t.clone().into(),
                        Cell::Blob(b) => hex(b).into(),
                    };
                    let _ = write!(out, "{}: {}", serde_json::Value::from(name.as_str()), v);
                }
                out.push('}');
            }
            out.push_str(if r.rows.is_empty() { "]\n" } else { "\n]\n" });
            out
        }
    }
}

/// Tables and views that `--campaign` narrows to the campaign's rows, with
/// the condition on each (`{cid}` is the campaign's id, `{jobs}` its jobs).
const CAMPAIGN_VIEWS: &[(&str, &str)] = &[
    ("campaigns", "id = {cid}"),
    ("campaign_jobs", "campaign_id = {cid}"),
    (
        "jobs",
        "seq IN (SELECT job_seq FROM main.campaign_jobs WHERE campaign_id = {cid})",
    ),
    ("attempts", "job_id IN {jobs}"),
    ("samples", "job_id IN {jobs}"),
    ("results", "job_id IN {jobs}"),
    ("stress_points", "job_id IN {jobs}"),
    ("profiles", "job_id IN {jobs}"),
    ("checkpoints", "job_id IN {jobs}"),
    ("results_view", "job_id IN {jobs}"),
    ("slurm_submissions", "campaign_id = {cid}"),
    (
        "slurm_tasks",
        "submission_id IN (SELECT id FROM main.slurm_submissions WHERE campaign_id = {cid})",
    ),
    ("slurm_task_jobs", "job_id IN {jobs}"),
    (
        "shards",
        "campaign = (SELECT name FROM main.campaigns WHERE id = {cid})",
    ),
    ("shard_jobs", "job_id IN {jobs}"),
];

/// Define the temporary views of `--campaign`: each table of
/// [`CAMPAIGN_VIEWS`] the database has gets a view of the same name in
/// `temp`, which unqualified names resolve to first. `Ok(false)` when the
/// campaign does not exist.
fn campaign_views(conn: &Connection, name: &str) -> rusqlite::Result<bool> {
    use rusqlite::OptionalExtension;
    let Some(cid) = conn
        .query_row(
            "SELECT id FROM main.campaigns WHERE name = ?1",
            [name],
            |r| r.get::<_, i64>(0),
        )
        .optional()?
    else {
        return Ok(false);
    };
    let jobs = format!(
        "(SELECT id FROM main.jobs WHERE seq IN (SELECT job_seq FROM main.campaign_jobs WHERE campaign_id = {cid}))"
    );
    for (table, condition) in CAMPAIGN_VIEWS {
        let exists: bool = conn.query_row(
            "SELECT count(*) > 0 FROM main.sqlite_master WHERE name = ?1",
            [table],
            |r| r.get(0),
        )?;
        if exists {
            let condition = condition
                .replace("{cid}", &cid.to_string())
                .replace("{jobs}", &jobs);
            conn.execute_batch(&format!(
                "CREATE TEMP VIEW {table} AS SELECT * FROM main.{table} WHERE {condition}"
            ))?;
        }
    }
    Ok(true)
}

/// Run `ribbon sql`.
pub fn run(args: &SqlArgs) -> anyhow::Result<()> {
    if let Some(n) = args.precision {
        if !(1..=MAX_PRECISION).contains(&n) {
            return Err(InputError(format!(
                "invalid value for --precision: expected significant digits in 1..={MAX_PRECISION}, got {n}"
            ))
            .into());
        }
    }
    let path = &args.db.db;
    let mut found = true;
    let conn = store::open_read_only_with(path, |c| match &args.campaign {
        Some(name) => campaign_views(c, name).map(|f| found = f),
        None => Ok(()),
    })
    .map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "no database at {} (pass --db PATH)",
            path.display()
        ))),
        e => e.into(),
    })?;
    if !found {
        let name = args.campaign.as_deref().unwrap_or_default();
        return Err(InputError(format!(
            "--campaign: no campaign named `{name}` in {} ({})",
            path.display(),
            known_campaigns(&conn)
        ))
        .into());
    }
    let r = query(&conn, &args.query)?;
    print!("{}", render(&r, args.format, args.precision));
    Ok(())
}

/// The campaigns a database holds, for an error message.
fn known_campaigns(conn: &Connection) -> String {
    let names: Vec<String> = conn
        .prepare("SELECT name FROM main.campaigns ORDER BY name")
        .and_then(|mut s| s.query_map([], |r| r.get(0))?.collect())
        .unwrap_or_default();
    if names.is_empty() {
        "it has none".to_string()
    } else {
        format!("it has {}", names.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> QueryResult {
        let conn = Connection::open_in_memory().unwrap();
        query(
            &conn,
            "SELECT 1 AS n, 0.1 AS x, 'a,\"b\"' AS s, NULL AS z, x'0aff' AS b
             UNION ALL SELECT 22, 2.5, 'plain', NULL, x''",
        )
        .unwrap()
    }

    #[test]
    fn formats() {
        let r = sample();
        assert_eq!(r.columns, vec!["n", "x", "s", "z", "b"]);
        let csv = render(&r, Format::Csv, None);
        assert_eq!(
            csv,
            "n,x,s,z,b\r\n1,0.1,\"a,\"\"b\"\"\",,0aff\r\n22,2.5,plain,,\r\n"
        );
        let json = render(&r, Format::Json, None);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v[0]["x"], 0.1);
        assert_eq!(v[0]["s"], "a,\"b\"");
        assert!(v[1]["z"].is_null());
        assert_eq!(v[0]["b"], "0aff");
        // Keys keep the column order.
        assert!(json.find("\"n\"").unwrap() < json.find("\"x\"").unwrap());
        let t = render(&r, Format::Table, None);
        assert!(t.contains("NULL") && t.contains("<2 bytes>") && t.ends_with("(2 rows)\n"));
    }

    #[test]
    fn sql_errors_are_input_errors() {
        let conn = Connection::open_in_memory().unwrap();
        let e = query(&conn, "SELEC 1").unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2);
        let e = query(&conn, "SELECT 1; SELECT 2").unwrap_err();
        assert_eq!(super::super::exit_code(&e), 2, "{e}");
    }
}
