//! Hypoelastic-plastic Al 6061-O: Johnson-Cook strength, Mie-Gruneisen EOS, J2 radial return (SPEC §5).
//! Pure functions of one material point taking plain numbers.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Material constants (SPEC §5, the paper's Table 1). Field names follow the SPEC's symbols in configs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Reference density rho0 [kg/m3].
    pub density: f64,
    /// Shear modulus G [Pa].
    pub shear_modulus: f64,
    /// Johnson-Cook A [Pa].
    #[serde(rename = "A")]
    pub jc_a: f64,
    /// Johnson-Cook B [Pa].
    #[serde(rename = "B")]
    pub jc_b: f64,
    /// Johnson-Cook hardening exponent n.
    pub n: f64,
    /// Johnson-Cook rate coefficient C.
    #[serde(rename = "C")]
    pub jc_c: f64,
    /// Reference strain rate [1/s].
    pub epdot0: f64,
    /// Extra rate term scale d_cs [1/s].
    pub d_cs: f64,
    /// Extra rate term exponent E_cs.
    #[serde(rename = "E_cs")]
    pub e_cs: f64,
    /// Thermal softening exponent m.
    pub m: f64,
    /// Melting temperature [K].
    #[serde(rename = "Tm")]
    pub t_melt: f64,
    /// Room (reference) temperature [K].
    #[serde(rename = "Tr")]
    pub t_room: f64,
    /// Gruneisen coefficient.
    #[serde(rename = "Gamma")]
    pub gamma: f64,
    /// Bulk sound speed c [m/s].
    #[serde(rename = "c")]
    pub c0: f64,
    #[serde(rename = "S1")]
    pub s1: f64,
    #[serde(rename = "S2")]
    pub s2: f64,
    /// Specific heat [J/(kg K)].
    #[serde(rename = "Cp")]
    pub cp: f64,
    /// Taylor-Quinney coefficient.
    #[serde(rename = "beta_TQ")]
    pub taylor_quinney: f64,
}

impl Material {
    /// The `paper` preset: Table 1 as printed (G = 77 GPa).
    pub fn paper() -> Self {
        Material {
            density: 2700.0,
            shear_modulus: 77.0e9,
            jc_a: 25.0e6,
            jc_b: 185.0e6,
            n: 0.28,
            jc_c: 0.002,
            epdot0: 1.0,
            d_cs: 8.0e4,
            e_cs: 0.5,
            m: 0.75,
            t_melt: 925.0,
            t_room: 293.0,
            gamma: 1.97,
            c0: 5240.0,
            s1: 1.4,
            s2: 0.0,
            cp: 896.0,
            taylor_quinney: 0.9,
        }
    }

    /// The `al6061-o` preset: as `paper` but with aluminium's shear modulus, 26 GPa (SPEC §5 [resolved]).
    pub fn al6061_o() -> Self {
        Material { shear_modulus: 26.0e9, ..Self::paper() }
    }

    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "al6061-o" => Some(Self::al6061_o()),
            _ => None,
        }
    }

    /// Bulk modulus `K = rho0 c^2` (SPEC §5).
    pub fn bulk_modulus(&self) -> f64 {
        self.density * self.c0 * self.c0
    }

    /// Young's modulus `E = 9KG/(3K+G)`.
    pub fn youngs_modulus(&self) -> f64 {
        let (k, g) = (self.bulk_modulus(), self.shear_modulus);
        9.0 * k * g / (3.0 * k + g)
    }

    /// Poisson's ratio `nu = (3K-2G)/(2(3K+G))`.
    pub fn poisson_ratio(&self) -> f64 {
        let (k, g) = (self.bulk_modulus(), self.shear_modulus);
        (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))
    }

    /// Longitudinal wave speed `sqrt((K + 4G/3)/rho)` at density `rho` (SPEC §4).
    pub fn longitudinal_wave_speed(&self, rho: f64) -> f64 {
        ((self.bulk_modulus() + 4.0 / 3.0 * self.shear_modulus) / rho).sqrt()
    }
}

/// Johnson-Cook strain-rate factor `1 + C ln(max(epdot/epdot0, 1)) [+ (epdot/d_cs)^E_cs]` (SPEC §5, eq. 25).
pub fn johnson_cook_rate_factor(mat: &Material, epdot: f64, extra_term: bool) -> f64 {
    let mut f = 1.0 + mat.jc_c * (epdot / mat.epdot0).max(1.0).ln();
    if extra_term {
        f += pow(epdot.max(0.0) / mat.d_cs, mat.e_cs);
    }
    f
}

