//! One self-contained `report.html`: fit tables, exclusions, the
//! `nt_boundary` rule and value, degenerate-fit messages, and every figure
//! embedded as a base64 PNG (readable offline; the SVG files sit beside it).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use super::figures::FigureFile;
use super::fit::CI_LEVEL;
use super::scan::{phase_reason, Exclusion, NtBoundary, Quantity, Scan, ScanRow};
use super::{ReportError, ReportOptions, SampleRecord, ThresholdFree, RESIDUAL_STRESS_RULE};

/// Everything on the page.
pub struct HtmlInput<'a> {
    pub opts: &'a ReportOptions,
    pub n_samples: usize,
    pub n_used: usize,
    pub excluded: &'a [Exclusion],
    /// The samples excluded for their phase (drawn grey in the figures).
    pub others: &'a [&'a SampleRecord],
    pub scan: &'a Scan,
    pub threshold: &'a [ThresholdFree],
    pub nt_boundary: &'a NtBoundary,
    pub figures: &'a [FigureFile],
}

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(super) fn num(v: Option<f64>, digits: usize) -> String {
    num_or(v, digits, "null")
}

/// `v` with `digits` decimals (in exponent form when very small or large),
/// or `missing` when it is absent or not finite.
pub(super) fn num_or(v: Option<f64>, digits: usize, missing: &str) -> String {
    match v {
        Some(x) if x.is_finite() => {
            if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
                format!("{x:.digits$e}")
            } else {
                format!("{x:.digits$}")
            }
        }
        _ => missing.into(),
    }
}

/// `": 7 stable, 2 edge"`: the excluded samples counted per phase.
fn phase_counts(excluded: &[Exclusion]) -> String {
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for e in excluded {
        match counts.iter_mut().find(|c| c.0 == e.phase) {
            Some(c) => c.1 += 1,
            None => counts.push((&e.phase, 1)),
        }
    }
    if counts.is_empty() {
        return String::new();
    }
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let parts: Vec<String> = counts
        .iter()
        .map(|(p, c)| format!("{c} {}", esc(p)))
        .collect();
    format!(": {}", parts.join(", "))
}

fn row_html(r: &ScanRow, out: &mut String) {
    let cls = if r.exponent.is_none() {
        " class=\"null\""
    } else {
        ""
    };
    let _ = writeln!(
        out,
        "<tr{cls}><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>[{}, {}]</td>\
         <td>{}</td><td>{}</td><td>{}</td><td class=\"note\">{}</td></tr>",
        esc(r.quantity),
        esc(r.exponent_name),
        num(Some(r.lower_bound), 3),
        num(r.exponent, 4),
        num(r.stderr, 4),
        num(r.ci95_low, 4),
        num(r.ci95_high, 4),
        num(r.prefactor, 4),
        r.n,
        r.dropped + r.missing,
        esc(&r.note)
    );
}

const ROW_HEAD: &str = "<tr><th>quantity</th><th>exponent</th><th>(1/ε)<sub>lb</sub></th>\
<th>value</th><th>std. error</th><th>95 % interval</th><th>prefactor A</th><th>n</th>\
<th>left out</th><th>note</th></tr>";

/// Per phase: how many samples were left out, why, and how many of them the
/// scatter figures still draw (grey, open) for each measurement.
fn phase_table(others: &[&SampleRecord], h: &mut String) {
    let mut phases: Vec<&str> = others.iter().map(|s| s.phase.as_str()).collect();
    phases.sort_unstable();
    phases.dedup();
    h.push_str(
        "<p>Left out for their phase (the scatter figures draw them as grey open markers \
         when they have the quantity on the axes):</p><table><tr><th>phase</th><th>samples</th>\
         <th>why left out</th><th>with α<sub>c</sub></th><th>with λ</th>\
         <th>with σ<sub>c</sub></th></tr>\n",
    );
    for ph in phases {
        let of: Vec<&&SampleRecord> = others.iter().filter(|s| s.phase == ph).collect();
        let count = |f: &dyn Fn(&SampleRecord) -> bool| of.iter().filter(|s| f(s)).count();
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td>{}</td><td class=\"note\">{}</td><td>{}</td>\
             <td>{}</td><td>{}</td></tr>",
            esc(ph),
            of.len(),
            esc(&phase_reason(ph)),
            count(&|s| s.alpha_c.is_some_and(f64::is_finite)),
            count(&|s| s.lambda_over_l.is_some_and(f64::is_finite)),
            count(&|s| s.sigma_c_over_t.is_some_and(f64::is_finite)),
        );
    }
    h.push_str("</table>\n");
}

/// The end of every page; [`append_section`] inserts before it.
pub(super) const PAGE_END: &str = "</body></html>\n";

