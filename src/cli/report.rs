//! `ribbon report`: read the finished samples of a database (or of one
//! campaign) read-only, fit the scaling laws, write `fits.json`, the figures
//! and `report.html` into one directory, and print a summary.
//!
//! `--study KIND` adds a study: its files go into the same directory and its
//! section is appended to `report.html` (which holds the scaling sections
//! when there are longitudinal samples to fit, and the study alone when
//! not). One arm per study in [`run`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::{sig, table, DbArg, InputError};
use crate::report::accuracy::{self, AccuracyFiles, AccuracyOptions, AccuracyStudy};
use crate::report::load::{load_samples_from, LoadError};
use crate::report::{
    self, stability, BootstrapOptions, ReportOptions, ReportSummary, SampleRecord,
};
use crate::store::StoreError;

/// A study `ribbon report --study` adds to the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StudyKind {
    /// Error against cost of mesh sizes, mesh kinds, stretch models and methods,
    /// per sample, against a Richardson-extrapolated reference.
    Accuracy,
    /// Where each method stops working: explicit step limits, implicit at
    /// large steps, Newton with and without the line search, the thin
    /// limit, poor mesh angles (`stability.json`, `stability.csv`, figures).
    Stability,
}

const STUDY_HELP: &str = "Studies (--study KIND):
  accuracy  For each sample (same h/W, W, L, T, E, nu) of the database or campaign:
            the error of alpha_c and of lambda/L of every job against a reference, and
            its wall time, per variant (mesh, stretch, method, time step, twist rate;
            node count fixed or chosen by target_error). The reference is the
            Richardson extrapolation (h ~ N^-1/2, observed order from the three
            finest node counts, GCI with safety factor 1.25) of the quasi-static,
            fixed-size (mesh, stretch) series that reaches the finest grid, when it
            converges monotonically with an order in 0.5..6; otherwise its finest
            run, flagged \"not extrapolated\"; no series of 3 sizes: no errors for
            that sample, and the table says why. The continuum onset of the infinite strip
            (ribbon onset) is shown beside it as a check. Dynamic jobs contribute
            alpha_c_amplitude (they compute no stability eigenvalues).
            Writes accuracy.json (everything), accuracy.csv (one row per job, with
            errors, Pareto-front flags, state and failure class),
            accuracy_sample<k>.png/.svg (error against wall time, log-log, with the
            Pareto front), and an \"Accuracy study\" section at the end of
            report.html; prints the table (--json: one object).
  stability Where each method stops working (sweeps/stability.toml): the explicit
            integrator's largest stable step (probe jobs) against mesh spacing and
            h/W beside the stiffest element's estimate; implicit alpha_c error
            against the time step; Newton with and without the line search against
            the twist step; the thin limit (conditioning, failures, regularised
            iterations); alpha_c against the mesh's minimum angle. Failed jobs are
            data, with their class (diverged, nan, stalled, factorization_failed).
            Writes stability.json, stability.csv, stability_*.png/.svg and its own
            report.html; prints the tables.

Examples:
  ribbon report --out report/
  ribbon report --db paper.sqlite --compare paper paper-converged --lower-bound 20 --out cmp/
  ribbon report --compare published.sqlite converged.sqlite:paper-converged --out cmp/
  ribbon report --db accuracy.sqlite --campaign accuracy --study accuracy --out report/";

