//! Progress of a run: indicatif bars on a terminal (an overall bar with an
//! ETA, one bar per worker with its job, step, `alpha` and branch), one line
//! per finished job otherwise, or nothing.
//!
//! A job's progress is its stored steps over [`expected_equilibria`], so the
//! overall bar moves with every step, not only when a job finishes. The ETA
//! extrapolates the progress made *in this run* (steps restored from a
//! checkpoint are credited, not counted as speed) and says `unknown` until
//! there is enough of it to extrapolate ([`eta_text`]).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use indicatif::{
    HumanDuration, MultiProgress, ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle,
};

use crate::experiment::params::Observe;
use crate::experiment::SampleParams;

/// Stored steps of a full quasi-static sample besides one per stress
/// confinement: the probe, about five onset iterates (the last on the
/// stable side), the branch switch and the wavelength's reading (measured:
/// 12.8 stored steps on average over `sweeps/paper.toml`'s 96 samples,
/// with 4 stress confinements; a fold of the wrinkled branch adds some).
pub const EQUILIBRIA_FULL: u64 = 8;
/// The same for an `observe = "onset"` sample (no wrinkled branch; the
/// stress confinements above the onset are not visited, so this is an
/// upper bound; measured: 8 steps at h/W 0.005, T 0.002 with 4 stress
/// confinements, one of them below the onset).
pub const EQUILIBRIA_ONSET: u64 = 6;

/// How many steps a sample is expected to store: the length of its
/// progress bar. The one place to change when the protocol changes.
///
/// Quasi-static samples: one per stress confinement within `alpha_max`,
/// plus [`EQUILIBRIA_FULL`] and one per `stress_onset_ratios` multiple, or
/// [`EQUILIBRIA_ONSET`]. Dynamic
/// samples store their states on the quasi-static confinement grid up to
/// the end of the twist (`1.25 alpha_c`, taken as 37.5, or the largest
/// stress confinement, capped by `alpha_max`). Continuum samples store
/// none. A job that stores more steps than expected shows a full bar until
/// it ends.
pub fn expected_equilibria(p: &SampleParams) -> u64 {
    if p.method == crate::experiment::Method::Continuum {
        return 0;
    }
    if p.method.is_dynamic() {
        return ((dynamic_alpha_end(p) / p.alpha_step).ceil() as u64 + 1).max(1);
    }
    let stress = p
        .stress_alphas
        .iter()
        .filter(|&&a| a <= p.alpha_max)
        .count() as u64;
    stress
        + match p.observe {
            Observe::Full => EQUILIBRIA_FULL + p.stress_onset_ratios.len() as u64,
            Observe::Onset => EQUILIBRIA_ONSET,
        }
}

/// Confinement a dynamic sample is assumed to integrate to, before its
/// onset is known: `1.25 alpha_c` with `alpha_c ~ 30` (the reference
/// ribbons), or the largest stress confinement, capped by `alpha_max`.
pub fn dynamic_alpha_end(p: &SampleParams) -> f64 {
    let stress = p.stress_alphas.iter().copied().fold(0.0, f64::max);
    p.alpha_max.min(37.5f64.max(stress))
}

/// Overall-bar units per job (a job's progress in thousandths).
const UNITS: u64 = 1000;

/// Thousandths of a job done after storing step `step` (steps count from 0),
/// capped below a whole job: only the completion counts the job as done.
fn job_units(step: usize, expected: u64) -> u64 {
    ((step as u64 + 1) * UNITS / expected.max(1)).min(UNITS - 1)
}

/// The ETA shown on the overall bar: `unknown` until this run has done at
/// least 1 % of the work (or a whole job) and has been going 3 s; then the
/// remaining work at the rate of this run's own progress. `credited` is the
/// part of `pos` restored from checkpoints, not done by this run.
pub fn eta_text(pos: u64, len: u64, credited: u64, elapsed: Duration) -> String {
    let worked = pos.saturating_sub(credited);
    let enough = worked > 0 && (worked * 100 >= len || worked >= UNITS);
    if !enough || elapsed < Duration::from_secs(3) {
        return "unknown".to_string();
    }
    let left = len.saturating_sub(pos) as f64;
    let secs = elapsed.as_secs_f64() * left / worked as f64;
    HumanDuration(Duration::from_secs_f64(secs)).to_string()
}

