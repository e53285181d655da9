//! The methods section of `report.html`: the groups, the gamma, delta_w
//! and gamma' table with differences to the reference, the sentences that
//! read it, and the lag figure.

use std::fmt::Write as _;

use super::markdown::{lag_spread, sentences, yes_no};
use super::Methods;
use crate::report::html::figure_html;
use crate::report::scaling::difference::md_interval;
use crate::report::text::{esc, num};
use crate::report::ReportError;

fn groups_table(m: &Methods, h: &mut String) {
    h.push_str(
        "<table><tr><th>group</th><th>criterion</th><th>samples</th><th>longitudinal</th>\
         <th>mean lag</th><th>lag range</th></tr>\n",
    );
    for g in &m.groups {
        let spread = lag_spread(g);
        let pct = |x: f64| format!("{:+.2} %", 100.0 * x);
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td></tr>",
            esc(&g.label),
            if g.is_reference { " (reference)" } else { "" },
            g.criterion.as_str(),
            g.n_samples,
            g.n_longitudinal,
            spread.map_or("–".into(), |s| pct(s.1)),
            spread.map_or("–".into(), |s| format!("{} to {}", pct(s.0), pct(s.2))),
        );
    }
    h.push_str("</table>\n");
}

fn exponent_table(m: &Methods, h: &mut String) {
    h.push_str(
        "<table><tr><th>law</th><th>1/ε &gt;</th><th>group</th><th>exponent</th>\
         <th>95 % interval (samples)</th><th>95 % interval (ribbons)</th><th>n</th>\
         <th>− reference</th><th>its 95 % interval</th><th>within intervals</th></tr>\n",
    );
    for (g, f) in m.table_rows() {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\"><code>{}</code></td><td>{}</td><td class=\"l\">{}</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(f.law),
            num(Some(f.lower_bound), 0),
            esc(&g.label),
            num(f.fit.exponent, 4),
            md_interval(f.fit.ci95),
            md_interval(f.fit.block_ci95),
            f.fit.n,
            num(f.difference, 4),
            md_interval(f.difference_ci95),
            yes_no(f.within_intervals)
        );
    }
    h.push_str("</table>\n");
}

/// The section, to append to `report.html` (`report::html::append_section`
/// rebuilds the contents).
pub fn html_section(m: &Methods) -> Result<String, ReportError> {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<h2 id=\"methods\">Onset methods</h2>\n<p>This campaign holds more than one way of \
         seeing the onset. The fits above use only “{}”, the reference here; each group below \
         is fitted alone (its longitudinal samples; bootstrap seeded with the report's seed \
         plus the group's rank, so the groups are independent draws), and its difference to \
         the reference has the percentile interval of those independent bootstraps. Files: \
         <code>methods.md</code>, <code>methods.json</code>.</p>",
        esc(&m.reference)
    );
    groups_table(m, &mut h);
    exponent_table(m, &mut h);
    h.push_str("<ul>\n");
    for s in sentences(m) {
        let _ = writeln!(h, "<li>{}</li>", esc(&s));
    }
    h.push_str("</ul>\n");
    for f in &m.figures {
        h.push_str(&figure_html(f)?);
    }
    Ok(h)
}
