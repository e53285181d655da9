//! Observables measured on a configuration: the longitudinal stress profile.

use crate::mechanics::cst::{green_strain, PlaneStress, TriangleRest};
use crate::mechanics::ribbon::Ribbon;

/// `<sigma_yy(x)>_y` over the middle third of the length, in bins of `x`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressProfile {
    /// Bin centres `x / W`.
    pub x: Vec<f64>,
    /// Bin half-width `/ W`.
    pub half_width: f64,
    /// Area-weighted mean longitudinal stress in each bin, in units of `E h`.
    pub sigma_yy: Vec<f64>,
}

/// Largest number of stress bins across the width (odd, so one bin is centred on `x = 0`).
pub const STRESS_BINS: usize = 21;

/// Bins for a mesh: at most `STRESS_BINS`, and no narrower than the node
/// spacing (so no bin is empty on coarse meshes); odd, at least 5.
pub fn bins_for(mesh_width: f64, spacing: f64) -> usize {
    let fit = (mesh_width / spacing).floor() as usize;
    let odd = if fit % 2 == 0 {
        fit.saturating_sub(1)
    } else {
        fit
    };
    odd.clamp(5, STRESS_BINS)
}

/// Centreline stress `<sigma_yy(0)>_y`: the intercept `a` of an area-weighted
/// least-squares fit `a + b x^2` to the triangles of the middle third with
/// `|x| < max(W/10, 2.5 spacing)`. The profile is even in `x` and smooth at
/// the centre (helicoid and wrinkled alike), and the fit does not depend on
/// where triangle centroids fall relative to a central bin.
pub fn centreline_stress(ribbon: &Ribbon, q: &[f64]) -> f64 {
    centreline_stress_of(ribbon, &triangle_stresses(ribbon, q))
}

/// [`centreline_stress`] from triangle stresses already computed with
/// [`triangle_stresses`] (a step records both the profile and the
/// centreline value, and the stresses are the expensive part).
pub fn centreline_stress_of(ribbon: &Ribbon, triangles: &[TriangleStress]) -> f64 {
    let third = ribbon.length() / 6.0;
    let window = (0.1 * ribbon.mesh.width).max(2.5 * ribbon.mesh.spacing);
    // Normal equations of the weighted fit in (1, x^2).
    let (mut s0, mut s1, mut s2, mut t0, mut t1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(c, a, s) in triangles {
        if c[1].abs() < third && c[0].abs() < window {
            let u = c[0] * c[0];
            s0 += a;
            s1 += a * u;
            s2 += a * u * u;
            t0 += a * s;
            t1 += a * s * u;
        }
    }
    let det = s0 * s2 - s1 * s1;
    if det.abs() <= 1e-14 * s0 * s2 {
        t0 / s0
    } else {
        (t0 * s2 - t1 * s1) / det
    }
}

/// A triangle's reference centroid `(x, y)`, its reference area and its
/// longitudinal stress `S_yy` (see [`triangle_stresses`]).
pub type TriangleStress = ([f64; 2], f64, f64);

/// Longitudinal stress of every triangle, with its reference centroid and
/// area: from the deformation gradient `F` with the continuum plane-stress
/// law (`E`, `nu` of the material, whatever the stretching model), the `yy`
/// component of the second Piola–Kirchhoff stress `S` (the material frame).
/// `S = Y G` with the Green strain `G` is exactly the constitutive
/// assumption of the helicoid theory (strain small, rotations not); the
/// nominal stress differs by a factor `1 + strain` (under uniaxial tension
/// `S_yy = T / (1 + T)`).
pub fn triangle_stresses(ribbon: &Ribbon, q: &[f64]) -> Vec<TriangleStress> {
    let mesh = &ribbon.mesh;
    let x = ribbon.model.positions(q);
    let law = PlaneStress::new(1.0, ribbon.elasticity.poisson);
    mesh.triangles
        .iter()
        .map(|t| {
            let p = [mesh.nodes[t[0]], mesh.nodes[t[1]], mesh.nodes[t[2]]];
            let c = [
                (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                (p[0][1] + p[1][1] + p[2][1]) / 3.0,
            ];
            let rest = TriangleRest::new(p);
            let f = rest.deformation_gradient([&x[t[0]], &x[t[1]], &x[t[2]]]);
            let s = law.stress(&green_strain(&f));
            (c, rest.area, s[(1, 1)])
        })
        .collect()
}

/// Area-weighted bin averages of `value(centroid, stress)` over triangles of
/// the middle third `|y| < L/6` of the free length, in `bins` bins of `x`.
pub fn binned(
    ribbon: &Ribbon,
    q: &[f64],
    bins: usize,
    value: impl Fn([f64; 2], f64) -> f64,
) -> StressProfile {
    binned_of(ribbon, &triangle_stresses(ribbon, q), bins, value)
}

/// [`binned`] from triangle stresses already computed.
pub fn binned_of(
    ribbon: &Ribbon,
    triangles: &[TriangleStress],
    bins: usize,
    value: impl Fn([f64; 2], f64) -> f64,
) -> StressProfile {
    binned_within(ribbon, triangles, bins, ribbon.length() / 6.0, value)
}

/// [`binned_of`] over the triangles with `|y| < half_length` (reference
/// centroids) instead of the middle third.
pub fn binned_within(
    ribbon: &Ribbon,
    triangles: &[TriangleStress],
    bins: usize,
    half_length: f64,
    value: impl Fn([f64; 2], f64) -> f64,
) -> StressProfile {
    assert!(bins % 2 == 1, "stress bins must be odd");
    let w = ribbon.mesh.width;
    let dx = w / bins as f64;
    let mut sum = vec![0.0; bins];
    let mut area = vec![0.0; bins];
    for &(c, a, s) in triangles {
        if c[1].abs() >= half_length {
            continue;
        }
        let b = (((c[0] + 0.5 * w) / dx).floor().max(0.0) as usize).min(bins - 1);
        sum[b] += value(c, s) * a;
        area[b] += a;
    }
    StressProfile {
        x: (0..bins)
            .map(|b| -0.5 * w + (b as f64 + 0.5) * dx)
            .collect(),
        half_width: 0.5 * dx,
        sigma_yy: sum
            .iter()
            .zip(&area)
            .map(|(s, a)| if *a > 0.0 { s / a } else { f64::NAN })
            .collect(),
    }
}

/// The stress profile `<sigma_yy(x)>_y` (see `triangle_stresses`), averaged by
/// area over triangles whose reference centroid lies in the middle third
/// `|y| < L/6` of the free length.
pub fn stress_profile(ribbon: &Ribbon, q: &[f64], bins: usize) -> StressProfile {
    binned(ribbon, q, bins, |_, s| s)
}

/// [`stress_profile`] from triangle stresses already computed.
pub fn stress_profile_of(
    ribbon: &Ribbon,
    triangles: &[TriangleStress],
    bins: usize,
) -> StressProfile {
    binned_of(ribbon, triangles, bins, |_, s| s)
}

/// The helicoid's longitudinal stress at `x / W` (units of `T`):
/// `1 + (alpha/2) ((x/W)^2 - 1/12)`.
pub fn helicoid_stress_over_t(alpha: f64, x: f64) -> f64 {
    1.0 + 0.5 * alpha * (x * x - 1.0 / 12.0)
}
