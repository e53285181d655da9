//! A sample by time integration of Newton's second law (PHYSICS.md,
//! "Dynamics"): the published method, for comparison with the quasi-static
//! path. Same mesh, calibration, model and observables; the states are
//! trajectory points rather than equilibria.
//!
//! # Units
//!
//! Lengths in `W`, forces in `E h W` (in-plane stiffness 1, as everywhere),
//! time in `t0 = W sqrt(rho / E)`: the areal mass density `rho h` is then 1
//! and the in-plane wave speed about 1 (`1 / sqrt(1 - nu^2)` for P waves).
//! Lumped masses: each node carries a third of the area of each adjacent
//! triangle; the rod unknown (end-to-end extension `u`, each rod moving by
//! `+-u/2`) carries its gripped nodes' mass times `1/4`
//! (`Ribbon::lumped_mass`).
//!
//! # Protocol
//!
//! 1. The untwisted equilibrium under the tension `T` (one quasi-static
//!    Newton solve): the ribbon starts at rest.
//! 2. The rods turn at the constant angular velocity `omega` (`twist_rate`):
//!    `theta(t) = omega t`, the clamped nodes following them rigidly, the
//!    rods' axial positions free (the force `T` does work on them). Damping
//!    `-c M v`.
//! 3. The state is sampled at the quasi-static protocol's confinement grid
//!    (multiples of `alpha_step` and the stress confinements; branch
//!    `dynamic`), and its symmetry-breaking amplitude monitored ten times
//!    per grid step (or after every time step, when a step is longer than
//!    that: a large implicit step is taken whole between sampling points). The amplitude onset `alpha_c_amplitude` is the first
//!    crossing of `amplitude_threshold` h, interpolated in `log amplitude`
//!    (the amplitude grows exponentially while the wrinkles are unstable);
//!    the onset state is recorded and gives `sigma_c`, the onset
//!    wavelength and the phase (from its deflection: there is no critical
//!    mode). Then sampling continues with the wrinkled leg's steps
//!    (`min(alpha_step, 0.02 alpha_c)`) up to `max(1.25 alpha_c, stress
//!    confinements)` (capped by `alpha_max`), and `lambda`, `r_wr` are read
//!    as on the quasi-static wrinkled branch (first state with 5x the
//!    threshold). `alpha_c` (the stability criterion) is not computed: the
//!    lowest eigenvalue at sampled states would cost a Lanczos run each,
//!    more than the integration of a coarse sample, and says nothing about
//!    a trajectory that is not an equilibrium.
//!
//! # Symmetry and imperfection
//!
//! Dynamics runs in the full space (no mirror-symmetric restriction). A
//! mirrored mesh and the symmetric start keep the helicoid symmetry up to
//! round-off, from which wrinkles would need some 30 e-foldings to reach
//! the threshold: the onset would be late by an amount set by round-off.
//! A fixed, seeded imperfection load breaks the symmetry instead: a force
//! per unit area `imperfection (h/W) T` (units of `E h / W`) along the
//! helicoid's normal `(-sin(tau y), 0, cos(tau y))`, with a smooth random
//! profile along `y` (sines vanishing at the clamps, wavelengths down to
//! `W/2`, largest value 1) and even across `x`, so it drives wrinkle-like
//! (symmetry-breaking) deflections only. Its static response grows like
//! `1 / lambda_min` towards the onset, an imperfect pitchfork; the default
//! is small enough to stay far below the threshold away from the onset.
//!
//! The load is proportional to the tension because the stiffness that
//! resists it is: away from the onset the ribbon answers it as a string
//! under `T` (deflection ~ `f L^2 / (pi^2 T)`), so a load fixed in `E h /
//! W` deflects a slack ribbon by `1/T` more. With the load in `(h/W) E h /
//! W` alone (before December 2026), the default 1e-5 deflected an `h/W =
//! 0.005`, `T = 5e-5` ribbon by the amplitude threshold (0.1 h) at `alpha
//! = 36`, far below its onset (118): an onset `global` by its own
//! imperfection. Scaled by `T`, the default's response is the reference
//! ribbon's (`T = 0.005`) at every tension.
//!
//! # Failures
//!
//! Every failed time step becomes [`SampleError::Dynamics`] with its class
//! (`diverged`: a speed above [`MAX_SPEED`]; `nan`; `stalled` and
//! `factorization_failed` from the implicit step's Newton).
//!
//! # Resume
//!
//! The twisting loop offers a checkpoint at its sampling points (every
//! [`CHECKPOINT_EVERY_STEPS`](super::CHECKPOINT_EVERY_STEPS) records, or
//! after [`CHECKPOINT_EVERY_S`](super::CHECKPOINT_EVERY_S)): positions,
//! velocities and time, the loop's bookkeeping and the Newton shift
//! ([`DynamicLeg`]). The rest is rebuilt from the parameters: the mesh,
//! the imperfection load (seeded), the time step, and Verlet's force at
//! the restored state (the one the uninterrupted run evaluated there). A
//! resumed run takes the very time steps the uninterrupted one would have:
//! its result equals that run's in every field but the wall times.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::error::SampleError;
use super::observer::{SampleObserver, Shared};
use super::params::{Method, Observe, SampleParams, DEFAULT_IMPLICIT_STEP, EXPLICIT_SAFETY};
use super::progress::{DynamicLeg, DynamicOnset, Reading, SampleProgress, Stage};
use super::result::{DynamicSummary, SampleResult, StepRecord, StressPoint};
use super::stepper::{Checkpoints, Stability, Stepper};
use super::wrinkles::{self, Phase};
use crate::mechanics::assembly::Dof;
use crate::solver::dynamics::{
    check_state, implicit_euler_step, stable_step_estimate, Motion, State, StepFailure, Verlet,
    MAX_SPEED,
};
use crate::solver::newton::{NewtonReport, Termination, Timings};
use crate::units;

