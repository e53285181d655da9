//! `method = "continuum"` end to end: a small sweep of strips through
//! `ribbon run` into a database, checked against the analysis called
//! directly, then `ribbon report` on it (fits of `alpha_c` and `lambda`,
//! none of the stresses, which the strip does not have).

use ribbon::lsa::{self, LsaSettings, StripSpec};

mod common;
use common::{run, write_sweep};

/// Twelve strips, 1/eps 2 .. 500 at h/W 0.001 and 0.002, and one that
/// buckles across its width: about a second.
const SWEEP: &str = r#"campaign = "strips"
[fixed]
method = "continuum"
[[ribbon]]
h_over_w = [0.001, 0.002]
width = 0.0254
tension = { logspace = [2e-6, 5e-4, 6] }
[[ribbon]]
h_over_w = 0.005
width = 0.0254
tension = 0.01
"#;

fn query(db: &std::path::Path, sql: &str) -> Vec<Vec<rusqlite::types::Value>> {
    let conn = rusqlite::Connection::open(db).unwrap();
    let mut stmt = conn.prepare(sql).unwrap();
    let n = stmt.column_count();
    stmt.query_map([], |r| (0..n).map(|i| r.get(i)).collect())
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

#[test]
fn a_continuum_sweep_expands_runs_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), "strips.toml", SWEEP);
    let db = dir.path().join("strips.sqlite");
    let (sweep, db_arg) = (sweep.to_str().unwrap(), db.to_str().unwrap());
    let plan = run(&["plan", sweep, "--workers", "2"], dir.path());
    assert_eq!(plan.code, 0, "{}", plan.stderr);
    assert!(plan.stdout.contains("13 jobs"), "{}", plan.stdout);
    let out = run(
        &["run", sweep, "--db", db_arg, "--workers", "2"],
        dir.path(),
    );
    assert_eq!(out.code, 0, "{}{}", out.stdout, out.stderr);

    use rusqlite::types::Value::{Integer, Null, Real, Text};
    let rows = query(
        &db,
        "SELECT j.h_over_w, j.tension, r.alpha_c, r.lambda_over_l_onset, r.phase, r.nodes, r.solves,
                r.lambda_over_l, r.r_wr_over_w, r.sigma_c_over_t, r.alpha_c_amplitude
           FROM results r JOIN jobs j ON j.id = r.job_id WHERE j.state = 'done' ORDER BY j.seq",
    );
    assert_eq!(rows.len(), 13);
    for row in &rows {
        let (Real(h), Real(t), Real(alpha_c), Real(lambda), Text(phase)) =
            (&row[0], &row[1], &row[2], &row[3], &row[4])
        else {
            panic!("{row:?}")
        };
        // The stored onset is the analysis of the same strip, called here.
        let spec = StripSpec {
            h_over_w: *h,
            tension: *t,
            poisson: 1.0 / 3.0,
            aspect: 0.457 / 0.0254,
        };
        let direct = lsa::onset(&spec, &LsaSettings::default()).unwrap();
        assert_eq!((*alpha_c, *lambda), (direct.alpha_c, direct.lambda_over_l));
        assert_eq!(phase, direct.phase);
        assert_eq!((&row[5], &row[6]), (&Integer(0), &Integer(0)));
        assert!(
            row[7..].iter().all(|v| *v == Null),
            "post-buckling values: {row:?}"
        );
    }
    assert_eq!(rows[12][4], Text("transverse".into()));
    let none = query(
        &db,
        "SELECT (SELECT count(*) FROM stress_points), (SELECT count(*) FROM samples),
                (SELECT count(*) FROM profiles)",
    );
    assert_eq!(none[0], vec![Integer(0), Integer(0), Integer(0)]);

    let rep = dir.path().join("rep");
    let out = run(
        &["report", "--db", db_arg, "--out", rep.to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(out.code, 0, "{}{}", out.stdout, out.stderr);
    let fits: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("fits.json")).unwrap()).unwrap();
    assert_eq!(fits["n_samples"], 13);
    let at_zero = |q: &str| {
        fits["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["quantity"] == q && r["lower_bound"] == 0.0)
            .unwrap_or_else(|| panic!("no {q} row"))
            .clone()
    };
    let longitudinal = fits["n_longitudinal"].as_u64().unwrap();
    assert!(longitudinal >= 10, "{fits}");
    for q in ["alpha_c", "lambda"] {
        assert_eq!(at_zero(q)["n"], longitudinal, "{q}");
        assert!(at_zero(q)["exponent"].as_f64().is_some(), "{q}");
    }
    for q in ["sigma_c", "sigma_res"] {
        assert_eq!(at_zero(q)["n"], 0, "{q}");
        assert!(at_zero(q)["exponent"].is_null(), "{q}");
    }
}
