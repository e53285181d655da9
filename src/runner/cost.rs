//! What a job will cost before it runs: the cost model `ribbon plan`
//! prices sweeps with (per-sample wall time from the mesh size and the
//! method), kept beside the runner's own expectation of a job's work
//! (`runner::expected_equilibria`).

use serde::Serialize;

use crate::experiment::SampleParams;

/// Seconds of one full quasi-static sample against the node count `n` of
/// its mesh, for one bending element: `fixed_s + c * n^exponent`. The fixed
/// part is what a sample spends whatever its size (the onset's few
/// equilibria and eigen solves on small meshes, the snaps of thin ribbons'
/// folds); the power is the sparse factorisations, which grow faster than
/// the mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleLaw {
    /// Seconds a sample costs whatever its mesh.
    pub fixed_s: f64,
    /// Seconds of the growing part on a one-node mesh.
    pub c: f64,
    /// Exponent of the node count in the growing part.
    pub exponent: f64,
}

impl SampleLaw {
    /// Seconds of a full sample on `nodes` nodes.
    pub fn seconds(&self, nodes: f64) -> f64 {
        self.fixed_s + self.c * nodes.powf(self.exponent)
    }
}

/// The cost model of the estimate.
///
/// A full quasi-static sample follows its bending element's [`SampleLaw`],
/// fitted to the mean per-sample wall time of campaigns run on this
/// project's 2-core machine with 2 workers (see [`HINGE_LAW`] and
/// [`SHELL_LAW`] for which). Single samples spread widely (a thin ribbon's
/// fold can cost ten times its neighbours), so the estimate is for
/// campaigns. An onset-only sample costs `onset_share` of a full one
/// (measured: 1.9 of 15.0 s at 3000 nodes, 5.6 of 13.4 s at 11250, h/W
/// 0.005, T 0.002).
///
/// A dynamic time step is priced against the reference equilibrium of the
/// earlier protocol, `c_seconds * nodes^exponent` (a Newton solve of about
/// three iterations plus its stability check; measured with `ribbon
/// simulate`, 947eb52: 0.55 s at 3000 nodes, 2.3 s at 11250).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostModel {
    /// A full sample with dihedral hinges (`bend = "hinge"`).
    pub hinge: SampleLaw,
    /// A full sample with the shell element (`bend = "shell"`).
    pub shell: SampleLaw,
    /// Cost of an onset-only sample relative to a full one.
    pub onset_share: f64,
    /// Seconds per reference equilibrium of a one-node mesh.
    pub c_seconds: f64,
    /// Exponent of the node count in an equilibrium's seconds.
    pub exponent: f64,
    /// Cost of one explicit (velocity Verlet) time step, in equilibria: one
    /// assembly of the model, against an equilibrium's Newton iterations,
    /// factorisations and stability check.
    pub explicit_step_share: f64,
    /// Cost of one implicit (backward Euler) time step, in equilibria: a
    /// Newton solve of a few iterations without the stability check.
    pub implicit_step_share: f64,
    /// Seconds of a `method = "continuum"` job (the strip's onset, no mesh:
    /// the same whatever the node count).
    pub continuum_s: f64,
}

/// The cost model `ribbon plan` uses.
pub const COST_MODEL: CostModel = CostModel {
    hinge: HINGE_LAW,
    shell: SHELL_LAW,
    onset_share: 0.45,
    c_seconds: 8.9e-5,
    exponent: 1.09,
    explicit_step_share: EXPLICIT_STEP_SHARE,
    implicit_step_share: IMPLICIT_STEP_SHARE,
    continuum_s: CONTINUUM_S,
};

/// See [`CostModel::hinge`]. The exponent and fixed part were fitted
/// (through the three mesh sizes' mean per-sample wall, 2 workers, machine
/// otherwise idle, simulation code of a801aa3) to `sweeps/demo.toml` (3027
/// nodes) and `sweeps/paper.toml` with its onset ratios (11 171 and 22 587
/// nodes). The protocol has since become cheaper; `c` is rescaled (from
/// 1.652e-5) so the paper campaign's samples' time is the mean of four
/// runs with the numerics of 4cfa110..f14c25d: 27.3, 22.4, 28.5 and 32.6
/// min (11.3 s a sample at 11 171 nodes, 29.4 s at 22 587), on days whose
/// speed differed by 1.5x.
const HINGE_LAW: SampleLaw = SampleLaw {
    fixed_s: 0.5,
    c: 1.29e-5,
    exponent: 1.46,
};

