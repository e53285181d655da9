//! The equilibrium and stability machinery of one sample, and what it has
//! recorded ([`Stepper`]): every method (the quasi-static protocol, the
//! bare twist, the dynamic methods, the probes) steps with it.

use std::time::{Duration, Instant};

use super::error::SampleError;
use super::observables::{bins_for, centreline_stress_of, stress_profile_of, triangle_stresses};
use super::observer::Shared;
use super::params::SampleParams;
use super::progress::{Reading, SampleProgress, Stage};
use super::result::{Branch, SampleResult, SampleTimings, StepRecord, StressPoint};
use super::setup::{newton_settings, sample_ribbon, Calibration};
use super::wrinkles;
use crate::mechanics::ribbon::Ribbon;
use crate::mechanics::symmetry::Reflection;
use crate::solver::newton::{minimize, NewtonReport, NewtonSettings, NewtonWorkspace};
use crate::solver::stability::{
    lanczos, lowest_eigenpair, Eigenpair, LanczosSettings, Pencil, ShiftStart,
};
use crate::units;
use crate::work::WorkCounts;

/// Steps recorded between two checkpoints. At 11250 nodes (the reference
/// mesh) the first checkpoint is 0.8 MB (three state vectors and five
/// steps), encoded in under 1 ms and stored in about 7 ms, while a step
/// takes about 0.5 s (`examples/bench_checkpoint`): every fifth step costs
/// well under 0.1 % of the run and a crash loses at most five steps.
pub const CHECKPOINT_EVERY_STEPS: usize = 5;

/// Seconds after which a checkpoint is offered at the next step boundary
/// even if fewer than [`CHECKPOINT_EVERY_STEPS`] steps were recorded (slow
/// steps on a fine mesh).
pub const CHECKPOINT_EVERY_S: f64 = 60.0;

/// Relative increment of `alpha` of the finite differences along the
/// branch (tangent, eigenvalue slope, buckling load): small enough for the
/// one-sided difference of the Hessian to be first-order exact to ~1e-5,
/// large enough that the difference of `1e5`-term sums stays above their
/// round-off.
const BRANCH_DIFFERENCE: f64 = 1e-5;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// What is known of a state's stability when it is recorded.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Stability {
    /// Lowest eigenvalue of `H v = lambda M v`, when computed.
    pub(crate) min_eigenvalue: Option<f64>,
    /// Whether the Hessian is positive definite, when checked.
    pub(crate) stable: Option<bool>,
}

impl Stability {
    /// Checked stable, eigenvalue not computed.
    pub(crate) fn stable() -> Self {
        Self::checked(true)
    }

    /// Checked, eigenvalue not computed.
    pub(crate) fn checked(stable: bool) -> Self {
        Stability {
            min_eigenvalue: None,
            stable: Some(stable),
        }
    }

    /// From a computed lowest eigenpair.
    pub(crate) fn from_pair(pair: &super::progress::Pair) -> Self {
        Stability {
            min_eigenvalue: Some(pair.value),
            stable: Some(pair.value > 0.0),
        }
    }
}

impl From<&Eigenpair> for Stability {
    fn from(e: &Eigenpair) -> Self {
        Stability {
            min_eigenvalue: Some(e.value),
            stable: Some(e.value > 0.0),
        }
    }
}

/// The equilibrium and stability machinery of one sample, and what it has
/// recorded.
pub(crate) struct Stepper<'a> {
    pub(crate) p: &'a SampleParams,
    pub(crate) ribbon: Ribbon,
    pub(crate) ws: NewtonWorkspace,
    pub(crate) settings: NewtonSettings,
    pub(crate) mass: Vec<f64>,
    lanczos: LanczosSettings,
    symmetry: Option<Reflection>,
    pub(crate) timings: SampleTimings,
    pub(crate) solves: usize,
    pub(crate) eigen_solves: usize,
    pub(crate) steps: Vec<StepRecord>,
    pub(crate) stress: Vec<StressPoint>,
    /// The last eigenvector: the next Lanczos start vector.
    pub(crate) mode: Option<Vec<f64>>,
    /// The last positive Lanczos shift (first shift tried next time).
    pub(crate) last_shift: f64,
    /// This thread's counters once the ribbon was built (the setup is not
    /// counted), and the work of earlier runs of the sample (restored from
    /// a checkpoint).
    work_start: WorkCounts,
    work_before: WorkCounts,
    /// What the workspace's factorisation is of, since the last solve.
    factor: Held,
}

