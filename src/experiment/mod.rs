//! One sample: the twist protocol, onset refinement, branch switching, observables.

pub mod calibration;
pub mod dynamic;
pub mod observables;
pub mod params;
pub mod probe;
pub mod progress;
pub mod protocol;
pub mod resolution;
pub mod sample;
pub mod wrinkles;
pub use params::{Method, Observe, SampleParams};