/// Amplitude (multiples of the threshold) at which the wrinkled wavelength is read
/// (as on the quasi-static wrinkled branch).
const APPRECIABLE: f64 = 5.0;
/// Amplitude checks per confinement step of the sampling grid.
const MONITOR_PER_STEP: f64 = 10.0;

/// The time stepper of a method.
enum Integrator {
    Implicit,
    Explicit(Box<Verlet>),
}

/// A running dynamic sample.
struct Run<'s, 'p> {
    r: &'s mut Stepper<'p>,
    p: &'p SampleParams,
    method: Method,
    dt: f64,
    omega: f64,
    damping: f64,
    integrator: Integrator,
    state: State,
    /// Imperfection amplitude per unknown direction: `(x dof, z dof, weight, y)`.
    imperfection: Vec<(usize, usize, f64, f64)>,
    force: Vec<f64>,
    time_steps: usize,
    newton_iterations: usize,
    /// Newton iterations and regularised ones since the last record.
    since_record: (usize, usize),
    max_speed: f64,
}

impl<'s, 'p> Run<'s, 'p> {
    /// A run of `p` from the equilibrium `q0` at rest, at zero twist, with
    /// time step `dt` and the method's integrator.
    fn at_rest(r: &'s mut Stepper<'p>, p: &'p SampleParams, dt: f64, q0: Vec<f64>) -> Self {
        Run::from_state(r, p, dt, State::at_rest(q0, 0.0))
    }

    /// The run `leg` was taken from, at its state, with its counts (the
    /// stepper already restored: twist and Newton shift).
    fn resumed(r: &'s mut Stepper<'p>, p: &'p SampleParams, dt: f64, leg: &DynamicLeg) -> Self {
        let state = State {
            q: leg.q.clone(),
            v: leg.v.clone(),
            t: leg.t,
        };
        let mut run = Run::from_state(r, p, dt, state);
        run.time_steps = leg.time_steps;
        run.newton_iterations = leg.newton_iterations;
        run.since_record = leg.since_record;
        run.max_speed = leg.max_speed;
        run
    }

