//! The stability study as text: its tables (printed and in the page),
//! `stability.csv` and the section of `report.html`.

use std::fmt::Write as _;

use super::{StabilityStudy, StudyRow};
use crate::report::html::figure_html;
use crate::report::plot::FigureFile;
use crate::report::text::{csv_field, esc, num_or, opt, pct};
use crate::report::ReportError;

fn outcome(r: &StudyRow) -> String {
    match (&r.failure_class, r.state.as_str()) {
        (Some(c), _) => format!("failed: {c}"),
        (None, s) => s.to_string(),
    }
}

/// A table: its title, header and rows, as printed and in the HTML page.
pub struct Table {
    pub title: &'static str,
    pub head: Vec<&'static str>,
    pub rows: Vec<Vec<String>>,
}

/// The study's tables.
pub fn tables(s: &StabilityStudy) -> Vec<Table> {
    vec![
        explicit_table(s),
        implicit_table(s),
        newton_table(s),
        thin_table(s),
        angles_table(s),
    ]
}

/// The explicit probes.
fn explicit_table(s: &StabilityStudy) -> Table {
    Table {
        title: "Explicit integrator: largest stable step (probes)",
        head: vec![
            "nodes",
            "h/W",
            "T",
            "jitter",
            "spacing/W",
            "min angle",
            "dt measured",
            "dt estimate",
            "ratio",
            "outcome",
        ],
        rows: s
            .explicit
            .iter()
            .map(|r| {
                vec![
                    r.nodes.to_string(),
                    r.h_over_w.to_string(),
                    r.tension.to_string(),
                    num_or(r.mesh_jitter, 2, "-"),
                    num_or(r.spacing, 4, "-"),
                    num_or(r.min_angle_deg, 1, "-"),
                    num_or(r.dt_measured, 5, "-"),
                    num_or(r.dt_estimate, 5, "-"),
                    num_or(r.dt_ratio, 3, "-"),
                    outcome(r),
                ]
            })
            .collect(),
    }
}

/// The implicit jobs.
fn implicit_table(s: &StabilityStudy) -> Table {
    Table {
        title: "Implicit integrator against its time step",
        head: vec![
            "nodes",
            "h/W",
            "dt",
            "mean dt",
            "time steps",
            "Newton/step",
            "alpha_c(amp)",
            "alpha_c(qs)",
            "error",
            "outcome",
        ],
        rows: s
            .implicit
            .iter()
            .map(|r| {
                vec![
                    r.nodes.to_string(),
                    r.h_over_w.to_string(),
                    num_or(r.time_step, 1, "-"),
                    num_or(r.mean_time_step, 1, "-"),
                    opt(r.time_steps, |x| x.to_string()),
                    num_or(r.newton_per_step, 2, "-"),
                    num_or(r.alpha_c, 3, "-"),
                    num_or(r.alpha_c_reference, 3, "-"),
                    pct(r.alpha_c_rel_error, 2, true),
                    outcome(r),
                ]
            })
            .collect(),
    }
}

/// The quasi-static jobs with and without the line search.
fn newton_table(s: &StabilityStudy) -> Table {
    Table {
        title: "Newton with and without the line search against the twist step",
        head: vec![
            "nodes",
            "h/W",
            "line search",
            "alpha_step",
            "steps",
            "Newton max",
            "Newton/step",
            "regularised",
            "alpha_c",
            "error",
            "outcome",
        ],
        rows: s
            .newton
            .iter()
            .map(|r| {
                vec![
                    r.nodes.to_string(),
                    r.h_over_w.to_string(),
                    if r.line_search { "on" } else { "off" }.into(),
                    r.alpha_step.to_string(),
                    r.steps.to_string(),
                    opt(r.newton_max, |x| x.to_string()),
                    num_or(r.newton_per_step, 2, "-"),
                    opt(r.regularized, |x| x.to_string()),
                    num_or(r.alpha_c, 3, "-"),
                    pct(r.alpha_c_rel_error, 2, true),
                    outcome(r),
                ]
            })
            .collect(),
    }
}

