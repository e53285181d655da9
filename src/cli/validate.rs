//! `ribbon validate NAME`: the physics checks of PHYSICS.md.

use std::process::ExitCode;

use clap::Args;

use crate::validate::{self, CHECKS};

/// `ribbon validate` arguments.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Checks:\n  derivatives  kernel and assembled gradients/Hessians against central differences\n  stretch      uniaxial tension: effective E and nu (cst exact; springs between bounds from their triangles)\n  bend         cylinders at 0/45/90 deg and a twist: B_eff/B and the bending Poisson ratio of hinge and shell\n  helicoid     stress profile below alpha = 24 against the analytic helicoid (springs judged from 11250 nodes)\n  thin-limit   onsets of ever thinner ribbons (T = 0.4 h/W) extrapolated to eps -> 0: alpha_0 = 24 +- 1\n  convergence  alpha_c and lambda_lon on N, 2N, 4N, 8N nodes (--nodes N, default 3000): order, Richardson\n  all          every check; exit status 1 if any fails\n\nExamples:\n  ribbon validate helicoid --nodes 11250 --json\n  ribbon validate all"
)]
pub struct ValidateArgs {
    /// Which check to run.
    #[arg(value_name = "NAME")]
    pub name: String,
    /// Target node count of the meshes (default: the check's own).
    #[arg(long, value_name = "N")]
    pub nodes: Option<usize>,
    /// One JSON object per check on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Refuse a `--nodes` below the coarsest mesh the checks can use: the
/// reference ribbon's floor (`params::min_nodes`) on every mesh kind they
/// build (random only for `derivatives`, both kinds for the others).
fn check_nodes(names: &[&str], n: usize) -> anyhow::Result<()> {
    use crate::experiment::params::{min_nodes, MAX_NODES};
    use crate::mesh::MeshKind;
    let aspect = crate::experiment::SampleParams::default().aspect();
    let (floor, kind) = names
        .iter()
        .flat_map(|name| match *name {
            "derivatives" => vec![MeshKind::Random],
            _ => vec![MeshKind::Random, MeshKind::Structured],
        })
        .map(|kind| (min_nodes(kind, aspect), kind))
        .max_by_key(|f| f.0)
        .unwrap_or((50, MeshKind::Random));
    if (floor..=MAX_NODES).contains(&n) {
        return Ok(());
    }
    Err(super::UsageError(format!(
        "invalid value for --nodes: must be between {floor} and {MAX_NODES} for {}, got {n} (a coarser {kind} mesh of the reference ribbon, L/W = {aspect:.2}, is too coarse for the bending calibration)",
        names.join(", ")
    ))
    .into())
}

/// Run the named check(s); exit status 1 if any fails.
pub fn run(args: &ValidateArgs) -> anyhow::Result<ExitCode> {
    let names: Vec<&str> = if args.name == "all" {
        CHECKS.to_vec()
    } else if CHECKS.contains(&args.name.as_str()) {
        vec![args.name.as_str()]
    } else {
        return Err(super::UsageError(format!(
            "unknown check `{}` (expected one of: {}, all)",
            args.name,
            CHECKS.join(", ")
        ))
        .into());
    };
    if let Some(n) = args.nodes {
        check_nodes(&names, n)?;
    }
    let mut all_pass = true;
    for name in names {
        let report =
            validate::run(name, args.nodes).map_err(|e| anyhow::anyhow!("check {name}: {e}"))?;
        all_pass &= report.pass;
        if args.json {
            let mut obj = serde_json::json!({ "name": report.name, "pass": report.pass, "criteria": report.criteria });
            if let (Some(o), serde_json::Value::Object(f)) = (obj.as_object_mut(), &report.figures)
            {
                for (k, v) in f {
                    o.insert(k.clone(), v.clone());
                }
            }
            println!("{obj}");
        } else {
            println!(
                "{:<12} {}  ({})",
                report.name,
                if report.pass { "PASS" } else { "FAIL" },
                report.criteria
            );
            print!("{}", crate::report::text::json_tree(&report.figures, 1));
        }
    }
    Ok(if all_pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