    /// A run at `state`, the rods at the stepper's twist; the explicit
    /// integrator's force is evaluated there.
    fn from_state(r: &'s mut Stepper<'p>, p: &'p SampleParams, dt: f64, state: State) -> Self {
        let imperfection = imperfection_load(r, p);
        let n = r.ribbon.model.n_unknowns;
        let theta = r.ribbon.theta;
        let mut run = Run {
            r,
            p,
            method: p.method,
            dt,
            omega: p.twist_rate_or_default(),
            damping: p.damping_or_default(),
            integrator: Integrator::Implicit,
            state,
            imperfection,
            force: vec![0.0; n],
            time_steps: 0,
            newton_iterations: 0,
            since_record: (0, 0),
            max_speed: 0.0,
        };
        run.update_force(theta);
        if p.method == Method::Explicit {
            let force = (!run.imperfection.is_empty()).then_some(run.force.as_slice());
            let verlet = Verlet::new(&run.r.ribbon.model, &run.state.q, force);
            run.integrator = Integrator::Explicit(Box::new(verlet));
        }
        run
    }

    fn alpha_at(&self, theta: f64) -> f64 {
        units::alpha(
            units::eta(theta, 1.0, self.r.ribbon.length()),
            self.p.tension,
        )
    }

    /// Fill `force` with the imperfection load at twist `theta`.
    fn update_force(&mut self, theta: f64) {
        let l = self.r.ribbon.length();
        for &(ix, iz, a, y) in &self.imperfection {
            let (s, c) = (theta * y / l).sin_cos();
            self.force[ix] = -a * s;
            self.force[iz] = a * c;
        }
    }

    /// Integrate to the time at which the twist gives confinement `alpha`,
    /// in equal steps no longer than `dt`.
    fn advance_to(&mut self, alpha: f64) -> Result<(), SampleError> {
        let theta_end = self.r.theta(alpha);
        let t_end = theta_end / self.omega;
        let span = t_end - self.state.t;
        if span <= 0.0 {
            return Ok(());
        }
        let n = ((span / self.dt) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        let h = span / n as f64;
        let t_start = self.state.t;
        for k in 0..n {
            let t_from = self.state.t;
            let theta = self.omega * (t_start + (k + 1) as f64 * h);
            self.r.ribbon.set_twist(theta);
            self.update_force(theta);
            let force = (!self.imperfection.is_empty()).then_some(self.force.as_slice());
            let motion = Motion {
                model: &self.r.ribbon.model,
                mass: &self.r.mass,
                force,
                damping: self.damping,
            };
            let outcome = match &mut self.integrator {
                Integrator::Explicit(v) => v.step(motion, h, &mut self.state),
                Integrator::Implicit => implicit_euler_step(
                    motion,
                    h,
                    &mut self.state,
                    &self.r.settings,
                    &mut self.r.ws,
                )
                .map(|rep| {
                    self.newton_iterations += rep.iterations;
                    self.since_record.0 += rep.iterations;
                    self.since_record.1 += rep.regularized;
                }),
            };
            if let Err(f) = outcome {
                return Err(self.failure(f, t_from, h));
            }
            self.time_steps += 1;
        }
        self.state.t = t_end;
        Ok(())
    }

    fn failure(&self, f: StepFailure, t: f64, h: f64) -> SampleError {
        let theta = self.omega * t;
        SampleError::Dynamics {
            class: f.class,
            method: self.method.as_str(),
            step: self.time_steps,
            time: t,
            alpha: self.alpha_at(theta),
            eta: units::eta(theta, 1.0, self.r.ribbon.length()),
            dt: h,
            reason: f.reason,
        }
    }

    /// Symmetry-breaking amplitude of the current state, in units of `h`.
    fn amplitude(&self) -> f64 {
        let w = self.r.ribbon.wrinkle_deflection(&self.state.q);
        wrinkles::amplitude(&self.r.ribbon.mesh, self.r.ribbon.length(), &w) / self.p.h_over_w
    }

    /// Record the current state as a `dynamic` step at confinement `alpha`.
    fn record(&mut self, alpha: f64, t0: Instant) -> StepRecord {
        let model = &self.r.ribbon.model;
        let gradient = model.gradient(&self.state.q);
        let report = NewtonReport {
            termination: Termination::Converged,
            iterations: self.since_record.0,
            regularized: self.since_record.1,
            indefinite: 0,
            gradient_norm: gradient.iter().fold(0.0, |m: f64, g| m.max(g.abs())),
            energy: model.energy(&self.state.q),
            max_residual: 0.0,
            timings: Timings::default(),
            inertia: None,
        };
        self.since_record = (0, 0);
        self.max_speed = self.max_speed.max(self.state.max_speed());
        let q = self.state.q.clone();
        self.r
            .record(alpha, &q, &report, Stability::default(), "dynamic", t0)
    }
}

/// The seeded imperfection load: per free node, its `x` and `z` unknowns,
/// the force amplitude `imperfection (h/W) m s(y)` and its reference `y`.
fn imperfection_load(r: &Stepper, p: &SampleParams) -> Vec<(usize, usize, f64, f64)> {
    let a = p.imperfection_or_default() * p.h_over_w * p.tension;
    if a == 0.0 {
        return Vec::new();
    }
    let l = r.ribbon.length();
    let y0 = -0.5 * l;
    let modes = (4.0 * l).ceil() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x1a9e_55f0_d1a7_c0de);
    let coef: Vec<f64> = (0..modes).map(|_| rng.random_range(-1.0..1.0)).collect();
    let profile = |y: f64| -> f64 {
        let s = ((y - y0) / l).clamp(0.0, 1.0);
        coef.iter()
            .enumerate()
            .map(|(k, c)| c * ((k + 1) as f64 * std::f64::consts::PI * s).sin())
            .sum()
    };
    let nodes = &r.ribbon.mesh.nodes;
    let mut out: Vec<(usize, usize, f64, f64)> = r
        .ribbon
        .model
        .dofs
        .iter()
        .zip(nodes)
        .filter_map(|(d, n)| match (d[0], d[2]) {
            (Dof::Free(ix), Dof::Free(iz)) => Some((ix, iz, profile(n[1]), n[1])),
            _ => None,
        })
        .collect();
    let peak = out.iter().fold(0.0f64, |m, x| m.max(x.2.abs()));
    for x in &mut out {
        // Force per unit area times the node's area (its lumped mass).
        x.2 *= a * r.mass[x.0] / peak.max(f64::MIN_POSITIVE);
    }
    out
}

