//! The parameters of one sample. Everything here can change a result, so all
//! of it is part of the canonical job id (see `sweep`).

use serde::{Deserialize, Serialize};

use crate::mechanics::StretchModel;
use crate::mesh::MeshKind;

/// One ribbon at one tension, and how it is discretised and solved.
///
/// Defaults are the `W = 2.54 cm`, `h/W = 0.01`, `L = 45.7 cm`,
/// `E = 3.4 GPa`, `nu = 1/3` reference ribbon at `T = 0.005`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleParams {
    /// Thickness ratio `h/W`.
    pub h_over_w: f64,
    /// Width `W` in metres.
    pub width: f64,
    /// Length `L` in metres.
    pub length: f64,
    /// Tensional strain `T = F / (E h W)`.
    pub tension: f64,
    /// Young's modulus `E` in pascals.
    pub youngs_modulus: f64,
    /// Poisson's ratio `nu`.
    pub poisson: f64,
    /// Target node count of the mesh (the mesh reports the count it reached).
    pub nodes: usize,
    /// Mesh kind.
    pub mesh: MeshKind,
    /// Mirror-symmetric node set under `x -> -x` (random meshes).
    pub mirror: bool,
    /// Seed of every random choice of this sample (mesh sampling, perturbations).
    pub seed: u64,
    /// Stretching model.
    pub stretch: StretchModel,
    /// Largest confinement `alpha` the twist protocol may reach (a sample
    /// stops at `max(1.25 alpha_c, max(stress_alphas))` if that is smaller).
    pub alpha_max: f64,
    /// Largest confinement increment of the wrinkled branch's adaptive
    /// steps before the wavelength is read; the helicoid is solved only at
    /// the stress confinements and around the predicted onset (dynamic
    /// runs sample their states on a grid of this spacing).
    pub alpha_step: f64,
    /// Confinements at which the centreline stress is recorded.
    pub stress_alphas: Vec<f64>,
    /// Wrinkle amplitude, in units of the thickness `h`, that defines the
    /// amplitude-based onset.
    #[serde(default = "default_amplitude_threshold")]
    pub amplitude_threshold: f64,
    /// Relative tolerance on `alpha_c` of the stability criterion.
    #[serde(default = "default_onset_tolerance")]
    pub onset_tolerance: f64,
    /// How much of the sample to compute: `full` (the default) or `onset`
    /// (stop once the onset is refined and its mode classified, without
    /// following the wrinkled branch). Left out of the canonical job
    /// parameters when `full`, so job ids from before it existed still hold.
    #[serde(default, skip_serializing_if = "Observe::is_full")]
    pub observe: Observe,
    /// How equilibrium is reached: `quasistatic` (the default: Newton at
    /// each twist step), or time integration of Newton's second law,
    /// `implicit` (backward Euler) or `explicit` (velocity Verlet); see
    /// `experiment::dynamic`. Left out of the canonical job parameters when
    /// `quasistatic`, like `observe`, so earlier job ids still hold.
    #[serde(default, skip_serializing_if = "Method::is_quasistatic")]
    pub method: Method,
    /// Time step of the dynamic methods, in `t0 = W sqrt(rho / E)`. `None`:
    /// [`EXPLICIT_SAFETY`] times the stiffest element's bound for
    /// `explicit` (see `solver::dynamics::stable_step_estimate`),
    /// [`DEFAULT_IMPLICIT_STEP`] for `implicit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// Angular velocity `omega = d theta / dt` of the end-to-end twist
    /// (rad per `t0`) of the dynamic methods: the rods turn at a constant
    /// rate, as in the published method (`alpha` then grows as `t^2`).
    /// `None`: [`DEFAULT_TWIST_RATE`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twist_rate: Option<f64>,
    /// Mass-proportional damping coefficient `c` of the dynamic methods
    /// (force `-c M v`; units of `1 / t0`). `None`: [`DEFAULT_DAMPING`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Imperfection of the dynamic methods: a seeded, fixed out-of-helicoid
    /// load that breaks the mirror symmetry so wrinkles can grow (see
    /// `experiment::dynamic`), as a force per unit area in units of
    /// `(h/W) E h / W`. `None`: [`DEFAULT_IMPERFECTION`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imperfection: Option<f64>,
    /// Newton iteration cap of every equilibrium (quasi-static) or time
    /// step (implicit). `None`: the solver's default (60).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_max_iterations: Option<usize>,
    /// The relative error on `alpha_c` and `lambda_lon` that `nodes` was
    /// chosen for by `nodes = "auto"` (`experiment::resolution`); `None`
    /// when the node count was given. Kept in the id so an automatic mesh
    /// is told apart from the same count given by hand, and left out when
    /// `None` so earlier ids hold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_error: Option<f64>,
    /// Newton's Armijo backtracking line search (default on). Off: every
    /// Newton step is taken in full, to chart Newton without the line
    /// search (the stability study). Left out of the job id when on.
    #[serde(default = "default_true", skip_serializing_if = "is_true")]
    pub line_search: bool,
    /// Seeded random displacement of the mesh's interior nodes, as a
    /// fraction of the spacing (see `mesh::Mesh::jittered`): poorly shaped
    /// triangles for the stability study. `None`: the mesh as generated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_jitter: Option<f64>,
    /// Instead of the twist protocol, a numerical probe of the method (see
    /// `experiment::probe`). `None`: the sample itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe: Option<Probe>,
    /// Confinement of the equilibrium a probe starts from. `None`: 0 (the
    /// untwisted ribbon under tension).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_alpha: Option<f64>,
}

