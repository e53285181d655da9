//! One complete sample (PHYSICS.md, "What one sample measures").
//!
//! 1. Helicoid branch: twist in steps of `alpha_step`; at each equilibrium the
//!    lowest eigenpair of `H v = lambda M v` (the Cholesky factorisation is
//!    the stability test; Lanczos gives `lambda_min` and the mode).
//! 2. Onset: the first unstable step brackets `alpha_c`; Illinois regula
//!    falsi on `lambda_min(alpha)` along the helicoid branch (which stays an
//!    exact equilibrium past the onset: the mesh is mirror symmetric and the
//!    wrinkle mode antisymmetric) until the bracket or the last step is
//!    below the tolerance.
//! 3. Critical mode: its out-of-helicoid component gives the onset
//!    wavelength and the phase.
//! 4. Branch switching: just past `alpha_c`, the helicoid plus the critical
//!    mode (amplitude `h`) is relaxed by Newton; the result must be off the
//!    helicoid and stable, else the perturbation grows or follows the new
//!    critical mode.
//! 5. Wrinkled branch: adaptive steps up to `max(1.25 alpha_c, the largest
//!    stress confinement)` (capped by `alpha_max`), checking stability at
//!    every step; amplitude-based onset, wavelength, wrinkled-zone width
//!    and residual stress from there.
//!
//! # Resume
//!
//! [`run_sample_from`] offers a [`SampleProgress`] to its `on_checkpoint`
//! callback at step boundaries: the head of each iteration of the helicoid,
//! onset and wrinkled loops, once [`CHECKPOINT_EVERY_STEPS`] steps have been
//! recorded since the last one, or [`CHECKPOINT_EVERY_S`] seconds have
//! passed with at least one new step. The branch switch between the onset
//! and the wrinkled branch is short and offers none. Handed back to
//! [`run_sample_from`], a progress continues the sample exactly where it
//! was: the resumed result equals the uninterrupted one in every field but
//! the wall times (see `experiment::progress` for what is in it).

use std::time::{Duration, Instant};

use super::observables::{
    bins_for, centreline_stress, centreline_stress_of, stress_profile_of, triangle_stresses,
};
use super::params::{Observe, SampleParams};
pub use super::progress::SampleProgress;
use super::progress::{Bound, HelicoidLeg, Onset, OnsetLeg, Pair, Reading, Stage, WrinkledLeg};
use super::protocol::{
    calibrated_ribbon, newton_settings, sample_mesh, Calibration, SampleError, StepRecord,
};
use super::wrinkles::{self, Phase};
use crate::mechanics::ribbon::Ribbon;
use crate::solver::newton::{minimize, NewtonReport, NewtonSettings, NewtonWorkspace, Termination};
use crate::solver::stability::{lowest_eigenpair, Eigenpair, LanczosSettings};
use crate::solver::symmetry::Reflection;
use crate::units;
use crate::work::WorkCounts;

/// Centreline stress at a requested confinement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressPoint {
    /// Confinement.
    pub alpha: f64,
    /// `<sigma_yy(0)>_y / T`.
    pub sigma0_over_t: f64,
    /// Whether the ribbon had wrinkled (`alpha > alpha_c`).
    pub buckled: bool,
}

/// Where the time went, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampleTimings {
    /// Mesh generation and calibration.
    pub setup_s: f64,
    /// Newton solves for equilibria.
    pub equilibrium_s: f64,
    /// Stability (factorisations and Lanczos).
    pub stability_s: f64,
    /// Stress profiles, deflections, spectra.
    pub observables_s: f64,
}

/// The measurements of one sample.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SampleResult {
    /// Bendability `1/eps = T (W/h)^2`.
    pub inv_eps: f64,
    /// Critical confinement by the stability criterion.
    pub alpha_c: Option<f64>,
    /// Final bracket of `alpha_c` (stable, unstable).
    pub alpha_c_bracket: Option<[f64; 2]>,
    /// Critical confinement by the amplitude criterion (`amplitude_threshold` h).
    pub alpha_c_amplitude: Option<f64>,
    /// Wavelength / L on the wrinkled branch at appreciable amplitude.
    pub lambda_over_l: Option<f64>,
    /// Confinement at which `lambda_over_l` was measured.
    pub lambda_alpha: Option<f64>,
    /// Wavelength / L of the critical mode at onset.
    pub lambda_over_l_onset: Option<f64>,
    /// Half-width of the wrinkled zone / W (same step as `lambda_over_l`).
    pub r_wr_over_w: Option<f64>,
    /// Centreline `sigma_yy(0) / T` at onset.
    pub sigma_c_over_t: Option<f64>,
    /// Centreline stress at the requested confinements.
    pub stress: Vec<StressPoint>,
    /// Phase of the first instability.
    pub phase: Phase,
    /// Share of the critical mode in the central half of the width.
    pub mode_centre_fraction: Option<f64>,
    /// Second eigenvalue at onset (gap to the next mode).
    pub second_eigenvalue_at_onset: Option<f64>,
    /// Nodes of the mesh.
    pub nodes: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Equilibrium solves (Newton runs) in all.
    pub solves: usize,
    /// Equilibrium solves spent refining the onset.
    pub onset_solves: usize,
    /// Linear solves inside Lanczos.
    pub eigen_solves: usize,
    /// The expensive operations the sample did, setup included, over all
    /// its runs (a resumed sample adds the runs before).
    pub counts: WorkCounts,
    /// Whether every reported wrinkled state was checked stable.
    pub wrinkled_branch_stable: bool,
    /// Calibration on the mesh.
    pub calibration: Calibration,
    /// Time split.
    pub timings: SampleTimings,
    /// Total wall time.
    pub wall_s: f64,
    /// Every equilibrium, in the order computed.
    pub steps: Vec<StepRecord>,
    /// What the time integration of a dynamic sample used and did (absent
    /// for quasi-static samples).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<super::dynamic::DynamicSummary>,
    /// Smallest triangle angle of the mesh, degrees (`mesh::MeshQuality`).
    pub min_angle_deg: f64,
    /// What a probe job measured (absent for samples); its other
    /// observables are `None`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probe: Option<super::probe::ProbeResult>,
}