/// The time step a dynamic sample uses: `time_step` if set, else
/// [`EXPLICIT_SAFETY`] times the stiffest element's bound (explicit) or
/// [`DEFAULT_IMPLICIT_STEP`] (implicit).
pub fn time_step_for(p: &SampleParams, estimate: f64) -> f64 {
    p.time_step.unwrap_or(match p.method {
        Method::Explicit => EXPLICIT_SAFETY * estimate,
        _ => DEFAULT_IMPLICIT_STEP,
    })
}

/// Run a dynamic sample (`p.method` implicit or explicit) from `resume`
/// (or the start), telling `observer` of every sampled state and offering
/// it checkpoints at sampling points (see "Resume").
pub fn run_dynamic(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    observer: &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError> {
    let start = Instant::now();
    let (mut r, calibration) = Stepper::new(p)?;
    let observer = Shared::new(observer);
    let mut cp = Checkpoints::for_run(&observer, &r, resume.as_ref(), start)?;
    let estimate = stable_step_estimate(&r.ribbon.model, &r.mass);
    let dt = time_step_for(p, estimate);
    let (mut run, mut watch) = match resume {
        None => {
            // 1. The untwisted equilibrium, at rest.
            let t0 = Instant::now();
            let helicoid = r.ribbon.helicoid();
            let (q0, report) = r.solve(0.0, &helicoid)?;
            let rec = r.record(0.0, &q0, &report, Stability::default(), "dynamic", t0);
            observer.step(&rec);
            (
                Run::at_rest(&mut r, p, dt, q0),
                Watch::new(p, rec.amplitude),
            )
        }
        Some(pr) => {
            let Stage::Dynamic(leg) = r.restore(pr) else {
                return Err(SampleError::Resume(
                    "a quasi-static sample's checkpoint cannot resume a dynamic one".into(),
                ));
            };
            (Run::resumed(&mut r, p, dt, &leg), Watch::resumed(p, leg))
        }
    };

    // 2-3. Turn the rods, sample, watch the amplitude.
    watch.twist(&mut run, &observer, &mut cp)?;
    check_state(&run.state).map_err(|f| run.failure(f, run.state.t, 0.0))?;
    let summary = DynamicSummary {
        method: p.method,
        time_step: run.dt,
        stable_step_estimate: estimate,
        twist_rate: run.omega,
        damping: run.damping,
        imperfection: p.imperfection_or_default(),
        time_steps: run.time_steps,
        final_time: run.state.t,
        newton_iterations: run.newton_iterations,
        max_speed: run.max_speed,
    };
    let implicit_steps = if p.method == Method::Implicit {
        run.time_steps
    } else {
        0
    };
    r.timings.equilibrium_s += watch.integration_s;
    Ok(finish(
        &mut r,
        calibration,
        cp.elapsed_s(),
        watch,
        summary,
        implicit_steps,
    ))
}

/// The result of a dynamic sample whose twisting loop ended as `watch`.
fn finish(
    r: &mut Stepper,
    calibration: super::setup::Calibration,
    wall_s: f64,
    watch: Watch,
    summary: DynamicSummary,
    implicit_steps: usize,
) -> SampleResult {
    let steps = std::mem::take(&mut r.steps);
    let mut stress = std::mem::take(&mut r.stress);
    stress.sort_by(|a, b| a.alpha.total_cmp(&b.alpha));
    let Watch {
        onset,
        reading,
        last_reading,
        ..
    } = watch;
    let reading = reading.or(last_reading);
    SampleResult {
        alpha_c_amplitude: onset.as_ref().map(|o| o.alpha),
        lambda_over_l: reading.map(|x| x.1),
        lambda_alpha: reading.map(|x| x.0),
        lambda_over_l_onset: onset.as_ref().and_then(|o| o.lambda_over_l),
        r_wr_over_w: reading.and_then(|x| x.2),
        sigma_c_over_t: onset.as_ref().map(|o| o.sigma_c_over_t),
        stress,
        phase: onset.as_ref().map_or(Phase::Stable, |o| o.phase),
        mode_centre_fraction: onset.as_ref().map(|o| o.centre_fraction),
        solves: r.solves + implicit_steps,
        eigen_solves: 0,
        steps,
        dynamics: Some(summary),
        ..r.unmeasured(calibration, wall_s)
    }
}

/// What the twisting loop of a dynamic sample tracks between its samples
/// (the amplitude checks in between only move `last`).
struct Watch<'p> {
    p: &'p SampleParams,
    /// The sampling grid before the onset.
    schedule: Vec<f64>,
    /// The last confinement reached.
    alpha: f64,
    /// The last amplitude check, `(alpha, amplitude)`.
    last: (f64, f64),
    /// Where the twisting stops (moves in once the onset is seen).
    alpha_end: f64,
    /// The next confinement sampled.
    next_record: f64,
    /// The sampling interval past the onset.
    step_after: f64,
    onset: Option<DynamicOnset>,
    /// The wavelength reading of the first appreciably wrinkled sample.
    reading: Option<Reading>,
    /// The latest wavelength reading.
    last_reading: Option<Reading>,
    /// Wall time in the time integration.
    integration_s: f64,
}

