//! Time integration of Newton's second law on a [`Model`]:
//! `M q'' = -grad E(q) - c M q' + f`, lumped (diagonal) masses `M`,
//! mass-proportional viscous damping `c` and a fixed external force `f`.
//! Prescribed motions (the rods' twist) enter through the model's base
//! positions, which the caller moves to the end of each step before taking it.
//!
//! Scaled units: lengths in `W`, forces in `E h W`, time in
//! `t0 = W sqrt(rho / E)`, so that the areal mass density `rho h` is 1 and
//! the in-plane wave speed is of order 1 (see `experiment::dynamic`).
//!
//! - [`implicit_euler_step`]: backward Euler. The step minimises the
//!   incremental potential `(1 + c dt) / (2 dt^2) |q - q_pred|_M^2 - f.q + E(q)`
//!   with `q_pred = q_n + dt v_n / (1 + c dt)`, whose stationarity condition
//!   is exactly `M (q - q_n - dt v_n) / dt^2 + c M (q - q_n) / dt + grad E(q) = f`.
//!   It reuses the quasi-static line-search Newton (an [`Inertia`] term on
//!   its workspace): the line search keeps every step stable, and the
//!   inertia term makes the Hessian positive definite for small `dt`.
//!   Unconditionally stable, first order, numerically dissipative.
//! - [`Verlet`]: explicit velocity Verlet (gradient only, no solves), the
//!   damping taken half-explicitly and half-implicitly so that it is exact
//!   for `c dt -> 0` and never amplifies. Conditionally stable: the step
//!   must stay below about `2 / omega_max`; [`stable_step_estimate`] gives
//!   the stiffest element's bound.

use super::newton::{
    minimize, Inertia, NewtonReport, NewtonSettings, NewtonWorkspace, Termination,
};
use super::FailureClass;
use crate::mechanics::assembly::{Dof, EnergyParts, Model};

/// Speed (units of `W / t0`, about ten in-plane wave speeds) above which a
/// state counts as blown up: no motion of the model comes near it.
pub const MAX_SPEED: f64 = 10.0;

/// Positions, velocities and time of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Unknowns.
    pub q: Vec<f64>,
    /// Their time derivatives.
    pub v: Vec<f64>,
    /// Time (units of `t0`).
    pub t: f64,
}

impl State {
    /// At rest at `q`, time `t`.
    pub fn at_rest(q: Vec<f64>, t: f64) -> State {
        let v = vec![0.0; q.len()];
        State { q, v, t }
    }

    /// Kinetic energy `1/2 v^T M v`.
    pub fn kinetic_energy(&self, mass: &[f64]) -> f64 {
        0.5 * self.v.iter().zip(mass).map(|(v, m)| m * v * v).sum::<f64>()
    }

    /// Largest speed component (NaN if any component is not finite).
    pub fn max_speed(&self) -> f64 {
        self.v.iter().fold(0.0, |m: f64, v| {
            if v.is_finite() && m.is_finite() {
                m.max(v.abs())
            } else {
                f64::NAN
            }
        })
    }
}

/// Why a time step failed.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFailure {
    /// Failure class.
    pub class: FailureClass,
    /// What happened, in a few words.
    pub reason: String,
}

/// The blow-up checks after every step: a non-finite state is `nan`, a
/// speed beyond [`MAX_SPEED`] `diverged`.
pub fn check_state(state: &State) -> Result<(), StepFailure> {
    let speed = state.max_speed();
    if !speed.is_finite() || state.q.iter().any(|x| !x.is_finite()) {
        return Err(StepFailure {
            class: FailureClass::Nan,
            reason: "the state is no longer finite".into(),
        });
    }
    if speed > MAX_SPEED {
        return Err(StepFailure {
            class: FailureClass::Diverged,
            reason: format!("speed {speed:.3e} W/t0 exceeds {MAX_SPEED} (blow-up)"),
        });
    }
    Ok(())
}