/// Arguments of `ribbon report`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = STUDY_HELP)]
pub struct ReportArgs {
    #[command(flatten)]
    pub db: DbArg,
    /// Directory the report is written into (created if needed).
    #[arg(long, value_name = "DIR", default_value = "report")]
    pub out: PathBuf,
    /// Only this campaign's samples.
    #[arg(long, value_name = "NAME")]
    pub campaign: Option<String>,
    /// Bootstrap resamples for the 95 % intervals (0: no intervals).
    #[arg(long, value_name = "N", default_value_t = report::scaling::fit::DEFAULT_RESAMPLES)]
    pub resamples: usize,
    /// Seed of the bootstrap.
    #[arg(long, value_name = "S", default_value_t = BootstrapOptions::default().seed)]
    pub seed: u64,
    /// Restrict the fits to 1/eps > X as well (repeatable): the rows at X are printed and
    /// written with an alpha_0-free fit, and the first X sets the thresholded-fit figure
    /// (points at or below it faded) instead of the near-threshold boundary.
    #[arg(long = "lower-bound", value_name = "X", value_parser = parse_lower_bound)]
    pub lower_bounds: Vec<f64>,
    /// With several onset methods: the relative onset lag within which a method counts as
    /// the quasi-static one (methods.md says from which 1/eps each is, and which twist rate
    /// would bring a dynamic method within it).
    #[arg(long, value_name = "REL", default_value_t = report::scaling::DEFAULT_LAG_TOLERANCE, value_parser = parse_lag_tolerance)]
    pub lag_tolerance: f64,
    /// Print a machine-readable JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
    /// Add a study to the report (its files in --out, its section in report.html; see below).
    #[arg(long, value_name = "KIND", value_enum, conflicts_with = "compare")]
    pub study: Option<StudyKind>,
    /// Compare two campaigns: each side is CAMPAIGN (in --db), a database PATH, or
    /// PATH:CAMPAIGN. Writes each side's report into --out/<side>/, then compare.md (the
    /// exponents of A and B side by side with both intervals, and B - A with its interval,
    /// over all samples and above each --lower-bound), compare.json and
    /// compare_vs_continuum.png (each sample's alpha_c, lambda and sigma_c over the
    /// continuum strip's, against 1/eps).
    #[arg(long, num_args = 2, value_names = ["A", "B"], conflicts_with = "campaign")]
    pub compare: Option<Vec<String>>,
}

/// A `--lower-bound`: a finite positive `1/eps`.
fn parse_lower_bound(text: &str) -> Result<f64, String> {
    let x: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("expected a number (a bound on 1/eps), got `{text}`"))?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!(
            "a lower bound on 1/eps must be finite and positive, got {text}"
        ))
    }
}

/// A `--lag-tolerance`: a relative lag in (0, 1).
fn parse_lag_tolerance(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x < 1.0 => Ok(x),
        _ => Err(format!(
            "expected a relative lag in (0, 1), e.g. 0.02 for 2 %, got `{text}`"
        )),
    }
}

/// One fit at lower bound 0 or at a `--lower-bound`, as printed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitLine {
    /// Samples with `1/eps` above it enter.
    pub lower_bound: f64,
    /// `alpha_c`, `lambda`, `sigma_c` or `sigma_res`.
    pub quantity: String,
    /// `gamma`, `delta`, ...
    pub exponent_name: String,
    /// Fitted exponent (null if degenerate).
    pub exponent: Option<f64>,
    /// Bootstrap 95 % interval, resampling samples.
    pub ci95_low: Option<f64>,
    pub ci95_high: Option<f64>,
    /// Bootstrap 95 % interval, resampling ribbons.
    pub block_ci95_low: Option<f64>,
    pub block_ci95_high: Option<f64>,
    /// Points in the fit.
    pub n: u64,
    /// Samples they come from.
    pub samples: u64,
    /// `"ok"` or why the fit is null.
    pub note: String,
}

/// What `ribbon report --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ReportOutput {
    /// The database read.
    pub db: PathBuf,
    /// The campaign, if one was chosen.
    pub campaign: Option<String>,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Seconds spent reading the database.
    pub load_s: f64,
    /// The fits over all samples (lower bound 0), then above each `--lower-bound`.
    pub fits: Vec<FitLine>,
    /// Excluded samples per reason.
    pub excluded_by_reason: BTreeMap<String, usize>,
    /// A warning when nothing could be fitted (no samples, none longitudinal).
    pub message: Option<String>,
    /// What `write_report` returned.
    pub summary: ReportSummary,
}

fn input_error(path: &Path, e: LoadError) -> anyhow::Error {
    match e {
        LoadError::Store(StoreError::Missing(_)) => anyhow::Error::new(InputError(format!(
            "no database at {} (create one with `ribbon enqueue SWEEP`, or pass --db PATH)",
            path.display()
        ))),
        LoadError::UnknownCampaign(_) => anyhow::Error::new(InputError(e.to_string())),
        LoadError::Store(e) => e.into(),
    }
}

