//! `ribbon onset`: the continuum onset of the infinite strip (linear
//! stability analysis, `crate::lsa`), in a fraction of a second per tension.
//!
//! The question "where does this ribbon first wrinkle, with which
//! wavelength, and does it wrinkle at all before it buckles across its
//! width" needs no mesh: this answers it for one tension or a list, which
//! is how to place a sweep's tensions inside the longitudinal phase before
//! spending hours on meshes.

use clap::Args;
use serde_json::json;

use crate::lsa::{self, LsaSettings, StripSpec};
use crate::units;

/// `ribbon onset` arguments.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Model: a shallow-shell perturbation of the helicoid, Fourier along the ribbon,\ncubic Hermite elements across the width (see src/lsa). It is the continuum the meshes\nconverge to (validate convergence); clamps and the finite length are not in it, nor the\nterms beyond thin-plate order but sigma_xx (they matter above eta^2 = alpha T ~ 0.1).\nA sweep with method = \"continuum\" runs it as jobs into a database (SWEEPS.md).\n\nExamples:\n  ribbon onset --h-over-w 0.005 --tension 0.002\n  ribbon onset --h-over-w 0.01 --tension 0.0005,0.001,0.002,0.004,0.008 --json"
)]
pub struct OnsetArgs {
    /// Thickness ratio h/W, in (0, 1).
    #[arg(long, value_name = "RATIO", default_value_t = 0.01)]
    pub h_over_w: f64,
    /// Tensional strain T = F / (E h W), in (0, 1); a comma-separated list scans them.
    #[arg(long, value_name = "T", value_delimiter = ',', default_value = "0.002")]
    pub tension: Vec<f64>,
    /// Poisson ratio, in (-1, 0.5).
    #[arg(long, value_name = "NU", default_value_t = 1.0 / 3.0)]
    pub poisson: f64,
    /// Free length over width L/W (sets the longest wave and the unit of lambda/L).
    #[arg(long, value_name = "RATIO", default_value_t = 0.457 / 0.0254)]
    pub aspect: f64,
    /// Hermite elements across the width (32 converges alpha_c to ~3e-6).
    #[arg(long, value_name = "N", default_value_t = 32)]
    pub elements: usize,
    /// One JSON object per tension (one per line).
    #[arg(long)]
    pub json: bool,
}

/// Print the onset of every requested tension.
pub fn run(args: &OnsetArgs) -> anyhow::Result<()> {
    if args.elements < 4 {
        return Err(super::UsageError(format!(
            "invalid value for --elements: {} (at least 4)",
            args.elements
        ))
        .into());
    }
    let specs: Vec<StripSpec> = args
        .tension
        .iter()
        .map(|&tension| StripSpec {
            h_over_w: args.h_over_w,
            tension,
            poisson: args.poisson,
            aspect: args.aspect,
        })
        .collect();
    for spec in &specs {
        spec.validate().map_err(usage_error)?;
    }
    let settings = LsaSettings::default().elements(args.elements);
    if !args.json {
        println!(
            "h/W {}  nu {:.4}  L/W {:.3}  ({} elements across the width)",
            args.h_over_w, args.poisson, args.aspect, args.elements
        );
        println!(
            "{:>10} {:>9} {:>12} {:>10} {:>10} {:>12}  phase",
            "T", "1/eps", "alpha_c", "lambda/L", "lambda/W", "mode r/W"
        );
    }
    for spec in &specs {
        let t = spec.tension;
        let started = std::time::Instant::now();
        let r = lsa::onset(spec, &settings).map_err(|e| match e {
            invalid @ lsa::LsaError::Invalid { .. } => usage_error(invalid),
            other => anyhow::anyhow!("T = {t}: {other}"),
        })?;
        let inv_eps = units::inv_eps(args.h_over_w, t);
        if args.json {
            println!(
                "{}",
                json!({
                    "h_over_w": args.h_over_w, "tension": t, "inv_eps": inv_eps,
                    "alpha_c": r.alpha_c, "lambda_over_l": r.lambda_over_l,
                    "lambda_over_w": r.wavelength_over_w, "mode_half_width": r.half_width,
                    "phase": r.phase, "evaluations": r.evaluations,
                    "wall_s": started.elapsed().as_secs_f64(),
                })
            );
        } else {
            println!(
                "{:>10} {:>9.2} {:>12.5} {:>10.5} {:>10.4} {:>12.4}  {}",
                t, inv_eps, r.alpha_c, r.lambda_over_l, r.wavelength_over_w, r.half_width, r.phase
            );
        }
    }
    Ok(())
}

/// A parameter the analysis refused, named by its flag: exit status 2.
fn usage_error(e: lsa::LsaError) -> anyhow::Error {
    match e {
        lsa::LsaError::Invalid { field, message } => super::UsageError(format!(
            "invalid value for --{}: {message}",
            field.replace('_', "-")
        ))
        .into(),
        other => other.into(),
    }
}