/// A numerical probe run in place of the twist protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Probe {
    /// The explicit integrator's largest stable time step, by bisection
    /// (`experiment::dynamic::explicit_stable_step`), beside the stiffest
    /// element's estimate.
    ExplicitStep,
}

impl Probe {
    /// The name as in sweep files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Probe::ExplicitStep => "explicit_step",
        }
    }
}

impl std::str::FromStr for Probe {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "explicit_step" => Ok(Probe::ExplicitStep),
            other => Err(format!("expected \"explicit_step\", got \"{other}\"")),
        }
    }
}

/// Largest `mesh_jitter` (fraction of the spacing): beyond about 0.43 two
/// displaced neighbours could fold a triangle over.
pub const MAX_MESH_JITTER: f64 = 0.4;

/// Most twist steps `alpha_max / alpha_step` a sample may take. Every step
/// is an equilibrium that is stored, and the checkpoint carries all of
/// them, so the count bounds time, memory and database size: 10 000 is 130
/// times the reference protocol (75 steps) and about 100 s of equilibria on
/// the coarsest mesh. Beyond it a step such as `1e-300` would allocate a
/// schedule of 10^302 confinements and abort the process.
pub const MAX_TWIST_STEPS: f64 = 10_000.0;

/// Largest node count of a mesh.
pub const MAX_NODES: usize = 2_000_000;

/// The coarsest mesh a sample runs on, per mesh kind: `N >= 2 (L/W) A^2 /
/// sqrt(3) + B` nodes, i.e. about `A` nodes across the width (`A` spacings
/// of the equilateral lattice of `N` nodes) plus `B` nodes for the sides of
/// short ribbons. Below it the bending calibration, which measures the
/// hinges whose edges lie more than two spacings from every side, finds
/// none (its constant is NaN) and the first equilibrium fails; at a few
/// nodes across the triangulation fails too. Measured with
/// `cargo run --release --example mesh_floor` (springs and CST, three seeds
/// of the random mesh, `L/W` from 1.2 to 50 in steps of 0.1 node across):
/// the first counts from which every count ran were, random, 64, 85, 122,
/// 175, 349, 699, 971 nodes at `L/W` 3, 4, 6, 9, 18, 36, 50 (4.1 across on
/// long ribbons, 4.3 on short ones), and structured, 55, 78, 117, 210,
/// 303, 584, 1168, 1622 at `L/W` 1.2, 2, 3, 6, 9, 18, 36, 50 (5.3 across, 6.3
/// at 1.2). `(A, B)` puts the floor at or just above each of them.
const MESH_FLOOR: [(MeshKind, f64, f64); 2] = [
    (MeshKind::Random, 4.1, 8.0),
    (MeshKind::Structured, 5.3, 20.0),
];

