//! The 1-D ring model: a thin rigid-plastic hoop driven by the same circuit (or current table), with the
//! same Johnson-Cook law and the same heating as the 3-D ring (SPEC §5, §8; the paper's eq. 30). Its radius
//! obeys `m r'' = Q_r - 2 pi A sigma`, `A = A0 r0 / r`, `sigma` the flow stress at `ep = ln(r / r0)`,
//! `epdot = r' / r` and the ring's temperature (Joule heating plus, where the model has it, plastic-work
//! heating). Rigid-plastic: below yield the ring does not move, and an inward-decelerating ring arrests.
//! Damage is not in it. It runs in milliseconds and serves `ringsph-gpu calibrate` and the 3-D checks.

use crate::loading::{CurrentSource, LoadingSpec, RingGeometry};
use crate::physics::em::{current_section, joule_heating_rate, radial_force, resistivity, ring_resistance, ring_self_inductance_dr};
use crate::physics::material::{johnson_cook_yield, Material};
use crate::physics::stress::ModelSwitches;

/// The 1-D model of one ring.
#[derive(Clone, Debug)]
pub struct Ring1d {
    pub spec: LoadingSpec,
    pub ring: RingGeometry,
    pub material: Material,
    pub model: ModelSwitches,
    /// Initial radial velocity [m/s].
    pub v0: f64,
}

/// The model's state at one time. Energies in J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    pub t: f64,
    /// Radius [m] and radial velocity [m/s].
    pub r: f64,
    pub v: f64,
    /// Capacitor charge [C], coil and ring currents [A].
    pub q: f64,
    pub i1: f64,
    pub i2: f64,
    /// Temperature [K].
    pub temp: f64,
    pub primary_joule: f64,
    pub ring_joule: f64,
    /// Plastic work `int 2 pi A sigma r' dt`.
    pub plastic_work: f64,
    /// Work of the magnetic force `int Q_r r' dt`.
    pub magnetic_work: f64,
}

/// `y = [r, v, q, I1, I2, T, primary Joule, ring Joule, plastic work, magnetic work]`.
type Y = [f64; 10];

impl Ring1d {
    fn sample(t: f64, y: &Y) -> Sample {
        Sample {
            t,
            r: y[0],
            v: y[1],
            q: y[2],
            i1: y[3],
            i2: y[4],
            temp: y[5],
            primary_joule: y[6],
            ring_joule: y[7],
            plastic_work: y[8],
            magnetic_work: y[9],
        }
    }

    /// The ring's hoop flow stress and the radial resultant `2 pi A sigma` it opposes the force with, at
    /// radius `r`, velocity `v`, temperature `temp`, under the magnetic force `q_r`.
    fn hoop_resultant(&self, r: f64, v: f64, temp: f64, q_r: f64) -> (f64, f64) {
        let area = current_section(self.ring.area0, self.ring.r0, r);
        let ep = (r / self.ring.r0).ln().max(0.0);
        let epdot = (v / r).max(0.0);
        let sy = johnson_cook_yield(&self.material, ep, epdot, temp, self.model.strain_rate_extra_term);
        let full = std::f64::consts::TAU * area * sy;
        // At rest (or arrested) a rigid-plastic ring carries whatever is below yield.
        let resultant = if v > 0.0 { full } else { q_r.clamp(0.0, full) };
        (sy, resultant)
    }

    fn derivatives(&self, t: f64, y: &Y) -> Y {
        let (r, v, temp) = (y[0], y[1], y[5]);
        let c = &self.spec.conductor;
        let area = current_section(self.ring.area0, self.ring.r0, r);
        let r2 = ring_resistance(resistivity(c.resistivity, c.resistivity_temp_coeff, c.reference_temperature, temp), r, area);
        let (dq, di1, di2, i1, i2, p1) = match &self.spec.currents {
            CurrentSource::Circuit(cir) => {
                let l11 = cir.primary_inductance(&self.spec.coil);
                let d = cir.derivatives(&self.spec.coil, l11, r2, &self.ring, [y[2], y[3], y[4]], (r, v));
                (d[0], d[1], d[2], y[3], y[4], cir.primary_resistance * y[3] * y[3])
            }
            CurrentSource::Table(tab) => {
                let (a, b) = tab.at(t);
                (0.0, 0.0, 0.0, a, b, 0.0)
            }
        };
        let q_r = radial_force(i1, i2, self.spec.coil.mutual_dr(r), ring_self_inductance_dr(r, self.ring.area0, self.ring.r0));
        let (sy, resultant) = self.hoop_resultant(r, v, temp, q_r);
        let plastic_power = if v > 0.0 { resultant * v } else { 0.0 };
        let mut tdot = joule_heating_rate(r2, i2, self.ring.mass, self.ring.cp);
        if self.model.plastic_work_heating && v > 0.0 {
            // beta sigma epdot / (rho Cp), as the 3-D stress pass (SPEC §5), with the ring incompressible.
            tdot += self.material.taylor_quinney * sy * (v / r) / (self.material.density * self.material.cp);
        }
        [v, (q_r - resultant) / self.ring.mass, dq, di1, di2, tdot, p1, r2 * i2 * i2, plastic_power, q_r * v]
    }

