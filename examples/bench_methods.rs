//! Methods benchmark: prints its figures, asserts nothing.
//!
//! `cargo run --release --example bench_methods -- [NODES] [TWIST_RATE] [METHODS]`
//! (defaults: 800 nodes, `omega = 1e-3` rad/t0, `quasistatic,implicit,explicit`).
//! One coarse reference ribbon (h/W 0.01, T 0.005, springs, random mirrored
//! mesh), stopped at its onset (`observe = onset`; the quasi-static path
//! runs the full sample, since its amplitude onset is read on the wrinkled
//! branch). Per method: wall time, `alpha_c` by the amplitude criterion
//! (and by stability for quasi-static), time steps and the step used. The
//! explicit step is the default, 0.5 of the stiffest element's bound, and
//! the measured stable step is printed beside it.

use std::time::Instant;

use ribbon::experiment::dynamic::{explicit_stable_step, StableStepSearch};
use ribbon::experiment::run_sample;
use ribbon::experiment::{Method, Observe, SampleParams};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let nodes: usize = args.next().map_or(Ok(800), |s| s.parse())?;
    let omega: f64 = args.next().map_or(Ok(1e-3), |s| s.parse())?;
    let methods: Vec<Method> = args
        .next()
        .unwrap_or_else(|| "quasistatic,implicit,explicit".into())
        .split(',')
        .map(|s| s.parse::<Method>().map_err(anyhow::Error::msg))
        .collect::<Result<_, _>>()?;
    let base = SampleParams {
        nodes,
        alpha_step: 4.0,
        alpha_max: 40.0,
        stress_alphas: vec![20.0],
        ..Default::default()
    };
    println!(
        "reference ribbon h/W {}, T {}, 1/eps {}, ~{} nodes; dynamic: omega {omega:e} rad/t0",
        base.h_over_w,
        base.tension,
        base.inv_eps(),
        nodes
    );
    if methods.contains(&Method::Explicit) {
        let t = Instant::now();
        let s = explicit_stable_step(&base, &StableStepSearch::default())?;
        println!(
            "explicit stable step: measured {:.4e} t0 (bracket {:.4e}..{:.4e}, {} probes, {:.1} s), stiffest-element estimate {:.4e} t0 (measured / estimate {:.3})",
            s.measured,
            s.bracket[0],
            s.bracket[1],
            s.probes,
            t.elapsed().as_secs_f64(),
            s.estimate,
            s.measured / s.estimate
        );
    }
    println!(
        "{:<12} {:>9} {:>11} {:>11} {:>10} {:>11}",
        "method", "wall_s", "alpha_c_amp", "alpha_c", "steps", "dt_t0"
    );
    for m in methods {
        let p = match m {
            Method::Quasistatic => base.clone(),
            _ => SampleParams {
                observe: Observe::Onset,
                twist_rate: Some(omega),
                ..base.clone()
            }
            .with_method(m),
        };
        let t = Instant::now();
        let line = match run_sample(&p, |_| {}) {
            Ok(res) => {
                let opt = |v: Option<f64>| v.map_or("none".into(), |x| format!("{x:.4}"));
                let (steps, dt) = res
                    .dynamics
                    .map_or((res.solves, f64::NAN), |d| (d.time_steps, d.time_step));
                format!(
                    "{:<12} {:>9.2} {:>11} {:>11} {:>10} {:>11.4e}",
                    m.as_str(),
                    t.elapsed().as_secs_f64(),
                    opt(res.alpha_c_amplitude),
                    opt(res.alpha_c),
                    steps,
                    dt
                )
            }
            Err(e) => format!(
                "{:<12} {:>9.2} failed: {e}",
                m.as_str(),
                t.elapsed().as_secs_f64()
            ),
        };
        println!("{line}");
    }
    Ok(())
}