/// Smallest node count for which a sample on a `kind` mesh of aspect
/// `L/W = aspect` triangulates, calibrates and reaches its first
/// equilibrium (see [`MESH_FLOOR`]); at least 50.
pub fn min_nodes(kind: MeshKind, aspect: f64) -> usize {
    let (_, across, sides) = MESH_FLOOR
        .iter()
        .copied()
        .find(|f| f.0 == kind)
        .expect("a floor per mesh kind");
    let n = (2.0 * aspect * across * across / 3f64.sqrt() + sides).ceil();
    if n.is_finite() {
        (n as usize).clamp(50, MAX_NODES)
    } else {
        MAX_NODES
    }
}

/// Nodes across the width of the floor's lattice, for messages.
fn floor_across(kind: MeshKind) -> f64 {
    MESH_FLOOR.iter().find(|f| f.0 == kind).map_or(0.0, |f| f.1)
}

fn default_true() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// How a sample reaches its states (PHYSICS.md, "Solving").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Quasi-static continuation: an equilibrium at each twist step.
    #[default]
    Quasistatic,
    /// Dynamics, backward Euler (a Newton solve per time step).
    Implicit,
    /// Dynamics, velocity Verlet (gradient only; conditionally stable).
    Explicit,
}

impl Method {
    /// Whether this is the default, `quasistatic`.
    pub fn is_quasistatic(&self) -> bool {
        *self == Method::Quasistatic
    }

    /// The name as in sweep files and on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Quasistatic => "quasistatic",
            Method::Implicit => "implicit",
            Method::Explicit => "explicit",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "quasistatic" => Ok(Method::Quasistatic),
            "implicit" => Ok(Method::Implicit),
            "explicit" => Ok(Method::Explicit),
            other => Err(format!(
                "expected \"quasistatic\", \"implicit\" or \"explicit\", got \"{other}\""
            )),
        }
    }
}

/// Fraction of the stiffest element's bound the explicit step defaults to.
/// On the 500-node reference mesh the measured limit is 1.31 times the
/// bound (`tests/dynamics.rs`): 0.5 leaves a factor 2.6 for twisted and
/// compressed states, other meshes and the bound's scatter.
pub const EXPLICIT_SAFETY: f64 = 0.5;
/// Default implicit time step (`t0`). Wrinkles near the onset grow at
/// rates of about `0.01-0.02 / t0`; on an 800-node reference ribbon the
/// amplitude onset moved by 0.24 (0.8 %) from `dt = 5` to `dt = 20`, at a
/// quarter of the cost.
pub const DEFAULT_IMPLICIT_STEP: f64 = 20.0;
/// Default twist rate `omega` (rad / `t0`). The dynamic onset lags the
/// quasi-static one by an amount that grows with the rate; at `1e-3` on an
/// 800-node reference ribbon it is about 5 % (`tests/dynamics.rs`).
pub const DEFAULT_TWIST_RATE: f64 = 1e-3;
/// Default damping `c` (`1 / t0`): below the growth rate of the wrinkles
/// near the onset (`0.01-0.02 / t0`), so damping delays them little, and
/// enough to damp the start-up transient over the twist's time scale.
pub const DEFAULT_DAMPING: f64 = 0.005;
/// Default imperfection (force per area in `(h/W) E h / W`): its static
/// deflection stays below a tenth of the amplitude threshold up to a few
/// per cent below the onset (0.003-0.009 h on the 800-node reference
/// ribbon), and it starts the wrinkles' growth some 3 e-foldings above
/// round-off's floor, which takes half a unit of `alpha` off the lag.
pub const DEFAULT_IMPERFECTION: f64 = 1e-5;

/// How much of a sample to compute (PHYSICS.md: model no more than the question needs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Observe {
    /// Onset, critical mode, then the wrinkled branch: every observable.
    #[default]
    Full,
    /// Onset and critical mode only (`alpha_c`, `lambda_onset`, `sigma_c`, phase).
    Onset,
}