/// How far past `alpha_c` (relative) the branch switch happens.
const SWITCH_OFFSET: f64 = 0.01;
/// Amplitude (units of h) below which a state counts as back on the helicoid.
const ON_HELICOID: f64 = 1e-3;
/// Amplitude (multiples of the threshold) at which the wrinkled wavelength is read.
const APPRECIABLE: f64 = 5.0;
/// Newton iterations above which a wrinkled-branch step is retried with half the increment.
const MAX_BRANCH_ITERATIONS: usize = 20;

/// Steps recorded between two checkpoints. At 11250 nodes (the reference
/// mesh) the first checkpoint is 0.8 MB (three state vectors and five
/// steps), encoded in under 1 ms and stored in about 7 ms, while a step
/// takes about 2 s (`examples/bench_checkpoint`): every fifth step costs
/// well under 0.1 % of the run and a crash loses at most five steps.
pub const CHECKPOINT_EVERY_STEPS: usize = 5;

/// Seconds after which a checkpoint is offered at the next step boundary
/// even if fewer than [`CHECKPOINT_EVERY_STEPS`] steps were recorded (slow
/// steps near the onset of a fine mesh).
pub const CHECKPOINT_EVERY_S: f64 = 60.0;

/// The equilibrium and stability machinery of one sample, and what it has
/// recorded: the twist protocol ([`super::protocol::run_twist`]) and the
/// full sample both step with it.
pub(crate) struct Stepper<'a> {
    p: &'a SampleParams,
    pub(crate) ribbon: Ribbon,
    pub(crate) ws: NewtonWorkspace,
    pub(crate) settings: NewtonSettings,
    pub(crate) mass: Vec<f64>,
    lanczos: LanczosSettings,
    symmetry: Option<Reflection>,
    pub(crate) timings: SampleTimings,
    pub(crate) solves: usize,
    eigen_solves: usize,
    pub(crate) steps: Vec<StepRecord>,
    stress: Vec<StressPoint>,
    mode: Option<Vec<f64>>,
    last_shift: f64,
    /// This thread's counters when the stepper was made, and the work of
    /// earlier runs of the sample (restored from a checkpoint).
    work_start: WorkCounts,
    work_before: WorkCounts,
}

impl<'a> Stepper<'a> {
    /// Check the parameters, build the mesh and the calibrated ribbon at
    /// zero twist, analyse the Hessian's pattern.
    pub(crate) fn new(p: &'a SampleParams) -> Result<(Self, Calibration), SampleError> {
        p.validate()?;
        let start = Instant::now();
        let work_start = WorkCounts::now();
        let mesh = sample_mesh(p)?;
        let (ribbon, calibration) = calibrated_ribbon(p, mesh)?;
        let ws = NewtonWorkspace::new(&ribbon.model, faer::Par::Seq)
            .map_err(|e| SampleError::Calibration(e.to_string()))?;
        let mass = ribbon.lumped_mass();
        let mut settings = newton_settings(&ribbon);
        if let Some(n) = p.newton_max_iterations {
            settings = settings.max_iterations(n);
        }
        settings = settings.line_search(p.line_search);
        let symmetry = ribbon.symmetry();
        let mut s = Stepper {
            p,
            ribbon,
            ws,
            settings,
            mass,
            lanczos: LanczosSettings {
                seed: p.seed,
                ..Default::default()
            },
            symmetry,
            timings: SampleTimings::default(),
            solves: 0,
            eigen_solves: 0,
            steps: Vec::new(),
            stress: Vec::new(),
            mode: None,
            last_shift: 1e-8,
            work_start,
            work_before: WorkCounts::ZERO,
        };
        s.timings.setup_s = start.elapsed().as_secs_f64();
        Ok((s, calibration))
    }