/// The rows at lower bound 0 and at each of `bounds`, and the exclusion
/// reasons, read back from the `fits.json` just written (the one source of
/// the numbers).
fn read_back(
    fits_json: &Path,
    bounds: &[f64],
) -> anyhow::Result<(Vec<FitLine>, BTreeMap<String, usize>)> {
    let text = std::fs::read_to_string(fits_json)?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    let f = |x: &serde_json::Value| x.as_f64();
    let s = |x: &serde_json::Value| x.as_str().unwrap_or_default().to_string();
    let rows = v["rows"].as_array().map(Vec::as_slice).unwrap_or_default();
    let fits = std::iter::once(0.0)
        .chain(bounds.iter().copied())
        .flat_map(|lb| {
            rows.iter()
                .filter(move |r| r["lower_bound"].as_f64() == Some(lb))
        })
        .map(|r| FitLine {
            lower_bound: f(&r["lower_bound"]).unwrap_or(0.0),
            quantity: s(&r["quantity"]),
            exponent_name: s(&r["exponent_name"]),
            exponent: f(&r["exponent"]),
            ci95_low: f(&r["ci95_low"]),
            ci95_high: f(&r["ci95_high"]),
            block_ci95_low: f(&r["block_ci95_low"]),
            block_ci95_high: f(&r["block_ci95_high"]),
            n: r["n"].as_u64().unwrap_or(0),
            samples: r["samples"].as_u64().unwrap_or(0),
            note: s(&r["note"]),
        })
        .collect();
    let mut reasons = BTreeMap::new();
    for e in v["excluded"].as_array().into_iter().flatten() {
        *reasons.entry(s(&e["reason"])).or_insert(0) += 1;
    }
    Ok((fits, reasons))
}

/// One bound's fits as a text table.
fn fit_table<'a>(
    fits: impl Iterator<Item = &'a FitLine>,
    opt: impl Fn(Option<f64>) -> String,
) -> String {
    let ci = |lo: Option<f64>, hi: Option<f64>| match (lo, hi) {
        (Some(a), Some(b)) => format!("[{}, {}]", sig(a, 4), sig(b, 4)),
        _ => "null".into(),
    };
    let rows: Vec<Vec<String>> = fits
        .map(|f| {
            vec![
                f.quantity.clone(),
                f.exponent_name.clone(),
                opt(f.exponent),
                ci(f.ci95_low, f.ci95_high),
                ci(f.block_ci95_low, f.block_ci95_high),
                f.n.to_string(),
                f.samples.to_string(),
                f.note.clone(),
            ]
        })
        .collect();
    table(
        &[
            "quantity",
            "exponent",
            "value",
            "95% CI samples",
            "95% CI ribbons",
            "n",
            "samples",
            "note",
        ],
        &rows,
        &[false, false, true, false, false, true, true, false],
    )
}

/// The summary as text.
pub fn render(o: &ReportOutput) -> String {
    let s = &o.summary;
    let mut out = format!("report of {}", o.db.display());
    if let Some(c) = &o.campaign {
        out.push_str(&format!(", campaign `{c}`"));
    }
    out.push_str(&format!(
        "\nwritten to {}: report.html, fits.json and {} figures (<name>.png, <name>.svg)\n",
        o.out_dir.display(),
        s.figures.len()
    ));
    out.push_str(&format!(
        "samples: {} finished, {} in the longitudinal fits, {} excluded\n",
        s.n_samples, s.n_longitudinal, s.n_excluded
    ));
    for (reason, n) in &o.excluded_by_reason {
        out.push_str(&format!("  {n} excluded: {reason}\n"));
    }
    if let Some(m) = &o.message {
        out.push_str(&format!("note: {m}\n"));
    }
    let opt = |x: Option<f64>| x.map(|v| sig(v, 4)).unwrap_or_else(|| "null".into());
    let mut bounds: Vec<f64> = o.fits.iter().map(|f| f.lower_bound).collect();
    bounds.dedup();
    for lb in bounds {
        out.push_str(&if lb == 0.0 {
            "\nfits over all samples (1/eps > 0):\n".to_string()
        } else {
            format!("\nfits over 1/eps > {} (--lower-bound):\n", sig(lb, 4))
        });
        out.push_str(&fit_table(
            o.fits.iter().filter(|f| f.lower_bound == lb),
            opt,
        ));
    }
    out.push_str(&format!(
        "\nnt_boundary: {}\nalpha_0 (free fit, all samples): {}\n",
        s.nt_boundary.map_or_else(
            || format!("null ({})", s.nt_boundary_reason),
            |v| format!("1/eps > {}", sig(v, 4))
        ),
        opt(s.alpha_0_free),
    ));
    if let Some(best) = s.wavelength_collapse_best {
        out.push_str(&format!(
            "wavelength normalisation with the least scatter across ribbons: {best} (fits.json, \
             `wavelength_collapse`)\n"
        ));
    }
    let c = &s.continuum;
    if let (Some(lo), Some(mean), Some(hi)) = (c.ratio_min, c.ratio_mean, c.ratio_max) {
        out.push_str(&format!(
            "alpha_c / continuum (ribbon onset, same h/W, T, nu, L/W) over {} samples: min {}, mean {}, max {}; phase differs from the strip's on {}{}\n",
            c.n,
            sig(lo, 4),
            sig(mean, 4),
            sig(hi, 4),
            c.phase_disagreements.len(),
            match c.phase_disagreements.len() {
                0 => String::new(),
                n => format!(
                    " ({}{}; all in fits.json, `continuum`)",
                    c.phase_disagreements[..n.min(5)].join(", "),
                    if n > 5 { ", ..." } else { "" }
                ),
            }
        ));
    }
    if let Some(m) = &s.methods {
        let groups: Vec<String> = m
            .groups
            .iter()
            .map(|(label, n)| format!("{label} ({n})"))
            .collect();
        out.push_str(&format!(
            "onset methods: several ways of seeing the onset, never pooled; the fits above use \
             `{}` only; every group ({}) is fitted in {} (and report.html, \"Onset methods\")\n",
            m.main_fits,
            groups.join(", "),
            m.files.join(", ")
        ));
    }
    out.push_str(&format!(
        "time: load {:.2} s, report {:.2} s\n",
        o.load_s, s.timings.total
    ));
    out
}