impl<'p> Watch<'p> {
    fn new(p: &'p SampleParams, amplitude: f64) -> Self {
        let mut watch = Watch {
            p,
            schedule: sampling_grid(p),
            alpha: 0.0,
            last: (0.0, amplitude),
            alpha_end: p.alpha_max,
            next_record: p.alpha_max,
            step_after: f64::INFINITY,
            onset: None,
            reading: None,
            last_reading: None,
            integration_s: 0.0,
        };
        watch.next_record = watch.next_on_schedule(0.0);
        watch
    }

    /// The loop `leg` was taken from.
    fn resumed(p: &'p SampleParams, leg: DynamicLeg) -> Self {
        Watch {
            p,
            schedule: sampling_grid(p),
            alpha: leg.alpha,
            last: leg.last,
            alpha_end: leg.alpha_end,
            next_record: leg.next_record,
            step_after: leg.step_after,
            onset: leg.onset,
            reading: leg.reading,
            last_reading: leg.last_reading,
            integration_s: leg.integration_s,
        }
    }

    /// The resumable state of the loop and of `run` at a sampling point.
    fn leg(&self, run: &Run) -> DynamicLeg {
        DynamicLeg {
            q: run.state.q.clone(),
            v: run.state.v.clone(),
            t: run.state.t,
            alpha: self.alpha,
            last: self.last,
            alpha_end: self.alpha_end,
            next_record: self.next_record,
            step_after: self.step_after,
            onset: self.onset.clone(),
            reading: self.reading,
            last_reading: self.last_reading,
            integration_s: self.integration_s,
            time_steps: run.time_steps,
            newton_iterations: run.newton_iterations,
            since_record: run.since_record,
            max_speed: run.max_speed,
        }
    }