/// The equation of motion `M q'' = f - grad E(q) - c M q'` the integrators
/// step: the model's energy `E`, lumped masses `M`, an external force `f`
/// per unknown (or none) and mass-proportional damping `c`.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    /// The potential energy.
    pub model: &'a Model,
    /// Lumped mass per unknown.
    pub mass: &'a [f64],
    /// External force per unknown, if any.
    pub force: Option<&'a [f64]>,
    /// Damping coefficient `c`.
    pub damping: f64,
}

impl<'a> Motion<'a> {
    /// Undamped and unforced.
    pub fn free(model: &'a Model, mass: &'a [f64]) -> Self {
        Motion {
            model,
            mass,
            force: None,
            damping: 0.0,
        }
    }
}

/// One backward-Euler step of size `dt` from `state` (updated in place),
/// with the model already at the end of the step's prescribed motion. The
/// workspace's inertia term is set for the step and removed after it.
pub fn implicit_euler_step(
    motion: Motion,
    dt: f64,
    state: &mut State,
    settings: &NewtonSettings,
    ws: &mut NewtonWorkspace,
) -> Result<NewtonReport, StepFailure> {
    let Motion {
        model,
        mass,
        force,
        damping,
    } = motion;
    let a = 1.0 + damping * dt;
    let weight: Vec<f64> = mass.iter().map(|m| m * a / (dt * dt)).collect();
    // The external force is a linear term: it shifts the centre by w^-1 f.
    let centre: Vec<f64> = (0..mass.len())
        .map(|i| {
            let f = force.map_or(0.0, |f| f[i]);
            state.q[i] + dt * state.v[i] / a + f / weight[i]
        })
        .collect();
    let mut q = centre.clone();
    ws.set_inertia(Some(Inertia { weight, centre }));
    let report = minimize(model, &mut q, settings, ws);
    ws.set_inertia(None);
    if report.termination != Termination::Converged {
        return Err(StepFailure {
            class: report.termination.failure_class(),
            reason: format!(
                "Newton {:?} after {} iterations, |grad| = {:.3e}",
                report.termination, report.iterations, report.gradient_norm
            ),
        });
    }
    for ((v, qn), qo) in state.v.iter_mut().zip(&q).zip(&state.q) {
        *v = (qn - qo) / dt;
    }
    state.q = q;
    state.t += dt;
    check_state(state)?;
    Ok(report)
}

/// Velocity Verlet with its force buffers: the force at the current state
/// is kept from one step to the next (one gradient per step).
pub struct Verlet {
    force: Vec<f64>,
    grad: Vec<f64>,
    hess: Vec<f64>,
    energy: EnergyParts,
}

impl Verlet {
    /// Buffers for `model`, and the force at `q` with the model as it is now
    /// (the start of the first step).
    pub fn new(model: &Model, q: &[f64], force: Option<&[f64]>) -> Verlet {
        let n = model.n_unknowns;
        let mut v = Verlet {
            force: vec![0.0; n],
            grad: vec![0.0; n],
            hess: vec![0.0; model.pattern().nnz()],
            energy: EnergyParts::default(),
        };
        v.evaluate(model, q, force);
        v
    }

    /// Potential energy parts at the current state.
    pub fn energy(&self) -> EnergyParts {
        self.energy
    }

    /// Gradient of the potential at the current state.
    pub fn gradient(&self) -> &[f64] {
        &self.grad
    }

    fn evaluate(&mut self, model: &Model, q: &[f64], force: Option<&[f64]>) {
        // Assembly computes the Hessian too: the element kernels have no
        // gradient-only path (a later optimisation in `mechanics`).
        self.energy = model.assemble(q, false, &mut self.grad, &mut self.hess);
        for (i, (f, g)) in self.force.iter_mut().zip(&self.grad).enumerate() {
            *f = force.map_or(0.0, |x| x[i]) - g;
        }
    }

