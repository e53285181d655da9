//! The limits of the parameters (node counts, twist steps, mesh jitter)
//! and the checks across parameters that the table's items name (`applies`:
//! where a parameter applies; `rule`: a rule against other parameters).
//! Each check returns the message after the parameter's name.

use super::SampleParams;
use crate::mesh::MeshKind;

/// Largest `mesh_jitter` (fraction of the spacing): beyond about 0.43 two
/// displaced neighbours could fold a triangle over.
pub const MAX_MESH_JITTER: f64 = 0.4;

/// Most twist steps `alpha_max / alpha_step` a sample may take. Every step
/// is an equilibrium that is stored, and the checkpoint carries all of
/// them, so the count bounds time, memory and database size: 10 000 is 130
/// times the reference protocol (75 steps) and about 100 s of equilibria on
/// the coarsest mesh. Beyond it a step such as `1e-300` would allocate a
/// schedule of 10^302 confinements and abort the process.
pub const MAX_TWIST_STEPS: f64 = 10_000.0;

/// Smallest `stress_onset_ratios` multiple: the wrinkled branch's first
/// state lies at `1.01 alpha_c` (a little further when the switch onto the
/// branch needs another kick), and a multiple is recorded only past it.
pub const MIN_STRESS_ONSET_RATIO: f64 = 1.05;

/// Largest node count of a mesh.
pub const MAX_NODES: usize = 2_000_000;

/// Smallest node count of a mesh on any ribbon (the floor of [`min_nodes`]).
pub const MIN_NODES: usize = 50;

/// The coarsest mesh a sample runs on, per mesh kind: `N >= 2 (L/W) A^2 /
/// sqrt(3) + B` nodes, i.e. about `A` nodes across the width (`A` spacings
/// of the equilateral lattice of `N` nodes) plus `B` nodes for the sides of
/// short ribbons. Below it the bending calibration, which measures the
/// hinges whose edges lie more than two spacings from every side, finds
/// none (its constant is NaN) and the first equilibrium fails; at a few
/// nodes across the triangulation fails too. Measured with
/// `cargo run --release --example mesh_floor` (springs and CST, three seeds
/// of the random mesh, `L/W` from 1.2 to 50 in steps of 0.1 node across):
/// the first counts from which every count ran were, random, 64, 85, 122,
/// 175, 349, 699, 971 nodes at `L/W` 3, 4, 6, 9, 18, 36, 50 (4.1 across on
/// long ribbons, 4.3 on short ones), and structured, 55, 78, 117, 210,
/// 303, 584, 1168, 1622 at `L/W` 1.2, 2, 3, 6, 9, 18, 36, 50 (5.3 across, 6.3
/// at 1.2). `(A, B)` puts the floor at or just above each of them.
const MESH_FLOOR: [(MeshKind, f64, f64); 2] = [
    (MeshKind::Random, 4.1, 8.0),
    (MeshKind::Structured, 5.3, 20.0),
];

/// Smallest node count for which a sample on a `kind` mesh of aspect
/// `L/W = aspect` triangulates, calibrates and reaches its first
/// equilibrium (see [`MESH_FLOOR`]); at least [`MIN_NODES`].
pub fn min_nodes(kind: MeshKind, aspect: f64) -> usize {
    let (_, across, sides) = MESH_FLOOR
        .iter()
        .copied()
        .find(|f| f.0 == kind)
        .expect("a floor per mesh kind");
    let n = (2.0 * aspect * across * across / 3f64.sqrt() + sides).ceil();
    if n.is_finite() {
        (n as usize).clamp(MIN_NODES, MAX_NODES)
    } else {
        MAX_NODES
    }
}

/// Nodes across the width of the floor's lattice, for messages.
fn floor_across(kind: MeshKind) -> f64 {
    MESH_FLOOR.iter().find(|f| f.0 == kind).map_or(0.0, |f| f.1)
}

/// `length`'s rule: a ribbon is longer than it is wide.
pub(super) fn length_exceeds_width(p: &SampleParams) -> Result<(), String> {
    if p.length <= p.width {
        return Err(format!(
            "must exceed the width ({} m) for a ribbon, got {} m",
            p.width, p.length
        ));
    }
    Ok(())
}

/// Where the dynamic methods' parameters apply.
pub(super) fn dynamic_only(p: &SampleParams) -> Result<(), String> {
    if !p.method.is_dynamic() {
        return Err("applies only to method \"implicit\" or \"explicit\"".into());
    }
    Ok(())
}

/// Where `probe_alpha` applies.
pub(super) fn probe_only(p: &SampleParams) -> Result<(), String> {
    if p.probe.is_none() {
        return Err("applies only to a probe job (`probe = \"explicit_step\"`)".into());
    }
    Ok(())
}

/// `probe`'s rule: a probe replaces the method.
pub(super) fn probe_is_quasistatic(p: &SampleParams) -> Result<(), String> {
    if p.probe.is_some() && !p.method.is_quasistatic() {
        return Err("a probe runs in place of the method: leave `method` quasistatic".into());
    }
    Ok(())
}

/// `stress_onset_ratios`' rule: only the quasi-static protocol knows its
/// onset before it reaches the confinements past it (a dynamic run finds
/// its amplitude onset as it goes, on a fixed time grid).
pub(super) fn onset_ratios_are_quasistatic(p: &SampleParams) -> Result<(), String> {
    if !p.stress_onset_ratios.is_empty() && !p.method.is_quasistatic() {
        return Err(
            "applies to the quasi-static protocol only: a dynamic run's onset is seen as it happens; use stress_alphas".into(),
        );
    }
    Ok(())
}

/// `nodes`' rule: the node count against the mesh's floor ([`min_nodes`])
/// and [`MAX_NODES`].
pub(super) fn check_nodes(p: &SampleParams) -> Result<(), String> {
    let floor = min_nodes(p.mesh, p.aspect());
    if (floor..=MAX_NODES).contains(&p.nodes) {
        return Ok(());
    }
    let why = if p.nodes < floor {
        let across = floor_across(p.mesh);
        format!(
            ": a coarser {} mesh has fewer than about {across} nodes across the width, too few for the bending calibration (no hinge two spacings from the sides) and the first equilibrium",
            p.mesh
        )
    } else {
        String::new()
    };
    Err(format!(
        "must be between {floor} and {MAX_NODES} for a {} mesh of L/W = {:.2}, got {}{why}",
        p.mesh,
        p.aspect(),
        p.nodes
    ))
}

/// `alpha_step`'s rule, against `alpha_max`: at least one step, at most
/// [`MAX_TWIST_STEPS`].
pub(super) fn check_twist_steps(p: &SampleParams) -> Result<(), String> {
    if p.alpha_step > p.alpha_max {
        return Err(format!(
            "must not exceed alpha_max = {}, got {}: the twist would end after its first step",
            p.alpha_max, p.alpha_step
        ));
    }
    let steps = p.alpha_max / p.alpha_step;
    if steps > MAX_TWIST_STEPS {
        return Err(format!(
            "must be at least alpha_max / {MAX_TWIST_STEPS} = {:?} (at most {MAX_TWIST_STEPS} twist steps, each a stored equilibrium), got {:?}: {steps:.3e} steps",
            p.alpha_max / MAX_TWIST_STEPS,
            p.alpha_step,
        ));
    }
    Ok(())
}