/// The page's head (title, style sheet) and its `<h1>`.
pub(super) fn page_start(title: &str) -> String {
    let mut h = String::new();
    let title = esc(title);
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{title}</title><style>\
         body{{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1200px;margin:2em auto;\
         padding:0 1em;color:#222;line-height:1.45}}\
         table{{border-collapse:collapse;margin:0.8em 0;font-size:0.9em}}\
         th,td{{border:1px solid #ccc;padding:0.25em 0.55em;text-align:right}}\
         th{{background:#f0f0f0}} td.note{{text-align:left;max-width:32em}}\
         tr.null td{{color:#999}} td.l{{text-align:left}}\
         figure{{margin:1.5em 0;border-top:1px solid #ddd;padding-top:0.8em}}\
         figure img{{max-width:100%;height:auto}} figcaption{{font-size:0.92em;color:#444}}\
         .rule{{background:#f7f7f0;border-left:4px solid #cc9;padding:0.5em 1em}}\
         code{{background:#f4f4f4;padding:0 0.2em}}\
         </style></head><body>\n<h1>{title}</h1>"
    );
    h
}

/// One figure: its title, the PNG embedded as base64, the caption and the
/// names of its files.
pub(super) fn figure_html(f: &FigureFile) -> Result<String, ReportError> {
    let bytes = std::fs::read(&f.png).map_err(|e| ReportError::io(&f.png, e))?;
    let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
    Ok(format!(
        "<figure id=\"{name}\"><h3>{}</h3><img alt=\"{}\" src=\"data:image/png;base64,{b64}\">\
         <figcaption>{} <i>Files: <code>{name}.png</code>, <code>{name}.svg</code>.</i>\
         </figcaption></figure>\n",
        esc(&f.title),
        esc(&f.title),
        esc(&f.caption),
        name = esc(&f.name)
    ))
}

/// A page of its own: the head, `body` (HTML) and the end; written to
/// `out_dir/report.html`. For a study run on a database without samples to
/// fit: the page then holds the study sections alone.
pub fn write_page(out_dir: &Path, title: &str, body: &str) -> Result<PathBuf, ReportError> {
    let path = out_dir.join("report.html");
    let h = format!("{}{body}{PAGE_END}", page_start(title));
    std::fs::write(&path, h).map_err(|e| ReportError::io(&path, e))?;
    Ok(path)
}

/// Insert `section` (HTML) at the end of the page at `path`, before its
/// closing tags (appended if they are missing). A study adds its section to
/// the report this way.
pub fn append_section(path: &Path, section: &str) -> Result<(), ReportError> {
    let mut page = std::fs::read_to_string(path).map_err(|e| ReportError::io(path, e))?;
    let at = page.rfind(PAGE_END.trim_end()).unwrap_or(page.len());
    page.insert_str(at, section);
    std::fs::write(path, page).map_err(|e| ReportError::io(path, e))
}

/// Write `report.html` into `out_dir`.
pub fn write_html(inp: &HtmlInput<'_>, out_dir: &Path) -> Result<PathBuf, ReportError> {
    let mut h = String::with_capacity(1 << 20);
    h.push_str(&page_start(&inp.opts.title));
    let b = &inp.opts.bootstrap;
    let _ = writeln!(
        h,
        "<p>{} samples; {} in the longitudinal phase enter the fits; {} excluded{} \
         (listed below). Every power law <code>y = A ε<sup>p</sup></code> is fitted by least \
         squares on <code>(ln ε, ln y)</code>; the standard errors are the least-squares ones; \
         the {:.0} % intervals are percentile intervals of a seeded Poisson bootstrap over \
         samples ({} resamples, ChaCha8 seed {}; each sample weighted by an independent \
         Poisson(1) draw per resample, the same weights for every quantity and lower bound). \
         The threshold of the α<sub>c</sub> law is α<sub>0</sub> = {}.</p>",
        inp.n_samples,
        inp.n_used,
        inp.excluded.len(),
        phase_counts(inp.excluded),
        CI_LEVEL * 100.0,
        b.resamples,
        b.seed,
        inp.opts.alpha_0
    );
    let _ = writeln!(h, "<p>Residual stress: {}</p>", esc(RESIDUAL_STRESS_RULE));

    // headline fits
    h.push_str("<h2>Fits over all longitudinal samples</h2>\n<table>");
    h.push_str(ROW_HEAD);
    for q in Quantity::ALL {
        if let Some(r) = inp.scan.row(q, 0) {
            row_html(r, &mut h);
        }
    }
    h.push_str("</table>\n<p>Laws: ");
    h.push_str(
        &Quantity::ALL
            .iter()
            .map(|q| format!("<code>{}</code> ({})", esc(q.law()), q.name()))
            .collect::<Vec<_>>()
            .join(", "),
    );
    h.push_str(". “left out” counts samples in range without the measurement or with a value that cannot be logged.</p>\n");

    // nt boundary
    let _ = writeln!(
        h,
        "<h2>Near-threshold boundary</h2>\n<p><b>nt_boundary = {}</b>: {}.</p>\n\
         <p class=\"rule\"><b>Rule.</b> {}</p>",
        inp.nt_boundary
            .value
            .map_or("null".to_string(), |v| num(Some(v), 4)),
        esc(&inp.nt_boundary.reason),
        esc(&inp.nt_boundary.rule)
    );

    // alpha_0 free
    h.push_str("<h2>Onset with the threshold α<sub>0</sub> free</h2>\n");
    for tf in inp.threshold {
        let _ = writeln!(h, "<h3>1/ε &gt; {}</h3>", tf.lower_bound);
        match &tf.result {
            Ok(t) => {
                let ci = |c: Option<(f64, f64)>| {
                    c.map_or("null".to_string(), |(a, b)| format!("[{a:.4}, {b:.4}]"))
                };
                let _ = writeln!(
                    h,
                    "<p><code>α_c = α_0 + A ε^γ</code>, least squares in α<sub>c</sub> \
                 (variable projection over γ), n = {}:</p><table>\
                 <tr><th>parameter</th><th>value</th><th>std. error</th><th>95 % interval</th></tr>\
                 <tr><td class=\"l\">α<sub>0</sub></td><td>{:.4}</td><td>{}</td><td>{}</td></tr>\
                 <tr><td class=\"l\">γ</td><td>{:.4}</td><td>{}</td><td>{}</td></tr>\
                 <tr><td class=\"l\">A</td><td>{:.4}</td><td></td><td></td></tr>\
                 </table><p>Residual std. of α<sub>c</sub>: {:.4}; smallest α<sub>c</sub>: {:.4}; \
                 {} of {} bootstrap resamples valid{}.</p>",
                    t.n,
                    t.alpha_0,
                    num(t.alpha_0_stderr, 4),
                    ci(t.alpha_0_ci95),
                    t.gamma,
                    num(t.gamma_stderr, 4),
                    ci(t.gamma_ci95),
                    t.amplitude,
                    t.residual_std,
                    t.min_alpha_c,
                    t.bootstrap.valid,
                    t.bootstrap.requested,
                    t.bootstrap
                        .note
                        .as_ref()
                        .map_or(String::new(), |n| format!(" ({})", esc(n)))
                );
            }
            Err(e) => {
                let _ = writeln!(h, "<p class=\"rule\">No fit: {}.</p>", esc(&e.to_string()));
            }
        }
    }

    // degenerate fits
    let nulls: Vec<&ScanRow> = inp
        .scan
        .rows
        .iter()
        .filter(|r| r.exponent.is_none())
        .collect();
    let no_ci: Vec<&ScanRow> = inp
        .scan
        .rows
        .iter()
        .filter(|r| r.exponent.is_some() && r.interval().is_none())
        .collect();
    h.push_str("<h2>Degenerate fits</h2>\n");
    if nulls.is_empty() && no_ci.is_empty() {
        h.push_str("<p>None: every fit of the scan has a value and an interval.</p>\n");
    } else {
        let _ = writeln!(
            h,
            "<p>{} fit(s) of the scan are null and {} have no interval:</p><ul>",
            nulls.len(),
            no_ci.len()
        );
        for r in nulls.iter().chain(&no_ci) {
            let _ = writeln!(
                h,
                "<li><code>{}</code> at (1/ε)<sub>lb</sub> = {}: {}</li>",
                r.quantity,
                num(Some(r.lower_bound), 4),
                esc(&r.note)
            );
        }
        h.push_str("</ul>\n");
    }

    // scan table
    let _ = writeln!(
        h,
        "<h2>Lower-bound scan</h2>\n<p>{} lower bounds (0, then distinct 1/ε values while at \
         least {} samples remain above; at most {} non-zero bounds, at evenly spaced ranks).</p>\
         <details><summary>Full table ({} rows)</summary><table>{ROW_HEAD}",
        inp.scan.lower_bounds.len(),
        inp.opts.min_points,
        inp.opts.max_lower_bounds,
        inp.scan.rows.len()
    );
    for r in &inp.scan.rows {
        row_html(r, &mut h);
    }
    h.push_str("</table></details>\n");

    // exclusions
    let _ = writeln!(
        h,
        "<h2>Excluded samples</h2>\n<p>{} sample(s) do not enter the longitudinal fits.</p>",
        inp.excluded.len()
    );
    if !inp.others.is_empty() {
        phase_table(inp.others, &mut h);
    }
    if !inp.excluded.is_empty() {
        let mut reasons: Vec<(String, usize)> = Vec::new();
        for e in inp.excluded {
            match reasons.iter_mut().find(|r| r.0 == e.reason) {
                Some(r) => r.1 += 1,
                None => reasons.push((e.reason.clone(), 1)),
            }
        }
        h.push_str("<ul>");
        for (r, c) in &reasons {
            let _ = write!(h, "<li>{c} × {}</li>", esc(r));
        }
        h.push_str("</ul><details><summary>List</summary><table><tr><th>job id</th><th>phase</th><th>reason</th></tr>\n");
        for e in inp.excluded {
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td class=\"note\">{}</td></tr>",
                esc(&e.job_id),
                esc(&e.phase),
                esc(&e.reason)
            );
        }
        h.push_str("</table></details>\n");
    }

    // figures
    h.push_str("<h2>Figures</h2>\n");
    for f in inp.figures {
        h.push_str(&figure_html(f)?);
    }
    h.push_str(PAGE_END);
    let path = out_dir.join("report.html");
    std::fs::write(&path, h).map_err(|e| ReportError::io(&path, e))?;
    Ok(path)
}
