//! Linear stability analysis of the infinite helicoid: the onset without a
//! two-dimensional mesh.
//!
//! When the question is only "at which confinement does the helicoid first
//! wrinkle, and with which wavelength", a ribbon that is long compared with
//! its width (`L/W = 18` in the reference campaign, some 30 wavelengths)
//! answers it as an infinite strip: the perturbation is Fourier along `y`
//! and one-dimensional across `x`. This module solves that problem to a
//! relative `1e-6` in milliseconds, where the triangulated sample takes a
//! minute; it is the continuum reference the mesh converges to and the
//! onset of `method = "continuum"` jobs (`experiment::continuum`).
//!
//! # Model (scaled units: lengths in `W`, forces in `E h W`)
//!
//! Shallow-shell (Donnell) perturbation of the helicoid of twist rate
//! `tau = eta` per unit width, pre-stressed by
//! `sigma_yy(x) = T (1 + alpha/2 (x^2 - 1/12))` (PHYSICS.md) and by the
//! transverse stress the curved fibres press inwards,
//! `sigma_xx(x) = -tau^2 int_x^{1/2} sigma_yy(s) s ds` (second order in
//! `eta`, kept because it drives the transverse buckling). The normal
//! deflection `zeta = Z(x) sin ky` bends (`B`, Kirchhoff plate with Poisson
//! ratio `nu`) and, through the helicoid's twist curvature `b_xy = tau`,
//! shears the mid-surface: `2 eps_xy = u_x,y + u_y,x - 2 tau zeta`. The
//! in-plane displacements `u_x = U cos ky`, `u_y = V sin ky` relax
//! (minimised out exactly: a Schur complement). Edges `x = +-1/2` are free;
//! their conditions are natural in the energy form used here.
//!
//! Averaged over `y`, the second variation is a quadratic form in the
//! nodal values of `Z`, `Q(alpha) = A_0 + alpha A_1 + alpha^2 A_2`: `A_0`
//! is bending plus tension (positive definite); the compressive part of
//! `sigma_yy` and the membrane coupling (`tau^2 = alpha T`) are linear in
//! `alpha`; `sigma_xx` adds to both `A_1` and `A_2`. At a fixed `k`,
//! `alpha(k)` is the smallest confinement at which `Q` stops being positive
//! definite (bisection on a Cholesky factorisation). The onset is the
//! minimum of `alpha(k)` over `k` (a log-spaced scan from the longest wave
//! the ribbon holds, `L`, then golden-section refinement); a minimum at `L`
//! itself means the strip buckles across its width (`transverse`). The
//! transverse pre-stress moves the longitudinal onset by 0.3 % at h/W 0.005,
//! T 0.002 (36.018 with it, 36.114 without, measured).
//!
//! # Discretisation
//!
//! `Z`, `U` and `V` are cubic Hermite on a uniform grid of `elements`
//! elements across the width (value and slope per node; `Z` must be `C^1`
//! for its curvature), integrated with 5-point Gauss–Legendre (exact for
//! every product here but the `x^4` weight of `sigma_xx`).

use nalgebra::{DMatrix, DVector};

/// What the analysis is asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripSpec {
    /// Thickness ratio `h/W`.
    pub h_over_w: f64,
    /// Tensional strain `T = F / (E h W)`.
    pub tension: f64,
    /// Poisson ratio.
    pub poisson: f64,
    /// Free length over width `L/W`: only sets the longest wavelength the
    /// scan tries (`L`) and the unit of `lambda/L`.
    pub aspect: f64,
}

impl StripSpec {
    /// Refuse parameters outside their physical ranges.
    pub fn validate(&self) -> Result<(), LsaError> {
        let invalid = |field, message| Err(LsaError::Invalid { field, message });
        if !(self.h_over_w > 0.0 && self.h_over_w < 1.0) {
            return invalid("h_over_w", format!("h/W = {} not in (0, 1)", self.h_over_w));
        }
        if !(self.tension > 0.0 && self.tension < 1.0) {
            return invalid("tension", format!("T = {} not in (0, 1)", self.tension));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return invalid("poisson", format!("nu = {} not in (-1, 0.5)", self.poisson));
        }
        if self.aspect.is_nan() || self.aspect <= 1.0 {
            return invalid("aspect", format!("L/W = {} not above 1", self.aspect));
        }
        Ok(())
    }

