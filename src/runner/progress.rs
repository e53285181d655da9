//! Progress of a run: indicatif bars on a terminal (an overall bar with ETA,
//! one line per worker with its job and current `alpha`), one line per
//! finished job otherwise, or nothing.

use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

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

pub(super) struct Progress {
    mode: ProgressMode,
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    workers: Vec<ProgressBar>,
}

/// One worker's line (a no-op unless bars are shown).
pub(super) struct WorkerBar(Option<ProgressBar>);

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
        let overall = multi.add(ProgressBar::new(jobs));
        overall.set_style(
            ProgressStyle::with_template(
                "{bar:30.cyan/blue} {pos}/{len} jobs  {elapsed_precise} elapsed  ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        overall.enable_steady_tick(Duration::from_millis(500));
        let style = ProgressStyle::with_template("{prefix:>9} {spinner} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner());
        let bars = (0..workers)
            .map(|w| {
                let b = multi.add(ProgressBar::new_spinner());
                b.set_style(style.clone());
                b.set_prefix(format!("worker {}", w + 1));
                b.set_message("idle");
                b.enable_steady_tick(Duration::from_millis(200));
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
        WorkerBar(self.workers.get(w).cloned())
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

    pub(super) fn inc(&self, n: u64) {
        if let Some(b) = &self.overall {
            if n > 0 {
                b.inc(n);
            }
        }
    }

    pub(super) fn finish(&self) {
        for b in &self.workers {
            b.finish_and_clear();
        }
        if let Some(b) = &self.overall {
            b.finish_and_clear();
        }
    }
}

impl WorkerBar {
    pub(super) fn start(&self, job: &str) {
        if let Some(b) = &self.0 {
            b.set_message(format!("{job}  setting up"));
        }
    }

    pub(super) fn step(&self, job: &str, step: usize, alpha: f64, branch: &str) {
        if let Some(b) = &self.0 {
            b.set_message(format!(
                "{job}  step {step:>3}  alpha {alpha:>8.3}  {branch}"
            ));
        }
    }

    pub(super) fn idle(&self) {
        if let Some(b) = &self.0 {
            b.set_message("idle");
        }
    }

    pub(super) fn done(&self) {
        if let Some(b) = &self.0 {
            b.set_message("no more jobs");
        }
    }
}
