//! `ribbon simulate`: one ribbon at one tension, twisted step by step.

use std::io::Write;

use clap::Args;

use crate::experiment::params::SampleParams;
use crate::experiment::protocol::{run_twist, StepRecord};
use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// Physics and numerics of one sample; defaults are the reference ribbon
/// (W = 2.54 cm, h/W = 0.01, L = 45.7 cm, E = 3.4 GPa, nu = 1/3, T = 0.005).
#[derive(Debug, Clone, Args)]
pub struct SampleArgs {
    /// Thickness ratio h/W, in (0, 1).
    #[arg(long, default_value_t = 0.01, value_name = "RATIO")]
    pub h_over_w: f64,
    /// Ribbon width W in metres.
    #[arg(long, default_value_t = 0.0254, value_name = "M")]
    pub width: f64,
    /// Ribbon length L in metres (> W).
    #[arg(long, default_value_t = 0.457, value_name = "M")]
    pub length: f64,
    /// Tensional strain T = F / (E h W), in (0, 1).
    #[arg(long, default_value_t = 0.005, value_name = "T")]
    pub tension: f64,
    /// Young's modulus E in pascals.
    #[arg(long, default_value_t = 3.4e9, value_name = "PA")]
    pub youngs_modulus: f64,
    /// Poisson's ratio, in (-1, 0.5).
    #[arg(long, default_value_t = 1.0 / 3.0, value_name = "NU")]
    pub poisson: f64,
    /// Target node count of the mesh (50 .. 2000000).
    #[arg(long, default_value_t = 11250, value_name = "N")]
    pub nodes: usize,
    /// Mesh kind: random (blue noise + Delaunay) or structured (triangular lattice).
    #[arg(long, default_value = "random", value_name = "KIND")]
    pub mesh: MeshKind,
    /// Do not mirror the random node set under x -> -x (breaks the pitchfork symmetry).
    #[arg(long)]
    pub no_mirror: bool,
    /// Stretching model: springs (Van Gelder, the published model) or cst (exact E and nu).
    #[arg(long, default_value = "springs", value_name = "MODEL")]
    pub stretch: StretchModel,
    /// Seed of every random choice (mesh sampling, perturbations).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest confinement alpha = eta^2 / T reached by the twist.
    #[arg(long, default_value_t = 20.0, value_name = "ALPHA")]
    pub alpha_max: f64,
    /// Confinement increment per twist step.
    #[arg(long, default_value_t = 2.0, value_name = "ALPHA")]
    pub alpha_step: f64,
    /// Confinements at which the centreline stress is recorded.
    #[arg(long, value_delimiter = ',', default_values_t = vec![30.0, 40.0, 50.0, 60.0], value_name = "A,B,..")]
    pub stress_alphas: Vec<f64>,
}

impl SampleArgs {
    /// The validated sample parameters (bad values are usage errors naming the flag).
    pub fn params(&self) -> anyhow::Result<SampleParams> {
        let p = SampleParams {
            h_over_w: self.h_over_w,
            width: self.width,
            length: self.length,
            tension: self.tension,
            youngs_modulus: self.youngs_modulus,
            poisson: self.poisson,
            nodes: self.nodes,
            mesh: self.mesh,
            mirror: !self.no_mirror,
            seed: self.seed,
            stretch: self.stretch,
            alpha_max: self.alpha_max,
            alpha_step: self.alpha_step,
            stress_alphas: self.stress_alphas.clone(),
        };
        p.validate().map_err(super::flag_error)?;
        Ok(p)
    }
}

/// `ribbon simulate` arguments.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  ribbon simulate --nodes 3000\n  ribbon simulate --h-over-w 0.005 --tension 0.01 --stretch cst --json > sample.json"
)]
pub struct SimulateArgs {
    /// The sample.
    #[command(flatten)]
    pub sample: SampleArgs,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn print_row(out: &mut impl Write, s: &StepRecord) {
    let _ = writeln!(
        out,
        "{:>4} {:>9.5} {:>8.3} {:>12.5e} {:>12.5e} {:>6} {:>10.4} {:>8.3}",
        s.step,
        s.eta,
        s.alpha,
        s.energy_stretch,
        s.energy_bend,
        s.newton_iterations,
        s.sigma0_over_t,
        s.wall_s
    );
}

/// Run `ribbon simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let p = args.sample.params()?;
    let stdout = std::io::stdout();
    if args.json {
        let run = run_twist(&p, |_| {})?;
        let steps: Vec<serde_json::Value> = run
            .steps
            .iter()
            .map(|s| {
                serde_json::json!({
                    "step": s.step, "eta": s.eta, "alpha": s.alpha,
                    "energy_stretch": s.energy_stretch, "energy_bend": s.energy_bend, "energy_total": s.energy_total,
                    "extension": s.extension, "newton_iterations": s.newton_iterations,
                    "regularized_iterations": s.regularized_iterations, "gradient_norm": s.gradient_norm,
                    "sigma0_over_t": s.sigma0_over_t, "wall_s": s.wall_s,
                    "profile": { "x_over_w": s.profile.x, "sigma_yy_over_t": s.profile.sigma_yy },
                })
            })
            .collect();
        let out = serde_json::json!({
            "params": p,
            "inv_eps": p.inv_eps(),
            "nodes": run.nodes,
            "unknowns": run.unknowns,
            "calibration": run.calibration,
            "wall_s": run.wall_s,
            "steps": steps,
        });
        let mut lock = stdout.lock();
        serde_json::to_writer(&mut lock, &out)?;
        writeln!(lock)?;
    } else {
        let mut lock = stdout.lock();
        writeln!(
            lock,
            "ribbon h/W = {}, W = {} m, L = {} m, T = {}, 1/eps = {:.4}, {} mesh ~{} nodes, {} stretching",
            p.h_over_w,
            p.width,
            p.length,
            p.tension,
            p.inv_eps(),
            p.mesh,
            p.nodes,
            p.stretch
        )?;
        writeln!(
            lock,
            "step       eta    alpha     E_stretch       E_bend newton  sigma0/T   wall_s"
        )?;
        drop(lock);
        let run = run_twist(&p, |s| print_row(&mut std::io::stdout().lock(), s))?;
        println!(
            "{} nodes, {} unknowns; springs scale {:.4}, hinge c = {:.4}; {:.2} s",
            run.nodes,
            run.unknowns,
            run.calibration.spring_scale,
            run.calibration.bend.c,
            run.wall_s
        );
    }
    Ok(())
}
