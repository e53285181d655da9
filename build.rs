//! Records the git commit of the build for `ribbon --version` and for the
//! provenance of every attempt (`attempts.git_commit`).
//!
//! Sets `RIBBON_VERSION` (always: `0.1.0 (commit 1a2b3c4d5e6f)`, or
//! `0.1.0 (commit unknown)` when the source is not a git checkout, e.g. a
//! tarball or a copy without `.git`) and `RIBBON_GIT_COMMIT` (only when the
//! commit is known). A `RIBBON_GIT_COMMIT` set in the environment wins, so a
//! build from an exported tree can still name its commit.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=RIBBON_GIT_COMMIT");
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let commit = std::env::var("RIBBON_GIT_COMMIT")
        .ok()
        .filter(|c| !c.trim().is_empty())
        .or_else(|| git_commit(&manifest));
    let version = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    match &commit {
        Some(c) => {
            println!("cargo:rustc-env=RIBBON_GIT_COMMIT={c}");
            println!("cargo:rustc-env=RIBBON_VERSION={version} (commit {c})");
        }
        None => println!("cargo:rustc-env=RIBBON_VERSION={version} (commit unknown)"),
    }
}

/// Output of `git ARGS` run in `dir`, trimmed; `None` if git is missing or fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8(out.stdout).ok()?.trim().to_string())
}

/// The commit checked out in `dir`, if `dir` is the top of a git work tree
/// (not merely inside someone else's repository), first 12 hex digits.
/// Asks cargo to rerun this script when `HEAD` or the branch it names moves.
fn git_commit(dir: &Path) -> Option<String> {
    let top = PathBuf::from(git(dir, &["rev-parse", "--show-toplevel"])?);
    if top.canonicalize().ok()? != dir.canonicalize().ok()? {
        return None;
    }
    let watch = |p: &str| {
        if let Some(path) = git(dir, &["rev-parse", "--git-path", p]) {
            let path = dir.join(path);
            if path.exists() {
                println!("cargo:rerun-if-changed={}", path.display());
            }
        }
    };
    watch("HEAD");
    watch("packed-refs");
    if let Some(branch) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
        watch(&branch);
    }
    let hash = git(dir, &["rev-parse", "HEAD"])?;
    let short: String = hash.chars().take(12).collect();
    (short.len() == 12 && short.chars().all(|c| c.is_ascii_hexdigit())).then_some(short)
}