/// How a run shows its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressMode {
    /// Bars on stderr (a terminal).
    Bars,
    /// One line per finished job on stderr.
    Lines,
    /// Nothing.
    Quiet,
}

impl ProgressMode {
    /// Bars when stderr is a terminal, lines otherwise.
    pub fn auto() -> Self {
        use std::io::IsTerminal;
        if std::io::stderr().is_terminal() {
            ProgressMode::Bars
        } else {
            ProgressMode::Lines
        }
    }
}

/// The overall bar and what its position is made of, shared by the writer
/// (finished jobs) and the workers (their current job's units).
struct Overall {
    bar: ProgressBar,
    total: u64,
    finished: AtomicU64,
    current: Vec<AtomicU64>,
    credited: Arc<AtomicU64>,
}

impl Overall {
    fn refresh(&self) {
        let finished = self.finished.load(Ordering::Relaxed);
        let current: u64 = self.current.iter().map(|c| c.load(Ordering::Relaxed)).sum();
        self.bar
            .set_position((finished * UNITS + current).min(self.total * UNITS));
        self.bar
            .set_message(format!("{finished}/{} jobs", self.total));
    }
}

pub(super) struct Progress {
    mode: ProgressMode,
    multi: Option<MultiProgress>,
    overall: Option<Arc<Overall>>,
    workers: Vec<ProgressBar>,
}

/// One worker's bar (a no-op unless bars are shown).
pub(super) struct WorkerBar(Option<(ProgressBar, Arc<Overall>, usize)>);

fn overall_style(credited: Arc<AtomicU64>) -> ProgressStyle {
    ProgressStyle::with_template(
        "{bar:30.cyan/blue} {msg}  {elapsed_precise} elapsed  ETA {eta_or_unknown}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .with_key(
        "eta_or_unknown",
        move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let text = eta_text(
                s.pos(),
                s.len().unwrap_or(0),
                credited.load(Ordering::Relaxed),
                s.elapsed(),
            );
            let _ = w.write_str(&text);
        },
    )
}

impl Progress {
    pub(super) fn new(mode: ProgressMode, workers: usize, jobs: u64) -> Self {
        if mode != ProgressMode::Bars {
            return Progress {
                mode,
                multi: None,
                overall: None,
                workers: Vec::new(),
            };
        }
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let credited = Arc::new(AtomicU64::new(0));
        let bar = multi.add(ProgressBar::new(jobs * UNITS));
        bar.set_style(overall_style(credited.clone()));
        bar.enable_steady_tick(Duration::from_millis(500));
        let overall = Arc::new(Overall {
            bar,
            total: jobs,
            finished: AtomicU64::new(0),
            current: (0..workers).map(|_| AtomicU64::new(0)).collect(),
            credited,
        });
        overall.refresh();
        let style = ProgressStyle::with_template(
            "{prefix:>9} {bar:20.green/white} {pos:>3}/{len:<3} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        let bars = (0..workers)
            .map(|w| {
                let b = multi.add(ProgressBar::new(1));
                b.set_style(style.clone());
                b.set_prefix(format!("worker {}", w + 1));
                b.set_message("idle");
                b.enable_steady_tick(Duration::from_millis(500));
                b
            })
            .collect();
        Progress {
            mode,
            multi: Some(multi),
            overall: Some(overall),
            workers: bars,
        }
    }

    pub(super) fn worker(&self, w: usize) -> WorkerBar {
        match (self.workers.get(w), &self.overall) {
            (Some(b), Some(o)) => WorkerBar(Some((b.clone(), o.clone(), w))),
            _ => WorkerBar(None),
        }
    }

    /// A line about a job: above the bars, or on stderr, or nowhere.
    pub(super) fn println(&self, line: &str) {
        match (self.mode, &self.multi) {
            (ProgressMode::Bars, Some(m)) => {
                let _ = m.println(line);
            }
            (ProgressMode::Lines, _) => eprintln!("{line}"),
            _ => {}
        }
    }

    /// `n` more jobs finished (done or failed).
    pub(super) fn inc(&self, n: u64) {
        if let Some(o) = &self.overall {
            if n > 0 {
                o.finished.fetch_add(n, Ordering::Relaxed);
                o.refresh();
            }
        }
    }

    pub(super) fn finish(&self) {
        for b in &self.workers {
            b.finish_and_clear();
        }
        if let Some(o) = &self.overall {
            o.bar.finish_and_clear();
        }
    }
}

impl WorkerBar {
    /// A job starts, with `restored` steps already stored by an earlier run.
    pub(super) fn start(&self, job: &str, p: &SampleParams, restored: usize) {
        if let Some((b, o, w)) = &self.0 {
            let expected = expected_equilibria(p);
            b.set_length(expected);
            b.set_position(restored as u64);
            b.set_message(format!("{job}  setting up"));
            let units = if restored > 0 {
                job_units(restored - 1, expected)
            } else {
                0
            };
            o.credited.fetch_add(units, Ordering::Relaxed);
            o.current[*w].store(units, Ordering::Relaxed);
            o.refresh();
        }
    }

