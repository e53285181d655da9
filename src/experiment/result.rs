//! What a sample records: each step ([`StepRecord`]), the stress at the
//! chosen confinements ([`StressPoint`]), and the whole result
//! ([`SampleResult`]). Plain data, shared by every method.

use serde::{Deserialize, Serialize};

use super::observables::StressProfile;
use super::params::{Method, Probe};
use super::setup::Calibration;
use super::wrinkles::Phase;
use crate::work::WorkCounts;

/// The branches a step can be on (the values of [`StepRecord::branch`]):
/// `dynamic` is every sampled state of a time-integrated sample.
pub const BRANCHES: [&str; 4] = ["helicoid", "onset", "wrinkled", "dynamic"];

/// A branch name, one of [`BRANCHES`]. An alias rather than `&'static str`
/// written out: serde's derive treats a literal `&str` field as borrowed
/// from the input, which would tie a decoded [`StepRecord`] (a checkpoint's
/// steps) to the lifetime of its bytes.
pub type Branch = &'static str;

/// Read a branch name back as one of [`BRANCHES`] (a checkpoint's steps).
fn branch_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Branch, D::Error> {
    let name = String::deserialize(d)?;
    BRANCHES
        .iter()
        .copied()
        .find(|b| *b == name)
        .ok_or_else(|| serde::de::Error::custom(format!("unknown branch `{name}`")))
}

/// One finished equilibrium (or sampled state of a dynamic sample).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// Step number, in the order computed (0 = the first).
    pub step: usize,
    /// `eta = theta W / L`.
    pub eta: f64,
    /// `alpha = eta^2 / T`.
    pub alpha: f64,
    /// Stretching energy (units of `E h W^2`).
    pub energy_stretch: f64,
    /// Bending energy (units of `E h W^2`).
    pub energy_bend: f64,
    /// Total potential energy including the load.
    pub energy_total: f64,
    /// End-to-end extension `u / L` of the rods.
    pub extension: f64,
    /// Newton iterations of this step.
    pub newton_iterations: usize,
    /// Iterations that needed the regularised Hessian.
    pub regularized_iterations: usize,
    /// Final largest gradient component.
    pub gradient_norm: f64,
    /// Centreline `<sigma_yy(0)>_y / T`.
    pub sigma0_over_t: f64,
    /// Smallest eigenvalue of `H v = lambda M v` (when computed: on the
    /// onset refinement's unstable side and at the branch switch; a state
    /// whose stability alone was asked has `stable` without it).
    pub min_eigenvalue: Option<f64>,
    /// Whether the equilibrium is stable (Hessian positive definite), when checked.
    pub stable: Option<bool>,
    /// Largest symmetry-breaking out-of-helicoid deflection over the middle
    /// half (see `Ribbon::wrinkle_deflection`), in units of `h` (hence its
    /// JSON key; the database stores it over `W`, `samples.amplitude_over_w`).
    #[serde(rename = "amplitude_over_h")]
    pub amplitude: f64,
    /// Which branch: `helicoid`, `onset` (refinement of the onset) or `wrinkled`.
    #[serde(deserialize_with = "branch_name")]
    pub branch: Branch,
    /// Wall time of the step in seconds.
    pub wall_s: f64,
    /// The stress profile, `sigma_yy / T` at bin centres `x / W`.
    pub profile: StressProfile,
}

/// Centreline stress at a requested confinement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressPoint {
    /// Confinement.
    pub alpha: f64,
    /// `<sigma_yy(0)>_y / T`.
    pub sigma0_over_t: f64,
    /// Whether the ribbon had wrinkled (`alpha > alpha_c`).
    pub buckled: bool,
    /// The multiple of the sample's onset this confinement was asked as
    /// (`stress_onset_ratios`); `None` for a fixed `stress_alphas` one.
    /// Always written (checkpoints are postcard, which cannot skip a
    /// field); `default` reads results stored before it existed.
    #[serde(default)]
    pub onset_ratio: Option<f64>,
}

