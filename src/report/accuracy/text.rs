//! The accuracy study as text: `accuracy.csv`, the printed summary and the
//! section of `report.html`.

use std::fmt::Write as _;

use super::{
    AccuracyStudy, JobEntry, JobValue, Reference, PARETO_RULE, QUANTITY_RULE, REFERENCE_RULE,
};
use crate::report::html::figure_html;
use crate::report::text::{csv_field, esc, num, opt, pct, sig, table};
use crate::report::ReportError;

/// `accuracy.csv`: one row per job.
pub fn csv_text(study: &AccuracyStudy) -> String {
    let mut out = String::from(
        "sample,variant,job_id,state,failure_class,target_error,nodes_requested,nodes,wall_s,\
         phase,alpha_c,alpha_c_source,alpha_c_rel_error,alpha_c_on_front,lambda_over_l,\
         lambda_source,lambda_rel_error,lambda_on_front\n",
    );
    let f = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    let u = |v: Option<u64>| v.map_or(String::new(), |x| x.to_string());
    for s in &study.samples {
        for j in &s.jobs {
            let cells = [
                csv_field(&s.label),
                csv_field(&j.variant),
                j.job_id.clone(),
                j.state.clone(),
                csv_field(j.failure_class.as_deref().unwrap_or("")),
                f(j.target_error),
                u(j.nodes_requested),
                u(j.nodes),
                f(j.wall_s),
                csv_field(j.phase.as_deref().unwrap_or("")),
                f(j.alpha_c.value),
                j.alpha_c.source.unwrap_or("").to_string(),
                f(j.alpha_c.rel_error),
                u8::from(j.alpha_c.on_front).to_string(),
                f(j.lambda.value),
                j.lambda.source.unwrap_or("").to_string(),
                f(j.lambda.rel_error),
                u8::from(j.lambda.on_front).to_string(),
            ];
            out.push_str(&cells.join(","));
            out.push('\n');
        }
    }
    out
}

/// One line per reference: value, uncertainty, order, series, continuum.
fn reference_line(r: &Reference) -> String {
    let name = r.quantity.name();
    match (r.value, r.richardson()) {
        (Some(v), Some(x)) => format!(
            "{name} reference {} ± {} (GCI {:.2} %, p {:.2}, {} on {}..{} nodes); continuum {}{}",
            sig(v, 6),
            sig(x.uncertainty, 2),
            100.0 * x.gci,
            x.order,
            r.variant.as_deref().unwrap_or("?"),
            x.nodes[2],
            x.nodes[0],
            opt(r.continuum, |x| sig(x, 6)),
            r.continuum_rel_diff
                .map_or(String::new(), |d| format!(" ({:+.2} %)", 100.0 * d)),
        ),
        (Some(v), None) => format!(
            "{name} reference {} (finest run, not extrapolated: {}); continuum {}{}",
            sig(v, 6),
            r.reason,
            opt(r.continuum, |x| sig(x, 6)),
            r.continuum_rel_diff
                .map_or(String::new(), |d| format!(" ({:+.2} %)", 100.0 * d)),
        ),
        _ => format!(
            "{name}: no reference ({}); continuum {}",
            r.reason,
            opt(r.continuum, |x| sig(x, 6))
        ),
    }
}

fn state_text(j: &JobEntry) -> String {
    match &j.failure_class {
        Some(c) => format!("failed ({c})"),
        None => j.state.clone(),
    }
}

/// The study as text: per sample its references and one row per job.
pub fn render_text(study: &AccuracyStudy) -> String {
    let mut out = format!(
        "accuracy study: {} sample(s), {} job(s): {} done, {} failed, {} queued or running\n",
        study.samples.len(),
        study.n_jobs,
        study.n_done,
        study.n_failed,
        study.n_pending
    );
    for s in &study.skipped {
        out.push_str(&format!("  skipped {}: {}\n", s.job_id, s.reason));
    }
    for (k, s) in study.samples.iter().enumerate() {
        out.push_str(&format!(
            "\nsample {}: {}, 1/eps {}\n",
            k + 1,
            s.label,
            sig(s.inv_eps, 4)
        ));
        for r in &s.references {
            out.push_str(&format!("  {}\n", reference_line(r)));
        }
        let mut jobs: Vec<&JobEntry> = s.jobs.iter().collect();
        jobs.sort_by(|a, b| {
            a.variant_index.cmp(&b.variant_index).then(
                a.nodes
                    .or(a.nodes_requested)
                    .cmp(&b.nodes.or(b.nodes_requested)),
            )
        });
        let rows: Vec<Vec<String>> = jobs
            .iter()
            .map(|j| {
                let front = |v: &JobValue| if v.on_front { "*" } else { "" };
                vec![
                    j.variant.clone(),
                    j.target_error.map_or(String::new(), |t| sig(t, 3)),
                    j.nodes
                        .or(j.nodes_requested)
                        .map_or("-".into(), |n| n.to_string()),
                    opt(j.wall_s, |x| sig(x, 3)),
                    opt(j.alpha_c.value, |x| sig(x, 6)),
                    format!(
                        "{}{}",
                        pct(j.alpha_c.rel_error, 3, false),
                        front(&j.alpha_c)
                    ),
                    opt(j.lambda.value, |x| sig(x, 4)),
                    format!("{}{}", pct(j.lambda.rel_error, 3, false), front(&j.lambda)),
                    state_text(j),
                ]
            })
            .collect();
        let t = table(
            &[
                "variant", "target", "nodes", "wall_s", "alpha_c", "err", "lambda/L", "err",
                "state",
            ],
            &rows,
            &[false, true, true, true, true, true, true, true, false],
        );
        for line in t.lines() {
            out.push_str(&format!("  {line}\n"));
        }
    }
    if !study.samples.is_empty() {
        out.push_str("\n* on the Pareto front (no other job is at most as costly and as wrong, and better in one)\n");
    }
    out
}

