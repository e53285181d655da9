//! `ribbon bench newton`: time the parts of one Newton iteration.

use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Subcommand};

use crate::experiment::protocol::{calibrated_ribbon, newton_settings, sample_mesh};
use crate::experiment::SampleParams;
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

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Run a benchmark.
pub fn run(args: &BenchArgs) -> anyhow::Result<ExitCode> {
    match &args.what {
        BenchWhat::Newton(a) => newton(a),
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
        "assembly_s": median(&mut asm),
        "factorization_s": median(&mut fac),
        "solve_s": median(&mut sol),
        "line_search_s": median(&mut ls),
        "iteration_s": median(&mut it),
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