    /// The work of the sample so far, over all its runs.
    pub(crate) fn work(&self) -> WorkCounts {
        self.work_before + (WorkCounts::now() - self.work_start)
    }

    pub(crate) fn theta(&self, alpha: f64) -> f64 {
        units::theta_for_alpha(alpha, self.p.tension, 1.0, self.ribbon.length())
    }

    /// Restrict Newton to the mirror-symmetric subspace (helicoid and onset:
    /// past the onset the helicoid is a saddle that unrestricted Newton would
    /// slide off, see `solver::symmetry`) or lift the restriction.
    fn symmetric(&mut self, on: bool) {
        self.ws
            .restrict_to(if on { self.symmetry.clone() } else { None });
    }

    /// Equilibrium at `alpha` from `start` (turned to the new twist first).
    pub(crate) fn solve(
        &mut self,
        alpha: f64,
        start: &[f64],
    ) -> Result<(Vec<f64>, NewtonReport), SampleError> {
        let t = Instant::now();
        let theta = self.theta(alpha);
        let mut q = self.ribbon.rotate_by(start, theta - self.ribbon.theta);
        self.ribbon.set_twist(theta);
        let report = minimize(&self.ribbon.model, &mut q, &self.settings, &mut self.ws);
        self.solves += 1;
        self.timings.equilibrium_s += t.elapsed().as_secs_f64();
        if !report.converged() {
            return Err(SampleError::Solve {
                step: self.steps.len(),
                alpha,
                eta: units::eta(theta, 1.0, self.ribbon.length()),
                termination: report.termination,
                iterations: report.iterations,
                gradient_norm: report.gradient_norm,
            });
        }
        Ok((q, report))
    }

    /// Lowest eigenpair at the last converged equilibrium.
    fn eigen(&mut self, tolerance: f64) -> Result<Eigenpair, SampleError> {
        let t = Instant::now();
        let settings = LanczosSettings {
            tolerance,
            ..self.lanczos
        };
        let (hess, chol) = self.ws.hessian_and_cholesky();
        let pair = lowest_eigenpair(
            &self.ribbon.model,
            hess,
            &self.mass,
            chol,
            self.mode.as_deref(),
            self.last_shift,
            &settings,
        )
        .ok_or_else(|| SampleError::Stability {
            alpha: units::alpha(
                units::eta(self.ribbon.theta, 1.0, self.ribbon.length()),
                self.p.tension,
            ),
        })?;
        self.eigen_solves += pair.steps;
        if pair.shift > 0.0 {
            self.last_shift = pair.shift;
        }
        self.mode = Some(pair.vector.clone());
        self.timings.stability_s += t.elapsed().as_secs_f64();
        Ok(pair)
    }

    /// Measure and keep a converged step (started at `t0`).
    pub(crate) fn record(
        &mut self,
        alpha: f64,
        q: &[f64],
        report: &NewtonReport,
        eig: Option<&Eigenpair>,
        branch: &'static str,
        t0: Instant,
    ) -> StepRecord {
        let t = Instant::now();
        let l = self.ribbon.length();
        let tension = self.p.tension;
        // The profile and the centreline value come from the same triangle
        // stresses: compute them once.
        let triangles = triangle_stresses(&self.ribbon, q);
        let mut profile = stress_profile_of(
            &self.ribbon,
            &triangles,
            bins_for(self.ribbon.mesh.width, self.ribbon.mesh.spacing),
        );
        profile.sigma_yy.iter_mut().for_each(|s| *s /= tension);
        let sigma0_over_t = centreline_stress_of(&self.ribbon, &triangles) / tension;
        let w = self.ribbon.wrinkle_deflection(q);
        let rec = StepRecord {
            step: self.steps.len(),
            eta: units::eta(self.ribbon.theta, 1.0, l),
            alpha,
            energy_stretch: report.energy.stretch,
            energy_bend: report.energy.bend,
            energy_total: report.energy.total(),
            extension: q[self.ribbon.rod] / l,
            newton_iterations: report.iterations,
            regularized_iterations: report.regularized,
            gradient_norm: report.gradient_norm,
            sigma0_over_t,
            min_eigenvalue: eig.map(|e| e.value),
            stable: eig.map(|e| e.positive_definite),
            amplitude: wrinkles::amplitude(&self.ribbon.mesh, l, &w) / self.p.h_over_w,
            branch,
            wall_s: t0.elapsed().as_secs_f64(),
            profile,
        };
        self.timings.observables_s += t.elapsed().as_secs_f64();
        self.steps.push(rec.clone());
        rec
    }