/// The thin limit.
fn thin_table(s: &StabilityStudy) -> Table {
    Table {
        title: "The thin limit",
        head: vec![
            "series",
            "nodes",
            "h/W",
            "1/eps",
            "steps",
            "Newton",
            "Newton max",
            "regularised",
            "lambda_min(0)",
            "lambda_max",
            "condition",
            "alpha_c",
            "outcome",
        ],
        rows: s
            .thin
            .iter()
            .map(|r| {
                vec![
                    r.series.clone().unwrap_or_default(),
                    r.nodes.to_string(),
                    r.h_over_w.to_string(),
                    num_or(Some(r.inv_eps), 1, "-"),
                    r.steps.to_string(),
                    opt(r.newton_total, |x| x.to_string()),
                    opt(r.newton_max, |x| x.to_string()),
                    opt(r.regularized, |x| x.to_string()),
                    num_or(r.lambda_min_0, 3, "-"),
                    num_or(r.lambda_max, 3, "-"),
                    num_or(r.condition, 3, "-"),
                    num_or(r.alpha_c, 3, "-"),
                    outcome(r),
                ]
            })
            .collect(),
    }
}

/// The jittered meshes.
fn angles_table(s: &StabilityStudy) -> Table {
    Table {
        title: "Meshes with poor minimum angles",
        head: vec![
            "nodes",
            "h/W",
            "jitter",
            "min angle",
            "steps",
            "Newton max",
            "regularised",
            "alpha_c",
            "alpha_c(0)",
            "error",
            "outcome",
        ],
        rows: s
            .angles
            .iter()
            .map(|r| {
                vec![
                    r.nodes.to_string(),
                    r.h_over_w.to_string(),
                    num_or(r.mesh_jitter, 2, "-"),
                    num_or(r.min_angle_deg, 1, "-"),
                    r.steps.to_string(),
                    opt(r.newton_max, |x| x.to_string()),
                    opt(r.regularized, |x| x.to_string()),
                    num_or(r.alpha_c, 3, "-"),
                    num_or(r.alpha_c_reference, 3, "-"),
                    pct(r.alpha_c_rel_error, 2, true),
                    outcome(r),
                ]
            })
            .collect(),
    }
}

/// `stability.csv`: one row per job and study, every [`StudyRow`] field.
pub fn csv(s: &StabilityStudy) -> String {
    let mut out = String::new();
    let mut header: Option<Vec<String>> = None;
    for r in s.rows() {
        let v = serde_json::to_value(r).unwrap_or_default();
        let Some(obj) = v.as_object() else { continue };
        if header.is_none() {
            let h: Vec<String> = obj.keys().cloned().collect();
            out.push_str(&h.join(","));
            out.push('\n');
            header = Some(h);
        }
        let cells: Vec<String> = header
            .iter()
            .flatten()
            .map(|k| match &obj[k] {
                serde_json::Value::Null => String::new(),
                serde_json::Value::String(s) => csv_field(s),
                other => other.to_string(),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// The study's section of `report.html`: the tables and figures (PNG
/// embedded), ready to be appended to a page.
pub fn html_section(s: &StabilityStudy, figures: &[FigureFile]) -> Result<String, ReportError> {
    let mut h = String::new();
    h.push_str(
        "<section id=\"stability\"><h2>Stability study: where each method stops working</h2>\n",
    );
    let states: Vec<String> = s
        .jobs_by_state
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect();
    let classes: Vec<String> = s
        .failures_by_class
        .iter()
        .map(|(k, v)| format!("{v} {k}"))
        .collect();
    let _ = writeln!(
        h,
        "<p>Jobs: {}. Failures by class: {}. A failed job is data here: its class is the first \
         word of its error.</p>",
        esc(&states.join(", ")),
        esc(&if classes.is_empty() {
            "none".to_string()
        } else {
            classes.join(", ")
        })
    );
    for t in tables(s) {
        let _ = write!(h, "<h3>{}</h3>\n<table><tr>", esc(t.title));
        for c in &t.head {
            let _ = write!(h, "<th>{}</th>", esc(c));
        }
        h.push_str("</tr>\n");
        for r in &t.rows {
            h.push_str("<tr>");
            for c in r {
                let _ = write!(h, "<td>{}</td>", esc(c));
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    let failed: Vec<&StudyRow> = s.rows().filter(|r| r.state == "failed").collect();
    if !failed.is_empty() {
        h.push_str("<h3>Failures</h3>\n<table><tr><th>study</th><th>job</th><th>class</th><th>error</th></tr>\n");
        for r in failed {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"note\">{}</td></tr>",
                r.study,
                esc(&r.job_id[..r.job_id.len().min(12)]),
                esc(r.failure_class.as_deref().unwrap_or("")),
                esc(r.error.as_deref().unwrap_or(""))
            );
        }
        h.push_str("</table>\n");
    }
    for f in figures {
        h.push_str(&figure_html(f)?);
    }
    h.push_str("</section>\n");
    Ok(h)
}
