//! Checkpoint resume of coarse samples (quasi-static at 1000 nodes, about
//! 2 s; implicit and explicit dynamics at 500): a run stopped mid-way and
//! resumed from its last checkpoint gives exactly the result of an
//! uninterrupted run, and checkpoints of another job or format are
//! refused.

use std::panic::{catch_unwind, AssertUnwindSafe};

use ribbon::experiment::{run_sample_from, SampleProgress, SampleResult, CHECKPOINT_EVERY_STEPS};
use ribbon::experiment::{OnStep, SampleObserver, SampleParams, StepRecord};
use ribbon::store::checkpoint::{self, CheckpointError, CHECKPOINT_FORMAT, CHECKPOINT_MAGIC};

/// An observer of two closures: one for the steps, one for the checkpoints.
struct Calls<S, C>(S, C);

impl<S: FnMut(&StepRecord), C: FnMut(&SampleProgress)> SampleObserver for Calls<S, C> {
    fn step(&mut self, record: &StepRecord) {
        (self.0)(record)
    }
    fn checkpoint(&mut self, progress: &SampleProgress) {
        (self.1)(progress)
    }
}

/// Goes through all the stages, with checkpoints in each: 9 helicoid
/// steps (the stress confinements to 40, the first unstable), the onset
/// refinement, the branch switch and the wrinkled branch (about 20 steps
/// in all).
fn params() -> SampleParams {
    SampleParams {
        nodes: 1000,
        tension: 0.002,
        alpha_step: 4.0,
        alpha_max: 60.0,
        stress_alphas: vec![
            4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0, 40.0, 44.0, 48.0, 52.0, 56.0,
        ],
        ..Default::default()
    }
}

/// The result as JSON without what depends on the clock (`wall_s`,
/// `timings` and every step's `wall_s`) or on the runs it took (`counts`:
/// a resumed run builds its mesh and calibration again, and counts it).
fn physics(r: &SampleResult) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    let obj = v.as_object_mut().unwrap();
    obj.remove("wall_s");
    obj.remove("timings");
    obj.remove("counts");
    for s in obj["steps"].as_array_mut().unwrap() {
        s.as_object_mut().unwrap().remove("wall_s");
    }
    v
}

fn resume(p: &SampleParams, bytes: &[u8]) -> (SampleResult, Vec<usize>) {
    let progress = checkpoint::decode(bytes, p).unwrap();
    let mut reported = Vec::new();
    let mut on_step = OnStep(|rec: &StepRecord| reported.push(rec.step));
    let res = run_sample_from(p, Some(progress), &mut on_step).unwrap();
    (res, reported)
}

#[test]
fn a_stopped_sample_resumes_from_its_last_checkpoint_to_the_uninterrupted_result() {
    let p = params();
    let mut checkpoints: Vec<Vec<u8>> = Vec::new();
    let reference = run_sample_from(
        &p,
        None,
        &mut Calls(
            |_: &StepRecord| {},
            |cp: &SampleProgress| checkpoints.push(checkpoint::encode(cp, &p)),
        ),
    )
    .unwrap();
    assert!(reference.alpha_c.is_some(), "the sample wrinkles");
    let n = reference.steps.len();
    let decoded: Vec<SampleProgress> = checkpoints
        .iter()
        .map(|b| checkpoint::decode::<SampleProgress>(b, &p).unwrap())
        .collect();
    // One checkpoint every CHECKPOINT_EVERY_STEPS steps, in every stage.
    let at: Vec<usize> = decoded.iter().map(|c| c.steps().len()).collect();
    let expected: Vec<usize> = (1..)
        .map(|k| k * CHECKPOINT_EVERY_STEPS)
        .take_while(|&s| s < n)
        .collect();
    assert_eq!(at, expected);
    let stages: Vec<&str> = decoded.iter().map(SampleProgress::stage).collect();
    for stage in ["helicoid", "onset", "wrinkled"] {
        assert!(
            stages.contains(&stage),
            "no checkpoint in {stage}: {stages:?}"
        );
    }

    // Stop the sample in its wrinkled branch (as a Ctrl-C or a kill would),
    // keeping the last checkpoint it handed out.
    let stop_at = n - 3;
    let mut last: Option<Vec<u8>> = None;
    let mut stopped_walls = Vec::new();
    let stopped = catch_unwind(AssertUnwindSafe(|| {
        run_sample_from(
            &p,
            None,
            &mut Calls(
                |rec: &StepRecord| {
                    stopped_walls.push(rec.wall_s);
                    if rec.step == stop_at {
                        panic!("stopped at step {stop_at}");
                    }
                },
                |cp: &SampleProgress| last = Some(checkpoint::encode(cp, &p)),
            ),
        )
    }));
    assert!(stopped.is_err());
    let bytes = last.expect("a checkpoint before the stop");
    let from = checkpoint::decode::<SampleProgress>(&bytes, &p)
        .unwrap()
        .steps()
        .len();
    assert!(
        from <= stop_at && from + CHECKPOINT_EVERY_STEPS > stop_at,
        "{from}"
    );
    let (resumed, reported) = resume(&p, &bytes);
    // Only the steps after the checkpoint are computed (and reported) again.
    assert_eq!(reported, (from..n).collect::<Vec<_>>());
    assert_eq!(physics(&resumed), physics(&reference));
    // The counts add the runs: the same equilibria (the setup, shared
    // between samples of a process, is not counted).
    assert_eq!(resumed.counts.equilibria, reference.counts.equilibria);
    // The restored steps are the very records of the stopped run, wall
    // times included (a recomputed step would have its own).
    for (a, w) in resumed.steps[..from].iter().zip(&stopped_walls) {
        assert_eq!(a.wall_s.to_bits(), w.to_bits(), "step {}", a.step);
    }

    // Resuming from any of the uninterrupted run's checkpoints, whatever the
    // stage, gives the same result too.
    for (bytes, &at) in checkpoints.iter().zip(&at) {
        let (res, reported) = resume(&p, bytes);
        assert_eq!(reported.first(), Some(&at));
        assert_eq!(physics(&res), physics(&reference), "resumed at step {at}");
    }
}