    /// Integrates from rest (capacitor charged, or the table's first currents) to `t_end` by RK4 with step
    /// `dt`, returning a sample every `every` steps (and the last).
    pub fn simulate(&self, t_end: f64, dt: f64, every: usize) -> Vec<Sample> {
        let q0 = match &self.spec.currents {
            CurrentSource::Circuit(c) => c.capacitance * c.voltage,
            CurrentSource::Table(_) => 0.0,
        };
        let (i10, i20) = match &self.spec.currents {
            CurrentSource::Table(t) => t.at(0.0),
            CurrentSource::Circuit(_) => (0.0, 0.0),
        };
        let mut y: Y = [self.ring.r0, self.v0, q0, i10, i20, self.material.t_room, 0.0, 0.0, 0.0, 0.0];
        let steps = (t_end / dt).ceil() as usize;
        let mut out = vec![Ring1d::sample(0.0, &y)];
        for k in 0..steps {
            let t = k as f64 * dt;
            let h = dt.min(t_end - t);
            y = crate::loading::rk4(&|s, y: &Y| self.derivatives(t + s, y), y, h);
            if y[1] < 0.0 {
                // Rigid-plastic arrest: the ring stops rather than springing back (the kinetic energy of a
                // step's overshoot, ~ m (a dt)^2, is negligible).
                y[1] = 0.0;
            }
            if (k + 1) % every.max(1) == 0 || k + 1 == steps {
                out.push(Ring1d::sample(t + h, &y));
            }
        }
        out
    }

    /// The sample at `t` (linear interpolation between the samples around it), `None` past the end.
    pub fn at(samples: &[Sample], t: f64) -> Option<Sample> {
        let k = samples.partition_point(|s| s.t < t);
        if k == samples.len() {
            return None;
        }
        if k == 0 || samples[k].t == t {
            return Some(samples[k]);
        }
        let (a, b) = (&samples[k - 1], &samples[k]);
        let w = (t - a.t) / (b.t - a.t);
        let l = |x: f64, y: f64| x + w * (y - x);
        Some(Sample {
            t,
            r: l(a.r, b.r),
            v: l(a.v, b.v),
            q: l(a.q, b.q),
            i1: l(a.i1, b.i1),
            i2: l(a.i2, b.i2),
            temp: l(a.temp, b.temp),
            primary_joule: l(a.primary_joule, b.primary_joule),
            ring_joule: l(a.ring_joule, b.ring_joule),
            plastic_work: l(a.plastic_work, b.plastic_work),
            magnetic_work: l(a.magnetic_work, b.magnetic_work),
        })
    }

    /// Energy of the circuit side at a sample: capacitor + magnetic + Joule + the magnetic work done on the
    /// ring [J] (constant for the circuit source: the 1-D model's energy balance).
    pub fn circuit_energy(&self, s: &Sample) -> f64 {
        match &self.spec.currents {
            CurrentSource::Circuit(c) => {
                c.stored_energy(&self.spec.coil, &self.ring, s.q, s.i1, s.i2, s.r) + s.primary_joule + s.ring_joule + s.magnetic_work
            }
            CurrentSource::Table(_) => f64::NAN,
        }
    }

    /// Kinetic energy of the ring [J].
    pub fn kinetic(&self, s: &Sample) -> f64 {
        0.5 * self.ring.mass * s.v * s.v
    }
}

/// The 1-D model of a case's ring (its reference radius, section, mass and heat capacity from the 3-D
/// scene's definitions, so both see the same ring).
pub fn from_config(cfg: &crate::config::Config) -> Result<Ring1d, String> {
    let crate::config::SceneSpec::Ring(spec) = &cfg.scene else { return Err(format!("{}: not a ring case", cfg.case)) };
    let spec_loading = cfg.loading.spec().ok_or_else(|| format!("{}: the ring has no currents (loading.currents = \"none\")", cfg.case))?;
    let x0 = crate::scene::ring::layout(spec, cfg.damage.seed);
    let r0 = x0.iter().map(|x| (x[0] * x[0] + x[1] * x[1]).sqrt()).sum::<f64>() / x0.len() as f64;
    let mass = cfg.material.density * std::f64::consts::TAU * spec.radius * spec.thickness * spec.height;
    Ok(Ring1d {
        spec: spec_loading,
        ring: RingGeometry { r0, area0: spec.thickness * spec.height, mass, cp: cfg.material.cp },
        material: cfg.material,
        model: cfg.model,
        v0: cfg.loading.radial_velocity,
    })
}