impl Observe {
    /// Whether this is the default, `full`.
    pub fn is_full(&self) -> bool {
        *self == Observe::Full
    }
}

fn default_amplitude_threshold() -> f64 {
    0.1
}

fn default_onset_tolerance() -> f64 {
    1e-4
}

impl Default for SampleParams {
    fn default() -> Self {
        SampleParams {
            h_over_w: 0.01,
            width: 0.0254,
            length: 0.457,
            tension: 0.005,
            youngs_modulus: 3.4e9,
            poisson: 1.0 / 3.0,
            nodes: 11250,
            mesh: MeshKind::Random,
            mirror: true,
            seed: 1,
            stretch: StretchModel::Springs,
            alpha_max: 150.0,
            alpha_step: 2.0,
            stress_alphas: vec![30.0, 40.0, 50.0, 60.0],
            amplitude_threshold: default_amplitude_threshold(),
            onset_tolerance: default_onset_tolerance(),
            observe: Observe::Full,
            method: Method::Quasistatic,
            time_step: None,
            twist_rate: None,
            damping: None,
            imperfection: None,
            newton_max_iterations: None,
            target_error: None,
            line_search: true,
            mesh_jitter: None,
            probe: None,
            probe_alpha: None,
        }
    }
}

impl SampleParams {
    /// Length in units of the width, `L / W`.
    pub fn aspect(&self) -> f64 {
        self.length / self.width
    }

    /// Bendability `1/eps = T (W/h)^2`.
    pub fn inv_eps(&self) -> f64 {
        crate::units::inv_eps(self.h_over_w, self.tension)
    }

    /// The twist rate of a dynamic sample (its default if unset).
    pub fn twist_rate_or_default(&self) -> f64 {
        self.twist_rate.unwrap_or(DEFAULT_TWIST_RATE)
    }

    /// The damping of a dynamic sample (its default if unset).
    pub fn damping_or_default(&self) -> f64 {
        self.damping.unwrap_or(DEFAULT_DAMPING)
    }

    /// The imperfection of a dynamic sample (its default if unset).
    pub fn imperfection_or_default(&self) -> f64 {
        self.imperfection.unwrap_or(DEFAULT_IMPERFECTION)
    }