#[test]
fn checkpoints_of_another_job_or_format_are_refused() {
    let p = params();
    let mut first: Option<Vec<u8>> = None;
    let short = SampleParams {
        alpha_max: 24.0,
        stress_alphas: vec![4.0, 8.0, 12.0, 16.0, 20.0],
        ..params()
    };
    run_sample_from(
        &short,
        None,
        &mut Calls(
            |_: &StepRecord| {},
            |cp: &SampleProgress| {
                first.get_or_insert_with(|| checkpoint::encode(cp, &short));
            },
        ),
    )
    .unwrap();
    let bytes = first.unwrap();
    assert!(bytes.starts_with(CHECKPOINT_MAGIC));
    assert!(checkpoint::decode::<SampleProgress>(&bytes, &short).is_ok());
    // Another job: other parameters.
    assert_eq!(
        checkpoint::decode::<SampleProgress>(&bytes, &p).unwrap_err(),
        CheckpointError::OtherJob
    );
    // Another format version.
    let mut other = bytes.clone();
    other[8..12].copy_from_slice(&(CHECKPOINT_FORMAT + 1).to_le_bytes());
    let e = checkpoint::decode::<SampleProgress>(&other, &short).unwrap_err();
    assert_eq!(
        e,
        CheckpointError::Format {
            found: CHECKPOINT_FORMAT + 1,
            supported: CHECKPOINT_FORMAT
        }
    );
    assert!(e.to_string().contains("format"), "{e}");
    // Not a checkpoint at all, or cut short.
    assert_eq!(
        checkpoint::decode::<SampleProgress>(b"{\"json\": true}", &short).unwrap_err(),
        CheckpointError::NotACheckpoint
    );
    assert!(matches!(
        checkpoint::decode::<SampleProgress>(&bytes[..bytes.len() / 2], &short).unwrap_err(),
        CheckpointError::Corrupt(_)
    ));
}

/// Run `p` once collecting its checkpoints, stop a second run at its
/// second-to-last step, and resume: from the stopped run's last checkpoint
/// and from every checkpoint of the first, the result is the
/// uninterrupted one. Returns the uninterrupted result.
fn resumes_exactly(p: &SampleParams) -> SampleResult {
    let mut checkpoints: Vec<Vec<u8>> = Vec::new();
    let reference = run_sample_from(
        p,
        None,
        &mut Calls(
            |_: &StepRecord| {},
            |cp: &SampleProgress| checkpoints.push(checkpoint::encode(cp, p)),
        ),
    )
    .unwrap();
    let n = reference.steps.len();
    assert!(checkpoints.len() >= 2, "{} checkpoints", checkpoints.len());
    let stop_at = n - 2;
    let mut last: Option<Vec<u8>> = None;
    let stopped = catch_unwind(AssertUnwindSafe(|| {
        run_sample_from(
            p,
            None,
            &mut Calls(
                |rec: &StepRecord| assert_ne!(rec.step, stop_at, "stopped"),
                |cp: &SampleProgress| last = Some(checkpoint::encode(cp, p)),
            ),
        )
    }));
    assert!(stopped.is_err());
    for bytes in std::iter::once(last.unwrap()).chain(checkpoints) {
        let progress = checkpoint::decode::<SampleProgress>(&bytes, p).unwrap();
        assert_eq!(progress.stage(), "dynamic");
        let from = progress.steps().len();
        let (resumed, reported) = resume(p, &bytes);
        assert_eq!(reported, (from..n).collect::<Vec<_>>());
        assert_eq!(physics(&resumed), physics(&reference), "resumed at {from}");
    }
    reference
}

/// A dynamic sample (backward Euler) through its amplitude onset and on
/// to its stress confinement: killed and resumed, the same trajectory.
#[test]
fn an_implicit_dynamic_sample_resumes_from_its_checkpoints_to_the_uninterrupted_result() {
    // Onset by amplitude at about 31 (quasi-static 28.6 on this mesh).
    let p = SampleParams {
        nodes: 800,
        tension: 0.005,
        alpha_step: 4.0,
        alpha_max: 40.0,
        stress_alphas: vec![20.0, 36.0],
        twist_rate: Some(2e-3),
        time_step: Some(20.0),
        ..Default::default()
    }
    .with_method(ribbon::experiment::Method::Implicit);
    let reference = resumes_exactly(&p);
    assert!(reference.alpha_c_amplitude.is_some(), "the sample wrinkles");
    assert!(reference.stress.iter().any(|s| s.buckled));
}

/// Velocity Verlet: its force buffer is rebuilt at the restored state, and
/// the trajectory goes on bit for bit.
#[test]
fn an_explicit_dynamic_sample_resumes_from_its_checkpoints_to_the_uninterrupted_result() {
    let p = SampleParams {
        nodes: 500,
        alpha_step: 0.1,
        alpha_max: 1.2,
        stress_alphas: vec![0.5],
        twist_rate: Some(1e-2),
        ..Default::default()
    }
    .with_method(ribbon::experiment::Method::Explicit);
    let reference = resumes_exactly(&p);
    assert!(reference.dynamics.unwrap().time_steps > 100);
}