/// The "Accuracy study" section of `report.html`: the rules, per sample the
/// reference choice, the figure and the table of jobs.
pub fn html_section(study: &AccuracyStudy) -> Result<String, ReportError> {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<h2 id=\"accuracy\">Accuracy study</h2>\n<p>{} sample(s), {} job(s): {} done, {} \
         failed, {} queued or running. Files: <code>accuracy.json</code>, \
         <code>accuracy.csv</code>.</p>\n<p class=\"rule\"><b>Quantities.</b> {}</p>\n\
         <p class=\"rule\"><b>Reference.</b> {}</p>\n<p class=\"rule\"><b>Pareto front.</b> {}</p>",
        study.samples.len(),
        study.n_jobs,
        study.n_done,
        study.n_failed,
        study.n_pending,
        esc(QUANTITY_RULE),
        esc(REFERENCE_RULE),
        esc(PARETO_RULE)
    );
    for s in &study.samples {
        let _ = writeln!(
            h,
            "<h3>{} (1/ε = {})</h3>\n<table><tr><th>quantity</th><th>reference</th>\
             <th>± (GCI |f₁|)</th><th>order p</th><th>series</th><th>finest three N</th>\
             <th>continuum</th><th>continuum − ref</th><th>choice</th></tr>",
            esc(&s.label),
            num(Some(s.inv_eps), 2)
        );
        for r in &s.references {
            let x = r.richardson();
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td><td class=\"note\">{}</td></tr>",
                r.quantity.name(),
                num(r.value, 5),
                num(x.map(|x| x.uncertainty).or(r.finest_run_change), 2),
                num(x.map(|x| x.order), 2),
                esc(r.variant.as_deref().unwrap_or("none")),
                x.map_or("".into(), |x| format!(
                    "{}, {}, {}",
                    x.nodes[2], x.nodes[1], x.nodes[0]
                )),
                num(r.continuum, 5),
                r.continuum_rel_diff
                    .map_or("".into(), |d| format!("{:+.2} %", 100.0 * d)),
                esc(&r.reason)
            );
        }
        h.push_str("</table>\n");
        if let Some(f) = s
            .figure
            .as_ref()
            .and_then(|n| study.figures.iter().find(|f| &f.name == n))
        {
            h.push_str(&figure_html(f)?);
        }
        h.push_str(
            "<details><summary>Jobs</summary><table><tr><th>variant</th><th>target</th>\
             <th>nodes</th><th>wall s</th><th>α<sub>c</sub></th><th>error</th><th>front</th>\
             <th>λ/L</th><th>error</th><th>front</th><th>state</th><th>job</th></tr>\n",
        );
        for j in &s.jobs {
            let front = |v: &JobValue| if v.on_front { "●" } else { "" };
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td>\
                 <td class=\"l\"><code>{}</code></td></tr>",
                esc(&j.variant),
                j.target_error.map_or(String::new(), |t| num(Some(t), 3)),
                j.nodes
                    .or(j.nodes_requested)
                    .map_or(String::new(), |n| n.to_string()),
                num(j.wall_s, 2),
                num(j.alpha_c.value, 5),
                pct(j.alpha_c.rel_error, 3, false),
                front(&j.alpha_c),
                num(j.lambda.value, 5),
                pct(j.lambda.rel_error, 3, false),
                front(&j.lambda),
                esc(&state_text(j)),
                esc(&j.job_id[..j.job_id.len().min(12)])
            );
        }
        h.push_str("</table></details>\n");
    }
    Ok(h)
}