/// What the workspace's factorisation holds, for the tangent solve and the
/// stability test to reuse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Held {
    /// Nothing usable (a shifted Hessian, or none).
    Nothing,
    /// Newton's last unregularised factor, at the iterate before the
    /// equilibrium (a full Newton step away), with its negative pivots.
    Newton(usize),
    /// `L D L^T` of the equilibrium's own Hessian.
    Exact,
}

impl<'a> Stepper<'a> {
    /// A result of this sample with every observable unset and the
    /// stepper's counters, timings and mesh figures: the twist protocol,
    /// the dynamic methods and the probes start from it and fill in what
    /// they measured.
    pub(crate) fn unmeasured(&self, calibration: Calibration, wall_s: f64) -> SampleResult {
        SampleResult {
            inv_eps: self.p.inv_eps(),
            alpha_c: None,
            alpha_c_bracket: None,
            alpha_c_amplitude: None,
            lambda_over_l: None,
            lambda_alpha: None,
            lambda_over_l_onset: None,
            r_wr_over_w: None,
            sigma_c_over_t: None,
            stress: Vec::new(),
            phase: wrinkles::Phase::Stable,
            mode_centre_fraction: None,
            second_eigenvalue_at_onset: None,
            nodes: self.ribbon.mesh.nodes.len(),
            unknowns: self.ribbon.model.n_unknowns,
            solves: self.solves,
            onset_solves: 0,
            eigen_solves: self.eigen_solves,
            counts: self.work(),
            wrinkled_branch_stable: false,
            calibration: Some(calibration),
            timings: self.timings,
            wall_s,
            steps: Vec::new(),
            dynamics: None,
            min_angle_deg: Some(self.ribbon.mesh.quality().min_angle_deg),
            probe: None,
            continuum: None,
        }
    }