    /// The first point of the sampling grid past `alpha` (else the end).
    fn next_on_schedule(&self, alpha: f64) -> f64 {
        self.schedule
            .iter()
            .copied()
            .find(|&a| a > alpha + 1e-12)
            .unwrap_or(self.alpha_end)
    }

    /// Turn the rods to the end: advance in amplitude checks, record at the
    /// sampling points and where the amplitude first crosses the threshold,
    /// offer a checkpoint after each record.
    fn twist(
        &mut self,
        run: &mut Run,
        observer: &Shared,
        cp: &mut Checkpoints,
    ) -> Result<(), SampleError> {
        let p = self.p;
        let monitor_step = p.alpha_step / MONITOR_PER_STEP;
        let mut t_rec = Instant::now();
        while self.alpha < self.alpha_end - 1e-12 {
            // A check at least one full time step ahead: a step longer than the
            // monitoring interval is taken whole, not cut to the interval.
            let one_step = run.alpha_at(run.omega * (run.state.t + run.dt));
            let target = self
                .next_record
                .min((self.alpha + monitor_step).max(one_step))
                .min(self.alpha_end);
            let t_adv = Instant::now();
            run.advance_to(target)?;
            self.integration_s += t_adv.elapsed().as_secs_f64();
            self.alpha = target;
            let amp = run.amplitude();
            let crossed = self.onset.is_none() && amp >= p.amplitude_threshold;
            let due = target >= self.next_record - 1e-12 || target >= self.alpha_end - 1e-12;
            if !crossed && !due {
                self.last = (target, amp);
                continue;
            }
            let rec = run.record(target, t_rec);
            t_rec = Instant::now();
            observer.step(&rec);
            if self.sampled(run, &rec, amp, crossed) {
                break;
            }
            self.last = (target, amp);
            cp.offer(run.r, || Stage::Dynamic(self.leg(run)));
        }
        Ok(())
    }

    /// Take in the sample `rec` at `self.alpha` (amplitude `amp`, `crossed`
    /// if it is the first past the threshold) and choose the next sampling
    /// point. Returns whether the twisting stops here (onset only).
    fn sampled(&mut self, run: &mut Run, rec: &StepRecord, amp: f64, crossed: bool) -> bool {
        let p = self.p;
        let alpha = self.alpha;
        if p.stress_alphas.iter().any(|&s| (s - alpha).abs() < 1e-12) {
            run.r.stress.push(StressPoint {
                alpha,
                sigma0_over_t: rec.sigma0_over_t,
                buckled: self.onset.is_some() || crossed,
                onset_ratio: None,
            });
        }
        if crossed {
            let o = DynamicOnset::at(run.r, &run.state.q, self.last, (alpha, amp), p, rec);
            self.alpha_end = p
                .alpha_max
                .min((1.25 * o.alpha).max(p.stress_alphas.iter().copied().fold(0.0, f64::max)));
            self.step_after = p.alpha_step.min(0.02 * o.alpha).max(1e-3);
            self.onset = Some(o);
            if p.observe == Observe::Onset {
                return true;
            }
        }
        if self.onset.is_some() {
            if let Some(x) = run.r.read_observables(&run.state.q, alpha) {
                self.last_reading = Some(x);
                if self.reading.is_none() && amp >= APPRECIABLE * p.amplitude_threshold {
                    self.reading = Some(x);
                }
            }
            let stop = p
                .stress_alphas
                .iter()
                .copied()
                .filter(|&s| s > alpha + 1e-12)
                .fold(self.alpha_end, f64::min);
            self.next_record = (alpha + self.step_after).min(stop);
        } else {
            self.next_record = self.next_on_schedule(alpha);
        }
        false
    }
}

