//! Synthetic campaigns drawn from known laws with noise, for tests,
//! benchmarks and demonstrations of the report. Nothing here is physics
//! output: the laws are put in by hand.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{SampleRecord, StressPoint};

/// The laws and noise of a synthetic campaign.
///
/// Every measured `y` is `A eps^p (1 + (eps / crossover_eps)^k)^(shift / k)`
/// (`k = crossover_sharpness`) times a log-normal factor
/// `exp(rel_noise * N(0, 1))`; with `shift = 0` (the default) the laws are
/// pure power laws. `k = 1` is a slow crossover (the exponent is still off by
/// `shift * eps / crossover_eps` well below it); a large `k` is nearly a
/// broken power law, so the crossover has a well-defined place.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticLaws {
    /// `alpha_c - 24 = amp_alpha * eps^gamma`.
    pub gamma: f64,
    pub amp_alpha: f64,
    /// `lambda / W = amp_lambda * eps^delta` (`lambda / L` is that times `W / L`).
    pub delta: f64,
    pub amp_lambda: f64,
    /// `-sigma_c(0)/T = amp_sigma_c * eps^gamma_prime`.
    pub gamma_prime: f64,
    pub amp_sigma_c: f64,
    /// Residual `-sigma_yy(0)/T = amp_sigma_res * eps^gamma_prime_res` after buckling.
    pub gamma_prime_res: f64,
    pub amp_sigma_res: f64,
    /// Standard deviation of the log-normal noise of each measurement.
    pub rel_noise: f64,
    /// Crossover `eps` of the far-from-threshold correction.
    pub crossover_eps: f64,
    /// Exponent shift of every law for `eps >> crossover_eps`.
    pub shift: f64,
    /// Sharpness `k` of the crossover (1: smooth).
    pub crossover_sharpness: f64,
    /// Probability that a sample's first instability is not longitudinal.
    pub non_longitudinal_fraction: f64,
    /// Probability that the wavelength was not measured.
    pub missing_lambda_fraction: f64,
    /// Range of tensions `T` (log-uniform) of each ribbon.
    pub tension_range: (f64, f64),
    /// Confinements at which the centreline stress is recorded.
    pub stress_alphas: [f64; 4],
}

impl Default for SyntheticLaws {
    fn default() -> Self {
        SyntheticLaws {
            gamma: 0.5,
            amp_alpha: 60.0,
            delta: 0.25,
            amp_lambda: 0.1,
            gamma_prime: 0.5,
            amp_sigma_c: 2.5,
            gamma_prime_res: 0.35,
            amp_sigma_res: 0.8,
            rel_noise: 0.05,
            crossover_eps: 0.05,
            shift: 0.0,
            crossover_sharpness: 1.0,
            non_longitudinal_fraction: 0.05,
            missing_lambda_fraction: 0.02,
            tension_range: (1e-3, 0.1),
            stress_alphas: [30.0, 40.0, 50.0, 60.0],
        }
    }
}

/// The six reference ribbons `(h/W, W in m)`, `L = 45.7 cm`.
pub const REFERENCE_RIBBONS: [(f64, f64); 6] = [
    (5e-3, 0.0508),
    (1e-2, 0.0508),
    (5e-3, 0.0254),
    (1e-2, 0.0254),
    (1.5e-2, 0.0254),
    (2e-2, 0.0254),
];

fn normal<R: Rng>(rng: &mut R) -> f64 {
    // Box–Muller; 1 - u keeps the logarithm finite.
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` samples spread round-robin over the [`REFERENCE_RIBBONS`], tensions
/// log-uniform in `laws.tension_range`, measurements from `laws`.
pub fn synthetic_campaign(seed: u64, n: usize, laws: &SyntheticLaws) -> Vec<SampleRecord> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let length = 0.457;
    let (t_lo, t_hi) = laws.tension_range;
    (0..n)
        .map(|i| {
            let (h_over_w, width) = REFERENCE_RIBBONS[i % REFERENCE_RIBBONS.len()];
            let u: f64 = rng.random();
            let tension = (t_lo.ln() + u * (t_hi / t_lo).ln()).exp();
            let inv_eps = tension / (h_over_w * h_over_w);
            let eps = 1.0 / inv_eps;
            let k = laws.crossover_sharpness;
            let corr = (1.0 + (eps / laws.crossover_eps).powf(k)).powf(laws.shift / k);
            let law = |amp: f64, p: f64, rng: &mut ChaCha8Rng| {
                amp * eps.powf(p) * corr * (laws.rel_noise * normal(rng)).exp()
            };
            let alpha_c = 24.0 + law(laws.amp_alpha, laws.gamma, &mut rng);
            let lambda = law(laws.amp_lambda, laws.delta, &mut rng);
            let sigma_c = -law(laws.amp_sigma_c, laws.gamma_prime, &mut rng);
            let res = law(laws.amp_sigma_res, laws.gamma_prime_res, &mut rng);
            let stress = laws
                .stress_alphas
                .iter()
                .map(|&alpha| {
                    let buckled = alpha > alpha_c;
                    let sigma0_over_t = if buckled {
                        -res * (0.02 * normal(&mut rng)).exp()
                    } else {
                        // helicoid centreline: 1 - alpha/24
                        (1.0 - alpha / 24.0) * (0.01 * normal(&mut rng)).exp()
                    };
                    StressPoint {
                        alpha,
                        sigma0_over_t,
                        buckled,
                        onset_ratio: None,
                    }
                })
                .collect();
            let phase = if rng.random::<f64>() < laws.non_longitudinal_fraction {
                "transverse"
            } else {
                "longitudinal"
            };
            // The law is in lambda/W, as the wavelength scales with the width.
            let lambda_over_l = (rng.random::<f64>() >= laws.missing_lambda_fraction)
                .then_some(lambda * width / length);
            SampleRecord {
                job_id: format!("synth-{seed}-{i:05}"),
                h_over_w,
                width,
                length,
                tension,
                poisson: 1.0 / 3.0,
                inv_eps,
                alpha_c: Some(alpha_c),
                alpha_c_amplitude: Some(alpha_c),
                protocol: Default::default(),
                lambda_over_l,
                sigma_c_over_t: Some(sigma_c),
                stress,
                phase: phase.to_string(),
            }
        })
        .collect()
}