    /// Bending modulus in scaled units, `(h/W)^2 / (12 (1 - nu^2))`.
    pub fn bending_modulus(&self) -> f64 {
        self.h_over_w.powi(2) / (12.0 * (1.0 - self.poisson.powi(2)))
    }
}

/// Discretisation and search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LsaSettings {
    /// Hermite elements across the width.
    pub elements: usize,
    /// Log-spaced wavenumbers of the coarse scan.
    pub scan_points: usize,
    /// Shortest wavelength scanned, in widths (the longest is `L`).
    pub shortest_wavelength: f64,
    /// Relative tolerance on `k` of the golden-section refinement.
    pub k_tolerance: f64,
    /// Keep the transverse pre-stress `sigma_xx`.
    pub transverse_prestress: bool,
}

impl Default for LsaSettings {
    fn default() -> Self {
        Self {
            // Converged to 3e-6 relative in alpha_c at h/W = 1e-4 (measured
            // against 64 and 128 elements), the narrowest mode of interest.
            elements: 32,
            scan_points: 32,
            shortest_wavelength: 0.01,
            // In ln k; alpha(k) is quadratic at its minimum, so alpha_c is
            // then known to ~1e-10.
            k_tolerance: 1e-5,
            transverse_prestress: true,
        }
    }
}

impl LsaSettings {
    /// Set the number of elements across the width.
    pub fn elements(mut self, n: usize) -> Self {
        self.elements = n;
        self
    }
    /// Switch the transverse pre-stress on or off.
    pub fn transverse_prestress(mut self, on: bool) -> Self {
        self.transverse_prestress = on;
        self
    }
}

/// The largest `|x|` (in `W`) where `|Z|`, sampled at equally spaced nodes
/// from `x = -1/2` to `1/2` with unit maximum, is at least 1/2: the outermost
/// half-maximum crossing, linearly interpolated between nodes (so it varies
/// smoothly with the parameters rather than in steps of the grid).
fn half_max_extent(mode: &[f64]) -> f64 {
    let h = 1.0 / (mode.len() - 1) as f64;
    let x = |i: usize| -0.5 + i as f64 * h;
    let mut extent: f64 = 0.0;
    for (i, v) in mode.iter().enumerate() {
        if v.abs() < 0.5 {
            continue;
        }
        // Walk outwards (away from the centre) to the crossing, if any.
        let out = if x(i) < 0.0 {
            i.checked_sub(1)
        } else {
            Some(i + 1)
        };
        let reach = match out.and_then(|j| mode.get(j).map(|w| (j, w.abs()))) {
            Some((j, w)) if w < 0.5 => {
                let f = (v.abs() - 0.5) / (v.abs() - w);
                x(i).abs() + f * (x(j).abs() - x(i).abs())
            }
            _ => x(i).abs(),
        };
        extent = extent.max(reach);
    }
    extent
}

/// The onset found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LsaOnset {
    /// Critical confinement `alpha_c = eta_c^2 / T`.
    pub alpha_c: f64,
    /// Critical wavenumber `k W`.
    pub k: f64,
    /// Critical wavelength in widths, `2 pi / k`.
    pub wavelength_over_w: f64,
    /// Half-width (in `W`) of the critical mode: the largest `|x|` where
    /// `|Z|` is at least half its maximum.
    pub half_width: f64,
    /// The critical mode `Z` at the grid nodes (`x` from -1/2 to 1/2), unit maximum.
    pub mode: Vec<f64>,
    /// Critical wavelength over the free length, `lambda / L`.
    pub lambda_over_l: f64,
    /// `longitudinal` (a minimum of `alpha(k)` inside the scan) or
    /// `transverse` (the minimum at the longest wave the ribbon holds: the
    /// strip buckles across its width before it wrinkles; `alpha_c` and the
    /// wavelength are then those of that longest wave).
    pub phase: &'static str,
    /// Evaluations of `alpha(k)` the search took.
    pub evaluations: usize,
}

