//! `ribbon simulate`: one ribbon at one tension, twisted step by step.

use std::io::Write;

use clap::Args;

use crate::experiment::params::{Method, Observe, SampleParams};
use crate::experiment::resolution;
use crate::experiment::run_sample;
use crate::experiment::StepRecord;
use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// `--nodes`: a count, or `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeCount {
    /// This many nodes (the mesh's target).
    Count(usize),
    /// Sized by `experiment::resolution` for the target error.
    Auto,
}

impl std::str::FromStr for NodeCount {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "auto" {
            return Ok(NodeCount::Auto);
        }
        s.parse()
            .map(NodeCount::Count)
            .map_err(|_| {
                format!("expected a whole number of nodes (at least the mesh's floor, at most 2000000) or `auto`, got `{s}`")
            })
    }
}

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
    /// Target node count of the mesh, from the mesh's floor (358 random, 604
    /// structured for L/W = 18; more for longer ribbons) to 2000000, or `auto`:
    /// the structured CST mesh that resolves the predicted mode to --target-error.
    #[arg(long, default_value = "11250", value_name = "N|auto")]
    pub nodes: NodeCount,
    /// With --nodes auto: relative error on alpha_c and lambda_lon to size the mesh for.
    #[arg(long, value_name = "REL")]
    pub target_error: Option<f64>,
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
    /// Largest confinement alpha = eta^2 / T the twist may reach; the sample
    /// stops at max(1.25 alpha_c, largest stress confinement) when that is smaller.
    #[arg(long, default_value_t = 150.0, value_name = "ALPHA")]
    pub alpha_max: f64,
    /// Largest confinement increment on the wrinkled branch before the wavelength is read (the
    /// helicoid is solved only at the stress confinements and around the predicted onset).
    #[arg(long, default_value_t = 2.0, value_name = "ALPHA")]
    pub alpha_step: f64,
    /// Confinements at which the centreline stress is recorded.
    #[arg(long, value_delimiter = ',', default_values_t = vec![30.0, 40.0, 50.0, 60.0], value_name = "A,B,..")]
    pub stress_alphas: Vec<f64>,
    /// Wrinkle amplitude (units of the thickness h) that defines the amplitude-based onset.
    #[arg(long, default_value_t = 0.1, value_name = "H")]
    pub amplitude_threshold: f64,
    /// Relative tolerance on alpha_c of the stability criterion.
    #[arg(long, default_value_t = 1e-4, value_name = "REL")]
    pub onset_tolerance: f64,
    /// What to compute: full (onset, then the wrinkled branch) or onset (stop after the onset and its mode).
    #[arg(long, value_enum, default_value_t = Observe::Full, value_name = "WHAT")]
    pub observe: Observe,
    /// How states are reached: quasistatic (equilibria), or time integration
    /// of Newton's second law, implicit (backward Euler) or explicit (velocity Verlet).
    #[arg(long, value_enum, default_value_t = Method::Quasistatic, value_name = "METHOD")]
    pub method: Method,
    /// Dynamic methods: time step in t0 = W sqrt(rho/E) [default: explicit 0.5 x the
    /// stiffest element's bound, implicit 20].
    #[arg(long, value_name = "T0")]
    pub time_step: Option<f64>,
    /// Dynamic methods: angular velocity d theta/dt of the end-to-end twist, rad per t0 [default: 1e-3].
    #[arg(long, value_name = "RAD_PER_T0")]
    pub twist_rate: Option<f64>,
    /// Dynamic methods: mass-proportional damping c (force -c M v), per t0 [default: 0.005].
    #[arg(long, value_name = "PER_T0")]
    pub damping: Option<f64>,
    /// Dynamic methods: symmetry-breaking imperfection load per area, units of (h/W) E h / W [default: 1e-5].
    #[arg(long, value_name = "LOAD")]
    pub imperfection: Option<f64>,
    /// Newton iteration cap per equilibrium or implicit time step [default: 60].
    #[arg(long, value_name = "N")]
    pub newton_max_iterations: Option<usize>,
    /// Take every Newton step in full (no backtracking line search).
    #[arg(long)]
    pub no_line_search: bool,
    /// Move the free nodes of the mesh by a seeded random fraction of the
    /// spacing, in [0, 0.4] (poorly shaped triangles; the clamps stay).
    #[arg(long, value_name = "FRACTION")]
    pub mesh_jitter: Option<f64>,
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
            nodes: match self.nodes {
                NodeCount::Count(n) => n,
                NodeCount::Auto => SampleParams::default().nodes,
            },
            mesh: self.mesh,
            mirror: !self.no_mirror,
            seed: self.seed,
            stretch: self.stretch,
            alpha_max: self.alpha_max,
            alpha_step: self.alpha_step,
            stress_alphas: self.stress_alphas.clone(),
            amplitude_threshold: self.amplitude_threshold,
            onset_tolerance: self.onset_tolerance,
            observe: self.observe,
            method: self.method,
            time_step: self.time_step,
            twist_rate: self.twist_rate,
            damping: self.damping,
            imperfection: self.imperfection,
            newton_max_iterations: self.newton_max_iterations,
            target_error: None,
            line_search: !self.no_line_search,
            mesh_jitter: self.mesh_jitter,
            probe: None,
            probe_alpha: None,
        };
        p.validate().map_err(super::flag_error)?;
        let p = match (self.nodes, self.target_error) {
            (NodeCount::Auto, target) => {
                let target = target.unwrap_or(resolution::DEFAULT_TARGET_ERROR);
                let chosen = resolution::auto_nodes(&p, target)
                    .map_err(|e| super::UsageError(format!("--nodes auto: {e}")))?;
                SampleParams {
                    nodes: chosen.nodes,
                    target_error: Some(target),
                    ..p
                }
            }
            (NodeCount::Count(_), Some(_)) => {
                return Err(super::UsageError(
                    "--target-error sizes automatic meshes only: give it with --nodes auto".into(),
                )
                .into())
            }
            (NodeCount::Count(_), None) => p,
        };
        let p = if self.method.is_quasistatic() {
            p
        } else {
            p.with_method(self.method)
        };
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
    let eig = s
        .min_eigenvalue
        .map(|v| format!("{v:>11.3e}"))
        .unwrap_or_else(|| format!("{:>11}", "-"));
    let _ = writeln!(
        out,
        "{:>4} {:<8} {:>8.4} {:>8.3} {:>11.4e} {:>11.4e} {:>4} {} {:>8.3} {:>9.4} {:>7.2}",
        s.step,
        s.branch,
        s.eta,
        s.alpha,
        s.energy_stretch,
        s.energy_bend,
        s.newton_iterations,
        eig,
        s.amplitude,
        s.sigma0_over_t,
        s.wall_s
    );
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}"))
        .unwrap_or_else(|| "none".into())
}

