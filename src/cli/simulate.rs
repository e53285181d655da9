//! `ribbon simulate`: one ribbon at one tension, twisted step by step.

use std::io::Write;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Arg, ArgAction, ArgMatches, Args, Command, FromArgMatches};

use crate::experiment::params::{
    continuum_refuses, Domain, Flag, Method, Param, SampleParams, Value, MAX_NODES, PARAMS,
};
use crate::experiment::resolution;
use crate::experiment::run_sample;
use crate::experiment::StepRecord;

/// Physics and numerics of one sample: one flag per parameter of the table
/// (`experiment::params::PARAMS`) whose item has one, with its help, value
/// name and default; defaults are the reference ribbon (W = 2.54 cm,
/// h/W = 0.01, L = 45.7 cm, E = 3.4 GPa, nu = 1/3, T = 0.002).
#[derive(Debug, Clone)]
pub struct SampleArgs {
    /// The flags given, over the defaults; not yet validated.
    given: SampleParams,
    /// `--nodes auto`: the count is chosen for the target error.
    auto_nodes: bool,
    /// `--target-error`, which sizes automatic meshes only.
    target_error: Option<f64>,
    /// The parameters whose flags were given on the command line (so a
    /// flag `--method continuum` would ignore is refused even at its default).
    given_flags: Vec<&'static str>,
}

/// What one flag's value says.
#[derive(Debug, Clone)]
enum Given {
    Value(Value),
    AutoNodes,
}

/// The parameter of `--target-error`: it sizes `--nodes auto`, and is set
/// on the sample with the node count it chose.
const TARGET_ERROR: &str = "target_error";

/// The parameters that have a flag, in table order.
fn flagged() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|p| p.spec.flag != Flag::No)
}

fn real(s: &str) -> Result<Given, String> {
    s.parse::<f64>()
        .map(|x| Given::Value(Value::Real(x)))
        .map_err(|e| e.to_string())
}

fn node_count(s: &str) -> Result<Given, String> {
    if s == "auto" {
        return Ok(Given::AutoNodes);
    }
    s.parse::<u64>()
        .map(|n| Given::Value(Value::Count(n)))
        .map_err(|_| {
            format!("expected a whole number of nodes (at least the mesh's floor, at most {MAX_NODES}) or `auto`, got `{s}`")
        })
}

/// A text the command keeps for the process (clap without its `string`
/// feature takes `&'static str`): the flag names and defaults, built once.
fn keep(s: String) -> &'static str {
    s.leak()
}

/// The flag of `param`: its value parser by domain, help, value name, default.
fn flag_arg(param: &'static Param) -> Arg {
    let spec = &param.spec;
    let arg = Arg::new(param.name)
        .long(keep(param.flag()))
        .help(spec.help);
    if spec.flag == Flag::Negated {
        return arg.action(ArgAction::SetTrue);
    }
    let arg = arg.value_name(spec.var).action(ArgAction::Set);
    let arg = match spec.domain {
        Domain::Real { .. } => arg.value_parser(real),
        Domain::Reals { .. } => arg
            .value_parser(real)
            .value_delimiter(',')
            .action(ArgAction::Append),
        // A plain `u64`, which `cli::negative_numbers` gives its range in errors.
        Domain::Count { .. } => arg.value_parser(clap::value_parser!(u64)),
        Domain::Choice(names) => {
            arg.value_parser(PossibleValuesParser::new(names).map(|w| Given::Value(Value::Word(w))))
        }
        Domain::Nodes => arg.value_parser(node_count),
        Domain::Bool => unreachable!("a switch's flag is negated: {}", param.name),
    };
    match param.default_value() {
        Some(Value::Reals(xs)) => arg.default_values(xs.iter().map(|x| keep(x.to_string()))),
        Some(v) => arg.default_value(keep(v.to_string())),
        None => arg,
    }
}

