//! The stress update of one material point over one step (SPEC §5, §6): the body of the `stress` pass.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use super::damage::{lemaitre_increment, lemaitre_y, DamageParams};
use super::kinematics::{det_minus_one, rate_of_deformation};
use super::material::{
    deviator, jaumann_trial, johnson_cook_hardening, johnson_cook_rate_factor, johnson_cook_thermal_factor,
    mie_gruneisen_pressure, radial_return, von_mises, Material,
};

/// The model switches of SPEC §10.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSwitches {
    pub damage: bool,
    pub strain_rate_extra_term: bool,
    pub plastic_work_heating: bool,
    pub random_initial_damage: bool,
}

impl ModelSwitches {
    /// The paper's Table 3 models 1-6 (SPEC §10).
    pub fn preset(name: &str) -> Option<Self> {
        let m = |damage, extra, heat, random| ModelSwitches {
            damage,
            strain_rate_extra_term: extra,
            plastic_work_heating: heat,
            random_initial_damage: random,
        };
        Some(match name {
            "model1" => m(false, false, false, false),
            "model2" => m(true, false, false, false),
            "model3" => m(true, true, false, false),
            "model4" => m(true, true, true, false),
            "model5" => m(true, false, false, true),
            "model6" => m(true, true, true, true),
            _ => return None,
        })
    }
}

/// Everything the stress pass keeps per material point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialPoint {
    /// Deviatoric Cauchy stress.
    pub s: Matrix3<f64>,
    /// Pressure (compression positive).
    pub p: f64,
    /// Effective plastic strain.
    pub ep: f64,
    /// Damage.
    pub d: f64,
    /// Temperature [K].
    pub temp: f64,
    /// Specific internal energy [J/kg].
    pub e: f64,
    /// Specific plastic work [J/kg].
    pub wp: f64,
    /// Effective strain rate of the last step [1/s].
    pub epdot: f64,
    pub failed: bool,
}

impl MaterialPoint {
    pub fn at_rest(mat: &Material, d0: f64) -> Self {
        MaterialPoint { s: Matrix3::zeros(), p: 0.0, ep: 0.0, d: d0, temp: mat.t_room, e: 0.0, wp: 0.0, epdot: 0.0, failed: false }
    }

    /// Cauchy stress `sigma = s - p I` (tension positive).
    pub fn cauchy(&self) -> Matrix3<f64> {
        self.s - Matrix3::identity() * self.p
    }
}

/// Advances one material point by `dt` given its `F = I + h` and `Fdot` (SPEC §5 and §6). Returns the point
/// after the step; a point whose `F` is singular keeps its stress and the caller's divergence check stops the run.
pub fn update_material_point(
    mp: &MaterialPoint,
    h: &Matrix3<f64>,
    fdot: &Matrix3<f64>,
    dt: f64,
    mat: &Material,
    model: &ModelSwitches,
    dmg: &DamageParams,
) -> MaterialPoint {
    if mp.failed {
        return MaterialPoint { s: Matrix3::zeros(), p: 0.0, epdot: 0.0, ..*mp };
    }
    let f = Matrix3::identity() + h;
    let jm1 = det_minus_one(h);
    let j = 1.0 + jm1;
    let rho = mat.density / j;
    let Some((d, w)) = rate_of_deformation(&f, fdot) else { return *mp };
    let d_dev = deviator(&d);
    let epdot = (2.0 / 3.0 * d_dev.component_mul(&d_dev).sum()).sqrt();

    // Deviatoric part: Jaumann trial, J2 return on the degraded Johnson-Cook surface (SPEC §5, §6).
    let om = 1.0 - mp.d;
    let g_d = om * mat.shear_modulus;
    let trial = jaumann_trial(&mp.s, &d_dev, &w, g_d, dt);
    let scale = om * johnson_cook_rate_factor(mat, epdot, model.strain_rate_extra_term) * johnson_cook_thermal_factor(mat, mp.temp);
    let ret = radial_return(&trial, mp.ep, g_d, |ep| {
        let (hard, slope) = johnson_cook_hardening(mat, ep);
        (hard * scale, slope * scale)
    });
    let ep = mp.ep + ret.dep;
    let mut temp = mp.temp;
    if model.plastic_work_heating {
        temp += mat.taylor_quinney * ret.yield_stress * ret.dep / (rho * mat.cp);
    }
    let wp = mp.wp + ret.yield_stress * ret.dep / rho;

    // Volumetric part: Mie-Gruneisen with the energy of the step's start (SPEC §5).
    let mu = -jm1 / j;
    let p = mie_gruneisen_pressure(mat, mu, mat.density * mp.e);

    // Lemaitre damage from the nominal stress of the new state (SPEC §6).
    let mut dmg_new = mp.d;
    let mut failed = false;
    if model.damage {
        let y = lemaitre_y(von_mises(&ret.s), p, mat.youngs_modulus(), mat.poisson_ratio(), mp.d);
        dmg_new = (mp.d + lemaitre_increment(dmg, y, ep, ret.dep)).min(1.0);
        failed = dmg_new >= dmg.d_c;
    }

    // Internal energy by the trapezoidal rule on sigma : d (SPEC §3).
    let sigma_old = mp.cauchy();
    let sigma_new = ret.s - Matrix3::identity() * p;
    let e = mp.e + dt * 0.5 * ((sigma_old + sigma_new).component_mul(&d).sum()) / rho;

    let mut out = MaterialPoint { s: ret.s, p, ep, d: dmg_new, temp, e, wp, epdot, failed };
    if failed {
        out.s = Matrix3::zeros();
        out.p = 0.0;
    }
    out
}