/// Errors of the analysis.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LsaError {
    /// A parameter out of its range; `field` names the [`StripSpec`] field
    /// (or `elements` for the settings), so callers can name their flag.
    #[error("invalid {field}: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
    #[error("the stiffness A_0 is not positive definite at k = {k}")]
    NotPositive { k: f64 },
    #[error("no instability: the helicoid is stable for every alpha at every scanned k")]
    Stable,
    #[error("the minimum of alpha(k) sits at the shortest wavelength scanned (k = {k}); lower shortest_wavelength")]
    EdgeOfScan { k: f64 },
}

const GAUSS5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Cubic Hermite shape functions on an element of length `h` at local
/// `s in [0, 1]`: values, first and second `x`-derivatives of the four
/// functions (value at left, slope at left, value at right, slope at right).
fn hermite(s: f64, h: f64) -> [[f64; 4]; 3] {
    let (s2, s3) = (s * s, s * s * s);
    let n = [
        1.0 - 3.0 * s2 + 2.0 * s3,
        h * (s - 2.0 * s2 + s3),
        3.0 * s2 - 2.0 * s3,
        h * (-s2 + s3),
    ];
    let d = [
        (-6.0 * s + 6.0 * s2) / h,
        1.0 - 4.0 * s + 3.0 * s2,
        (6.0 * s - 6.0 * s2) / h,
        -2.0 * s + 3.0 * s2,
    ];
    let dd = [
        (-6.0 + 12.0 * s) / (h * h),
        (-4.0 + 6.0 * s) / h,
        (6.0 - 12.0 * s) / (h * h),
        (-2.0 + 6.0 * s) / h,
    ];
    [n, d, dd]
}

/// The quadratic form at one `k`, `Q(alpha) = a0 + alpha a1 + alpha^2 a2`.
struct Forms {
    /// Bending + tension: positive definite.
    a0: DMatrix<f64>,
    /// Per unit alpha: the compressive part of `sigma_yy`, the membrane
    /// coupling (`tau^2 = alpha T`) and the first-order transverse pre-stress.
    a1: DMatrix<f64>,
    /// Per unit alpha^2: the second-order transverse pre-stress.
    a2: DMatrix<f64>,
}

impl Forms {
    fn at(&self, alpha: f64) -> DMatrix<f64> {
        &self.a0 + &self.a1 * alpha + &self.a2 * (alpha * alpha)
    }
}