    /// The wrinkled-branch wavelength and wrinkled-zone width of state `q`.
    pub(crate) fn read_observables(&mut self, q: &[f64], alpha: f64) -> Option<Reading> {
        let t = Instant::now();
        let l = self.ribbon.length();
        let w = self.ribbon.wrinkle_deflection(q);
        let lam = wrinkles::centreline_wavelength(&self.ribbon.mesh, l, &w);
        let rw = wrinkles::wrinkled_half_width(
            &self.ribbon.mesh,
            l,
            &w,
            bins_for(self.ribbon.mesh.width, self.ribbon.mesh.spacing),
        );
        self.timings.observables_s += t.elapsed().as_secs_f64();
        lam.map(|lam| (alpha, lam / l, rw))
    }

    /// Whether `alpha` is one of the requested stress confinements.
    fn is_stress_alpha(&self, alpha: f64) -> bool {
        self.p
            .stress_alphas
            .iter()
            .any(|&s| (s - alpha).abs() < 1e-12)
    }

    /// The progress at a step boundary in `stage`.
    fn snapshot(&self, stage: Stage, elapsed_s: f64) -> SampleProgress {
        SampleProgress {
            stage,
            theta: self.ribbon.theta,
            newton_shift: self.ws.regularization_shift(),
            lanczos_shift: self.last_shift,
            mode: self.mode.clone(),
            solves: self.solves,
            eigen_solves: self.eigen_solves,
            timings: self.timings,
            elapsed_s,
            steps: self.steps.clone(),
            stress: self.stress.clone(),
            work: self.work(),
        }
    }

    /// Put the stepper back where `pr` was taken; returns its stage.
    fn restore(&mut self, pr: SampleProgress) -> Stage {
        let setup_s = self.timings.setup_s;
        self.ribbon.set_twist(pr.theta);
        self.ws.set_regularization_shift(pr.newton_shift);
        self.last_shift = pr.lanczos_shift;
        self.mode = pr.mode;
        self.solves = pr.solves;
        self.eigen_solves = pr.eigen_solves;
        self.timings = pr.timings;
        self.timings.setup_s += setup_s;
        self.steps = pr.steps;
        self.stress = pr.stress;
        // The setup just redone counts on top of the earlier runs' work.
        self.work_before = pr.work;
        pr.stage
    }
}

/// When to offer a checkpoint, and to whom.
struct Checkpoints<'c> {
    on_checkpoint: &'c mut dyn FnMut(&SampleProgress),
    /// Steps recorded at the last checkpoint (or at the start).
    steps: usize,
    at: Instant,
    /// Wall time of earlier runs of this sample.
    before_s: f64,
    start: Instant,
}

impl Checkpoints<'_> {
    fn elapsed_s(&self) -> f64 {
        self.before_s + self.start.elapsed().as_secs_f64()
    }

    /// At a step boundary: hand `on_checkpoint` the progress (built by
    /// `stage` only then) if enough steps or time have passed.
    fn offer(&mut self, r: &Stepper, stage: impl FnOnce() -> Stage) {
        let new = r.steps.len().saturating_sub(self.steps);
        let due = new >= CHECKPOINT_EVERY_STEPS
            || (new > 0 && self.at.elapsed() >= Duration::from_secs_f64(CHECKPOINT_EVERY_S));
        if due {
            let progress = r.snapshot(stage(), self.elapsed_s());
            (self.on_checkpoint)(&progress);
            self.steps = r.steps.len();
            self.at = Instant::now();
        }
    }
}