/// See [`CostModel::shell`]. Fitted to `sweeps/paper-converged.toml`
/// (structured CST, shell, 3311 to 69439 nodes, 96 samples, 156.8 min of
/// samples; 2 workers, with builds beside it for about a fifth of its 80
/// minutes): the exponent by relative error over the 40 mesh sizes' means,
/// then both parts scaled so the campaign's total is right (a single
/// thin-ribbon fold took 1940 s of it). Per sample the law is off by 30 %
/// (rms), so it is a campaign's estimate. It predates a801aa3, which made
/// the factorisation of small meshes faster (3.4 times at 3000 nodes: faer
/// now picks its supernodal factorisation there): it overestimates small
/// meshes, `sweeps/demo-auto.toml` (8138 to 36337
/// nodes) by 3.3 times (18 min of CPU against 5 min 24 s measured).
const SHELL_LAW: SampleLaw = SampleLaw {
    fixed_s: 5.8,
    c: 2.12e-5,
    exponent: 1.55,
};

/// See [`CostModel::continuum_s`]. Measured: `ribbon run
/// sweeps/continuum.toml` (1000 strips, 697 longitudinal at 58 evaluations
/// of `alpha(k)` each, 303 transverse at 33) took 99 s of CPU on 2 workers,
/// 0.10 s a job with the runner's writes (its wall time was twice that, with
/// another build on both cores).
const CONTINUUM_S: f64 = 0.1;

/// See [`CostModel::explicit_step_share`]. Measured with
/// `examples/bench_methods` at 800 nodes on 2 shared cores: an equilibrium
/// of the quasi-static sample 66 ms (2.19 s for 33), an explicit step 3.0 ms
/// (14499 in 43.6 s), an implicit step at `dt = 20` 33 ms (386 in 12.6 s).
const EXPLICIT_STEP_SHARE: f64 = 0.05;
/// See [`CostModel::implicit_step_share`] and [`EXPLICIT_STEP_SHARE`].
const IMPLICIT_STEP_SHARE: f64 = 0.5;

/// Rough time step of a dynamic job without building its mesh: the
/// explicit default is 0.5 of the stiffest element's bound, taken as half
/// the mean spacing of a triangular lattice with the job's node count (the
/// smallest `sqrt(m / k)` on random meshes is about that).
fn dynamic_time_step(p: &SampleParams) -> f64 {
    use crate::experiment::params::{Method, DEFAULT_IMPLICIT_STEP, EXPLICIT_SAFETY};
    p.time_step.unwrap_or(match p.method {
        Method::Explicit => {
            let spacing = (2.0 * p.aspect() / (3f64.sqrt() * p.nodes as f64)).sqrt();
            EXPLICIT_SAFETY * 0.5 * spacing
        }
        _ => DEFAULT_IMPLICIT_STEP,
    })
}

impl CostModel {
    /// Stored steps of a quasi-static job (`runner::expected_equilibria`,
    /// what its progress bar counts); time steps of a dynamic one (the
    /// twist `theta(alpha_end)` over the twist rate, in steps of the job's
    /// time step; see `runner::dynamic_alpha_end` and [`dynamic_time_step`]).
    pub fn steps(&self, p: &SampleParams) -> u64 {
        if p.method.is_dynamic() {
            let theta = crate::units::theta_for_alpha(
                crate::runner::dynamic_alpha_end(p),
                p.tension,
                1.0,
                p.aspect(),
            );
            let t = theta / p.twist_rate_or_default();
            return (t / dynamic_time_step(p)).ceil().max(1.0) as u64;
        }
        crate::runner::expected_equilibria(p)
    }