    /// Step `step` (counted from 0) is stored.
    pub(super) fn step(&self, job: &str, step: usize, alpha: f64, branch: &str) {
        if let Some((b, o, w)) = &self.0 {
            let expected = b.length().unwrap_or(1);
            b.set_position((step as u64 + 1).min(expected));
            b.set_message(format!(
                "{job}  step {step:>3}  alpha {alpha:>8.3}  {branch}"
            ));
            o.current[*w].store(job_units(step, expected), Ordering::Relaxed);
            o.refresh();
        }
    }

    pub(super) fn idle(&self) {
        self.clear("idle");
    }

    pub(super) fn done(&self) {
        self.clear("no more jobs");
    }

    fn clear(&self, msg: &'static str) {
        if let Some((b, o, w)) = &self.0 {
            b.set_position(0);
            b.set_message(msg);
            o.current[*w].store(0, Ordering::Relaxed);
            o.refresh();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_is_unknown_until_this_run_has_progressed() {
        let len = 10 * UNITS;
        let long = Duration::from_secs(60);
        // Nothing done, or done only by an earlier run (restored): unknown, not 0 s.
        assert_eq!(eta_text(0, len, 0, long), "unknown");
        assert_eq!(eta_text(3 * UNITS, len, 3 * UNITS, long), "unknown");
        // Too early to extrapolate.
        assert_eq!(
            eta_text(5 * UNITS, len, 0, Duration::from_secs(1)),
            "unknown"
        );
        // Half the work of this run in 60 s: 60 s more.
        assert_eq!(
            eta_text(5 * UNITS, len, 0, long),
            HumanDuration(Duration::from_secs(60)).to_string()
        );
        // A quarter done by this run, a quarter restored: the rate is this run's.
        assert_eq!(
            eta_text(5 * UNITS, len, 5 * UNITS / 2, long),
            HumanDuration(Duration::from_secs(120)).to_string()
        );
    }

    #[test]
    fn a_job_moves_with_its_steps_and_only_completion_finishes_it() {
        assert_eq!(job_units(0, 55), 18);
        assert_eq!(job_units(26, 54), 500);
        assert_eq!(job_units(54, 55), UNITS - 1);
        assert_eq!(job_units(90, 55), UNITS - 1);
        assert_eq!(job_units(3, 0), UNITS - 1);
    }

    #[test]
    fn expected_equilibria_follow_the_protocol() {
        let mut p = SampleParams::default();
        // The default stress confinements: 30, 40, 50, 60.
        assert_eq!(expected_equilibria(&p), 4 + EQUILIBRIA_FULL);
        p.alpha_max = 45.0;
        assert_eq!(expected_equilibria(&p), 2 + EQUILIBRIA_FULL);
        p.alpha_max = 150.0;
        p.stress_onset_ratios = vec![1.1, 1.25];
        assert_eq!(expected_equilibria(&p), 4 + 2 + EQUILIBRIA_FULL);
        p.observe = Observe::Onset;
        assert_eq!(expected_equilibria(&p), 4 + EQUILIBRIA_ONSET);
        p.stress_onset_ratios.clear();
        p.method = crate::experiment::Method::Implicit;
        p.alpha_step = 2.5;
        p.stress_alphas = vec![30.0];
        // To alpha 37.5 in steps of 2.5: 15 steps after the untwisted state.
        assert_eq!(expected_equilibria(&p), 16);
        p.alpha_max = 20.0;
        assert_eq!(expected_equilibria(&p), 9);
    }
}