    /// Switch to `method` and write out the dynamic parameters' defaults
    /// (twist rate, damping, imperfection, and the implicit step), so they
    /// are in the job id: a later change of a default then makes new ids.
    /// The explicit step stays `None`, a rule (a fraction of the mesh's
    /// stiffest-element bound) rather than a number. Quasi-static clears them.
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        if method.is_quasistatic() {
            self.time_step = None;
            self.twist_rate = None;
            self.damping = None;
            self.imperfection = None;
        } else {
            self.twist_rate.get_or_insert(DEFAULT_TWIST_RATE);
            self.damping.get_or_insert(DEFAULT_DAMPING);
            self.imperfection.get_or_insert(DEFAULT_IMPERFECTION);
            if method == Method::Implicit {
                self.time_step.get_or_insert(DEFAULT_IMPLICIT_STEP);
            }
        }
        self
    }

    /// Check every parameter against its valid range. The error names the
    /// parameter (as spelled in sweep files; CLI flags use dashes) and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn finite(name: &'static str, v: f64) -> Result<(), ParamError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    message: format!("must be a finite number, got {v}"),
                })
            }
        }
        fn range(
            name: &'static str,
            v: f64,
            lo: f64,
            hi: f64,
            what: &str,
        ) -> Result<(), ParamError> {
            finite(name, v)?;
            if v > lo && v < hi {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    message: format!("must be {what}, got {v}"),
                })
            }
        }
        range("h_over_w", self.h_over_w, 0.0, 1.0, "in (0, 1)")?;
        range(
            "width",
            self.width,
            0.0,
            f64::INFINITY,
            "a positive length in metres",
        )?;
        range(
            "length",
            self.length,
            0.0,
            f64::INFINITY,
            "a positive length in metres",
        )?;
        if self.length <= self.width {
            return Err(ParamError {
                name: "length",
                message: format!(
                    "must exceed the width ({} m) for a ribbon, got {} m",
                    self.width, self.length
                ),
            });
        }
        range("tension", self.tension, 0.0, 1.0, "in (0, 1) (a strain)")?;
        range(
            "youngs_modulus",
            self.youngs_modulus,
            0.0,
            f64::INFINITY,
            "a positive modulus in pascals",
        )?;
        finite("poisson", self.poisson)?;
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(ParamError {
                name: "poisson",
                message: format!("must be in (-1, 0.5), got {}", self.poisson),
            });
        }
        self.check_nodes()?;
        range("alpha_max", self.alpha_max, 0.0, 1e4, "in (0, 1e4)")?;
        range("alpha_step", self.alpha_step, 0.0, 1e4, "in (0, 1e4)")?;
        self.check_twist_steps()?;
        range(
            "amplitude_threshold",
            self.amplitude_threshold,
            0.0,
            1e3,
            "in (0, 1e3) (units of h)",
        )?;
        range(
            "onset_tolerance",
            self.onset_tolerance,
            1e-12,
            0.1,
            "in (1e-12, 0.1)",
        )?;
        let dynamic = [
            ("time_step", self.time_step),
            ("twist_rate", self.twist_rate),
            ("damping", self.damping),
            ("imperfection", self.imperfection),
        ];
        for (name, v) in dynamic {
            let Some(v) = v else { continue };
            if self.method.is_quasistatic() {
                return Err(ParamError {
                    name,
                    message: "applies only to method \"implicit\" or \"explicit\"".into(),
                });
            }
            match name {
                "time_step" => range(name, v, 0.0, 1e6, "a time step in (0, 1e6) (units of t0)")?,
                "twist_rate" => range(name, v, 0.0, 1.0, "in (0, 1) (rad per t0)")?,
                _ => {
                    finite(name, v)?;
                    if !(0.0..1e6).contains(&v) {
                        return Err(ParamError {
                            name,
                            message: format!("must be in [0, 1e6), got {v}"),
                        });
                    }
                }
            }
        }
        if let Some(n) = self.newton_max_iterations {
            if n == 0 || n > 100_000 {
                return Err(ParamError {
                    name: "newton_max_iterations",
                    message: format!("must be between 1 and 100000, got {n}"),
                });
            }
        }
        if let Some(e) = self.target_error {
            range(
                "target_error",
                e,
                1e-4,
                0.5,
                "a relative error in (1e-4, 0.5)",
            )?;
        }
        if let Some(j) = self.mesh_jitter {
            finite("mesh_jitter", j)?;
            if !(0.0..=MAX_MESH_JITTER).contains(&j) {
                return Err(ParamError {
                    name: "mesh_jitter",
                    message: format!(
                        "must be in [0, {MAX_MESH_JITTER}] (a fraction of the mesh spacing), got {j}"
                    ),
                });
            }
        }
        if let Some(a) = self.probe_alpha {
            if self.probe.is_none() {
                return Err(ParamError {
                    name: "probe_alpha",
                    message: "applies only to a probe job (`probe = \"explicit_step\"`)".into(),
                });
            }
            finite("probe_alpha", a)?;
            if !(0.0..1e4).contains(&a) {
                return Err(ParamError {
                    name: "probe_alpha",
                    message: format!("must be a confinement in [0, 1e4), got {a}"),
                });
            }
        }
        if self.probe.is_some() && !self.method.is_quasistatic() {
            return Err(ParamError {
                name: "probe",
                message: "a probe runs in place of the method: leave `method` quasistatic".into(),
            });
        }
        for &a in &self.stress_alphas {
            range(
                "stress_alphas",
                a,
                0.0,
                1e4,
                "a list of confinements in (0, 1e4)",
            )?;
        }
        Ok(())
    }
}