/// `x^e`, with the exponents 1 and 1/2 (the shipped `damage.t` and `E_cs`) taken without `powf`: `x` itself
/// (what `powf` gives exactly) and `sqrt(x)` (correctly rounded, where `powf` is within an ulp of it). The
/// stress pass calls this per particle and step.
#[inline]
pub fn pow(x: f64, e: f64) -> f64 {
    if e == 1.0 {
        x
    } else if e == 0.5 && x > 0.0 {
        x.sqrt()
    } else {
        x.powf(e)
    }
}

/// Thermal softening factor `1 - Tstar^m`, `Tstar = clamp((T-Tr)/(Tm-Tr), 0, 1)` (SPEC §5).
pub fn johnson_cook_thermal_factor(mat: &Material, temp: f64) -> f64 {
    let ts = ((temp - mat.t_room) / (mat.t_melt - mat.t_room)).clamp(0.0, 1.0);
    1.0 - ts.powf(mat.m)
}

/// Strain hardening `A + B ep^n` and its derivative w.r.t. `ep` (SPEC §5).
pub fn johnson_cook_hardening(mat: &Material, ep: f64) -> (f64, f64) {
    let ep = ep.max(0.0);
    let pow_n = ep.powf(mat.n);
    let hard = mat.jc_a + mat.jc_b * pow_n;
    // The slope B n ep^(n-1) is infinite at ep = 0 for n < 1; a floor keeps Newton finite (it is only a
    // search direction). Above the floor it reuses ep^n: one power per Newton iteration, not two.
    const FLOOR: f64 = 1e-9;
    let slope = if ep > FLOOR { mat.jc_b * mat.n * pow_n / ep } else { mat.jc_b * mat.n * FLOOR.powf(mat.n - 1.0) };
    (hard, slope)
}

/// Modified Johnson-Cook yield stress (SPEC §5, eq. 25).
pub fn johnson_cook_yield(mat: &Material, ep: f64, epdot: f64, temp: f64, extra_term: bool) -> f64 {
    johnson_cook_hardening(mat, ep).0 * johnson_cook_rate_factor(mat, epdot, extra_term) * johnson_cook_thermal_factor(mat, temp)
}

/// Mie-Gruneisen pressure, LS-DYNA form (SPEC §5). `mu = rho/rho0 - 1`, `e_vol` internal energy per unit
/// reference volume.
pub fn mie_gruneisen_pressure(mat: &Material, mu: f64, e_vol: f64) -> f64 {
    let k = mat.bulk_modulus();
    if mu > 0.0 {
        let den = 1.0 - (mat.s1 - 1.0) * mu - mat.s2 * mu * mu / (mu + 1.0);
        k * mu * (1.0 + (1.0 - 0.5 * mat.gamma) * mu) / (den * den) + mat.gamma * e_vol
    } else {
        k * mu + mat.gamma * e_vol
    }
}

/// Von Mises equivalent of a deviatoric tensor, `sqrt(1.5 s:s)` (SPEC §5).
pub fn von_mises(s: &Matrix3<f64>) -> f64 {
    (1.5 * s.component_mul(s).sum()).sqrt()
}

/// Deviatoric part.
pub fn deviator(a: &Matrix3<f64>) -> Matrix3<f64> {
    a - Matrix3::identity() * (a.trace() / 3.0)
}

/// Jaumann-rate elastic trial: `s + dt (2 G d' + w s - s w)` (SPEC §5).
pub fn jaumann_trial(s: &Matrix3<f64>, d_dev: &Matrix3<f64>, w: &Matrix3<f64>, shear_modulus: f64, dt: f64) -> Matrix3<f64> {
    s + (d_dev * (2.0 * shear_modulus) + w * s - s * w) * dt
}

/// Result of a radial return.
#[derive(Clone, Copy, Debug)]
pub struct Return {
    pub s: Matrix3<f64>,
    /// Plastic strain increment.
    pub dep: f64,
    /// Yield stress at the end of the step (0 where elastic: then `s` is inside the surface).
    pub yield_stress: f64,
}

/// Newton iterations of the scalar return (the GPU engine uses the same count).
pub const RETURN_ITERATIONS: usize = 12;