impl Args for SampleArgs {
    fn augment_args(cmd: Command) -> Command {
        flagged().fold(cmd, |cmd, param| cmd.arg(flag_arg(param)))
    }
    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl FromArgMatches for SampleArgs {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut args = SampleArgs {
            given: SampleParams::default(),
            auto_nodes: false,
            target_error: None,
            given_flags: Vec::new(),
        };
        args.update_from_arg_matches(m)?;
        Ok(args)
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        for param in flagged() {
            if m.value_source(param.name) == Some(clap::parser::ValueSource::CommandLine) {
                self.given_flags.push(param.name);
            }
            if param.spec.flag == Flag::Negated {
                if m.get_flag(param.name) {
                    (param.set)(&mut self.given, &Value::Bool(false));
                }
                continue;
            }
            if let Domain::Count { .. } = param.spec.domain {
                if let Some(n) = m.get_one::<u64>(param.name) {
                    (param.set)(&mut self.given, &Value::Count(*n));
                }
                continue;
            }
            let Some(given) = m.get_many::<Given>(param.name) else {
                continue;
            };
            let mut reals = Vec::new();
            for g in given {
                match g {
                    Given::AutoNodes => self.auto_nodes = true,
                    Given::Value(Value::Real(x)) if param.name == TARGET_ERROR => {
                        self.target_error = Some(*x)
                    }
                    Given::Value(Value::Real(x))
                        if matches!(param.spec.domain, Domain::Reals { .. }) =>
                    {
                        reals.push(*x)
                    }
                    Given::Value(v) => (param.set)(&mut self.given, v),
                }
            }
            if matches!(param.spec.domain, Domain::Reals { .. }) {
                (param.set)(&mut self.given, &Value::Reals(reals));
            }
        }
        Ok(())
    }
}

impl SampleArgs {
    /// The validated sample parameters (bad values are usage errors naming the flag).
    pub fn params(&self) -> anyhow::Result<SampleParams> {
        let p = self.given.clone();
        self.continuum_flags(&p)?;
        p.validate().map_err(super::flag_error)?;
        let p = match (self.auto_nodes, self.target_error) {
            (true, target) => {
                let target = target.unwrap_or(resolution::DEFAULT_TARGET_ERROR);
                let chosen = resolution::auto_nodes(&p, target)
                    .map_err(|e| super::UsageError(format!("--nodes auto: {e}")))?;
                SampleParams {
                    nodes: chosen.nodes,
                    target_error: Some(target),
                    ..p
                }
            }
            (false, Some(_)) => {
                return Err(super::UsageError(
                    "--target-error sizes automatic meshes only: give it with --nodes auto".into(),
                )
                .into())
            }
            (false, None) => p,
        };
        let p = if p.method.is_quasistatic() {
            p
        } else {
            let method = p.method;
            p.with_method(method)
        };
        Ok(p)
    }

    /// With `--method continuum`, refuse a flag the strip would ignore
    /// (`--nodes auto` included), given at any value.
    fn continuum_flags(&self, p: &SampleParams) -> anyhow::Result<()> {
        if p.method != Method::Continuum {
            return Ok(());
        }
        let ignored = self
            .given_flags
            .iter()
            .filter_map(|name| Param::named(name))
            .find(|q| !q.spec.continuum);
        match ignored {
            Some(q) => Err(super::UsageError(format!(
                "invalid value for --{}: {} (with --method continuum)",
                q.flag(),
                continuum_refuses()
            ))
            .into()),
            None => Ok(()),
        }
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
    let ribbon = format!(
        "ribbon h/W = {}, W = {} m, L = {} m, T = {}, 1/eps = {:.4}",
        p.h_over_w,
        p.width,
        p.length,
        p.tension,
        p.inv_eps()
    );
    if p.method == Method::Continuum {
        println!("{ribbon}; continuum (the infinite strip's onset, no mesh)");
    } else {
        println!(
            "{ribbon}; {} mesh ~{} nodes, {} stretching, {}",
            p.mesh, p.nodes, p.stretch, p.method
        );
        println!("step branch        eta    alpha   E_stretch      E_bend  itn  lambda_min amp[h]  sigma0/T  wall_s");
    }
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
    if let Some(c) = &res.continuum {
        println!(
            "continuum            {} elements, lambda/W {}, mode half-width {} W; not computed: {}",
            c.elements,
            opt(c.lambda_over_w),
            opt(c.mode_half_width),
            c.not_computed.join(", ")
        );
    }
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