impl SampleParams {
    /// The node count against the mesh's floor ([`min_nodes`]) and [`MAX_NODES`].
    fn check_nodes(&self) -> Result<(), ParamError> {
        let floor = min_nodes(self.mesh, self.aspect());
        if (floor..=MAX_NODES).contains(&self.nodes) {
            return Ok(());
        }
        let why = if self.nodes < floor {
            let across = floor_across(self.mesh);
            format!(
                ": a coarser {} mesh has fewer than about {across} nodes across the width, too few for the bending calibration (no hinge two spacings from the sides) and the first equilibrium",
                self.mesh
            )
        } else {
            String::new()
        };
        Err(ParamError {
            name: "nodes",
            message: format!(
                "must be between {floor} and {MAX_NODES} for a {} mesh of L/W = {:.2}, got {}{why}",
                self.mesh,
                self.aspect(),
                self.nodes
            ),
        })
    }

    /// `alpha_step` against `alpha_max`: at least one step, at most
    /// [`MAX_TWIST_STEPS`].
    fn check_twist_steps(&self) -> Result<(), ParamError> {
        if self.alpha_step > self.alpha_max {
            return Err(ParamError {
                name: "alpha_step",
                message: format!(
                    "must not exceed alpha_max = {}, got {}: the twist would end after its first step",
                    self.alpha_max, self.alpha_step
                ),
            });
        }
        let steps = self.alpha_max / self.alpha_step;
        if steps > MAX_TWIST_STEPS {
            return Err(ParamError {
                name: "alpha_step",
                message: format!(
                    "must be at least alpha_max / {MAX_TWIST_STEPS} = {:?} (at most {MAX_TWIST_STEPS} twist steps, each a stored equilibrium), got {:?}: {steps:.3e} steps",
                    self.alpha_max / MAX_TWIST_STEPS,
                    self.alpha_step,
                ),
            });
        }
        Ok(())
    }
}

/// A parameter outside its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{name}` {message}")]
pub struct ParamError {
    /// The parameter's name as spelled in sweep files.
    pub name: &'static str,
    /// What was expected and what was given.
    pub message: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_reference_ribbon() {
        let p = SampleParams::default();
        p.validate().unwrap();
        assert!((p.inv_eps() - 50.0).abs() < 1e-9);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let mut p = SampleParams {
            h_over_w: 0.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "h_over_w");
        p.h_over_w = 0.01;
        p.tension = f64::NAN;
        assert_eq!(p.validate().unwrap_err().name, "tension");
        p.tension = 0.005;
        p.poisson = 0.5;
        assert_eq!(p.validate().unwrap_err().name, "poisson");
        p.poisson = 0.3;
        p.nodes = 3;
        assert_eq!(p.validate().unwrap_err().name, "nodes");
    }