    /// One step of size `dt` from `state` (updated in place); the model must
    /// already be at the end of the step's prescribed motion.
    pub fn step(&mut self, motion: Motion, dt: f64, state: &mut State) -> Result<(), StepFailure> {
        let Motion {
            model,
            mass,
            force,
            damping,
        } = motion;
        let h = 0.5 * dt;
        for i in 0..mass.len() {
            state.v[i] += h * (self.force[i] / mass[i] - damping * state.v[i]);
            state.q[i] += dt * state.v[i];
        }
        self.evaluate(model, &state.q, force);
        let d = 1.0 / (1.0 + h * damping);
        for i in 0..mass.len() {
            state.v[i] = (state.v[i] + h * self.force[i] / mass[i]) * d;
        }
        state.t += dt;
        check_state(state)
    }
}

/// The explicit step bound of the stiffest element: the smallest
/// `sqrt(m / k)` over every element corner, `k` the stiffness the corner
/// feels moving alone (a spring's `k`; for a constant-strain triangle the
/// P-wave modulus times area times the squared shape-function gradient,
/// `(lambda + 2 mu) A |b|^2`) and `m` the lumped mass of its lightest
/// moving coordinate. On a chain of equal springs this is exactly the
/// stability limit `2 / omega_max`. On a 2D mesh a node feels several
/// elements at once (which lowers the limit) but the lightest node and the
/// stiffest element are rarely coupled that tightly (which raises it): on
/// the 500-node reference mesh the measured limit is 1.31 times this bound
/// (`experiment::dynamic::explicit_stable_step`). Bending hinges are far
/// softer than stretching at `h/W << 1` and are left out.
pub fn stable_step_estimate(model: &Model, mass: &[f64]) -> f64 {
    let node_mass: Vec<f64> = model
        .dofs
        .iter()
        .map(|d| {
            d.iter()
                .filter_map(|c| match *c {
                    Dof::Free(i) => Some(mass[i]),
                    Dof::Rod { index, weight } if weight != 0.0 => {
                        Some(mass[index] / (weight * weight))
                    }
                    _ => None,
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut best = f64::INFINITY;
    let mut corner = |n: usize, k: f64| {
        let m = node_mass[n];
        if m.is_finite() && k > 0.0 {
            best = best.min((m / k).sqrt());
        }
    };
    for s in &model.springs {
        corner(s.nodes[0], s.k);
        corner(s.nodes[1], s.k);
    }
    let p_modulus = model.material.lambda + 2.0 * model.material.mu;
    for t in &model.triangles {
        for (c, &n) in t.nodes.iter().enumerate() {
            let b = t.rest.b[c];
            corner(n, p_modulus * t.rest.area * (b[0] * b[0] + b[1] * b[1]));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::assembly::{Elements, Kinematics, SpringElement};
    use crate::mechanics::cst::PlaneStress;
    use nalgebra::Vector3;

    /// A chain of `n` unit masses on unit springs along `x`, both ends fixed
    /// (only the `x` coordinates free).
    fn chain(n: usize) -> (Model, Vec<f64>) {
        let nodes = n + 2;
        let mut dofs = Vec::new();
        let mut next = 0;
        for i in 0..nodes {
            if i == 0 || i == nodes - 1 {
                dofs.push([Dof::Fixed; 3]);
            } else {
                dofs.push([Dof::Free(next), Dof::Fixed, Dof::Fixed]);
                next += 1;
            }
        }
        let base = (0..nodes)
            .map(|i| Vector3::new(i as f64, 0.0, 0.0))
            .collect();
        let springs = (0..nodes - 1)
            .map(|i| SpringElement {
                nodes: [i, i + 1],
                rest: 1.0,
                k: 1.0,
            })
            .collect();
        let model = Model::new(
            Kinematics {
                dofs,
                n_unknowns: n,
                base,
            },
            Elements {
                springs,
                triangles: Vec::new(),
                material: PlaneStress::new(1.0, 0.3),
                hinges: Vec::new(),
                shells: Vec::new(),
            },
            Vec::new(),
        );
        (model, vec![1.0; n])
    }

    fn run_verlet(dt: f64, steps: usize) -> Result<f64, StepFailure> {
        let (model, mass) = chain(20);
        let q: Vec<f64> = (0..20)
            .map(|i| (i + 1) as f64 + 1e-3 * if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let mut state = State::at_rest(q, 0.0);
        let mut v = Verlet::new(&model, &state.q, None);
        for _ in 0..steps {
            v.step(Motion::free(&model, &mass), dt, &mut state)?;
        }
        Ok(state.kinetic_energy(&mass) + v.energy().total())
    }

    #[test]
    fn chain_estimate_is_its_stability_limit() {
        let (model, mass) = chain(20);
        // sqrt(m / k) = 1, and omega_max of a fixed chain is just below 2.
        assert!((stable_step_estimate(&model, &mass) - 1.0).abs() < 1e-12);
        let e0 = run_verlet(0.0, 0).unwrap();
        // Below the limit the energy is conserved to O(dt^2); above it, it blows up.
        let e = run_verlet(0.5, 2000).unwrap();
        assert!((e - e0).abs() < 0.5 * e0, "{e} vs {e0}");
        let err = run_verlet(1.1, 2000).unwrap_err();
        assert!(matches!(
            err.class,
            FailureClass::Diverged | FailureClass::Nan
        ));
    }

    #[test]
    fn implicit_step_is_stable_far_beyond_the_explicit_limit() {
        let (model, mass) = chain(20);
        let q: Vec<f64> = (0..20)
            .map(|i| (i + 1) as f64 + 1e-2 * ((i as f64) * 0.7).sin())
            .collect();
        let mut state = State::at_rest(q, 0.0);
        let mut ws = NewtonWorkspace::new(&model, faer::Par::Seq).unwrap();
        let settings = NewtonSettings::default().gradient_tolerance(1e-12);
        let e0 = model.energy(&state.q).total();
        const DT: f64 = 10.0;
        for _ in 0..50 {
            implicit_euler_step(
                Motion::free(&model, &mass),
                DT,
                &mut state,
                &settings,
                &mut ws,
            )
            .unwrap();
            // Backward Euler dissipates: the mechanical energy never grows.
            let e = model.energy(&state.q).total() + state.kinetic_energy(&mass);
            assert!(e <= e0 * (1.0 + 1e-9), "{e} > {e0}");
        }
        assert!((state.t - 50.0 * DT).abs() < 1e-12);
    }

    #[test]
    fn damped_implicit_relaxes_to_the_static_response_of_a_force() {
        // A constant force on every mass: the chain settles where springs balance it.
        let (model, mass) = chain(5);
        let q: Vec<f64> = (1..=5).map(|i| i as f64).collect();
        let mut state = State::at_rest(q.clone(), 0.0);
        let mut ws = NewtonWorkspace::new(&model, faer::Par::Seq).unwrap();
        let settings = NewtonSettings::default().gradient_tolerance(1e-13);
        let f = vec![1e-3; 5];
        for _ in 0..400 {
            let motion = Motion {
                force: Some(&f),
                damping: 1.0,
                ..Motion::free(&model, &mass)
            };
            implicit_euler_step(motion, 0.5, &mut state, &settings, &mut ws).unwrap();
        }
        // Static: u'' = -f per unit length on 6 unit springs, u_i = f i (6 - i) / 2.
        for (i, (x, x0)) in state.q.iter().zip(&q).enumerate() {
            let k = (i + 1) as f64;
            let u = 1e-3 * k * (6.0 - k) / 2.0;
            assert!((x - x0 - u).abs() < 1e-8, "node {k}: {} vs {u}", x - x0);
        }
    }
}
