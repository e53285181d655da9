//! One self-contained `report.html` of the scaling study: fit tables,
//! exclusions, the `nt_boundary` rule and value, degenerate-fit messages, and
//! every figure embedded as a base64 PNG (readable offline; the SVG files sit
//! beside it). One function per section of the page.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::fit::CI_LEVEL;
use super::laws::SideFit;
use super::scan::{phase_reason, Exclusion, NtBoundary, Quantity, Scan, ScanRow};
use super::{ReportOptions, SampleRecord, SideFits, ThresholdFree, RESIDUAL_STRESS_RULE};
use crate::report::html::{figure_html, page_start, with_contents, PAGE_END};
use crate::report::plot::FigureFile;
use crate::report::text::{esc, num};
use crate::report::ReportError;

/// Everything on the page.
pub(crate) struct HtmlInput<'a> {
    pub(crate) opts: &'a ReportOptions,
    pub(crate) n_samples: usize,
    pub(crate) n_used: usize,
    pub(crate) excluded: &'a [Exclusion],
    /// The samples excluded for their phase (drawn grey in the figures).
    pub(crate) others: &'a [&'a SampleRecord],
    pub(crate) scan: &'a Scan,
    pub(crate) threshold: &'a [ThresholdFree],
    pub(crate) nt_boundary: &'a NtBoundary,
    pub(crate) side: &'a SideFits,
    pub(crate) figures: &'a [FigureFile],
    /// Which samples the fits use, when the campaign holds several onset
    /// protocols (see `report::methods`).
    pub(crate) main_fits_note: Option<String>,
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
         <td>[{}, {}]</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
         <td class=\"note\">{}</td></tr>",
        esc(r.quantity),
        esc(r.exponent_name),
        num(Some(r.lower_bound), 3),
        num(r.exponent, 4),
        num(r.stderr, 4),
        num(r.ci95_low, 4),
        num(r.ci95_high, 4),
        num(r.block_ci95_low, 4),
        num(r.block_ci95_high, 4),
        num(r.prefactor, 4),
        r.n,
        r.samples,
        r.ribbons,
        r.dropped + r.missing,
        esc(&r.note)
    );
}

const ROW_HEAD: &str = "<tr><th>quantity</th><th>exponent</th><th>(1/ε)<sub>lb</sub></th>\
<th>value</th><th>std. error</th><th>95 % interval (samples)</th>\
<th>95 % interval (ribbons)</th><th>prefactor A</th><th>n</th><th>samples</th><th>ribbons</th>\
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