/// What the first state past the amplitude threshold says about the onset.
impl DynamicOnset {
    fn at(
        r: &Stepper,
        q: &[f64],
        before: (f64, f64),
        after: (f64, f64),
        p: &SampleParams,
        rec: &StepRecord,
    ) -> DynamicOnset {
        let thr = p.amplitude_threshold;
        let (a0, x0) = before;
        let (a1, x1) = after;
        let alpha = if x0 > 0.0 && x0 < thr && x1 > x0 {
            a0 + (a1 - a0) * (thr / x0).ln() / (x1 / x0).ln()
        } else {
            a1
        };
        let l = r.ribbon.length();
        let w = r.ribbon.wrinkle_deflection(q);
        let mesh = &r.ribbon.mesh;
        DynamicOnset {
            alpha,
            lambda_over_l: wrinkles::mode_wavelength(mesh, l, &w).map(|x| x / l),
            phase: wrinkles::classify(mesh, l, &w),
            centre_fraction: wrinkles::mode_distribution(mesh, l, &w).0,
            sigma_c_over_t: rec.sigma0_over_t,
        }
    }
}

/// How [`explicit_stable_step`] probes a step size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StableStepSearch {
    /// Verlet steps per probe.
    pub steps: usize,
    /// Size of the seeded random kick of every unknown, in mesh spacings
    /// (excites every mode, the stiffest included).
    pub kick: f64,
    /// Growth of the excess mechanical energy over its initial value that
    /// counts as unstable. Below the limit, velocity Verlet's energy error
    /// is bounded by `1 / (1 - (omega dt / 2)^2)`, so 100 puts the measured
    /// limit within about half a per cent of the true one.
    pub growth: f64,
    /// Relative width of the final bracket.
    pub tolerance: f64,
    /// Confinement of the equilibrium the probes start from.
    pub alpha: f64,
}

impl Default for StableStepSearch {
    fn default() -> Self {
        StableStepSearch {
            steps: 2000,
            kick: 1e-4,
            growth: 100.0,
            tolerance: 0.01,
            alpha: 0.0,
        }
    }
}

impl StableStepSearch {
    /// Set the steps per probe.
    pub fn steps(mut self, n: usize) -> Self {
        self.steps = n;
        self
    }
    /// Set the relative bracket width.
    pub fn tolerance(mut self, tol: f64) -> Self {
        self.tolerance = tol;
        self
    }
    /// Set the confinement of the starting equilibrium.
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
}

/// The measured explicit stability limit of a sample's mesh and model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StableStep {
    /// Largest step found bounded (the bracket's lower end), units of `t0`.
    pub measured: f64,
    /// `[bounded, unbounded]`.
    pub bracket: [f64; 2],
    /// The stiffest element's bound (`solver::dynamics::stable_step_estimate`).
    pub estimate: f64,
    /// Probes run.
    pub probes: usize,
}

/// Measure the largest stable step of the explicit integrator on the
/// sample's mesh and model by bisection: from the equilibrium at
/// `search.alpha` plus a seeded random kick, undamped, rods held still, a
/// step is bounded when `search.steps` Verlet steps keep the excess
/// mechanical energy below `search.growth` times its start (and speeds
/// below `MAX_SPEED`). The method of `p` is not used.
pub fn explicit_stable_step(
    p: &SampleParams,
    search: &StableStepSearch,
) -> Result<StableStep, SampleError> {
    let (mut r, _) = Stepper::new(p)?;
    explicit_stable_step_on(&mut r, p, search)
}

