//! What a job will cost before it runs: the cost model `ribbon plan`
//! prices sweeps with (per-sample wall time from the mesh size and the
//! method), kept beside the runner's own expectation of a job's work
//! (`runner::expected_equilibria`).

use serde::Serialize;

use crate::experiment::SampleParams;

/// The cost model of the estimate.
///
/// A full quasi-static sample takes `sample_c * nodes^sample_exponent`
/// seconds, fitted to the mean per-sample wall time of two campaigns run
/// on this project's 2-core machine with 2 workers (ebd15ec's protocol):
/// `sweeps/demo.toml` (10 samples of 3027 nodes, mean 4.6 s) and
/// `sweeps/paper.toml` (64 of 11250 nodes, mean 10.0 s; 32 of 22500, mean
/// 31.6 s). The exponent is below one because a sample's fixed work (mesh,
/// calibration, eigen solves) and the folds of thin ribbons' wrinkled
/// branches (approached and snapped through, 10-20 s at any size) weigh
/// more on small meshes; single samples spread widely (5 to 255 s at
/// 22500 nodes), so the estimate is for campaigns. An onset-only sample
/// costs `onset_share` of a full one (measured: 1.9 of 15.0 s at 3000
/// nodes, 5.6 of 13.4 s at 11250, h/W 0.005, T 0.002).
///
/// A dynamic time step is priced against the reference equilibrium of the
/// earlier protocol, `c_seconds * nodes^exponent` (a Newton solve of about
/// three iterations plus its stability check; measured with `ribbon
/// simulate`, 947eb52: 0.55 s at 3000 nodes, 2.3 s at 11250).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostModel {
    /// Seconds of a full quasi-static sample on a one-node mesh.
    pub sample_c: f64,
    /// Exponent of the node count in a sample's seconds.
    pub sample_exponent: f64,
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
    sample_c: 6.5e-3,
    sample_exponent: 0.82,
    onset_share: 0.45,
    c_seconds: 8.9e-5,
    exponent: 1.09,
    explicit_step_share: EXPLICIT_STEP_SHARE,
    implicit_step_share: IMPLICIT_STEP_SHARE,
    continuum_s: CONTINUUM_S,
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
        let n = p.nodes as f64;
        let sample = self.sample_c * n.powf(self.sample_exponent);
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
        format!(
            "a sample ~ {:e} * nodes^{} s ({} of it onset-only), fitted to the demo and paper campaigns on 2 cores; a dynamic time step ~ {} (explicit) or {} (implicit) equilibria of ~ {:e} * nodes^{} s; a continuum job {} s",
            self.sample_c, self.sample_exponent, self.onset_share, self.explicit_step_share, self.implicit_step_share, self.c_seconds, self.exponent, self.continuum_s
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::Method;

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
