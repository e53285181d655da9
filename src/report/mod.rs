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
//! * [`compare`]: two campaigns side by side (`ribbon report --compare`).
//! * [`methods`]: one campaign's onset protocols side by side (quasi-static,
//!   amplitude, dynamic at each rate), the section `ribbon report` adds when
//!   a campaign holds more than one.
//! * [`accuracy`]: the accuracy study (`ribbon report --study accuracy`).
//! * [`stability`]: the stability study (`ribbon report --study stability`).

use std::path::{Path, PathBuf};

pub mod accuracy;
pub mod compare;
pub(crate) mod html;
pub mod load;
pub mod methods;
pub(crate) mod plot;
pub(crate) mod scaling;
pub mod stability;
pub(crate) mod text;

pub use plot::FigureFile;
pub(crate) use scaling::scan::partition;
pub use scaling::{
    fit::{
        fit_power_law, fit_threshold_power_law, BootstrapOptions, FailureKind, FitFailure,
        PowerLawFit, ThresholdFit,
    },
    synthetic::{synthetic_campaign, SyntheticLaws},
    write_report, ReportOptions, ReportSummary, SampleRecord, StressPoint, Timings,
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
