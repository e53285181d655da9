//! The reports: three studies over one store, with shared plotting, text
//! and loading.
//!
//! * [`load`]: every query the reports make of the store, in one place.
//! * [`plot`]: panels, axes, legends, colours and the PNG/SVG writers.
//! * [`text`]: significant figures, tables, CSV fields, missing values
//!   (used by `cli` too).
//! * [`html`]: the page every report writes into.
//! * [`scaling`]: the scaling-law fits, the `1/eps` scan, their figures and
//!   page (`ribbon report`).
//! * [`accuracy`]: the accuracy study (`ribbon report --study accuracy`).
//! * [`stability`]: the stability study (`ribbon report --study stability`).

use std::path::{Path, PathBuf};

pub mod accuracy;
pub mod html;
pub mod load;
pub(crate) mod plot;
pub mod scaling;
pub mod stability;
pub mod text;

pub use plot::FigureFile;
pub use scaling::fit::{
    fit_power_law, fit_threshold_power_law, BootstrapOptions, FailureKind, FitFailure, PowerLawFit,
    ThresholdFit,
};
pub use scaling::scan::{
    nt_boundary, nt_rule, partition, run_scan, Exclusion, NtBoundary, Quantity, Scan, ScanRow,
    NT_MIN_POINTS,
};
pub use scaling::synthetic::{synthetic_campaign, SyntheticLaws};
pub use scaling::{
    write_report, ReportOptions, ReportSummary, SampleRecord, StressPoint, ThresholdFree, Timings,
    RESIDUAL_STRESS_RULE,
};

/// What can go wrong while writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be written or read.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// `fits.json` could not be serialised.
    #[error("fits.json: {0}")]
    Json(#[from] serde_json::Error),
    /// A figure could not be drawn.
    #[error("figure: {0}")]
    Plot(String),
}

impl ReportError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
