//! Helpers shared by the end-to-end tests of the `ribbon` binary (each test
//! file is its own crate and uses a different subset, hence the allow).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `ribbon` binary Cargo built for these tests. A plain
/// `std::process::Command`, so tests can also spawn it and signal it.
pub fn ribbon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ribbon"))
}

/// The repository's `sweeps/` directory.
pub fn sweeps() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps")
}

/// Four quick jobs (one onset below alpha = 40 on these coarse meshes),
/// shared by the runner and SLURM tests.
pub const SMALL: &str = r#"campaign = "small"
[fixed]
nodes = 400
alpha_max = 40
alpha_step = 5
stress_alphas = [30]
[grid]
h_over_w = { values = [0.01, 0.02] }
width = 0.0254
tension = { values = [0.004, 0.016] }
"#;

/// Exit status and output of one finished run.
pub struct Out {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Run `ribbon ARGS` in `dir` to completion (exit code -1 if killed by a signal).
pub fn run(args: &[&str], dir: &Path) -> Out {
    let out = ribbon().args(args).current_dir(dir).output().unwrap();
    Out {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8(out.stdout).unwrap(),
        stderr: String::from_utf8(out.stderr).unwrap(),
    }
}

/// Whether `program` is a file in one of `PATH`'s folders (for tests that
/// need an outside tool: chromium, sbatch).
pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
}

/// Three jobs of a few seconds each (1 500 nodes, to `alpha = 36`) in a
/// campaign `campaign`: long enough that a test can look at a live run.
pub fn three_quick_jobs(campaign: &str) -> String {
    format!(
        r#"campaign = "{campaign}"
[fixed]
nodes = 1500
alpha_max = 36
alpha_step = 3
stress_alphas = [30]
[grid]
h_over_w = 0.01
width = 0.0254
tension = {{ values = [0.003, 0.006, 0.008] }}
"#
    )
}

/// Write a sweep file `dir/name` and return its path.
pub fn write_sweep(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