/// Load the finished samples of `args` (read-only).
fn load(args: &ReportArgs) -> anyhow::Result<(Vec<SampleRecord>, f64)> {
    let path = &args.db.db;
    let t0 = Instant::now();
    let samples =
        load_samples_from(path, args.campaign.as_deref()).map_err(|e| input_error(path, e))?;
    Ok((samples, t0.elapsed().as_secs_f64()))
}

fn title(args: &ReportArgs) -> String {
    match &args.campaign {
        Some(c) => format!("ribbon report: campaign {c}"),
        None => format!("ribbon report: {}", args.db.db.display()),
    }
}

/// The scaling report of `samples`: fits, figures, `report.html`.
fn scaling_report(
    args: &ReportArgs,
    samples: &[SampleRecord],
    load_s: f64,
) -> anyhow::Result<ReportOutput> {
    let path = &args.db.db;
    let opts = ReportOptions {
        bootstrap: BootstrapOptions {
            resamples: args.resamples,
            seed: args.seed,
        },
        title: title(args),
        lower_bounds: args.lower_bounds.clone(),
        lag_tolerance: args.lag_tolerance,
        ..Default::default()
    };
    let summary = report::write_report(samples, &args.out, &opts)?;
    let (fits, excluded_by_reason) = read_back(&summary.fits_json, &args.lower_bounds)?;
    let what = match &args.campaign {
        Some(c) => format!("campaign `{c}`"),
        None => "the database".to_string(),
    };
    let message = if summary.n_samples == 0 {
        Some(format!(
            "{what} has no finished samples yet: every fit is null (run the jobs first)"
        ))
    } else if summary.n_longitudinal == 0 {
        Some(format!(
            "none of the {} finished samples of {what} is longitudinal: every fit is null",
            summary.n_samples
        ))
    } else {
        None
    };
    Ok(ReportOutput {
        db: path.clone(),
        campaign: args.campaign.clone(),
        out_dir: args.out.clone(),
        load_s,
        fits,
        excluded_by_reason,
        message,
        summary,
    })
}

/// What `ribbon report --study accuracy --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyOutput {
    pub db: PathBuf,
    pub campaign: Option<String>,
    pub out_dir: PathBuf,
    /// `report.html` (with the study section at its end).
    pub report_html: PathBuf,
    /// The scaling report, when the database had longitudinal samples to fit.
    pub report: Option<ReportOutput>,
    /// The study's files.
    pub files: AccuracyFiles,
    /// The study (what `accuracy.json` holds).
    pub study: AccuracyStudy,
}

/// `report.html`: the scaling report when there is something to fit, else
/// a page for the study alone.
fn base_page(
    args: &ReportArgs,
    samples: &[SampleRecord],
    load_s: f64,
) -> anyhow::Result<(Option<ReportOutput>, PathBuf)> {
    if report::partition(samples).0.is_empty() {
        std::fs::create_dir_all(&args.out)
            .map_err(|e| anyhow::anyhow!("{}: {e}", args.out.display()))?;
        let body = format!(
            "<p>No scaling sections: the {} has no finished longitudinal sample to fit ({}              finished in all).</p>\n",
            if args.campaign.is_some() { "campaign" } else { "database" },
            samples.len()
        );
        let html = report::html::write_page(&args.out, &title(args), &body)?;
        Ok((None, html))
    } else {
        let o = scaling_report(args, samples, load_s)?;
        let html = o.summary.report_html.clone();
        Ok((Some(o), html))
    }
}

