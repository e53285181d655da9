//! `ribbon sql "QUERY"`: run one SQL statement on a read-only connection
//! (`SQLITE_OPEN_READ_ONLY` and `PRAGMA query_only`) and print the rows as
//! an aligned table, CSV or JSON.

use std::fmt::Write as _;

use rusqlite::types::ValueRef;
use rusqlite::Connection;

use super::{table, DbArg, InputError};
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
    let bad = |e: rusqlite::Error| anyhow::Error::new(InputError(format!("SQL error: {e}")));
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

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Format a result.
pub fn render(r: &QueryResult, format: Format) -> String {
    match format {
        Format::Table => {
            let rows: Vec<Vec<String>> = r
                .rows
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|c| match c {
                            Cell::Null => "NULL".to_string(),
                            Cell::Blob(b) => format!("<{} bytes>", b.len()),
                            c => plain(c),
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
                "({} row{})",
                r.rows.len(),
                if r.rows.len() == 1 { "" } else { "s" }
            );
            out
        }
        Format::Csv => {
            let mut out = String::new();
            let line = |cells: Vec<String>| cells.join(",") + "\r\n";
            out.push_str(&line(r.columns.iter().map(|c| csv_field(c)).collect()));
            for row in &r.rows {
                out.push_str(&line(row.iter().map(|c| csv_field(&plain(c))).collect()));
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

/// Run `ribbon sql`.
pub fn run(args: &SqlArgs) -> anyhow::Result<()> {
    let path = &args.db.db;
    let conn = store::open_read_only(path).map_err(|e| match e {
        StoreError::Missing(_) => anyhow::Error::new(InputError(format!(
            "no database at {} (pass --db PATH)",
            path.display()
        ))),
        e => e.into(),
    })?;
    let r = query(&conn, &args.query)?;
    print!("{}", render(&r, args.format));
    Ok(())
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
        let csv = render(&r, Format::Csv);
        assert_eq!(
            csv,
            "n,x,s,z,b\r\n1,0.1,\"a,\"\"b\"\"\",,0aff\r\n22,2.5,plain,,\r\n"
        );
        let json = render(&r, Format::Json);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v[0]["x"], 0.1);
        assert_eq!(v[0]["s"], "a,\"b\"");
        assert!(v[1]["z"].is_null());
        assert_eq!(v[0]["b"], "0aff");
        // Keys keep the column order.
        assert!(json.find("\"n\"").unwrap() < json.find("\"x\"").unwrap());
        let t = render(&r, Format::Table);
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
