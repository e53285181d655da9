//! One sample: parameters, the mesh and calibrated model, the methods that
//! take it through its onset (quasi-static equilibria, time integration,
//! probes, or the infinite strip's onset without a mesh), observables and
//! results.
//!
//! Modules and their arrows (each uses only those after it; no file
//! imports one before it): this dispatcher; `continuum` (the strip's
//! onset from `crate::lsa` as a sample, no mesh); the methods, `quasistatic`
//! (with its `onset` refinement), `probe` (which times explicit steps of
//! `dynamic`), `twist` and `dynamic`; `onset`; `stepper` (equilibria,
//! stability, records); `observer` (what a running sample tells its
//! caller); `progress` (the resumable state); `result` (what a
//! sample records: result, step, stress point, dynamic and probe
//! summaries); `setup` (mesh, calibration); `error`; `resolution` (the
//! continuum onset and mesh choice); and the leaves `params`,
//! `calibration`, `observables`, `wrinkles`.

pub mod calibration;
pub mod continuum;
pub mod dynamic;
pub mod error;
pub mod observables;
pub mod observer;
mod onset;
pub mod params;
pub mod probe;
pub mod progress;
mod quasistatic;
pub mod resolution;
pub mod result;
pub mod setup;
pub(crate) mod stepper;
pub mod twist;
pub mod wrinkles;

use std::time::Instant;

pub use error::SampleError;
pub use observer::{OnStep, SampleObserver};
pub use params::{Method, Observe, SampleParams};
pub use progress::SampleProgress;
pub use result::{ContinuumSummary, SampleResult, SampleTimings, StepRecord, StressPoint};
pub use stepper::{CHECKPOINT_EVERY_S, CHECKPOINT_EVERY_STEPS};

/// Run the whole sample, calling `on_step` after every equilibrium.
pub fn run_sample(
    p: &SampleParams,
    on_step: impl FnMut(&StepRecord),
) -> Result<SampleResult, SampleError> {
    run_sample_from(p, None, &mut OnStep(on_step))
}

/// Run the sample from `resume` (or from the start), telling `observer`
/// of every new equilibrium ([`SampleObserver::step`]) and offering it
/// checkpoints at step boundaries ([`SampleObserver::checkpoint`]; see
/// `quasistatic`, "Resume", and `dynamic`, "Resume"). A resumed run
/// reports only the steps after the progress's; its result has all of
/// them.
///
/// `resume` must come from this job (`store::checkpoint::decode` checks that);
/// one whose state vectors do not fit this sample's mesh is an error.
pub fn run_sample_from(
    p: &SampleParams,
    resume: Option<SampleProgress>,
    observer: &mut dyn SampleObserver,
) -> Result<SampleResult, SampleError> {
    if p.probe.is_some() {
        return probe::run_probe(p, resume);
    }
    if p.method == Method::Continuum {
        return continuum::run_continuum(p, resume);
    }
    if p.method.is_dynamic() {
        return dynamic::run_dynamic(p, resume, observer);
    }
    let start = Instant::now();
    let (mut r, calibration) = stepper::Stepper::new(p)?;
    let observer = observer::Shared::new(observer);
    let mut cp = stepper::Checkpoints::for_run(&observer, &r, resume.as_ref(), start)?;
    let mut on_step = |rec: &StepRecord| observer.step(rec);
    quasistatic::run(&mut r, calibration, resume, &mut on_step, &mut cp)
}
