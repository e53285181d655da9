//! The report: scaling-law fits across samples, their uncertainties, the
//! `1/eps` lower-bound scan, figures and a self-contained HTML page.
//!
//! The input is a slice of [`SampleRecord`]s (one per sample, whatever store
//! they come from); [`write_report`] writes everything into one directory.
//!
//! * [`fit`]: power-law fits in log–log space with standard errors and a
//!   seeded (Poisson) bootstrap; the threshold law with `alpha_0` free.
//! * [`scan`]: the four laws against `eps` for a scan of lower bounds on
//!   `1/eps`, exclusions, and the near-threshold boundary.
//! * [`synthetic`]: campaigns drawn from known laws, for tests and benchmarks.

use serde::{Deserialize, Serialize};

pub mod fit;
pub mod scan;
pub mod synthetic;

pub use fit::{
    fit_power_law, fit_threshold_power_law, BootstrapOptions, FailureKind, FitFailure, PowerLawFit,
    ThresholdFit,
};
pub use scan::{nt_boundary, partition, run_scan, Exclusion, Quantity, Scan, ScanRow, NT_RULE};
pub use synthetic::{synthetic_campaign, SyntheticLaws};

/// The centreline stress recorded at one chosen confinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StressPoint {
    /// Confinement `alpha = eta^2 / T` of the record.
    pub alpha: f64,
    /// `sigma_yy(0) / T` (stress in units of `E h`, divided by `T`).
    pub sigma0_over_t: f64,
    /// Whether the ribbon had buckled (wrinkled) at this confinement.
    pub buckled: bool,
}

/// What the report needs of one sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Canonical job id.
    pub job_id: String,
    /// Thickness ratio `h/W`.
    pub h_over_w: f64,
    /// Width `W` in metres.
    pub width: f64,
    /// Length `L` in metres.
    pub length: f64,
    /// Tensional strain `T`.
    pub tension: f64,
    /// Bendability `1/eps = T (W/h)^2`.
    pub inv_eps: f64,
    /// Critical confinement at onset (stability criterion).
    pub alpha_c: Option<f64>,
    /// Wrinkle wavelength over the ribbon length, `lambda_lon / L`.
    pub lambda_over_l: Option<f64>,
    /// Centreline stress at onset over the tension, `sigma_c(0)/T`.
    pub sigma_c_over_t: Option<f64>,
    /// Centreline stress at the chosen confinements.
    pub stress: Vec<StressPoint>,
    /// Phase of the first instability (`"longitudinal"` enters the fits).
    pub phase: String,
}

/// Settings of a report. Every one of them is written to `fits.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportOptions {
    /// Bootstrap resamples and seed.
    pub bootstrap: BootstrapOptions,
    /// A lower bound stays in the scan while at least this many samples
    /// remain above it; fits with fewer points are null.
    pub min_points: usize,
    /// Largest number of non-zero lower bounds in the scan.
    pub max_lower_bounds: usize,
    /// Threshold subtracted in the `alpha_c` law (`alpha_0 = 24`).
    pub alpha_0: f64,
    /// Title of the HTML page.
    pub title: String,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            bootstrap: BootstrapOptions::default(),
            min_points: 4,
            max_lower_bounds: 40,
            alpha_0: 24.0,
            title: "ribbon report".to_string(),
        }
    }
}

#[cfg(test)]
mod tests;
