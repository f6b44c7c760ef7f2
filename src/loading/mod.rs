//! The ring's electromagnetic loading (SPEC §8) as state that both engines drive: per body, the currents
//! (a coupled circuit, or a measured table), the body force they give, and the Joule heating. Not physics
//! (the laws are in `physics::em`) and not an engine: each engine reduces its particles to [`BodyMeans`]
//! every step and hands them to [`BodyLoading::step`], which returns the [`BodyLoad`] every particle of the
//! body takes (the gpu engine mirrors this in `shaders/loading.wgsl`).

pub mod circuit;
pub mod table;

use serde::{Deserialize, Serialize};

use crate::physics::em::{
    current_section, joule_heating_rate, radial_force, resistivity, ring_resistance, ring_self_inductance_dr, Coil,
};
pub use circuit::Circuit;
pub use table::CurrentTable;

/// Where the currents come from (config `loading.currents`).
#[derive(Clone, Debug, PartialEq)]
pub enum CurrentSource {
    /// The coupled two-loop circuit of SPEC §8, integrated alongside the mechanics.
    Circuit(Circuit),
    /// Measured `I1(t)`, `I2(t)`, linearly interpolated.
    Table(CurrentTable),
}

/// The ring as a conductor: resistivity `eta(T) = eta0 (1 + alpha (T - t_ref))` (SPEC §8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Conductor {
    /// Resistivity at `reference_temperature` [Ohm m].
    pub resistivity: f64,
    /// Its temperature coefficient [1/K].
    pub resistivity_temp_coeff: f64,
    /// [K].
    pub reference_temperature: f64,
}

impl Default for Conductor {
    fn default() -> Self {
        // shared/data/README.md: Al 6061-O at 293 K; the coefficient is the pure-Al value (an assumption).
        Conductor { resistivity: 3.66e-8, resistivity_temp_coeff: 0.0039, reference_temperature: 293.0 }
    }
}

/// Everything the loading of one ring needs besides its state: the coil, the current source, the conductor.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadingSpec {
    pub coil: Coil,
    pub currents: CurrentSource,
    pub conductor: Conductor,
}

/// A ring body as the circuit sees it: its reference mean radius and current section, its mass and heat
/// capacity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingGeometry {
    /// Mass-weighted mean cylindrical radius of the reference positions [m].
    pub r0: f64,
    /// Reference section `A0` (thickness x height) [m2].
    pub area0: f64,
    /// The ring's mass [kg].
    pub mass: f64,
    /// Specific heat [J/(kg K)].
    pub cp: f64,
}

/// What an engine's per-step reduction gives: mass-weighted means over the body's particles (SPEC §8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyMeans {
    /// Mean cylindrical radius of the current positions [m].
    pub radius: f64,
    /// Mean radial velocity [m/s].
    pub radial_velocity: f64,
    /// Mean temperature [K].
    pub temperature: f64,
    /// Mean radial unit vector `(x, y)` (zero for a perfectly symmetric ring): the body force is applied
    /// along `e_r - mean(e_r)`, so that it is self-balanced to rounding (the discretised ring's small
    /// asymmetry would otherwise give it a net force).
    pub mean_er: [f64; 2],
}

/// What every particle of a body takes from one loading step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyLoad {
    /// Radial body force per unit mass `b_r = Q_r / m_ring` at the step's start [m/s2] (SPEC §8).
    pub force_per_mass: f64,
    /// Joule temperature rise over the step [K].
    pub joule_dtemp: f64,
    /// `mean(e_r)` of the step's reduction (see [`BodyMeans::mean_er`]).
    pub mean_er: [f64; 2],
}

/// The evolving loading of one body, at the time level `t` of the engine's step start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyLoading {
    pub t: f64,
    /// Capacitor charge [C] (circuit only).
    pub q: f64,
    /// Coil current [A].
    pub i1: f64,
    /// Ring current [A].
    pub i2: f64,
    /// Largest `|I1|`, `|I2|` so far [A].
    pub peak_i1: f64,
    pub peak_i2: f64,
    /// Joule heat of the primary `int R1 I1^2` and of the ring `int R2 I2^2` [J].
    pub primary_joule: f64,
    pub ring_joule: f64,
    /// Work of the magnetic force on the radius `int Q_r rdot` [J] (the circuit's side of the ledger).
    pub magnetic_work: f64,
    /// The means and force of the last step (for output).
    pub radius: f64,
    pub radial_velocity: f64,
    pub temperature: f64,
    /// `Q_r` of the last step [N] and the mean radial direction it was applied against.
    pub force: f64,
    pub mean_er: [f64; 2],
}

impl BodyLoading {
    /// The loading at `t = 0`: the capacitor charged to `V0`, no current.
    pub fn initial(spec: &LoadingSpec, ring: &RingGeometry, temperature: f64) -> Self {
        let q = match &spec.currents {
            CurrentSource::Circuit(c) => c.capacitance * c.voltage,
            CurrentSource::Table(_) => 0.0,
        };
        let (i1, i2) = match &spec.currents {
            CurrentSource::Table(t) => t.at(0.0),
            CurrentSource::Circuit(_) => (0.0, 0.0),
        };
        BodyLoading {
            q,
            i1,
            i2,
            peak_i1: i1.abs(),
            peak_i2: i2.abs(),
            radius: ring.r0,
            temperature,
            ..Default::default()
        }
    }