    /// Check the parameters, build the mesh and the calibrated ribbon at
    /// zero twist, analyse the Hessian's pattern.
    pub(crate) fn new(p: &'a SampleParams) -> Result<(Self, Calibration), SampleError> {
        p.validate()?;
        let start = Instant::now();
        let (ribbon, calibration) = sample_ribbon(p)?;
        // Counted from here: the mesh and its calibration may be shared with
        // an earlier sample, and a sample's counts must not depend on which
        // samples its process ran before it (or a resumed one's would not
        // add up to an uninterrupted one's).
        let work_start = WorkCounts::now();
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
            factor: Held::Nothing,
        };
        s.timings.setup_s = start.elapsed().as_secs_f64();
        Ok((s, calibration))
    }

    /// The work of the sample so far, over all its runs.
    pub(crate) fn work(&self) -> WorkCounts {
        self.work_before + (WorkCounts::now() - self.work_start)
    }

    /// The twist angle of confinement `alpha`.
    pub(crate) fn theta(&self, alpha: f64) -> f64 {
        units::theta_for_alpha(alpha, self.p.tension, 1.0, self.ribbon.length())
    }

    /// The confinement of the current twist.
    pub(crate) fn alpha(&self) -> f64 {
        units::alpha(
            units::eta(self.ribbon.theta, 1.0, self.ribbon.length()),
            self.p.tension,
        )
    }

    /// Restrict Newton to the mirror-symmetric subspace (helicoid and onset:
    /// past the onset the helicoid is a saddle that unrestricted Newton would
    /// slide off, see `mechanics::symmetry`) or lift the restriction.
    pub(crate) fn symmetric(&mut self, on: bool) {
        self.ws
            .restrict_to(if on { self.symmetry.clone() } else { None });
    }

    /// Equilibrium at `alpha` from `start` (turned to the new twist first).
    pub(crate) fn solve(
        &mut self,
        alpha: f64,
        start: &[f64],
    ) -> Result<(Vec<f64>, NewtonReport), SampleError> {
        let theta = self.theta(alpha);
        let q = self.ribbon.rotate_by(start, theta - self.ribbon.theta);
        self.solve_at_twist(alpha, q)
    }

    /// Equilibrium at `alpha` from `q`, which is already at that twist.
    pub(crate) fn solve_at_twist(
        &mut self,
        alpha: f64,
        q: Vec<f64>,
    ) -> Result<(Vec<f64>, NewtonReport), SampleError> {
        let cap = self.settings.max_iterations;
        self.solve_capped(alpha, q, cap, None)
    }

    /// [`Stepper::solve_at_twist`] with at most `cap` Newton iterations:
    /// fewer for an attempt that is given up early and retried closer,
    /// more for a snap past a fold of the branch. `stagnation`: give up
    /// after that many iterations without halving the gradient (see
    /// [`NewtonSettings::stagnation_window`]).
    pub(crate) fn solve_capped(
        &mut self,
        alpha: f64,
        mut q: Vec<f64>,
        cap: usize,
        stagnation: Option<usize>,
    ) -> Result<(Vec<f64>, NewtonReport), SampleError> {
        let t = Instant::now();
        let theta = self.theta(alpha);
        self.ribbon.set_twist(theta);
        let settings = self
            .settings
            .max_iterations(cap)
            .stagnation_window(stagnation);
        let report = minimize(&self.ribbon.model, &mut q, &settings, &mut self.ws);
        // Newton's factor stands for the equilibrium's only after a step
        // from a converged-enough iterate (not the start itself).
        self.factor = match report.inertia {
            Some(n) if report.iterations >= 2 => Held::Newton(n),
            _ => Held::Nothing,
        };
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

    /// The tangent predictor from the equilibrium `q` at `alpha` (its
    /// branch tangent `tangent`) to `target`, in the frame that turns with
    /// the twist: `q` plus the tangent less its turning part
    /// ([`Ribbon::turning_rate`]), then turned exactly to the new twist.
    /// The plain tangent `q + d q'` turns the cross-sections along a chord,
    /// poor for the 0.6 rad of a step from `alpha` 40 to 50 at T 0.002: on
    /// the wrinkled branch of the 11 250-node bench sample its largest
    /// gradient component was 9 to 20 times the turned state's on the steps
    /// to the stress confinements, and the co-rotating one's was below the
    /// plain tangent's on all 70 steps traced (that sample's 3 and the 67 of
    /// the global-phase h/W 0.02, T 0.0065).
    pub(crate) fn co_rotating_prediction(
        &self,
        q: &[f64],
        tangent: &[f64],
        alpha: f64,
        target: f64,
    ) -> Vec<f64> {
        let theta = self.theta(alpha);
        // theta ~ sqrt(alpha): d theta / d alpha = theta / (2 alpha)
        // (no equilibrium has a tangent at alpha = 0).
        let turning_per_alpha = if alpha > 0.0 {
            theta / (2.0 * alpha)
        } else {
            0.0
        };
        let turning = self.ribbon.turning_rate(q);
        let d = target - alpha;
        let moved: Vec<f64> = q
            .iter()
            .zip(tangent)
            .zip(&turning)
            .map(|((x, t), w)| x + d * (t - turning_per_alpha * w))
            .collect();
        self.ribbon.rotate_by(&moved, self.theta(target) - theta)
    }

    /// Set the twist of `target` and return the start for its solve from
    /// the equilibrium `q` at `alpha`: `q` turned to the new twist, or,
    /// given the branch tangent, whichever of that and
    /// [`Stepper::co_rotating_prediction`] is nearer equilibrium (the
    /// prediction wins short steps, the turned state some long ones).
    pub(crate) fn start_towards(
        &mut self,
        q: &[f64],
        tangent: Option<&[f64]>,
        alpha: f64,
        target: f64,
    ) -> Vec<f64> {
        let turned = self
            .ribbon
            .rotate_by(q, self.theta(target) - self.theta(alpha));
        self.ribbon.set_twist(self.theta(target));
        match tangent {
            Some(t) => {
                let predicted = self.co_rotating_prediction(q, t, alpha, target);
                self.better_start(predicted, turned)
            }
            None => turned,
        }
    }

    /// Of two starts at the current twist, the one with the smaller largest
    /// gradient component (two gradient assemblies, a small fraction of the
    /// Newton iterations a poor start costs).
    pub(crate) fn better_start(&self, a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
        let model = &self.ribbon.model;
        let mut g = vec![0.0; model.n_unknowns];
        let mut norm = |q: &[f64]| {
            model.gradient_into(q, &mut g);
            g.iter().fold(0.0f64, |m, x| m.max(x.abs()))
        };
        let (na, nb) = (norm(&a), norm(&b));
        if nb < na {
            b
        } else {
            a
        }
    }

    /// Whether the last converged equilibrium is stable, cheaply: from the
    /// inertia of Newton's last factor when it stands for the equilibrium
    /// (see [`Held::Newton`]), else [`Stepper::negative_eigenvalues`]. For
    /// states with a margin (the wrinkled branch); decisions at the onset
    /// use the exact count.
    pub(crate) fn stable(&mut self) -> Result<bool, SampleError> {
        match self.factor {
            Held::Newton(n) => Ok(n == 0),
            _ => Ok(self.negative_eigenvalues()? == 0),
        }
    }

    /// Negative eigenvalues of the last equilibrium's Hessian (Sylvester's
    /// inertia of its `L D L^T` factorisation; the state is stable exactly
    /// when there are none). The factor stays for the tangent.
    pub(crate) fn negative_eigenvalues(&mut self) -> Result<usize, SampleError> {
        let t = Instant::now();
        let alpha = self.alpha();
        let (hess, chol) = self.ws.hessian_and_cholesky();
        let found = chol
            .factorize_indefinite(hess)
            .ok()
            .and_then(|_| chol.negative_pivots());
        self.timings.stability_s += t.elapsed().as_secs_f64();
        self.factor = if found.is_some() {
            Held::Exact
        } else {
            Held::Nothing
        };
        found.ok_or(SampleError::Stability { alpha })
    }

    /// Lowest eigenpair at the last converged equilibrium. `shift`: the
    /// Hessian is known to be indefinite, start the shift-invert at this
    /// shift (not at zero).
    pub(crate) fn eigen(
        &mut self,
        tolerance: f64,
        shift: Option<f64>,
    ) -> Result<Eigenpair, SampleError> {
        let t = Instant::now();
        let settings = LanczosSettings {
            tolerance,
            ..self.lanczos
        };
        let alpha = self.alpha();
        let first = shift.unwrap_or(self.last_shift);
        let (hess, chol) = self.ws.hessian_and_cholesky();
        let pencil = Pencil {
            model: &self.ribbon.model,
            hess,
            mass: &self.mass,
        };
        let start = match shift {
            None => ShiftStart::Unshifted(first),
            Some(_) => ShiftStart::At(first),
        };
        let pair = lowest_eigenpair(pencil, chol, self.mode.as_deref(), start, &settings)
            .ok_or(SampleError::Stability { alpha })?;
        self.eigen_solves += pair.steps;
        self.factor = Held::Nothing;
        if pair.shift > 0.0 {
            self.last_shift = pair.shift;
        }
        self.mode = Some(pair.vector.clone());
        self.timings.stability_s += t.elapsed().as_secs_f64();
        Ok(pair)
    }

    /// Lowest eigenpair of a stable equilibrium whose own Hessian the
    /// workspace holds factorised (after [`Stepper::negative_eigenvalues`]
    /// found none): shift-invert on that factor, no new factorisation.
    pub(crate) fn eigen_of_stable(&mut self, tolerance: f64) -> Result<Eigenpair, SampleError> {
        let t = Instant::now();
        let alpha = self.alpha();
        if self.factor != Held::Exact {
            return self.eigen(tolerance, None);
        }
        let settings = LanczosSettings {
            tolerance,
            ..self.lanczos
        };
        let pair = lanczos(
            &self.mass,
            self.ws.cholesky(),
            0.0,
            self.mode.as_deref(),
            &settings,
        )
        .ok_or(SampleError::Stability { alpha })?;
        self.eigen_solves += pair.steps;
        self.mode = Some(pair.vector.clone());
        self.timings.stability_s += t.elapsed().as_secs_f64();
        Ok(pair)
    }

    /// The shift for the shift-invert of an unstable equilibrium's Hessian
    /// (`H + s M` must be positive definite, and the closer `s` to
    /// `-lambda_min` the faster Lanczos separates the lowest mode): twice
    /// the largest of `expected` (what the caller predicts of `-lambda_min`)
    /// and minus the last mode's Rayleigh quotient here (an upper bound of
    /// `lambda_min`), else the last shift that worked.
    pub(crate) fn shift_for_unstable(&self, expected: f64) -> f64 {
        let Some(v) = &self.mode else {
            return if expected > 0.0 {
                2.0 * expected
            } else {
                self.last_shift
            };
        };
        let mut hv = vec![0.0; v.len()];
        self.ribbon
            .model
            .pattern()
            .sym_mul(self.ws.hessian(), v, &mut hv);
        let vhv: f64 = hv.iter().zip(v).map(|(a, b)| a * b).sum();
        let vmv: f64 = v.iter().zip(&self.mass).map(|(a, m)| a * a * m).sum();
        let rho = vhv / vmv;
        let scale = expected.max(if rho.is_finite() { -rho } else { 0.0 });
        if scale > 0.0 {
            2.0 * scale
        } else {
            self.last_shift
        }
    }

    /// `dq/dalpha` along the branch through the equilibrium `q` at the
    /// current twist: `H q' = -dg/dalpha`, with `dg/dalpha` (the clamps
    /// turning, the unknowns held) by a central difference of two gradient
    /// assemblies, and `H` the factor the workspace holds (Newton's, or the
    /// stability test's) or, failing that, a fresh `L D L^T`.
    pub(crate) fn tangent(&mut self, q: &[f64]) -> Option<Vec<f64>> {
        let t = Instant::now();
        let alpha = self.alpha();
        let theta = self.ribbon.theta;
        let d = BRANCH_DIFFERENCE * alpha.max(1.0);
        let mut gp = vec![0.0; q.len()];
        let mut gm = vec![0.0; q.len()];
        self.ribbon.set_twist(self.theta(alpha + d));
        self.ribbon.model.gradient_into(q, &mut gp);
        self.ribbon.set_twist(self.theta((alpha - d).max(0.0)));
        self.ribbon.model.gradient_into(q, &mut gm);
        self.ribbon.set_twist(theta);
        let span = alpha + d - (alpha - d).max(0.0);
        let mut x: Vec<f64> = gp.iter().zip(&gm).map(|(a, b)| -(a - b) / span).collect();
        if self.factor == Held::Nothing {
            let (hess, chol) = self.ws.hessian_and_cholesky();
            chol.factorize_indefinite(hess).ok()?;
            self.factor = Held::Exact;
        }
        self.ws.cholesky().solve_in_place(&mut x);
        if let Some(sym) = self.ws.symmetry() {
            sym.symmetrize(&mut x);
        }
        self.timings.stability_s += t.elapsed().as_secs_f64();
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// The Hessian one difference step further along the branch (state
    /// `q + d q'`, confinement `alpha + d`), minus the Hessian at `q`,
    /// over `d`: `dH/dalpha` along the branch, in the pattern's order.
    fn hessian_slope(&mut self, q: &[f64], tangent: &[f64]) -> Vec<f64> {
        let alpha = self.alpha();
        let theta = self.ribbon.theta;
        let d = BRANCH_DIFFERENCE * alpha.max(1.0);
        let ahead: Vec<f64> = q.iter().zip(tangent).map(|(a, b)| a + d * b).collect();
        let model = &self.ribbon.model;
        let mut g = vec![0.0; model.n_unknowns];
        let mut h = vec![0.0; model.pattern().nnz()];
        self.ribbon.set_twist(self.theta(alpha + d));
        self.ribbon.model.assemble(&ahead, false, &mut g, &mut h);
        self.ribbon.set_twist(theta);
        h.iter_mut()
            .zip(self.ws.hessian())
            .for_each(|(a, b)| *a = (*a - b) / d);
        h
    }

    /// `d lambda / d alpha` of the eigenpair `pair` (`M`-normalised) along
    /// the branch through `q` (Hellmann–Feynman: `v^T (dH/dalpha) v`).
    pub(crate) fn eigen_slope(&mut self, q: &[f64], tangent: &[f64], pair: &Eigenpair) -> f64 {
        let t = Instant::now();
        let slope = self.hessian_slope(q, tangent);
        let v = &pair.vector;
        let mut hv = vec![0.0; v.len()];
        self.ribbon.model.pattern().sym_mul(&slope, v, &mut hv);
        self.timings.stability_s += t.elapsed().as_secs_f64();
        dot(&hv, v)
    }

    /// A start vector for the wrinkle mode from the continuum's: the
    /// profile `profile` across the width (at equally spaced `x` from
    /// `-1/2` to `1/2`) times `cos(k y) + sin(k y)` (any phase of the
    /// finite ribbon's pattern overlaps it) under a half sine that vanishes
    /// at the clamps, along the ideal helicoid normal at the current twist.
    pub(crate) fn continuum_mode(&self, k: f64, profile: &[f64]) -> Vec<f64> {
        let l = self.ribbon.length();
        let last = profile.len().saturating_sub(1).max(1) as f64;
        let across = |x: f64| {
            let f = ((x + 0.5) * last).clamp(0.0, last);
            let i = (f.floor() as usize).min(profile.len().saturating_sub(2));
            let t = f - i as f64;
            profile.get(i).copied().unwrap_or(0.0) * (1.0 - t)
                + profile.get(i + 1).copied().unwrap_or(0.0) * t
        };
        let mut v = vec![0.0; self.ribbon.model.n_unknowns];
        for (d, p) in self.ribbon.model.dofs.iter().zip(&self.ribbon.mesh.nodes) {
            let (x, y) = (p[0], p[1]);
            let envelope = (std::f64::consts::PI * (y / l + 0.5)).sin().max(0.0);
            let w = across(x) * ((k * y).cos() + (k * y).sin()) * envelope;
            let phi = self.ribbon.theta * y / l;
            let normal = [-phi.sin(), 0.0, phi.cos()];
            for c in 0..3 {
                if let crate::mechanics::assembly::Dof::Free(i) = d[c] {
                    v[i] = w * normal[c];
                }
            }
        }
        v
    }

    /// Measure and keep a converged step (started at `t0`).
    pub(crate) fn record(
        &mut self,
        alpha: f64,
        q: &[f64],
        report: &NewtonReport,
        stability: Stability,
        branch: Branch,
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
            min_eigenvalue: stability.min_eigenvalue,
            stable: stability.stable,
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
    pub(crate) fn is_stress_alpha(&self, alpha: f64) -> bool {
        self.p
            .stress_alphas
            .iter()
            .any(|&s| (s - alpha).abs() < 1e-12)
    }

    /// The progress at a step boundary in `stage`.
    pub(crate) fn snapshot(&self, stage: Stage, elapsed_s: f64) -> SampleProgress {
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
    pub(crate) fn restore(&mut self, pr: SampleProgress) -> Stage {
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

/// When to offer a checkpoint, and to whom (the sample's observer).
pub(crate) struct Checkpoints<'c, 'o> {
    pub(crate) observer: &'c Shared<'o>,
    /// Steps recorded at the last checkpoint (or at the start).
    pub(crate) steps: usize,
    pub(crate) at: Instant,
    /// Wall time of earlier runs of this sample.
    pub(crate) before_s: f64,
    pub(crate) start: Instant,
}

impl<'c, 'o> Checkpoints<'c, 'o> {
    /// Checkpoints of a run of `r`'s sample begun at `start`, from `resume`
    /// (or the start): a progress whose state vectors do not fit `r`'s
    /// mesh is an error.
    pub(crate) fn for_run(
        observer: &'c Shared<'o>,
        r: &Stepper,
        resume: Option<&SampleProgress>,
        start: Instant,
    ) -> Result<Self, SampleError> {
        let unknowns = r.ribbon.model.n_unknowns;
        if let Some(pr) = resume.filter(|pr| !pr.vectors_fit(unknowns)) {
            return Err(SampleError::Resume(format!(
                "the checkpoint's state vectors do not fit this mesh ({unknowns} unknowns; stage {})",
                pr.stage()
            )));
        }
        Ok(Checkpoints {
            observer,
            steps: resume.map_or(0, |pr| pr.steps().len()),
            at: Instant::now(),
            before_s: resume.map_or(0.0, |pr| pr.elapsed_s),
            start,
        })
    }

    /// Wall time of the sample over all its runs.
    pub(crate) fn elapsed_s(&self) -> f64 {
        self.before_s + self.start.elapsed().as_secs_f64()
    }

    /// At a step boundary: hand the observer the progress (built by
    /// `stage` only then) if enough steps or time have passed.
    pub(crate) fn offer(&mut self, r: &Stepper, stage: impl FnOnce() -> Stage) {
        let new = r.steps.len().saturating_sub(self.steps);
        let due = new >= CHECKPOINT_EVERY_STEPS
            || (new > 0 && self.at.elapsed() >= Duration::from_secs_f64(CHECKPOINT_EVERY_S));
        if due {
            let progress = r.snapshot(stage(), self.elapsed_s());
            self.observer.checkpoint(&progress);
            self.steps = r.steps.len();
            self.at = Instant::now();
        }
    }
}
#[cfg(test)]
mod tests {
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

    /// The equilibrium at `alpha` on the symmetric branch, from the analytic helicoid.
    /// The helicoid equilibrium at `alpha` (symmetric subspace).
    fn branch_point(r: &mut Stepper, alpha: f64) -> Vec<f64> {
        r.symmetric(true);
        r.ribbon.set_twist(r.theta(alpha));
        let start = r.ribbon.helicoid();
        r.solve_at_twist(alpha, start).unwrap().0
    }

    /// A thin ribbon (1/eps = 80) on a light mesh, onset near alpha 35.
    fn thin_ribbon() -> SampleParams {
        SampleParams {
            nodes: 1500,
            h_over_w: 0.005,
            tension: 0.002,
            ..Default::default()
        }
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    #[test]
    fn co_rotating_prediction_is_the_tangent_to_first_order_and_nearer_equilibrium_far_out() {
        let p = thin_ribbon();
        let (mut r, _) = Stepper::new(&p).unwrap();
        let alpha = 20.0;
        let q = branch_point(&mut r, alpha);
        let tangent = r.tangent(&q).unwrap();
        let plain =
            |d: f64| -> Vec<f64> { q.iter().zip(&tangent).map(|(a, b)| a + d * b).collect() };
        let apart = |d: f64| {
            let co = r.co_rotating_prediction(&q, &tangent, alpha, alpha + d);
            let diff: Vec<f64> = co.iter().zip(plain(d)).map(|(a, b)| a - b).collect();
            max_abs(&diff)
        };
        // Both are q + d q' + O(d^2): halving the step quarters the gap.
        let ratio = apart(1.0) / apart(0.5);
        assert!((3.5..4.5).contains(&ratio), "gap ratio {ratio}");
        // A long step (the twist grows by 0.95 rad): the chord of the
        // rotation leaves the plain tangent farther from equilibrium.
        let target = 32.0;
        let co = r.co_rotating_prediction(&q, &tangent, alpha, target);
        r.ribbon.set_twist(r.theta(target));
        let g = |x: &[f64]| max_abs(&r.ribbon.model.gradient(x));
        let (g_co, g_plain) = (g(&co), g(&plain(target - alpha)));
        assert!(g_co < 0.1 * g_plain, "co-rotating {g_co}, plain {g_plain}");
    }

    #[test]
    fn tangent_matches_the_difference_of_neighbouring_equilibria() {
        let p = thin_ribbon();
        let (mut r, _) = Stepper::new(&p).unwrap();
        let alpha = 20.0;
        let q = branch_point(&mut r, alpha);
        let tangent = r.tangent(&q).unwrap();
        let d = 0.01;
        let (qp, _) = r.solve(alpha + d, &q).unwrap();
        let (qm, _) = r.solve(alpha - d, &q).unwrap();
        let fd: Vec<f64> = qp
            .iter()
            .zip(&qm)
            .map(|(a, b)| (a - b) / (2.0 * d))
            .collect();
        let err: Vec<f64> = tangent.iter().zip(&fd).map(|(a, b)| a - b).collect();
        // Central differences of the branch are second-order: O(d^2) ~ 1e-4 relative.
        assert!(
            max_abs(&err) < 1e-3 * max_abs(&fd),
            "{} of {}",
            max_abs(&err),
            max_abs(&fd)
        );
    }

    #[test]
    fn eigenvalue_slope_matches_the_difference_of_neighbouring_eigenvalues() {
        let p = thin_ribbon();
        let (mut r, _) = Stepper::new(&p).unwrap();
        let alpha = 36.0;
        let q = branch_point(&mut r, alpha);
        assert!(r.negative_eigenvalues().unwrap() > 0, "unstable at {alpha}");
        let tangent = r.tangent(&q).unwrap();
        let pair = r.eigen(1e-10, None).unwrap();
        let slope = r.eigen_slope(&q, &tangent, &pair);
        // The mode's Rayleigh quotient at its own state is its eigenvalue:
        // the shift for a shift-invert is twice its magnitude.
        let shift = r.shift_for_unstable(0.0);
        assert!(
            (shift - 2.0 * pair.value.abs()).abs() < 1e-6 * shift,
            "{shift} vs {}",
            pair.value
        );

        let d = 0.01;
        let lam = |r: &mut Stepper, a: f64| {
            r.solve(a, &q).unwrap();
            r.eigen(1e-10, None).unwrap().value
        };
        let (lp, lm) = (lam(&mut r, alpha + d), lam(&mut r, alpha - d));
        let fd = (lp - lm) / (2.0 * d);
        // One-sided differences of the Hessian along the tangent (step
        // 1e-5 alpha) against central ones of the eigenvalue (0.01): both
        // first-order in their steps and in lambda'' ~ lambda' / alpha.
        assert!((slope - fd).abs() < 3e-3 * fd.abs(), "{slope} vs {fd}");
    }
}
