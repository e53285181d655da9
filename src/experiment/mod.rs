//! One sample: the twist protocol, onset refinement, branch switching, observables.

pub mod params;
pub use params::SampleParams;
