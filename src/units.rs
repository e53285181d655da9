//! Dimensionless groups and unit scaling: the one place they are defined.
//!
//! Internally lengths are measured in the ribbon width `W` and forces in
//! `E h W`, so the in-plane (2D) stiffness `E h` is 1 and the bending modulus
//! is `(h/W)^2 / (12 (1 - nu^2))`. Energies are then in units of `E h W^2`.

/// Geometric strain of twist, `eta = theta W / L`.
pub fn eta(theta: f64, width: f64, length: f64) -> f64 {
    theta * width / length
}

/// Total end-to-end twist angle that gives confinement `alpha` at tension `t`:
/// `alpha = eta^2 / T`, so `theta = sqrt(alpha T) L / W`.
pub fn theta_for_alpha(alpha: f64, tension: f64, width: f64, length: f64) -> f64 {
    (alpha * tension).max(0.0).sqrt() * length / width
}

/// Confinement `alpha = eta^2 / T`.
pub fn alpha(eta: f64, tension: f64) -> f64 {
    eta * eta / tension
}

/// Inverse bendability `eps = (h/W)^2 / T`.
pub fn eps(h_over_w: f64, tension: f64) -> f64 {
    h_over_w * h_over_w / tension
}

/// Bendability `1/eps = T (W/h)^2`.
pub fn inv_eps(h_over_w: f64, tension: f64) -> f64 {
    tension / (h_over_w * h_over_w)
}

/// Bending modulus in scaled units (`B / (E h W^2)`):
/// `(h/W)^2 / (12 (1 - nu^2))`.
pub fn scaled_bending_modulus(h_over_w: f64, poisson: f64) -> f64 {
    h_over_w * h_over_w / (12.0 * (1.0 - poisson * poisson))
}

/// Physical longitudinal force `F = T E h W` in newtons.
pub fn force_newtons(tension: f64, youngs_modulus: f64, h_over_w: f64, width: f64) -> f64 {
    tension * youngs_modulus * h_over_w * width * width
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_and_theta_are_inverse() {
        let (t, w, l) = (0.005, 0.0254, 0.457);
        let theta = theta_for_alpha(30.0, t, w, l);
        let a = alpha(eta(theta, w, l), t);
        assert!((a - 30.0).abs() < 1e-12);
    }

    #[test]
    fn bendability_groups() {
        assert!((inv_eps(0.01, 0.005) - 50.0).abs() < 1e-9);
        assert!((eps(0.01, 0.005) * inv_eps(0.01, 0.005) - 1.0).abs() < 1e-12);
        let b = scaled_bending_modulus(0.01, 1.0 / 3.0);
        assert!((b - 1e-4 / (12.0 * (8.0 / 9.0))).abs() < 1e-18);
    }
}
