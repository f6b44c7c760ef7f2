//! Lemaitre ductile damage and the Weibull field of initial damage (SPEC §6).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Weibull};
use serde::{Deserialize, Serialize};

/// Lemaitre parameters (SPEC §6, the paper's Table 2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DamageParams {
    /// Damage strength S [Pa].
    #[serde(rename = "S")]
    pub s: f64,
    /// Damage exponent t.
    pub t: f64,
    /// Critical damage D_c.
    #[serde(rename = "D_c")]
    pub d_c: f64,
    /// Plastic strain below which damage does not grow.
    pub ep_threshold: f64,
    /// Listed in the paper's Table 2 without a definition: kept, unused (SPEC §6).
    pub alpha: f64,
    /// Listed in the paper's Table 2 without a definition: kept, unused (SPEC §6).
    pub beta: f64,
    /// Mean of the Weibull initial damage.
    pub weibull_mean: f64,
    /// Standard deviation of the Weibull initial damage.
    pub weibull_sd: f64,
    /// Seed of the initial-damage field.
    pub seed: u64,
}

impl Default for DamageParams {
    fn default() -> Self {
        DamageParams {
            s: 0.625e6,
            t: 1.0,
            d_c: 0.5,
            ep_threshold: 0.15,
            alpha: 10.0,
            beta: 0.25,
            weibull_mean: 0.0024,
            weibull_sd: 0.00397,
            seed: 1,
        }
    }
}

/// Lemaitre damage energy release rate `Y` (SPEC §6, eq. 27). `s_eq` von Mises of the nominal stress,
/// `p` the pressure, `e`/`nu` Young's modulus and Poisson's ratio, `d` the current damage.
pub fn lemaitre_y(s_eq: f64, p: f64, e: f64, nu: f64, d: f64) -> f64 {
    if s_eq <= 0.0 {
        return 0.0;
    }
    let triax = p / s_eq;
    let om = 1.0 - d;
    s_eq * s_eq / (2.0 * e * om * om) * (2.0 / 3.0 * (1.0 + nu) + 3.0 * (1.0 - 2.0 * nu) * triax * triax)
}

/// Damage increment `dD = (Y/S)^t dep` above the plastic-strain threshold (SPEC §6, eq. 26).
pub fn lemaitre_increment(params: &DamageParams, y: f64, ep: f64, dep: f64) -> f64 {
    if ep < params.ep_threshold || dep <= 0.0 {
        0.0
    } else {
        crate::physics::material::pow(y / params.s, params.t) * dep
    }
}

/// Weibull shape `k` and scale `lambda` with the given mean and standard deviation (solved by bisection on
/// the coefficient of variation, which decreases monotonically with `k`).
pub fn weibull_shape_scale(mean: f64, sd: f64) -> (f64, f64) {
    let cv2 = (sd / mean).powi(2);
    let cv2_of = |k: f64| {
        let g1 = gamma(1.0 + 1.0 / k);
        let g2 = gamma(1.0 + 2.0 / k);
        g2 / (g1 * g1) - 1.0
    };
    let (mut lo, mut hi) = (0.05f64, 50.0f64);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if cv2_of(mid) > cv2 { lo = mid } else { hi = mid }
    }
    let k = (lo * hi).sqrt();
    (k, mean / gamma(1.0 + 1.0 / k))
}

/// One independent Weibull draw per particle, clamped at `0.99 D_c` (SPEC §6). The generator is ChaCha8,
/// whose stream is fixed by the seed on every platform.
pub fn initial_damage(params: &DamageParams, n: usize) -> Vec<f64> {
    let (k, lambda) = weibull_shape_scale(params.weibull_mean, params.weibull_sd);
    let dist = Weibull::new(lambda, k).expect("validated Weibull parameters");
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    (0..n).map(|_| dist.sample(&mut rng).min(0.99 * params.d_c)).collect()
}

/// Lanczos approximation of the gamma function (|rel err| < 1e-13 for x > 0.5).
pub fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weibull_parameters_of_the_spec() {
        let (k, l) = weibull_shape_scale(0.0024, 0.00397);
        assert!((k - 0.6305).abs() < 5e-4, "k = {k}");
        assert!((l - 0.0016964).abs() < 2e-6, "lambda = {l}");
    }

    #[test]
    fn gamma_known_values() {
        assert!((gamma(5.0) - 24.0).abs() < 1e-10);
        assert!((gamma(0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-12);
    }
}
