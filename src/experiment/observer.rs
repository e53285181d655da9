//! What a running sample tells its caller, as it goes: [`SampleObserver`]
//! (in the spirit of argmin's observers), one object with one method per
//! event, each a no-op unless the observer overrides it.
//!
//! The events: [`SampleObserver::step`] after every new equilibrium
//! (quasi-static) or sampled state (dynamic), and
//! [`SampleObserver::checkpoint`] at a step boundary from which the sample
//! can be resumed (at a quasi-static stage's iteration head, at a dynamic
//! sample's sampling point).
//! An observer may unwind (the runner cancels a job so); nothing the
//! sample holds is left half-updated by it.

use std::cell::RefCell;

use super::progress::SampleProgress;
use super::result::StepRecord;

/// Receives a running sample's events (see the module doc).
pub trait SampleObserver {
    /// A new step: every one the run computes, in order (a resumed run
    /// reports only those after its progress).
    fn step(&mut self, _record: &StepRecord) {}

    /// A resumable state at a step boundary.
    fn checkpoint(&mut self, _progress: &SampleProgress) {}
}

/// Observes the steps only, with a closure (what `run_sample` takes).
#[derive(Debug, Clone, Copy)]
pub struct OnStep<F>(pub F);

impl<F: FnMut(&StepRecord)> SampleObserver for OnStep<F> {
    fn step(&mut self, record: &StepRecord) {
        (self.0)(record)
    }
}

/// One observer seen through two handles at once: the protocols take
/// their step callback and their checkpoints (`stepper::Checkpoints`) as
/// two arguments. The calls never nest (a checkpoint is
/// offered between steps), so the borrow is never contended.
pub(crate) struct Shared<'o>(RefCell<&'o mut dyn SampleObserver>);

impl<'o> Shared<'o> {
    pub(crate) fn new(observer: &'o mut dyn SampleObserver) -> Self {
        Shared(RefCell::new(observer))
    }

    pub(crate) fn step(&self, record: &StepRecord) {
        self.0.borrow_mut().step(record)
    }

    pub(crate) fn checkpoint(&self, progress: &SampleProgress) {
        self.0.borrow_mut().checkpoint(progress)
    }
}