/// [`explicit_stable_step`] on a stepper already built for `p`.
pub(crate) fn explicit_stable_step_on(
    r: &mut Stepper,
    p: &SampleParams,
    search: &StableStepSearch,
) -> Result<StableStep, SampleError> {
    let estimate = stable_step_estimate(&r.ribbon.model, &r.mass);
    let helicoid = r.ribbon.helicoid();
    let (q_eq, _) = r.solve(search.alpha, &helicoid)?;
    let model = &r.ribbon.model;
    let v_eq = model.energy(&q_eq).total();
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x57ab_1e57_e9a1_0001);
    let amp = search.kick * r.ribbon.mesh.spacing;
    let q_kick: Vec<f64> = q_eq
        .iter()
        .map(|x| x + amp * rng.random_range(-1.0..1.0))
        .collect();
    let excess0 = model.energy(&q_kick).total() - v_eq;
    let mass = &r.mass;
    let bounded = |dt: f64| -> bool {
        let mut state = State::at_rest(q_kick.clone(), 0.0);
        let mut verlet = Verlet::new(model, &state.q, None);
        for _ in 0..search.steps {
            if verlet
                .step(Motion::free(model, mass), dt, &mut state)
                .is_err()
            {
                return false;
            }
            let excess = state.kinetic_energy(mass) + verlet.energy().total() - v_eq;
            let grown = excess.is_nan() || excess > search.growth * excess0;
            if grown || state.max_speed() > MAX_SPEED {
                return false;
            }
        }
        true
    };
    let mut probes = 0;
    let mut probe = |dt: f64| {
        probes += 1;
        bounded(dt)
    };
    let (mut lo, mut hi) = if probe(estimate) {
        let mut lo = estimate;
        let mut hi = 2.0 * estimate;
        while probe(hi) {
            lo = hi;
            hi *= 2.0;
            if hi > 1e3 * estimate {
                break;
            }
        }
        (lo, hi)
    } else {
        let mut hi = estimate;
        let mut lo = 0.5 * estimate;
        while !probe(lo) {
            hi = lo;
            lo *= 0.5;
            if lo < 1e-6 * estimate {
                break;
            }
        }
        (lo, hi)
    };
    while hi - lo > search.tolerance * lo {
        let mid = 0.5 * (lo + hi);
        if probe(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(StableStep {
        measured: lo,
        bracket: [lo, hi],
        estimate,
        probes,
    })
}

/// The sampling grid: multiples of `alpha_step` below `alpha_max`, then
/// `alpha_max`, with the stress confinements as exact stops.
pub(crate) fn sampling_grid(p: &SampleParams) -> Vec<f64> {
    let mut schedule: Vec<f64> = (0..)
        .map(|k| k as f64 * p.alpha_step)
        .take_while(|&a| a < p.alpha_max)
        .collect();
    schedule.push(p.alpha_max);
    schedule.extend(
        p.stress_alphas
            .iter()
            .copied()
            .filter(|&a| a <= p.alpha_max),
    );
    schedule.sort_by(f64::total_cmp);
    schedule.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    schedule
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::OnStep;

    fn coarse() -> SampleParams {
        SampleParams {
            nodes: 500,
            alpha_step: 4.0,
            alpha_max: 8.0,
            stress_alphas: vec![4.0],
            ..Default::default()
        }
    }

    #[test]
    fn dynamic_sample_records_the_grid_with_branch_dynamic() {
        let p = SampleParams {
            twist_rate: Some(2e-2),
            time_step: Some(2.0),
            ..coarse()
        }
        .with_method(Method::Implicit);
        let mut seen = 0;
        let res = run_dynamic(&p, None, &mut OnStep(|_: &StepRecord| seen += 1)).unwrap();
        assert_eq!(seen, res.steps.len());
        let alphas: Vec<f64> = res.steps.iter().map(|s| s.alpha).collect();
        assert_eq!(alphas.len(), 3, "{alphas:?}");
        for (a, b) in alphas.iter().zip([0.0, 4.0, 8.0]) {
            assert!((a - b).abs() < 1e-9, "{alphas:?}");
        }
        assert!(res.steps.iter().all(|s| s.branch == "dynamic"));
        let d = res.dynamics.unwrap();
        assert_eq!(d.time_step, 2.0);
        // theta(alpha = 8) / omega, in steps of at most dt.
        let t_end = res.steps.last().unwrap().eta * p.aspect() / 2e-2;
        assert!((d.final_time - t_end).abs() < 1e-6 * t_end, "{d:?}");
        assert!(d.time_steps as f64 >= t_end / 2.0);
        assert_eq!(res.stress.len(), 1);
        assert!(res.alpha_c.is_none());
    }
}