/// Assemble the forms at wavenumber `k`. `sigma_xx = alpha X1(x) + alpha^2
/// X2(x)` with `X1 = -T^2 (1/4 - x^2) / 2` and `X2 = T^2 [(1/4 - x^2)/48 -
/// (1/16 - x^4)/8]` (the integral of `tau^2 sigma_yy s` with `tau^2 = alpha T`).
fn assemble(spec: &StripSpec, k: f64, elements: usize, transverse: bool) -> Forms {
    let n_nodes = elements + 1;
    let nz = 2 * n_nodes;
    let h = 1.0 / elements as f64;
    let b = spec.bending_modulus();
    let nu = spec.poisson;
    let t = spec.tension;
    let mut a0 = DMatrix::<f64>::zeros(nz, nz);
    let mut a1 = DMatrix::<f64>::zeros(nz, nz);
    let mut a2 = DMatrix::<f64>::zeros(nz, nz);
    // Membrane blocks with tau = 1: [U V] x [U V], [U V] x Z, Z x Z.
    let mut muu = DMatrix::<f64>::zeros(2 * nz, 2 * nz);
    let mut muz = DMatrix::<f64>::zeros(2 * nz, nz);
    let mut mzz = DMatrix::<f64>::zeros(nz, nz);
    let membrane = 1.0 / (4.0 * (1.0 - nu * nu));
    let on = if transverse { 1.0 } else { 0.0 };
    for e in 0..elements {
        let x0 = -0.5 + e as f64 * h;
        let dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3];
        for &(g, w) in &GAUSS5 {
            let s = 0.5 * (1.0 + g);
            let x = x0 + s * h;
            let wt = 0.5 * w * h;
            let [nv, d1, d2] = hermite(s, h);
            let x1 = -on * t * t * (0.25 - x * x) / 2.0;
            let x2 = on * t * t * ((0.25 - x * x) / 48.0 - (1.0 / 16.0 - x.powi(4)) / 8.0);
            for i in 0..4 {
                for j in 0..4 {
                    let (zi, zj) = (dofs[i], dofs[j]);
                    // Bending, y-averaged: B/4 [(Z'' - k^2 Z)^2 + 2 (1 - nu) k^2 (Z Z'' + Z'^2)].
                    let lap_i = d2[i] - k * k * nv[i];
                    let lap_j = d2[j] - k * k * nv[j];
                    let bend = b / 4.0
                        * (lap_i * lap_j
                            + (1.0 - nu)
                                * k
                                * k
                                * (nv[i] * d2[j] + d2[i] * nv[j] + 2.0 * d1[i] * d1[j]));
                    // Pre-stress: 1/4 (sigma_yy k^2 Z^2 + sigma_xx Z'^2).
                    a0[(zi, zj)] += wt * (bend + 0.25 * t * k * k * nv[i] * nv[j]);
                    a1[(zi, zj)] += wt
                        * 0.25
                        * (t * k * k * 0.5 * (x * x - 1.0 / 12.0) * nv[i] * nv[j]
                            + x1 * d1[i] * d1[j]);
                    a2[(zi, zj)] += wt * 0.25 * x2 * d1[i] * d1[j];
                    // Membrane, y-averaged, with eps_xx = U', eps_yy = k V,
                    // gamma = V' - k U - 2 Z (tau = 1):
                    // 1/(4 (1 - nu^2)) [(U' + k V)^2 - 2 (1 - nu) k U' V + (1 - nu) gamma^2 / 2].
                    let (ui, uj, vi, vj) = (zi, zj, nz + zi, nz + zj);
                    // Strain components per unit dof: (eps_xx, eps_yy, gamma).
                    let eu = |a: usize| [d1[a], 0.0, -k * nv[a]];
                    let ev = |a: usize| [0.0, k * nv[a], d1[a]];
                    let ez = |a: usize| [0.0, 0.0, -2.0 * nv[a]];
                    let form = |p: [f64; 3], q: [f64; 3]| {
                        membrane
                            * ((p[0] + p[1]) * (q[0] + q[1])
                                - (1.0 - nu) * (p[0] * q[1] + p[1] * q[0])
                                + 0.5 * (1.0 - nu) * p[2] * q[2])
                    };
                    muu[(ui, uj)] += wt * form(eu(i), eu(j));
                    muu[(ui, vj)] += wt * form(eu(i), ev(j));
                    muu[(vi, uj)] += wt * form(ev(i), eu(j));
                    muu[(vi, vj)] += wt * form(ev(i), ev(j));
                    muz[(ui, zj)] += wt * form(eu(i), ez(j));
                    muz[(vi, zj)] += wt * form(ev(i), ez(j));
                    mzz[(zi, zj)] += wt * form(ez(i), ez(j));
                }
            }
        }
    }
    // Relax the in-plane field: S = Mzz - Muz^T Muu^-1 Muz (tau = 1), then
    // the membrane energy is tau^2 S = alpha T S.
    let chol = muu
        .cholesky()
        .expect("the membrane block is positive definite for k > 0");
    let relaxed = chol.solve(&muz);
    let s = mzz - muz.transpose() * relaxed;
    a1 += s * t;
    Forms { a0, a1, a2 }
}

/// Largest confinement searched for an instability at one `k`.
const ALPHA_CEILING: f64 = 1e4;

/// `alpha(k)`: the smallest positive `alpha` at which `Q(alpha)` stops
/// being positive definite, `None` below [`ALPHA_CEILING`].
///
/// Found by bracketing (doubling from 8) and bisection on the success of a
/// Cholesky factorisation, to a relative `1e-12`: robust whatever the
/// `alpha`-dependence, and cheap on a `2 (elements + 1)` square matrix.
/// The mode is left to [`critical_mode`], at the minimum only: the scan
/// and the refinement need the values alone, and an eigen-decomposition per
/// evaluation cost as much as the bisection.
fn critical_alpha(
    spec: &StripSpec,
    k: f64,
    settings: &LsaSettings,
) -> Result<Option<f64>, LsaError> {
    let f = assemble(spec, k, settings.elements, settings.transverse_prestress);
    let stable = |alpha: f64| f.at(alpha).cholesky().is_some();
    if !stable(0.0) {
        return Err(LsaError::NotPositive { k });
    }
    let (mut lo, mut hi) = (0.0, 8.0);
    while stable(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > ALPHA_CEILING {
            return Ok(None);
        }
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(0.5 * (lo + hi)))
}