/// J2 radial return (SPEC §5). `yield_at(ep)` gives `(sigma_Y, d sigma_Y / d ep)` of the degraded material at
/// plastic strain `ep`; `g` is the (degraded) shear modulus. The increment solves
/// `s_eq_trial - 3 G dep = sigma_Y(ep + dep)`, so the returned stress lies on the hardening curve at the
/// *new* plastic strain (the SPEC's `dep = (s_eq - sy)/(3G)` is that equation with `sy` held at the start).
/// Newton starts from its first iterate from `dep = 0`, `(s_eq - sy)/(3G + dsy/dep)`, and converges to
/// 1e-14 in ~2 iterations a step (3 from the SPEC's value; the gpu engine runs a fixed count from it).
pub fn radial_return(trial: &Matrix3<f64>, ep: f64, g: f64, yield_at: impl Fn(f64) -> (f64, f64)) -> Return {
    let s_eq = von_mises(trial);
    let (sy0, slope0) = yield_at(ep);
    // A non-finite trial (a diverging run) passes through unchanged, for the run's divergence check.
    if !s_eq.is_finite() || s_eq <= sy0 || g <= 0.0 {
        return Return { s: *trial, dep: 0.0, yield_stress: 0.0 };
    }
    // The first Newton iterate from dep = 0 (the slope at the start comes with sy0); the hardening curve is
    // nearly straight over one step's increment, so it is within ~1e-7 of the root.
    let mut dep = (s_eq - sy0) / (3.0 * g + slope0);
    let mut converged = false;
    for _ in 0..RETURN_ITERATIONS {
        let (sy, slope) = yield_at(ep + dep);
        let f = s_eq - 3.0 * g * dep - sy;
        let step = f / (3.0 * g + slope);
        dep = (dep + step).clamp(0.0, s_eq / (3.0 * g));
        if step.abs() <= 1e-14 * (dep + 1e-30) {
            converged = true;
            break;
        }
    }
    // Converged, the return line's `s_eq - 3 G dep` is the yield stress at `ep + dep` to 1e-14 (no further
    // `powf`); else the hardening curve's own value.
    let sy = if converged { s_eq - 3.0 * g * dep } else { yield_at(ep + dep).0 }.max(0.0);
    Return { s: trial * (sy / s_eq), dep, yield_stress: sy }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_constants_of_presets() {
        let p = Material::paper();
        assert!((p.bulk_modulus() - 74.13e9).abs() < 0.01e9);
        let a = Material::al6061_o();
        assert!((a.youngs_modulus() - 69.8e9).abs() < 0.2e9, "{}", a.youngs_modulus());
        assert!((a.poisson_ratio() - 0.343).abs() < 0.002);
    }

    #[test]
    fn pow_special_exponents_match_powf() {
        for x in [0.0, 1e-300, 3.7e-5, 0.125, 1.0, 2.5, 7.9e4, 1e300, f64::INFINITY] {
            assert_eq!(pow(x, 1.0), x.powf(1.0), "{x}");
            let (a, b) = (pow(x, 0.5), x.powf(0.5));
            assert!(a == b || (a - b).abs() <= f64::EPSILON * b, "{x}: {a} {b}");
            assert_eq!(pow(x, 0.28), x.powf(0.28));
        }
        assert!(pow(f64::NAN, 0.5).is_nan() && pow(f64::NAN, 1.0).is_nan());
        assert_eq!(pow(-0.0, 0.5).to_bits(), (-0.0f64).powf(0.5).to_bits());
    }

    #[test]
    fn extra_rate_term_units() {
        // d_cs = 8e4 1/s: at 1e4 1/s the extra term adds (1/8)^0.5 = 0.354 (SPEC §5 [resolved]).
        let m = Material::paper();
        let f = johnson_cook_rate_factor(&m, 1e4, true) - johnson_cook_rate_factor(&m, 1e4, false);
        assert!((f - 0.125f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn eos_is_continuous_at_zero() {
        let m = Material::paper();
        // Both branches have slope K at mu = 0.
        let mu = 1e-9;
        let a = mie_gruneisen_pressure(&m, mu, 0.0);
        let b = mie_gruneisen_pressure(&m, -mu, 0.0);
        assert!(((a - b) / (2.0 * mu) / m.bulk_modulus() - 1.0).abs() < 1e-6);
    }
}