    /// Estimated seconds of one job on one core.
    pub fn seconds(&self, p: &SampleParams) -> f64 {
        use crate::experiment::{Method, Observe};
        use crate::mechanics::BendModel;
        let n = p.nodes as f64;
        let sample = match p.bend {
            BendModel::Hinge => self.hinge.seconds(n),
            BendModel::Shell => self.shell.seconds(n),
        };
        let equilibrium = self.c_seconds * n.powf(self.exponent);
        match (p.method, p.observe) {
            (Method::Quasistatic, Observe::Full) => sample,
            (Method::Quasistatic, Observe::Onset) => sample * self.onset_share,
            (Method::Implicit, _) => equilibrium * self.steps(p) as f64 * self.implicit_step_share,
            (Method::Explicit, _) => equilibrium * self.steps(p) as f64 * self.explicit_step_share,
            (Method::Continuum, _) => self.continuum_s,
        }
    }

    /// One-line statement of the model.
    pub fn describe(&self) -> String {
        let law = |l: &SampleLaw| format!("{} + {:e} * nodes^{} s", l.fixed_s, l.c, l.exponent);
        format!(
            "a sample ~ {} with hinges, {} with the shell ({} of it onset-only), fitted to campaigns on 2 cores; a dynamic time step ~ {} (explicit) or {} (implicit) equilibria of ~ {:e} * nodes^{} s; a continuum job {} s",
            law(&self.hinge), law(&self.shell), self.onset_share, self.explicit_step_share, self.implicit_step_share, self.c_seconds, self.exponent, self.continuum_s
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Method;

    #[test]
    fn each_bending_element_is_priced_by_its_own_law() {
        use crate::mechanics::BendModel;
        let hinge = SampleParams::default();
        let shell = SampleParams {
            bend: BendModel::Shell,
            ..hinge.clone()
        };
        let n = hinge.nodes as f64;
        assert_eq!(COST_MODEL.seconds(&hinge), COST_MODEL.hinge.seconds(n));
        assert_eq!(COST_MODEL.seconds(&shell), COST_MODEL.shell.seconds(n));
        // Both laws grow faster than the mesh past the fixed part.
        for law in [COST_MODEL.hinge, COST_MODEL.shell] {
            let growth = |n: f64| law.seconds(n) - law.fixed_s;
            assert!(growth(20000.0) > 2.0 * growth(10000.0), "{law:?}");
        }
    }

    /// The demo measured (10 samples of 3027 nodes, 2 workers, machine
    /// otherwise idle, f14c25d: 17.1 and 16.4 s of samples, 9.2 and 8.8 s
    /// of wall, in two runs): the estimate within the 30 % the plan
    /// promises.
    #[test]
    fn the_demo_is_priced_within_thirty_per_cent_of_its_measured_run() {
        let sweep = crate::sweep::parse(
            std::path::Path::new("demo.toml"),
            include_str!("../../sweeps/demo.toml"),
        )
        .unwrap();
        let cpu: f64 = sweep
            .jobs
            .iter()
            .map(|j| COST_MODEL.seconds(&j.params))
            .sum();
        assert!(
            (cpu / 16.75 - 1.0).abs() <= 0.3,
            "estimate {cpu} s against 16.75 s"
        );
    }

    #[test]
    fn a_continuum_job_costs_the_strip_whatever_its_ribbon() {
        let p = SampleParams::default().with_method(Method::Continuum);
        let thin = SampleParams {
            h_over_w: 1e-4,
            ..p.clone()
        };
        assert_eq!(COST_MODEL.seconds(&p), COST_MODEL.continuum_s);
        assert_eq!(COST_MODEL.seconds(&thin), COST_MODEL.continuum_s);
        assert_eq!(COST_MODEL.steps(&p), 0);
        // Milliseconds against the mesh's seconds: a thousand strips cost
        // less than a couple of default samples.
        let sample = COST_MODEL.seconds(&SampleParams::default());
        assert!(COST_MODEL.continuum_s > 0.0 && 1000.0 * COST_MODEL.continuum_s < 20.0 * sample);
        assert!(COST_MODEL.describe().contains("continuum"));
    }
}