/// What was fitted, how, and the residual-stress rule.
fn intro(inp: &HtmlInput<'_>, h: &mut String) {
    let b = &inp.opts.bootstrap;
    let _ = writeln!(
        h,
        "<p>{} samples; {} in the longitudinal phase enter the fits; {} excluded{} \
         (listed below). Every power law <code>y = A ε<sup>p</sup></code> is fitted by least \
         squares on <code>(ln ε, ln y)</code>; the standard errors are the least-squares ones; \
         the {:.0} % intervals are percentile intervals of a seeded Poisson bootstrap ({} \
         resamples, ChaCha8 seed {}; the same weights for every quantity and lower bound), \
         once over samples (each sample weighted by an independent Poisson(1) draw per \
         resample) and once over ribbons (a block bootstrap: each ribbon h/W, W, L weighted by \
         one draw, carried by all its samples, whose errors share a mesh and a calibration). \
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
    if let Some(note) = &inp.main_fits_note {
        let _ = writeln!(
            h,
            "<p class=\"rule\">{} <a href=\"#methods\">Onset methods</a>.</p>",
            esc(note)
        );
    }
}

/// The fits over all longitudinal samples and their laws.
fn headline_fits(inp: &HtmlInput<'_>, h: &mut String) {
    h.push_str("<h2>Fits over all longitudinal samples</h2>\n<table>");
    h.push_str(ROW_HEAD);
    for q in Quantity::ALL {
        if let Some(r) = inp.scan.row(q, 0) {
            row_html(r, h);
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
}

/// The near-threshold boundary, its value and its rule.
fn nt_section(inp: &HtmlInput<'_>, h: &mut String) {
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
}

/// The fits with the threshold `alpha_0` free.
fn threshold_free_section(inp: &HtmlInput<'_>, h: &mut String) {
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
}

/// One side fit as a table row.
fn side_row(f: &SideFit, h: &mut String) {
    let ci =
        |c: Option<(f64, f64)>| c.map_or("null".to_string(), |(a, b)| format!("[{a:.4}, {b:.4}]"));
    let fit = f.fit.as_ref();
    let _ = writeln!(
        h,
        "<tr><td class=\"l\"><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
         <td>{}</td><td class=\"note\">{}</td></tr>",
        esc(&f.law),
        num(fit.map(|p| p.exponent), 4),
        num(fit.map(|p| p.exponent_stderr), 4),
        ci(fit.and_then(|p| p.exponent_ci95)),
        ci(f.block_exponent_ci95.map(|[a, b]| (a, b))),
        num(fit.map(|p| p.prefactor), 4),
        fit.map_or(0, |p| p.n),
        esc(f.error.as_deref().unwrap_or("ok"))
    );
}

/// The fits beside the scan: residual stress per confinement, wavelength
/// against tension, and the wavelength collapse.
fn side_fits_section(inp: &HtmlInput<'_>, h: &mut String) {
    const HEAD: &str = "<table><tr><th>law</th><th>exponent</th><th>std. error</th>\
        <th>95 % interval (samples)</th><th>95 % interval (ribbons)</th><th>prefactor</th>\
        <th>n</th><th>note</th></tr>";
    h.push_str("<h2>Residual stress at each confinement alone</h2>\n");
    h.push_str(HEAD);
    for f in &inp.side.residual_by_confinement {
        side_row(f, h);
    }
    h.push_str("</table>\n<h2>Wavelength against the tension</h2>\n");
    h.push_str(HEAD);
    for f in &inp.side.wavelength_vs_tension {
        side_row(f, h);
    }
    let c = &inp.side.collapse;
    let _ = writeln!(
        h,
        "</table>\n<h2>Which wavelength normalisation collapses the ribbons</h2>\n\
         <p>Scatter within ribbons (a power law per ribbon, {} ribbons): {}. Best: <b>{}</b>.</p>\
         <table><tr><th>quantity</th><th>exponent</th><th>residual std. of ln y</th>\
         <th>collapse ratio</th></tr>",
        c.ribbons,
        num(c.within_ribbon_std, 4),
        c.best.unwrap_or("none")
    );
    for r in &c.rows {
        let _ = writeln!(
            h,
            "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            r.quantity,
            num(r.exponent, 4),
            num(r.residual_std, 4),
            num(r.collapse_ratio, 3)
        );
    }
    let _ = writeln!(h, "</table><p class=\"rule\">{}</p>", esc(c.rule));
}

/// The null fits of the scan and those without an interval.
fn degenerate_section(inp: &HtmlInput<'_>, h: &mut String) {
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
}

/// The full lower-bound scan.
fn scan_section(inp: &HtmlInput<'_>, h: &mut String) {
    let _ = writeln!(
        h,
        "<h2>Lower-bound scan</h2>\n<p>{} lower bounds (0, then every distinct 1/ε value with at \
         least {} samples above it; beyond {} such values, that many at evenly spaced ranks).</p>\
         <details><summary>Full table ({} rows)</summary><table>{ROW_HEAD}",
        inp.scan.lower_bounds.len(),
        inp.opts.min_points,
        inp.opts.max_lower_bounds,
        inp.scan.rows.len()
    );
    for r in &inp.scan.rows {
        row_html(r, h);
    }
    h.push_str("</table></details>\n");
}

/// The samples left out of the fits, by phase and reason.
fn exclusions_section(inp: &HtmlInput<'_>, h: &mut String) {
    let _ = writeln!(
        h,
        "<h2>Excluded samples</h2>\n<p>{} sample(s) do not enter the longitudinal fits.</p>",
        inp.excluded.len()
    );
    if !inp.others.is_empty() {
        phase_table(inp.others, h);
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
}

/// Write `report.html` into `out_dir`.
pub(crate) fn write_html(inp: &HtmlInput<'_>, out_dir: &Path) -> Result<PathBuf, ReportError> {
    let mut h = String::with_capacity(1 << 20);
    h.push_str(&page_start(&inp.opts.title));
    for section in [
        intro,
        headline_fits,
        nt_section,
        threshold_free_section,
        side_fits_section,
        degenerate_section,
        scan_section,
        exclusions_section,
    ] {
        section(inp, &mut h);
    }
    h.push_str("<h2>Figures</h2>\n");
    for f in inp.figures {
        h.push_str(&figure_html(f)?);
    }
    h.push_str(PAGE_END);
    let path = out_dir.join("report.html");
    let h = with_contents(&h);
    std::fs::write(&path, h).map_err(|e| ReportError::io(&path, e))?;
    Ok(path)
}
