//! `ribbon plan SWEEP`: the jobs a sweep expands to, with an estimated cost,
//! without running or storing anything.

use std::path::PathBuf;

use rusqlite::OptionalExtension;
use serde::Serialize;

use super::{human_duration, sig, table};
use crate::experiment::{Method, SampleParams};
use crate::runner::cost::{CostModel, COST_MODEL};
use crate::store::{self, JobState};
use crate::sweep::{self, Sweep};

/// Arguments of `ribbon plan`.
#[derive(Debug, Clone, clap::Args)]
pub struct PlanArgs {
    /// Sweep file (TOML; see SWEEPS.md).
    pub sweep: PathBuf,
    /// Print machine-readable JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Workers assumed for the wall-time estimate [default: available cores].
    #[arg(long, value_name = "N")]
    pub workers: Option<usize>,
    /// Also show each job's state in this database (read-only; jobs already
    /// done there, from any campaign, are left out of the estimate).
    #[arg(long, value_name = "PATH")]
    pub db: Option<PathBuf>,
}

/// One job of a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanJob {
    /// Canonical job id.
    pub id: String,
    /// `h/W`.
    pub h_over_w: f64,
    /// `W` in metres.
    pub width: f64,
    /// `T`.
    pub tension: f64,
    /// `1/eps = T (W/h)^2`.
    pub inv_eps: f64,
    /// Target node count.
    pub nodes: usize,
    /// Seed.
    pub seed: u64,
    /// Estimated equilibria (Newton solves).
    pub steps: u64,
    /// Estimated seconds on one core.
    pub est_seconds: f64,
    /// State in the database given with `--db` (`None`: not stored there, or no `--db`).
    pub state: Option<JobState>,
    /// All parameters.
    pub params: SampleParams,
}

/// What `ribbon plan` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Campaign name.
    pub campaign: String,
    /// Sweep file.
    pub file: String,
    /// Description from the file.
    pub description: Option<String>,
    /// Number of jobs.
    pub count: usize,
    /// Of those, how many are already done in the `--db` database.
    pub done: usize,
    /// Smallest and largest `1/eps`.
    pub inv_eps_range: [f64; 2],
    /// The jobs, in queue order.
    pub jobs: Vec<PlanJob>,
    /// The cost estimate.
    pub estimate: Estimate,
}

/// The cost estimate of a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// The model's statement.
    pub model: String,
    /// Its constants.
    pub cost_model: CostModel,
    /// Sum of the estimates of the jobs still to run (one core).
    pub cpu_seconds: f64,
    /// Workers assumed.
    pub workers: usize,
    /// Wall time with the jobs handed out in queue order to the first free worker.
    pub wall_seconds: f64,
}

/// Build the plan of a sweep; `states` gives each job's state in a database
/// (same order as `sweep.jobs`), if one was consulted.
pub fn plan(sweep: &Sweep, workers: usize, states: Option<&[Option<JobState>]>) -> Plan {
    let workers = workers.max(1);
    let jobs: Vec<PlanJob> = sweep
        .jobs
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let p = &j.params;
            PlanJob {
                state: states.and_then(|s| s[i]),
                id: j.id.clone(),
                h_over_w: p.h_over_w,
                width: p.width,
                tension: p.tension,
                inv_eps: p.inv_eps(),
                nodes: p.nodes,
                seed: p.seed,
                steps: COST_MODEL.steps(p),
                est_seconds: COST_MODEL.seconds(p),
                params: p.clone(),
            }
        })
        .collect();
    let mut load = vec![0.0f64; workers];
    let todo = || jobs.iter().filter(|j| j.state != Some(JobState::Done));
    for j in todo() {
        let (i, _) = load
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("at least one worker");
        load[i] += j.est_seconds;
    }
    let inv = jobs.iter().map(|j| j.inv_eps);
    let lo = inv.clone().fold(f64::INFINITY, f64::min);
    let hi = inv.fold(f64::NEG_INFINITY, f64::max);
    Plan {
        campaign: sweep.campaign.clone(),
        file: sweep.path.display().to_string(),
        description: sweep.description.clone(),
        count: jobs.len(),
        done: jobs.len() - todo().count(),
        inv_eps_range: [lo, hi],
        estimate: Estimate {
            model: COST_MODEL.describe(),
            cost_model: COST_MODEL,
            cpu_seconds: todo().map(|j| j.est_seconds).sum(),
            workers,
            wall_seconds: load.into_iter().fold(0.0, f64::max),
        },
        jobs,
    }
}

