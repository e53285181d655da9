//! Named physics checks (`ribbon validate NAME`), PHYSICS.md "Checks that must hold".
//!
//! Each check returns a [`CheckReport`]: its name, whether it passed, and
//! the figures it measured (JSON), so the CLI, the tests and CI read the same
//! numbers.

use serde_json::Value;

pub mod bend;
pub mod convergence;
pub mod derivatives;
pub mod helicoid;
pub mod stretch;
pub mod thin_limit;

/// The outcome of one check.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckReport {
    /// Check name.
    pub name: String,
    /// Whether every criterion held.
    pub pass: bool,
    /// The criteria, in words.
    pub criteria: String,
    /// Measured figures.
    pub figures: Value,
}

/// Every check's name, in the order `validate all` runs them.
pub const CHECKS: &[&str] = &[
    "derivatives",
    "stretch",
    "bend",
    "helicoid",
    "thin-limit",
    "convergence",
];

/// Run one named check on a mesh of about `nodes` nodes (`None`: the check's default).
pub fn run(name: &str, nodes: Option<usize>) -> Result<CheckReport, String> {
    match name {
        "derivatives" => derivatives::run(nodes.unwrap_or(600)),
        "stretch" => stretch::run(nodes.unwrap_or(11250)),
        "bend" => bend::run(nodes.unwrap_or(11250)),
        "helicoid" => helicoid::run(nodes.unwrap_or(11250)),
        "thin-limit" => thin_limit::run(nodes.unwrap_or(12000)),
        "convergence" => convergence::run(nodes.unwrap_or(3000)),
        other => Err(format!(
            "unknown check `{other}` (expected one of: {}, all)",
            CHECKS.join(", ")
        )),
    }
}

/// The reference ribbon's scaled mesh at `nodes` nodes.
pub fn reference_mesh(
    nodes: usize,
    kind: crate::mesh::MeshKind,
    seed: u64,
) -> Result<crate::mesh::Mesh, String> {
    let p = crate::experiment::SampleParams {
        nodes,
        mesh: kind,
        seed,
        ..Default::default()
    };
    crate::experiment::setup::sample_mesh(&p).map_err(|e| e.to_string())
}