/// The JSON of one step.
pub fn step_json(s: &StepRecord) -> serde_json::Value {
    serde_json::json!({
        "step": s.step, "branch": s.branch, "eta": s.eta, "alpha": s.alpha,
        "energy_stretch": s.energy_stretch, "energy_bend": s.energy_bend, "energy_total": s.energy_total,
        "extension": s.extension, "newton_iterations": s.newton_iterations,
        "regularized_iterations": s.regularized_iterations, "gradient_norm": s.gradient_norm,
        "sigma0_over_t": s.sigma0_over_t, "min_eigenvalue": s.min_eigenvalue, "stable": s.stable,
        "amplitude_over_h": s.amplitude, "wall_s": s.wall_s,
        "profile": { "x_over_w": s.profile.x, "sigma_yy_over_t": s.profile.sigma_yy },
    })
}

/// Run `ribbon simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let p = args.sample.params()?;
    if args.json {
        let res = match run_sample(&p, |_| {}) {
            Ok(res) => res,
            Err(e) => {
                // One object on stdout even when failing: the class and the message.
                let out = serde_json::json!({
                    "failure_class": e.class().map(|c| c.as_str()),
                    "error": e.to_string(),
                    "params": serde_json::to_value(&p)?,
                });
                let mut lock = std::io::stdout().lock();
                serde_json::to_writer(&mut lock, &out)?;
                writeln!(lock)?;
                return Err(anyhow::anyhow!("sample failed: {e}"));
            }
        };
        let steps: Vec<serde_json::Value> = res.steps.iter().map(step_json).collect();
        let mut out = serde_json::to_value(&res)?;
        out["steps"] = serde_json::Value::Array(steps);
        out["params"] = serde_json::to_value(&p)?;
        out["phase"] = serde_json::Value::String(res.phase.as_str().into());
        let mut lock = std::io::stdout().lock();
        serde_json::to_writer(&mut lock, &out)?;
        writeln!(lock)?;
        return Ok(());
    }
    println!(
        "ribbon h/W = {}, W = {} m, L = {} m, T = {}, 1/eps = {:.4}; {} mesh ~{} nodes, {} stretching, {}",
        p.h_over_w, p.width, p.length, p.tension, p.inv_eps(), p.mesh, p.nodes, p.stretch, p.method
    );
    println!("step branch        eta    alpha   E_stretch      E_bend  itn  lambda_min amp[h]  sigma0/T  wall_s");
    let res = run_sample(&p, |s| print_row(&mut std::io::stdout().lock(), s))
        .map_err(|e| anyhow::anyhow!("sample failed: {e}"))?;
    println!();
    println!("phase                {}", res.phase.as_str());
    println!(
        "alpha_c              {}  (stability; bracket {:?}, {} onset solves)",
        opt(res.alpha_c),
        res.alpha_c_bracket,
        res.onset_solves
    );
    println!(
        "alpha_c_amplitude    {}  (amplitude > {} h)",
        opt(res.alpha_c_amplitude),
        p.amplitude_threshold
    );
    println!("lambda/L onset       {}", opt(res.lambda_over_l_onset));
    println!(
        "lambda/L wrinkled    {}  (at alpha = {})",
        opt(res.lambda_over_l),
        opt(res.lambda_alpha)
    );
    println!("r_wr/W               {}", opt(res.r_wr_over_w));
    if let Some(d) = &res.dynamics {
        println!(
            "time step            {:.4e} t0  (stiffest-element estimate {:.4e} t0; {} steps to t = {:.1} t0)",
            d.time_step, d.stable_step_estimate, d.time_steps, d.final_time
        );
        println!(
            "twist rate {:e} rad/t0, damping {:e} /t0, imperfection {:e}; {} Newton iterations, max speed {:.3e} W/t0",
            d.twist_rate, d.damping, d.imperfection, d.newton_iterations, d.max_speed
        );
    }
    println!("sigma_c(0)/T         {}", opt(res.sigma_c_over_t));
    for s in &res.stress {
        println!(
            "sigma(0)/T at {:>5.1}  {:.6}  ({})",
            s.alpha,
            s.sigma0_over_t,
            if s.buckled { "buckled" } else { "helicoid" }
        );
    }
    println!(
        "{} nodes, {} unknowns, {} solves, {} Lanczos solves; {:.2} s (equilibrium {:.2}, stability {:.2}, observables {:.2}, setup {:.2})",
        res.nodes,
        res.unknowns,
        res.solves,
        res.eigen_solves,
        res.wall_s,
        res.timings.equilibrium_s,
        res.timings.stability_s,
        res.timings.observables_s,
        res.timings.setup_s
    );
    Ok(())
}
