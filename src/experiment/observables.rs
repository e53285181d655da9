//! Observables measured on a configuration: the longitudinal stress profile.

use crate::mechanics::cst::{green_strain, PlaneStress, TriangleRest};
use crate::mechanics::ribbon::Ribbon;

/// `<sigma_yy(x)>_y` over the middle third of the length, in bins of `x`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StressProfile {
    /// Bin centres `x / W`.
    pub x: Vec<f64>,
    /// Bin half-width `/ W`.
    pub half_width: f64,
    /// Area-weighted mean longitudinal stress in each bin, in units of `E h`.
    pub sigma_yy: Vec<f64>,
}

impl StressProfile {
    /// Centreline stress: the central bin (the bin count is odd).
    pub fn centre(&self) -> f64 {
        self.sigma_yy[self.sigma_yy.len() / 2]
    }
}

/// Number of stress bins across the width (odd, so one bin is centred on `x = 0`).
pub const STRESS_BINS: usize = 21;

/// Stress per triangle from the deformation gradient with the continuum
/// plane-stress law (`E`, `nu` of the material, whatever the stretching
/// model), taken as the `yy` component of the second Piola–Kirchhoff stress,
/// i.e. in the material frame; averaged by area over triangles whose
/// reference centroid lies in the middle third `|y| < L/6` of the free length.
pub fn stress_profile(ribbon: &Ribbon, q: &[f64], bins: usize) -> StressProfile {
    assert!(bins % 2 == 1, "stress bins must be odd");
    let mesh = &ribbon.mesh;
    let x = ribbon.model.positions(q);
    let law = PlaneStress::new(1.0, ribbon.elasticity.poisson);
    let w = mesh.width;
    let dx = w / bins as f64;
    let third = ribbon.length() / 6.0;
    let mut sum = vec![0.0; bins];
    let mut area = vec![0.0; bins];
    for t in &mesh.triangles {
        let p = [mesh.nodes[t[0]], mesh.nodes[t[1]], mesh.nodes[t[2]]];
        let cx = (p[0][0] + p[1][0] + p[2][0]) / 3.0;
        let cy = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
        if cy.abs() >= third {
            continue;
        }
        let rest = TriangleRest::new(p);
        let g = green_strain(&rest.deformation_gradient([&x[t[0]], &x[t[1]], &x[t[2]]]));
        let s = law.stress(&g);
        let b = (((cx + 0.5 * w) / dx).floor() as usize).min(bins - 1);
        sum[b] += s[(1, 1)] * rest.area;
        area[b] += rest.area;
    }
    StressProfile {
        x: (0..bins).map(|b| -0.5 * w + (b as f64 + 0.5) * dx).collect(),
        half_width: 0.5 * dx,
        sigma_yy: sum.iter().zip(&area).map(|(s, a)| if *a > 0.0 { s / a } else { f64::NAN }).collect(),
    }
}

/// The helicoid's longitudinal stress averaged over a bin `[x - hw, x + hw]`
/// (units of `T`): `1 + (alpha/2) (<x^2> - 1/12)` with `<x^2> = x^2 + hw^2/3`.
pub fn helicoid_stress_over_t(alpha: f64, x: f64, half_width: f64) -> f64 {
    1.0 + 0.5 * alpha * (x * x + half_width * half_width / 3.0 - 1.0 / 12.0)
}
