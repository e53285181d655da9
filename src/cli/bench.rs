//! `ribbon bench newton`: time the parts of one Newton iteration.
//! `ribbon bench sample`: one whole sample, its work counts, and its cost in
//! numeric factorisations of its own mesh (a figure that does not depend on
//! the machine, which `wall_s` does by 2x).

use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Subcommand};

use crate::experiment::setup::{calibrated_ribbon, newton_settings, sample_mesh, sample_ribbon};
use crate::experiment::SampleParams;
use crate::report::scaling::fit::median;
use crate::solver::linear::SparseCholesky;
use crate::solver::newton::{minimize, NewtonWorkspace};
use crate::units;

/// `ribbon bench` arguments.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// What to time.
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// Benchmarks.
#[derive(Debug, Clone, Subcommand)]
pub enum BenchWhat {
    /// Assembly, numeric factorisation, solve and line search of one Newton iteration.
    Newton(NewtonBenchArgs),
    /// One sample (the `simulate` flags), its work counts and its cost in
    /// factorisations: wall time / median numeric factorisation of its Hessian.
    Sample(Box<SampleBenchArgs>),
}

/// `ribbon bench sample` arguments.
#[derive(Debug, Clone, Args)]
pub struct SampleBenchArgs {
    /// The sample.
    #[command(flatten)]
    pub sample: super::simulate::SampleArgs,
    /// Factorisations timed after the sample (the median is the unit).
    #[arg(long, default_value_t = 7, value_name = "N")]
    pub repeat: usize,
    /// One JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `ribbon bench newton` arguments.
#[derive(Debug, Clone, Args)]
pub struct NewtonBenchArgs {
    /// Target node count of the mesh (nodes).
    #[arg(long, value_name = "N", default_value_t = 11250)]
    pub nodes: usize,
    /// Stretching model (springs or cst).
    #[arg(long, value_name = "MODEL", default_value = "springs")]
    pub stretch: crate::mechanics::StretchModel,
    /// Threads for assembly and factorisation (threads; 1 = one core).
    #[arg(long, value_name = "T", default_value_t = 1)]
    pub threads: usize,
    /// Repetitions (runs; the median of each part is reported, in seconds).
    #[arg(long, value_name = "N", default_value_t = 7)]
    pub repeat: usize,
    /// One JSON object on stdout (times in seconds, keys ending in `_s`).
    #[arg(long)]
    pub json: bool,
}

/// Run a benchmark.
pub fn run(args: &BenchArgs) -> anyhow::Result<ExitCode> {
    match &args.what {
        BenchWhat::Newton(a) => newton(a),
        BenchWhat::Sample(a) => sample(a),
    }
}

fn newton(a: &NewtonBenchArgs) -> anyhow::Result<ExitCode> {
    let p = SampleParams {
        nodes: a.nodes,
        stretch: a.stretch,
        ..Default::default()
    };
    p.validate().map_err(super::flag_error)?;
    if a.threads == 0 || a.repeat == 0 {
        return Err(super::UsageError("--threads and --repeat must be at least 1".into()).into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()?;
    let par = if a.threads == 1 {
        faer::Par::Seq
    } else {
        faer::Par::rayon(a.threads)
    };
    let mesh = sample_mesh(&p)?;
    let (mut ribbon, _) = calibrated_ribbon(&p, mesh)?;
    // Time the iteration at the equilibrium of alpha = 12 (a positive definite Hessian).
    let theta = units::theta_for_alpha(12.0, p.tension, 1.0, ribbon.length());
    ribbon.set_twist(theta);
    let mut q = ribbon.helicoid();
    let mut ws = NewtonWorkspace::new(&ribbon.model, par)?;
    let report = minimize(&ribbon.model, &mut q, &newton_settings(&ribbon), &mut ws);
    anyhow::ensure!(
        report.converged(),
        "equilibrium at alpha = 12 did not converge: {:?}",
        report.termination
    );
    let model = &ribbon.model;
    let n = model.n_unknowns;
    let (mut asm, mut fac, mut sol, mut ls, mut it) = (vec![], vec![], vec![], vec![], vec![]);
    let mut chol = SparseCholesky::analyze(model.pattern(), par)?;
    let mut g = vec![0.0; n];
    let mut h = vec![0.0; model.pattern().nnz()];
    pool.install(|| -> anyhow::Result<()> {
        for _ in 0..a.repeat {
            let t_all = Instant::now();
            let t = Instant::now();
            model.assemble(&q, false, &mut g, &mut h);
            asm.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            chol.factorize(&h)?;
            fac.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let mut x: Vec<f64> = g.iter().map(|v| -v).collect();
            chol.solve_in_place(&mut x);
            let mut r = vec![0.0; n];
            model.pattern().sym_mul(&h, &x, &mut r);
            sol.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let trial: Vec<f64> = q.iter().zip(&x).map(|(a, b)| a + b).collect();
            std::hint::black_box(model.energy(&trial));
            ls.push(t.elapsed().as_secs_f64());
            it.push(t_all.elapsed().as_secs_f64());
        }
        Ok(())
    })?;
    let out = serde_json::json!({
        "nodes": ribbon.mesh.nodes.len(),
        "unknowns": n,
        "hessian_nnz": model.pattern().nnz(),
        "factor_nnz": chol.factor_nnz(),
        "threads": a.threads,
        "stretch": a.stretch,
        "repeat": a.repeat,
        "assembly_s": median(&mut asm).unwrap_or(f64::NAN),
        "factorization_s": median(&mut fac).unwrap_or(f64::NAN),
        "solve_s": median(&mut sol).unwrap_or(f64::NAN),
        "line_search_s": median(&mut ls).unwrap_or(f64::NAN),
        "iteration_s": median(&mut it).unwrap_or(f64::NAN),
    });
    if a.json {
        println!("{out}");
    } else {
        for (k, v) in out.as_object().unwrap() {
            println!("{k:>16}  {v}");
        }
        println!("(medians over {} repetitions; line_search_s is one energy evaluation, the common case of a full step)", a.repeat);
    }
    Ok(ExitCode::SUCCESS)
}

/// Run the sample on this thread (one core, as a campaign worker does), then
/// time `repeat` numeric factorisations of its Hessian at the untwisted
/// equilibrium (positive definite: every factorisation runs to the end).
fn sample(a: &SampleBenchArgs) -> anyhow::Result<ExitCode> {
    let p = a.sample.params()?;
    if p.method == crate::experiment::Method::Continuum {
        // Its unit is a factorisation of the sample's mesh, which the strip has not.
        return Err(super::UsageError(
            "bench sample states a sample's cost in factorisations of its mesh's Hessian; --method continuum builds no mesh (time it with ribbon onset --json, wall_s)".into(),
        )
        .into());
    }
    if a.repeat == 0 {
        return Err(super::UsageError("--repeat must be at least 1".into()).into());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let res = pool
        .install(|| crate::experiment::run_sample(&p, |_| {}))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let factorization_s = pool.install(|| median_factorization(&p, a.repeat))?;
    let t = &res.timings;
    let out = serde_json::json!({
        "nodes": res.nodes,
        "unknowns": res.unknowns,
        "alpha_c": res.alpha_c,
        "phase": res.phase.as_str(),
        "wall_s": res.wall_s,
        "factorization_s": factorization_s,
        "cost_in_factorisations": res.wall_s / factorization_s,
        "counts": res.counts,
        "split_s": {
            "setup": t.setup_s,
            "equilibria": t.equilibrium_s,
            "stability": t.stability_s,
            "observables": t.observables_s,
        },
        "split_in_factorisations": {
            "setup": t.setup_s / factorization_s,
            "equilibria": t.equilibrium_s / factorization_s,
            "stability": t.stability_s / factorization_s,
            "observables": t.observables_s / factorization_s,
        },
        "steps": res.steps.len(),
    });
    if a.json {
        println!("{out}");
    } else {
        print!("{}", crate::report::text::json_tree(&out, 0));
        println!("(one core; factorization_s is the median of {} numeric factorisations of this mesh's Hessian, timed after the sample in the same process)", a.repeat);
    }
    Ok(ExitCode::SUCCESS)
}

/// Median time of a numeric factorisation of the sample's Hessian (on the
/// mesh the sample just built, shared through `setup::sample_ribbon`).
fn median_factorization(p: &SampleParams, repeat: usize) -> anyhow::Result<f64> {
    let (ribbon, _) = sample_ribbon(p)?;
    let mut q = ribbon.helicoid();
    let mut ws = NewtonWorkspace::new(&ribbon.model, faer::Par::Seq)?;
    let report = minimize(&ribbon.model, &mut q, &newton_settings(&ribbon), &mut ws);
    anyhow::ensure!(report.converged(), "untwisted equilibrium did not converge");
    let model = &ribbon.model;
    let mut g = vec![0.0; model.n_unknowns];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.assemble(&q, false, &mut g, &mut h);
    let mut chol = SparseCholesky::analyze(model.pattern(), faer::Par::Seq)?;
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        chol.factorize(&h)?;
        times.push(t.elapsed().as_secs_f64());
    }
    median(&mut times).ok_or_else(|| anyhow::anyhow!("no factorisation timed"))
}