    /// One step of `dt` from the body's means at the step's start: the force of the currents at `t`, then the
    /// currents and the Joule heating advanced to `t + dt` by RK4 with the radius moving at the mean radial
    /// velocity over the step (SPEC §8). The temperature in `eta(T)` is the mean temperature plus the step's
    /// own Joule rise.
    pub fn step(&mut self, spec: &LoadingSpec, ring: &RingGeometry, m: &BodyMeans, dt: f64) -> BodyLoad {
        let (r, vr) = (m.radius, m.radial_velocity);
        let dl22 = ring_self_inductance_dr(r, ring.area0, ring.r0);
        let q_r = radial_force(self.i1, self.i2, spec.coil.mutual_dr(r), dl22);
        let resistance = |r: f64, temp: f64| {
            let c = &spec.conductor;
            ring_resistance(resistivity(c.resistivity, c.resistivity_temp_coeff, c.reference_temperature, temp), r, current_section(ring.area0, ring.r0, r))
        };
        let t0 = self.t;
        let temp0 = m.temperature;
        let (temp1, i1, i2) = match &spec.currents {
            CurrentSource::Circuit(c) => {
                let l11 = c.primary_inductance(&spec.coil);
                // y = [q, I1, I2, T, primary Joule, ring Joule, magnetic work]
                let f = |s: f64, y: &[f64; 7]| -> [f64; 7] {
                    let rs = r + vr * s;
                    let r2 = resistance(rs, y[3]);
                    let d = c.derivatives(&spec.coil, l11, r2, ring, [y[0], y[1], y[2]], (rs, vr));
                    let qf = radial_force(y[1], y[2], spec.coil.mutual_dr(rs), ring_self_inductance_dr(rs, ring.area0, ring.r0));
                    [
                        d[0],
                        d[1],
                        d[2],
                        joule_heating_rate(r2, y[2], ring.mass, ring.cp),
                        c.primary_resistance * y[1] * y[1],
                        r2 * y[2] * y[2],
                        qf * vr,
                    ]
                };
                let y = rk4(&f, [self.q, self.i1, self.i2, temp0, self.primary_joule, self.ring_joule, self.magnetic_work], dt);
                self.q = y[0];
                self.primary_joule = y[4];
                self.ring_joule = y[5];
                self.magnetic_work = y[6];
                (y[3], y[1], y[2])
            }
            CurrentSource::Table(tab) => {
                // y = [T, ring Joule, magnetic work]
                let f = |s: f64, y: &[f64; 3]| -> [f64; 3] {
                    let rs = r + vr * s;
                    let (a, b) = tab.at(t0 + s);
                    let r2 = resistance(rs, y[0]);
                    let qf = radial_force(a, b, spec.coil.mutual_dr(rs), ring_self_inductance_dr(rs, ring.area0, ring.r0));
                    [joule_heating_rate(r2, b, ring.mass, ring.cp), r2 * b * b, qf * vr]
                };
                let y = rk4(&f, [temp0, self.ring_joule, self.magnetic_work], dt);
                self.ring_joule = y[1];
                self.magnetic_work = y[2];
                let (a, b) = tab.at(t0 + dt);
                (y[0], a, b)
            }
        };
        self.t = t0 + dt;
        self.i1 = i1;
        self.i2 = i2;
        self.peak_i1 = self.peak_i1.max(i1.abs());
        self.peak_i2 = self.peak_i2.max(i2.abs());
        self.radius = r;
        self.radial_velocity = vr;
        self.temperature = temp0;
        self.force = q_r;
        self.mean_er = m.mean_er;
        BodyLoad { force_per_mass: q_r / ring.mass, joule_dtemp: temp1 - temp0, mean_er: m.mean_er }
    }
}

/// One classical Runge-Kutta step of `dy/ds = f(s, y)` from `s = 0` to `s = h`.
pub fn rk4<const K: usize>(f: &impl Fn(f64, &[f64; K]) -> [f64; K], y: [f64; K], h: f64) -> [f64; K] {
    let add = |a: &[f64; K], b: &[f64; K], c: f64| -> [f64; K] { std::array::from_fn(|k| a[k] + c * b[k]) };
    let k1 = f(0.0, &y);
    let k2 = f(0.5 * h, &add(&y, &k1, 0.5 * h));
    let k3 = f(0.5 * h, &add(&y, &k2, 0.5 * h));
    let k4 = f(h, &add(&y, &k3, h));
    std::array::from_fn(|k| y[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]))
}

/// Mass-weighted sums over a body's particles, in fixed blocks summed in order, so that the result does
/// not depend on the thread count. `part(i)` gives particle `i`'s `(x, y)` relative to the body's axis, its
/// velocity `(vx, vy)`, its mass and its temperature.
pub fn body_means(range: std::ops::Range<usize>, part: impl Fn(usize) -> ([f64; 2], [f64; 2], f64, f64) + Sync) -> BodyMeans {
    use rayon::prelude::*;
    const BLOCK: usize = 1024;
    let start = range.start;
    let blocks: Vec<[f64; 6]> = (0..range.len().div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut s = [0.0; 6];
            for i in start + b * BLOCK..(start + (b + 1) * BLOCK).min(range.end) {
                let (x, v, m, temp) = part(i);
                let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
                let (c, sn) = if r > 0.0 { (x[0] / r, x[1] / r) } else { (0.0, 0.0) };
                s[0] += m;
                s[1] += m * r;
                s[2] += m * (v[0] * c + v[1] * sn);
                s[3] += m * temp;
                s[4] += m * c;
                s[5] += m * sn;
            }
            s
        })
        .collect();
    let mut s = [0.0; 6];
    for b in &blocks {
        for k in 0..6 {
            s[k] += b[k];
        }
    }
    let m = s[0].max(f64::MIN_POSITIVE);
    BodyMeans { radius: s[1] / m, radial_velocity: s[2] / m, temperature: s[3] / m, mean_er: [s[4] / m, s[5] / m] }
}