/// The mode at `(k, alpha)`: the eigenvector of the eigenvalue of
/// `Q(alpha)` nearest zero.
fn critical_mode(spec: &StripSpec, k: f64, alpha: f64, settings: &LsaSettings) -> DVector<f64> {
    let f = assemble(spec, k, settings.elements, settings.transverse_prestress);
    let eig = f.at(alpha).symmetric_eigen();
    let imin = (0..eig.eigenvalues.len())
        .min_by(|&a, &b| {
            eig.eigenvalues[a]
                .abs()
                .total_cmp(&eig.eigenvalues[b].abs())
        })
        .expect("nonempty");
    eig.eigenvectors.column(imin).into_owned()
}

/// The onset of the infinite strip: the minimum over `k` of `alpha(k)`.
pub fn onset(spec: &StripSpec, settings: &LsaSettings) -> Result<LsaOnset, LsaError> {
    spec.validate()?;
    if settings.elements < 4 || settings.scan_points < 3 {
        return Err(LsaError::Invalid {
            field: "elements",
            message: "at least 4 elements and 3 scan points".into(),
        });
    }
    let tau = 2.0 * std::f64::consts::PI;
    let (k_lo, k_hi) = (tau / spec.aspect, tau / settings.shortest_wavelength);
    let mut evaluations = 0;
    let mut eval = |k: f64| -> Result<f64, LsaError> {
        evaluations += 1;
        Ok(critical_alpha(spec, k, settings)?.unwrap_or(f64::INFINITY))
    };
    let ks: Vec<f64> = (0..settings.scan_points)
        .map(|i| k_lo * (k_hi / k_lo).powf(i as f64 / (settings.scan_points - 1) as f64))
        .collect();
    let mut values = Vec::with_capacity(ks.len());
    for &k in &ks {
        values.push(eval(k)?);
    }
    let best = (0..ks.len())
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .expect("nonempty scan");
    if !values[best].is_finite() {
        return Err(LsaError::Stable);
    }
    if best + 1 == ks.len() {
        return Err(LsaError::EdgeOfScan { k: ks[best] });
    }
    let phase = if best == 0 {
        "transverse"
    } else {
        "longitudinal"
    };
    let k = if best == 0 {
        k_lo
    } else {
        golden_minimum(
            ks[best - 1].ln(),
            ks[best + 1].ln(),
            settings.k_tolerance,
            |lk| eval(lk.exp()),
        )?
        .exp()
    };
    let alpha_c = critical_alpha(spec, k, settings)?.ok_or(LsaError::Stable)?;
    evaluations += 1;
    let z = critical_mode(spec, k, alpha_c, settings);
    // Node values are the even entries (odd ones are slopes).
    let mut mode: Vec<f64> = z.iter().step_by(2).copied().collect();
    let peak = mode.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let sign = if mode[mode.len() / 2] < 0.0 {
        -1.0
    } else {
        1.0
    };
    for v in &mut mode {
        *v *= sign / peak;
    }
    let half_width = half_max_extent(&mode);
    Ok(LsaOnset {
        alpha_c,
        k,
        wavelength_over_w: tau / k,
        lambda_over_l: tau / k / spec.aspect,
        phase,
        half_width,
        mode,
        evaluations,
    })
}

/// Golden-section minimum of `f` on `[a, b]` to width `tolerance`.
fn golden_minimum(
    mut a: f64,
    mut b: f64,
    tolerance: f64,
    mut f: impl FnMut(f64) -> Result<f64, LsaError>,
) -> Result<f64, LsaError> {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > tolerance {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = f(d)?;
        }
    }
    Ok(0.5 * (a + b))
}

#[cfg(test)]
mod tests;