fn run_accuracy(args: &ReportArgs) -> anyhow::Result<()> {
    let path = &args.db.db;
    let (samples, load_s) = load(args)?;
    let jobs = report::load::accuracy_jobs_from(path, args.campaign.as_deref())
        .map_err(|e| input_error(path, e))?;
    let (report, report_html) = base_page(args, &samples, load_s)?;
    let mut study = accuracy::analyse(&jobs, &AccuracyOptions::default());
    let files = accuracy::write_study(&mut study, &args.out)?;
    report::html::append_section(&report_html, &accuracy::html_section(&study)?)?;
    let output = AccuracyOutput {
        db: path.clone(),
        campaign: args.campaign.clone(),
        out_dir: args.out.clone(),
        report_html,
        report,
        files,
        study,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&output)?);
    } else {
        if let Some(r) = &output.report {
            println!("{}", render(r));
        }
        print!("{}", accuracy::render_text(&output.study));
        println!(
            "\nwritten to {}: accuracy.json, accuracy.csv, {} figures (accuracy_sample<k>.png, .svg), \
             the \"Accuracy study\" section of report.html",
            args.out.display(),
            output.files.figures.len()
        );
    }
    Ok(())
}

/// Run `ribbon report`.
pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    if let Some(sides) = &args.compare {
        return super::report_compare::run(args, sides);
    }
    match args.study {
        None => {
            let (samples, load_s) = load(args)?;
            let output = scaling_report(args, &samples, load_s)?;
            if args.json {
                println!("{}", serde_json::to_string_pretty(&output)?);
            } else {
                print!("{}", render(&output));
            }
            Ok(())
        }
        Some(StudyKind::Accuracy) => run_accuracy(args),
        Some(StudyKind::Stability) => run_stability(args),
    }
}

/// What `ribbon report --study stability --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityOutput {
    /// The database read.
    pub db: PathBuf,
    /// The campaign, if one was chosen.
    pub campaign: Option<String>,
    /// The files written.
    pub files: stability::StudyFiles,
    /// The tables.
    pub study: stability::StabilityStudy,
}

/// The study as text: counts, then every table.
pub fn render_stability(o: &StabilityOutput) -> String {
    let s = &o.study;
    let mut out = format!("stability study of {}", o.db.display());
    if let Some(c) = &o.campaign {
        out.push_str(&format!(", campaign `{c}`"));
    }
    let files = &o.files;
    out.push_str(&format!(
        "\nwritten to {}: report.html, stability.json, stability.csv and {} figures\n",
        files
            .json
            .parent()
            .map_or_else(|| ".".into(), |p| p.display().to_string()),
        files.figures.len()
    ));
    let join = |m: &BTreeMap<String, usize>| {
        if m.is_empty() {
            "none".to_string()
        } else {
            m.iter()
                .map(|(k, v)| format!("{v} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    out.push_str(&format!(
        "jobs: {}; failures by class: {}\n",
        join(&s.jobs_by_state),
        join(&s.failures_by_class)
    ));
    for t in stability::tables(s) {
        out.push_str(&format!("\n{}:\n", t.title));
        if t.rows.is_empty() {
            out.push_str("  (no jobs)\n");
            continue;
        }
        let right: Vec<bool> = t
            .head
            .iter()
            .map(|h| !matches!(*h, "outcome" | "series"))
            .collect();
        out.push_str(&table(&t.head, &t.rows, &right));
    }
    out
}

/// `ribbon report --study stability`.
fn run_stability(args: &ReportArgs) -> anyhow::Result<()> {
    let path = &args.db.db;
    let conn =
        crate::store::open_read_only(path).map_err(|e| input_error(path, LoadError::Store(e)))?;
    let jobs = report::load::stability_jobs(&conn, args.campaign.as_deref())
        .map_err(|e| input_error(path, e))?;
    let study = stability::analyse(&jobs);
    let title = match &args.campaign {
        Some(c) => format!("ribbon stability study: campaign {c}"),
        None => format!("ribbon stability study: {}", path.display()),
    };
    let files = stability::write_study(&study, &args.out, &title)?;
    let output = StabilityOutput {
        db: path.clone(),
        campaign: args.campaign.clone(),
        files,
        study,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&output)?);
    } else {
        print!("{}", render_stability(&output));
    }
    Ok(())
}