/// The plan as text.
pub fn render(plan: &Plan) -> String {
    let with_state = plan.jobs.iter().any(|j| j.state.is_some());
    let mut out = format!(
        "campaign `{}` ({}): {} jobs, 1/eps {} .. {}\n",
        plan.campaign,
        plan.file,
        plan.count,
        sig(plan.inv_eps_range[0], 4),
        sig(plan.inv_eps_range[1], 4)
    );
    if let Some(d) = &plan.description {
        out.push_str(&format!("  {d}\n"));
    }
    out.push('\n');
    let rows: Vec<Vec<String>> = plan
        .jobs
        .iter()
        .map(|j| {
            let mut row = vec![
                j.id[..12].to_string(),
                sig(j.h_over_w, 4),
                sig(j.width, 4),
                sig(j.tension, 4),
                sig(j.inv_eps, 4),
                // A continuum job builds no mesh: its node count is unused.
                if j.params.method == Method::Continuum {
                    "-".to_string()
                } else {
                    j.nodes.to_string()
                },
                j.seed.to_string(),
                j.steps.to_string(),
                if j.est_seconds < 1.0 {
                    sig(j.est_seconds, 2)
                } else {
                    format!("{:.0}", j.est_seconds)
                },
            ];
            if with_state {
                row.push(j.state.map_or("new".to_string(), |s| s.to_string()));
            }
            row
        })
        .collect();
    let mut headers = vec![
        "id", "h/W", "W [m]", "T", "1/eps", "nodes", "seed", "solves", "est [s]",
    ];
    if with_state {
        headers.push("state");
    }
    out.push_str(&table(
        &headers,
        &rows,
        &[false, true, true, true, true, true, true, true, true, false],
    ));
    let e = &plan.estimate;
    if plan.done > 0 {
        out.push_str(&format!(
            "\n{} of {} jobs are already done in the database and are not counted below\n",
            plan.done, plan.count
        ));
    }
    out.push_str(&format!(
        "\nestimated cost: {} of CPU, about {} of wall time on {} worker{}\n(estimate only: {})\n",
        human_duration(e.cpu_seconds),
        human_duration(e.wall_seconds),
        e.workers,
        if e.workers == 1 { "" } else { "s" },
        e.model
    ));
    out
}

/// Run `ribbon plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let sweep = sweep::load(&args.sweep)?;
    let workers = args.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if workers == 0 {
        return Err(super::InputError("--workers must be at least 1".into()).into());
    }
    let states = match &args.db {
        None => None,
        Some(path) => {
            let conn = store::open_read_only(path).map_err(|e| match e {
                store::StoreError::Missing(_) => anyhow::Error::new(super::InputError(format!(
                    "no database at {}",
                    path.display()
                ))),
                e => e.into(),
            })?;
            let mut stmt = conn.prepare("SELECT state FROM jobs WHERE id = ?1")?;
            let mut states = Vec::with_capacity(sweep.jobs.len());
            for j in &sweep.jobs {
                let s: Option<String> = stmt.query_row([&j.id], |r| r.get(0)).optional()?;
                states.push(s.map(|s| s.parse::<JobState>()).transpose()?);
            }
            Some(states)
        }
    };
    let p = plan(&sweep, workers, states.as_deref());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&p)?);
    } else {
        print!("{}", render(&p));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn estimate_follows_the_model_and_schedules_in_order() {
        let s = sweep::parse(
            Path::new("p.toml"),
            "campaign = \"p\"\n[fixed]\nalpha_max = 60\nalpha_step = 2\n\
             [[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\nnodes = 1000\ntension = [0.001, 0.002, 0.004]\n\
             [[ribbon]]\nh_over_w = 0.01\nwidth = 0.0254\nnodes = 8000\ntension = 0.003\n",
        )
        .unwrap();
        let p = plan(&s, 2, None);
        assert_eq!(p.count, 4);
        let m = COST_MODEL;
        let small = m.hinge.seconds(1000.0);
        let big = m.hinge.seconds(8000.0);
        assert!((p.jobs[0].est_seconds - small).abs() < 1e-9);
        // The default stress confinements 30, 40, 50, 60, all within alpha_max = 60.
        assert_eq!(p.jobs[0].steps, 4 + crate::runner::EQUILIBRIA_FULL);
        assert!((p.estimate.cpu_seconds - (3.0 * small + big)).abs() < 1e-9);
        // Jobs go to the first free worker: w0 = small + small, w1 = small + big.
        assert!((p.estimate.wall_seconds - (small + big)).abs() < 1e-9);
        assert_eq!(p.inv_eps_range, [10.0, 40.0]);
        let text = render(&p);
        assert!(text.contains("4 jobs"), "{text}");
        assert!(text.contains(&p.jobs[3].id[..12]), "{text}");
        assert!(text.contains("estimate only"), "{text}");
        assert!(!text.contains("state"), "{text}");

        // Jobs already done elsewhere are shown and left out of the estimate.
        let states = [Some(JobState::Done), None, Some(JobState::Queued), None];
        let p = plan(&s, 2, Some(&states));
        assert_eq!(p.done, 1);
        assert!((p.estimate.cpu_seconds - (2.0 * small + big)).abs() < 1e-9);
        assert!((p.estimate.wall_seconds - (small + big)).abs() < 1e-9);
        let text = render(&p);
        assert!(text.contains("1 of 4 jobs are already done"), "{text}");
        assert!(
            text.contains(" done\n") && text.contains(" new\n"),
            "{text}"
        );
    }
}