/// The helicoid schedule: multiples of `alpha_step` below `alpha_max`, then
/// `alpha_max`, with the stress confinements as exact stops.
pub(crate) fn helicoid_schedule(p: &SampleParams) -> Vec<f64> {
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

/// Run the whole sample, calling `on_step` after every equilibrium.
pub fn run_sample(
    p: &SampleParams,
    on_step: impl FnMut(&StepRecord),
) -> Result<SampleResult, SampleError> {
    run_sample_from(p, None, on_step, |_| {})
}

/// Run the sample from `resume` (or from the start), calling `on_step`
/// after every new equilibrium and `on_checkpoint` at step boundaries (see
/// the module doc, "Resume"). A resumed run reports only the steps after
/// the progress's through `on_step`; its result has all of them.
///
/// `resume` must come from this job (check with [`SampleProgress::decode`]);
/// one whose state vectors do not fit this sample's mesh is an error.
pub fn run_sample_from(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    mut on_step: impl FnMut(&StepRecord),
    mut on_checkpoint: impl FnMut(&SampleProgress),
) -> Result<SampleResult, SampleError> {
    if p.probe.is_some() {
        return super::probe::run_probe(p, resume);
    }
    if !p.method.is_quasistatic() {
        return super::dynamic::run_dynamic(p, resume, on_step);
    }
    let start = Instant::now();
    let (mut r, calibration) = Stepper::new(p)?;
    let unknowns = r.ribbon.model.n_unknowns;
    let mut before_s = 0.0;
    let stage = match resume {
        None => Stage::Helicoid(HelicoidLeg {
            next: 0,
            q: r.ribbon.helicoid(),
            lower: None,
        }),
        Some(pr) => {
            if !pr.vectors_fit(unknowns) {
                return Err(SampleError::Resume(format!(
                    "the checkpoint's state vectors do not fit this mesh ({unknowns} unknowns)"
                )));
            }
            before_s = pr.elapsed_s;
            r.restore(pr)
        }
    };
    let mut cp = Checkpoints {
        on_checkpoint: &mut on_checkpoint,
        steps: r.steps.len(),
        at: Instant::now(),
        before_s,
        start,
    };
    let on_step: &mut dyn FnMut(&StepRecord) = &mut on_step;
    let schedule = helicoid_schedule(p);
    let mut stage = stage;
    let end = loop {
        stage = match stage {
            Stage::Helicoid(leg) => match helicoid(&mut r, leg, &schedule, on_step, &mut cp)? {
                Ok(next) => next,
                Err(phase) => break End::NoOnset(phase),
            },
            Stage::Onset(leg) => {
                let critical = onset(&mut r, leg, on_step, &mut cp)?;
                if p.observe == Observe::Onset {
                    break End::OnsetOnly(Box::new(critical.onset));
                }
                Stage::Wrinkled(switch_branch(&mut r, critical, on_step)?)
            }
            Stage::Wrinkled(leg) => {
                break End::Wrinkled(Box::new(wrinkled(&mut r, leg, on_step, &mut cp)?))
            }
        };
    };
    let l = r.ribbon.length();
    let mut res = SampleResult {
        wrinkled_branch_stable: true,
        ..SampleResult::unmeasured(p, &r, calibration, cp.elapsed_s())
    };
    match end {
        End::NoOnset(phase) => res.phase = phase,
        End::OnsetOnly(o) => res.set_onset(&o, l),
        End::Wrinkled(w) => {
            let o = &w.onset;
            // Amplitude onset: first crossing of the threshold, interpolated
            // in amplitude^2 (which grows linearly in alpha past a pitchfork).
            let thr = p.amplitude_threshold;
            let alpha_c_amplitude = w
                .amplitude_trace
                .windows(2)
                .find(|w| w[0].1 < thr && w[1].1 >= thr)
                .map(|w| {
                    let (a0, x0) = (w[0].0, w[0].1 * w[0].1);
                    let (a1, x1) = (w[1].0, w[1].1 * w[1].1);
                    a0 + (a1 - a0) * (thr * thr - x0) / (x1 - x0)
                });
            let reading = w.reading.or(w.last_reading);
            res.set_onset(o, l);
            res.alpha_c_amplitude = alpha_c_amplitude;
            res.lambda_over_l = reading.map(|x| x.1);
            res.lambda_alpha = reading.map(|x| x.0);
            res.r_wr_over_w = reading.and_then(|x| x.2);
            res.wrinkled_branch_stable = w.all_stable;
            r.stress.sort_by(|a, b| a.alpha.total_cmp(&b.alpha));
        }
    }
    res.stress = r.stress;
    res.steps = r.steps;
    Ok(res)
}

impl SampleResult {
    /// A result of `p` with every observable unset and the counters,
    /// timings and mesh figures of the stepper `r`: the twist protocol, the
    /// dynamic methods and the probes start from it and fill in what they
    /// measured.
    pub(crate) fn unmeasured(
        p: &SampleParams,
        r: &Stepper<'_>,
        calibration: Calibration,
        wall_s: f64,
    ) -> SampleResult {
        SampleResult {
            inv_eps: p.inv_eps(),
            alpha_c: None,
            alpha_c_bracket: None,
            alpha_c_amplitude: None,
            lambda_over_l: None,
            lambda_alpha: None,
            lambda_over_l_onset: None,
            r_wr_over_w: None,
            sigma_c_over_t: None,
            stress: Vec::new(),
            phase: Phase::Stable,
            mode_centre_fraction: None,
            second_eigenvalue_at_onset: None,
            nodes: r.ribbon.mesh.nodes.len(),
            unknowns: r.ribbon.model.n_unknowns,
            solves: r.solves,
            onset_solves: 0,
            eigen_solves: r.eigen_solves,
            counts: r.work(),
            wrinkled_branch_stable: false,
            calibration,
            timings: r.timings,
            wall_s,
            steps: Vec::new(),
            dynamics: None,
            min_angle_deg: r.ribbon.mesh.quality().min_angle_deg,
            probe: None,
        }
    }

    /// Fill in what the onset established (free length `l`).
    fn set_onset(&mut self, o: &Onset, l: f64) {
        self.alpha_c = Some(o.alpha_c);
        self.alpha_c_bracket = Some(o.bracket);
        self.lambda_over_l_onset = o.lambda.map(|x| x / l);
        self.sigma_c_over_t = Some(o.sigma_c_over_t);
        self.phase = o.phase;
        self.mode_centre_fraction = Some(o.centre_fraction);
        self.second_eigenvalue_at_onset = Some(o.second);
        self.onset_solves = o.solves;
    }
}

/// How the sample ended.
enum End {
    /// No instability up to `alpha_max` (`Stable`), or unstable from the
    /// start (`Other`).
    NoOnset(Phase),
    /// Through the onset, then stopped (`Observe::Onset`).
    OnsetOnly(Box<Onset>),
    /// Through the onset and along the wrinkled branch.
    Wrinkled(Box<WrinkledLeg>),
}

/// Stage 1, the helicoid branch up the schedule, until the first unstable step:
/// then the onset refinement (`Ok`), or the phase if there is none (`Err`).
fn helicoid(
    r: &mut Stepper,
    mut leg: HelicoidLeg,
    schedule: &[f64],
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<Result<Stage, Phase>, SampleError> {
    r.symmetric(true);
    let mut upper: Option<Bound> = None;
    while leg.next < schedule.len() {
        cp.offer(r, || Stage::Helicoid(leg.clone()));
        let alpha = schedule[leg.next];
        let t0 = Instant::now();
        let (qn, report) = r.solve(alpha, &leg.q)?;
        let eig = r.eigen(1e-6)?;
        let rec = r.record(alpha, &qn, &report, Some(&eig), "helicoid", t0);
        on_step(&rec);
        leg.q = qn;
        leg.next += 1;
        if eig.positive_definite {
            if r.is_stress_alpha(alpha) {
                r.stress.push(StressPoint {
                    alpha,
                    sigma0_over_t: rec.sigma0_over_t,
                    buckled: false,
                });
            }
            leg.lower = Some(Bound {
                alpha,
                lambda: eig.value,
                q: leg.q.clone(),
            });
        } else {
            upper = Some(Bound {
                alpha,
                lambda: eig.value,
                q: Vec::new(),
            });
            break;
        }
    }
    Ok(match (leg.lower, upper) {
        (Some(lo), Some(hi)) => {
            let alpha_c = lo.alpha - lo.lambda * (hi.alpha - lo.alpha) / (hi.lambda - lo.lambda);
            Ok(Stage::Onset(OnsetLeg {
                iteration: 0,
                a_lo: lo.alpha,
                l_lo: lo.lambda,
                q_c: lo.q.clone(),
                q_lo: lo.q,
                a_hi: hi.alpha,
                l_hi: hi.lambda,
                side: 0,
                alpha_c,
                last: f64::NAN,
                pair: None,
                solves_before: r.solves,
                widths: vec![hi.alpha - lo.alpha],
            }))
        }
        (Some(_), None) => Err(Phase::Stable),
        (None, _) => Err(Phase::Other),
    })
}

/// Stages 2 and 3: Illinois regula falsi on `lambda_min(alpha)` along the helicoid,
/// then the critical mode's wavelength and phase.
fn onset(
    r: &mut Stepper,
    mut leg: OnsetLeg,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<Critical, SampleError> {
    let p = r.p;
    r.symmetric(true);
    while leg.iteration < 40 {
        cp.offer(r, || Stage::Onset(leg.clone()));
        leg.iteration += 1;
        let t0 = Instant::now();
        let (a_lo, a_hi) = (leg.a_lo, leg.a_hi);
        let guess = a_lo - leg.l_lo * (a_hi - a_lo) / (leg.l_hi - leg.l_lo);
        let width = a_hi - a_lo;
        // lambda_min has a kink where the critical mode overtakes a stable
        // global mode as the lowest one, which stalls the secant at the
        // stable end: bisect when the bracket has not halved in two steps
        // (Brent's rule).
        let w = &leg.widths;
        let stalled = w.len() >= 3 && width > 0.5 * w[w.len() - 3];
        let a_new = if stalled || !guess.is_finite() {
            0.5 * (a_lo + a_hi)
        } else {
            guess.clamp(a_lo + 1e-3 * width, a_hi - 1e-3 * width)
        };
        // Start from the stable end: `solve` turns the start from the current twist.
        let theta_lo = r.theta(a_lo);
        r.ribbon.set_twist(theta_lo);
        let (qn, report) = r.solve(a_new, &leg.q_lo)?;
        let eig = r.eigen(1e-9)?;
        let rec = r.record(a_new, &qn, &report, Some(&eig), "onset", t0);
        on_step(&rec);
        leg.alpha_c = a_new;
        leg.q_c = qn.clone();
        let converged_step = (a_new - leg.last).abs() <= 0.1 * p.onset_tolerance * a_new;
        leg.last = a_new;
        if eig.value > 0.0 && eig.positive_definite {
            leg.a_lo = a_new;
            leg.l_lo = eig.value;
            leg.q_lo = qn;
            if leg.side == 1 {
                leg.l_hi *= 0.5;
            }
            leg.side = 1;
        } else {
            leg.a_hi = a_new;
            leg.l_hi = eig.value;
            if leg.side == -1 {
                leg.l_lo *= 0.5;
            }
            leg.side = -1;
        }
        leg.pair = Some(Pair {
            value: eig.value,
            second: eig.second,
            vector: eig.vector,
        });
        leg.widths.push(leg.a_hi - leg.a_lo);
        if leg.a_hi - leg.a_lo <= p.onset_tolerance * a_new || converged_step {
            break;
        }
    }
    let solves = r.solves - leg.solves_before;
    let pair = leg.pair.expect("at least one refinement step");
    let l = r.ribbon.length();
    let t = Instant::now();
    let sigma_c_over_t = centreline_stress(&r.ribbon, &leg.q_c) / p.tension;
    let w_mode = r.ribbon.mode_deflection(&leg.q_c, &pair.vector);
    let lambda = wrinkles::mode_wavelength(&r.ribbon.mesh, l, &w_mode);
    let phase = wrinkles::classify(&r.ribbon.mesh, l, &w_mode);
    let (centre_fraction, _) = wrinkles::mode_distribution(&r.ribbon.mesh, l, &w_mode);
    r.timings.observables_s += t.elapsed().as_secs_f64();
    let onset = Onset {
        alpha_c: leg.alpha_c,
        bracket: [leg.a_lo, leg.a_hi],
        solves,
        sigma_c_over_t,
        lambda,
        phase,
        centre_fraction,
        second: pair.second,
    };
    Ok(Critical {
        onset,
        q_c: leg.q_c,
        mode: pair.vector,
        mode_amp: w_mode.iter().fold(0.0f64, |m, v| m.max(v.abs())),
    })
}

/// The onset, its equilibrium and its critical mode: where the branch
/// switch starts.
struct Critical {
    onset: Onset,
    q_c: Vec<f64>,
    mode: Vec<f64>,
    /// The mode's largest deflection (sizes the kick).
    mode_amp: f64,
}

/// Stage 4, branch switching just past the onset, in the full space: the
/// critical state plus the mode (amplitude `h`), relaxed; pushed harder if
/// it falls back onto the helicoid, following the new unstable mode if it
/// lands on a saddle. Returns the wrinkled branch set up at its first state.
fn switch_branch(
    r: &mut Stepper,
    crit: Critical,
    on_step: &mut dyn FnMut(&StepRecord),
) -> Result<WrinkledLeg, SampleError> {
    let p = r.p;
    let h = p.h_over_w;
    let l = r.ribbon.length();
    let Critical {
        onset,
        mut q_c,
        mut mode,
        mode_amp,
    } = crit;
    r.symmetric(false);
    let alpha_c = onset.alpha_c;
    let alpha_end = p
        .alpha_max
        .min((1.25 * alpha_c).max(p.stress_alphas.iter().copied().fold(0.0, f64::max)));
    let mut alpha = (alpha_c * (1.0 + SWITCH_OFFSET)).min(alpha_end);
    let mut kick = h / mode_amp.max(f64::MIN_POSITIVE);
    let mut wrinkled: Option<Vec<f64>> = None;
    for _attempt in 0..6 {
        let t0 = Instant::now();
        let start_state: Vec<f64> = q_c.iter().zip(&mode).map(|(a, v)| a + kick * v).collect();
        let (qn, report) = r.solve(alpha, &start_state)?;
        let eig = r.eigen(1e-6)?;
        let amp = wrinkles::amplitude(&r.ribbon.mesh, l, &r.ribbon.wrinkle_deflection(&qn)) / h;
        if amp < ON_HELICOID {
            // Fell back onto the helicoid: push harder, a little further past the onset.
            kick *= 4.0;
            alpha = (alpha * (1.0 + SWITCH_OFFSET)).min(alpha_end);
            continue;
        }
        if !eig.positive_definite {
            // A saddle: follow its own unstable mode.
            let w = r.ribbon.mode_deflection(&qn, &eig.vector);
            let amp_mode = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            mode = eig.vector.clone();
            kick = h / amp_mode.max(f64::MIN_POSITIVE);
            q_c = qn;
            continue;
        }
        let rec = r.record(alpha, &qn, &report, Some(&eig), "wrinkled", t0);
        on_step(&rec);
        wrinkled = Some(qn);
        break;
    }
    let Some(q_w) = wrinkled else {
        return Err(SampleError::Solve {
            step: r.steps.len(),
            alpha,
            eta: units::eta(r.theta(alpha), 1.0, l),
            termination: Termination::Stalled,
            iterations: 0,
            gradient_norm: f64::NAN,
        });
    };
    // 5. The wrinkled branch starts here, stopping at the stress confinements.
    let mut stops: Vec<f64> = p
        .stress_alphas
        .iter()
        .copied()
        .filter(|&s| s > alpha && s <= alpha_end)
        .collect();
    stops.push(alpha_end);
    stops.sort_by(f64::total_cmp);
    let amplitude_trace = vec![
        (alpha_c, 0.0),
        (alpha, r.steps.last().map(|s| s.amplitude).unwrap_or(0.0)),
    ];
    let mut reading = None;
    let mut last_reading = None;
    if let Some(x) = r.read_observables(&q_w, alpha) {
        last_reading = Some(x);
        if amplitude_trace[1].1 >= APPRECIABLE * p.amplitude_threshold {
            reading = Some(x);
        }
    }
    Ok(WrinkledLeg {
        onset,
        alpha,
        alpha_end,
        stops,
        step: p.alpha_step.min(0.02 * alpha_c).max(1e-3),
        all_stable: true,
        amplitude_trace,
        reading,
        last_reading,
        previous: None,
        q_w,
    })
}

/// Stage 5: follow the wrinkled branch with adaptive steps up to `alpha_end`.
fn wrinkled(
    r: &mut Stepper,
    mut leg: WrinkledLeg,
    on_step: &mut dyn FnMut(&StepRecord),
    cp: &mut Checkpoints,
) -> Result<WrinkledLeg, SampleError> {
    let p = r.p;
    r.symmetric(false);
    let max_step = p.alpha_step;
    let alpha_c = leg.onset.alpha_c;
    // Secant predictor: extrapolate the last two accepted states linearly in
    // alpha (the wrinkle pattern moves smoothly along the branch; turning the
    // cross-sections alone would shear it).
    while leg.alpha < leg.alpha_end - 1e-12 {
        cp.offer(r, || Stage::Wrinkled(leg.clone()));
        let alpha = leg.alpha;
        let next_stop = leg
            .stops
            .iter()
            .copied()
            .find(|&s| s > alpha + 1e-12)
            .unwrap_or(leg.alpha_end);
        let target = (alpha + leg.step).min(next_stop);
        let t0 = Instant::now();
        let predicted: Vec<f64> = match &leg.previous {
            Some((a_prev, q_prev)) if alpha > *a_prev => {
                let f = (target - alpha) / (alpha - a_prev);
                leg.q_w
                    .iter()
                    .zip(q_prev)
                    .map(|(a, b)| a + f * (a - b))
                    .collect()
            }
            _ => leg.q_w.clone(),
        };
        // The predictor already carries the new twist: set it first so `solve` turns nothing.
        let theta = r.theta(target);
        let rotated_back = r.ribbon.rotate_by(&predicted, r.ribbon.theta - theta);
        let attempt = r.solve(target, &rotated_back);
        let (qn, report) = match attempt {
            Ok(x) if x.1.iterations <= MAX_BRANCH_ITERATIONS => x,
            Ok(_) | Err(_) if leg.step > 1e-3 * alpha_c => {
                leg.step *= 0.5;
                let back = r.theta(alpha);
                r.ribbon.set_twist(back);
                continue;
            }
            Ok(x) => x,
            Err(e) => return Err(e),
        };
        let eig = r.eigen(1e-6)?;
        leg.all_stable &= eig.positive_definite;
        let rec = r.record(target, &qn, &report, Some(&eig), "wrinkled", t0);
        on_step(&rec);
        if r.is_stress_alpha(target) {
            r.stress.push(StressPoint {
                alpha: target,
                sigma0_over_t: rec.sigma0_over_t,
                buckled: true,
            });
        }
        leg.amplitude_trace.push((target, rec.amplitude));
        if let Some(x) = r.read_observables(&qn, target) {
            leg.last_reading = Some(x);
            if leg.reading.is_none() && rec.amplitude >= APPRECIABLE * p.amplitude_threshold {
                leg.reading = Some(x);
            }
        }
        leg.previous = Some((alpha, std::mem::replace(&mut leg.q_w, qn)));
        leg.alpha = target;
        // Aim at about six Newton iterations per step.
        if report.iterations <= 6 {
            leg.step = (leg.step * 1.6).min(max_step);
        } else if report.iterations > 10 {
            leg.step *= 0.7;
        }
    }
    Ok(leg)
}

#[cfg(test)]
mod line_search_tests {
    use super::*;

    #[test]
    fn full_newton_steps_reach_the_same_equilibrium_on_an_easy_step() {
        let on = SampleParams {
            nodes: 500,
            ..Default::default()
        };
        let off = SampleParams {
            line_search: false,
            ..on.clone()
        };
        let solve = |p: &SampleParams| {
            let (mut r, _) = Stepper::new(p).unwrap();
            assert_eq!(r.settings.line_search, p.line_search);
            let start = r.ribbon.helicoid();
            let (q0, _) = r.solve(0.0, &start).unwrap();
            r.solve(4.0, &q0).unwrap()
        };
        let (qa, ra) = solve(&on);
        let (qb, rb) = solve(&off);
        assert!(ra.converged() && rb.converged());
        let diff = qa
            .iter()
            .zip(&qb)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff < 1e-7, "equilibria differ by {diff}");
        assert!(
            (ra.energy.total() - rb.energy.total()).abs()
                < 1e-12 * ra.energy.total().abs().max(1e-12)
        );
    }
}