    #[test]
    fn the_twist_takes_one_to_ten_thousand_steps() {
        let p = SampleParams {
            alpha_max: 150.0,
            alpha_step: 1e-300,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "alpha_step");
        assert!(e.message.contains("at most 10000 twist steps"), "{e}");
        assert!(e.message.contains("0.015"), "{e}");
        let edge = SampleParams {
            alpha_step: 0.015,
            ..p.clone()
        };
        edge.validate().unwrap();
        let above = SampleParams {
            alpha_max: 1.0,
            alpha_step: 2.0,
            stress_alphas: vec![],
            ..p.clone()
        };
        let e = above.validate().unwrap_err();
        assert_eq!(e.name, "alpha_step");
        assert!(e.message.contains("must not exceed alpha_max = 1"), "{e}");
        SampleParams {
            alpha_step: 1.0,
            ..above
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn meshes_below_the_floor_are_refused_with_the_reason() {
        let aspect = SampleParams::default().aspect();
        assert_eq!(min_nodes(MeshKind::Random, aspect), 358);
        assert_eq!(min_nodes(MeshKind::Structured, aspect), 604);
        assert_eq!(min_nodes(MeshKind::Random, 1.2), 50);
        for (mesh, nodes) in [(MeshKind::Random, 357), (MeshKind::Structured, 603)] {
            let p = SampleParams {
                mesh,
                nodes,
                ..Default::default()
            };
            let e = p.validate().unwrap_err();
            assert_eq!(e.name, "nodes");
            assert!(e.message.contains(&format!("between {}", nodes + 1)), "{e}");
            assert!(e.message.contains("bending calibration"), "{e}");
            SampleParams {
                nodes: nodes + 1,
                ..p
            }
            .validate()
            .unwrap();
        }
    }

    /// The floor is where samples start to run: at it (on short and long
    /// ribbons, both mesh kinds) the calibration and the first equilibria
    /// work; a random mesh with 4 nodes across the width fails.
    #[test]
    fn samples_run_from_the_mesh_floor() {
        let run = |mesh: MeshKind, aspect: f64, nodes: usize| {
            let p = SampleParams {
                length: aspect * 0.0254,
                mesh,
                nodes,
                alpha_max: 2.0,
                alpha_step: 2.0,
                stress_alphas: vec![],
                observe: Observe::Onset,
                ..Default::default()
            };
            crate::experiment::run_sample(&p, |_| {})
        };
        for mesh in [MeshKind::Random, MeshKind::Structured] {
            for aspect in [1.5, 3.0, 18.0] {
                let n = min_nodes(mesh, aspect);
                let r = run(mesh, aspect, n);
                assert!(r.is_ok(), "{mesh} L/W {aspect} at {n}: {:?}", r.err());
            }
        }
        // Below the floor validation refuses the sample; on such a mesh (4
        // nodes across at L/W = 18: 2 * 18 * 16 / sqrt(3) = 333 nodes) the
        // calibration has no hinge to measure.
        let p = SampleParams {
            nodes: 333,
            ..Default::default()
        };
        let e = run(MeshKind::Random, 18.0, 333).unwrap_err();
        assert!(e.to_string().contains("between 358"), "{e}");
        let mesh = crate::experiment::setup::sample_mesh(&p).unwrap();
        let (_, cal) = crate::experiment::setup::calibrated_ribbon(&p, mesh).unwrap();
        assert_eq!(cal.bend.hinges, 0);
        assert!(cal.bend.c.is_nan());
    }

    #[test]
    fn quasistatic_serialises_without_the_dynamic_keys() {
        let p = SampleParams::default();
        let json = serde_json::to_value(&p).unwrap();
        for key in [
            "method",
            "time_step",
            "twist_rate",
            "damping",
            "imperfection",
            "newton_max_iterations",
            "line_search",
            "mesh_jitter",
            "probe",
            "probe_alpha",
        ] {
            assert!(json.get(key).is_none(), "{key} in {json}");
        }
        // Off, the line search is in the id; a probe reads back.
        let p2 = SampleParams {
            line_search: false,
            probe: Some(Probe::ExplicitStep),
            probe_alpha: Some(10.0),
            ..p.clone()
        };
        p2.validate().unwrap();
        let json2 = serde_json::to_value(&p2).unwrap();
        assert_eq!(json2["line_search"], false);
        assert_eq!(json2["probe"], "explicit_step");
        assert_eq!(serde_json::from_value::<SampleParams>(json2).unwrap(), p2);
        let bad = SampleParams {
            mesh_jitter: Some(0.5),
            ..p.clone()
        };
        assert_eq!(bad.validate().unwrap_err().name, "mesh_jitter");
        let bad = SampleParams {
            probe_alpha: Some(1.0),
            ..p.clone()
        };
        assert_eq!(bad.validate().unwrap_err().name, "probe_alpha");
        let d = p.clone().with_method(Method::Implicit);
        let json = serde_json::to_value(&d).unwrap();
        assert_eq!(json["method"], "implicit");
        assert_eq!(json["time_step"], DEFAULT_IMPLICIT_STEP);
        assert_eq!(json["damping"], DEFAULT_DAMPING);
        let back: SampleParams = serde_json::from_value(json).unwrap();
        assert_eq!(back, d);
        assert_eq!(d.with_method(Method::Quasistatic), p);
    }

    #[test]
    fn dynamic_keys_need_a_dynamic_method() {
        let p = SampleParams {
            damping: Some(0.1),
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "damping");
        let p = p.with_method(Method::Explicit);
        p.validate().unwrap();
        assert!(p.time_step.is_none(), "the explicit step stays a rule");
        let bad = SampleParams {
            twist_rate: Some(-1.0),
            ..p
        };
        assert_eq!(bad.validate().unwrap_err().name, "twist_rate");
    }
}