/// Where the time went, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SampleTimings {
    /// Mesh generation and calibration (near zero for a sample whose mesh
    /// an earlier sample of the same process built: `setup::sample_ribbon`),
    /// and the analysis of the Hessian's pattern.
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
    /// Calibration on the mesh (`None`: no mesh, `method = "continuum"`).
    pub calibration: Option<Calibration>,
    /// Time split.
    pub timings: SampleTimings,
    /// Total wall time.
    pub wall_s: f64,
    /// Every equilibrium, in the order computed.
    pub steps: Vec<StepRecord>,
    /// What the time integration of a dynamic sample used and did (absent
    /// for quasi-static samples).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicSummary>,
    /// Smallest triangle angle of the mesh, degrees (`mesh::MeshQuality`;
    /// `None`: no mesh).
    pub min_angle_deg: Option<f64>,
    /// What a probe job measured (absent for samples); its other
    /// observables are `None`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probe: Option<ProbeResult>,
    /// What the strip of a `method = "continuum"` sample gave beyond the
    /// columns, and what it cannot give (absent for other methods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub continuum: Option<ContinuumSummary>,
}

/// The onset quantities of the infinite strip (`crate::lsa`) that have no
/// column, and the result's fields the strip has no value for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContinuumSummary {
    /// Hermite elements across the width.
    pub elements: usize,
    /// Critical wavenumber `k W` (`None`: no onset, as for the rest).
    pub k: Option<f64>,
    /// Critical wavelength over the width, `lambda / W`.
    pub lambda_over_w: Option<f64>,
    /// Half-width of the critical mode (in `W`): the largest `|x|` where
    /// its deflection is at least half its maximum.
    pub mode_half_width: Option<f64>,
    /// The critical mode across the width at the grid nodes (`x / W` from
    /// -1/2 to 1/2), unit maximum.
    pub mode: Vec<f64>,
    /// Evaluations of `alpha(k)` the search took.
    pub evaluations: Option<usize>,
    /// The result's fields the strip has no value for (post-buckling
    /// quantities and the mesh's onset criteria): `null` or empty.
    pub not_computed: Vec<&'static str>,
}

/// What a dynamic sample's time integration used and did.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DynamicSummary {
    /// `implicit` or `explicit`.
    pub method: Method,
    /// Largest time step used (units of `t0`; the last step before each
    /// sampling point is shortened to land on it).
    pub time_step: f64,
    /// The stiffest element's explicit bound (`solver::dynamics::stable_step_estimate`).
    pub stable_step_estimate: f64,
    /// `omega = d theta / dt` (rad per `t0`).
    pub twist_rate: f64,
    /// Damping coefficient `c` (`1 / t0`).
    pub damping: f64,
    /// Imperfection load (force per area in `(h/W) T E h / W`).
    pub imperfection: f64,
    /// Time steps taken.
    pub time_steps: usize,
    /// Time reached (units of `t0`).
    pub final_time: f64,
    /// Newton iterations over all implicit steps (0 for explicit).
    pub newton_iterations: usize,
    /// Largest speed component seen at the sampling points (`W / t0`).
    pub max_speed: f64,
}

/// What a probe job measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProbeResult {
    /// Which probe.
    pub kind: Probe,
    /// Confinement of the equilibrium probed.
    pub alpha: f64,
    /// Largest step found stable (the bracket's lower end), units of `t0`.
    pub measured_step: f64,
    /// `[stable, unstable]`.
    pub bracket: [f64; 2],
    /// The stiffest element's bound (`solver::dynamics::stable_step_estimate`).
    pub estimate: f64,
    /// Step sizes tried.
    pub probes: usize,
    /// Verlet steps per step size.
    pub steps_per_probe: usize,
    /// Nominal mesh spacing, units of `W`.
    pub spacing: f64,
    /// Smallest triangle angle of the mesh, degrees.
    pub min_angle_deg: f64,
}
