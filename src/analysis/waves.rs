//! Wave measurements shared by the verification tests and `bench accuracy`: the arrival speed of an
//! elastic pulse along a bar (tests/verification.rs) and the breathing period of a ring (tests/ring.rs).

use crate::analysis::ring_means;
use crate::engine::{Engine, State};
use crate::scene::Scene;

/// Velocity amplitude of the pulse [m/s] (14 MPa in al6061-o: elastic).
pub const PULSE_V0: f64 = 1.0;
/// Length of the pulse's cosine ramp [m].
pub const PULSE_RAMP: f64 = 1.0e-3;
/// The two cross-sections between which the pulse's speed is measured [m].
pub const PULSE_STATIONS: (f64, f64) = (8.0e-3, 18.0e-3);
/// The measurement gives up at this time [s].
pub const PULSE_T_MAX: f64 = 6.0e-6;

/// The pulse bar of the verification test (a free 24 mm bar of al6061-o without XSPH) as TOML text;
/// resolution, kernel and numerics come from overrides.
pub const PULSE_BAR: &str = "scene = \"bar\"\nmodel = \"model1\"\n[material]\npreset = \"al6061-o\"\n[numerics]\nxsph_eps = 0.0\n[bar]\nlength = \"24 mm\"\ngrip = 0.0\ndefect = false\nv_end = 0.0\n";

/// A velocity step entering from the left end: `v = PULSE_V0` over the first 1.5 mm with a cosine ramp.
pub fn apply_pulse(scene: &mut Scene) {
    for (i, x) in scene.x0.iter().enumerate() {
        let s = ((x[0] - 1.5e-3) / PULSE_RAMP + 0.5).clamp(0.0, 1.0);
        scene.v0[i] = [PULSE_V0 * 0.5 * (1.0 + (std::f64::consts::PI * s).cos()), 0.0, 0.0];
    }
}

/// Time at which the cross-section mean of `v_x` nearest `x` first exceeds `level` (linear interpolation).
pub struct Crossing {
    idx: Vec<usize>,
    prev: (f64, f64),
    pub at: Option<f64>,
}

impl Crossing {
    pub fn new(scene: &Scene, x: f64) -> Self {
        let idx = (0..scene.len()).filter(|&i| (scene.x0[i][0] - x).abs() <= 0.5001 * scene.numerics.dx).collect();
        Crossing { idx, prev: (0.0, 0.0), at: None }
    }

    pub fn see(&mut self, st: &State, level: f64) {
        let v = self.idx.iter().map(|&i| st.v[i][0]).sum::<f64>() / self.idx.len() as f64;
        if self.at.is_none() && v >= level {
            let (t0, v0) = self.prev;
            self.at = Some(t0 + (level - v0) / (v - v0) * (st.time - t0));
        }
        self.prev = (st.time, v);
    }
}

/// `sqrt(E / rho)` of the scene's first material [m/s].
pub fn bar_speed(scene: &Scene) -> f64 {
    let mat = scene.materials[0];
    (mat.youngs_modulus() / mat.density).sqrt()
}

/// The speed [m/s] at which the quarter-amplitude level of the pulse of [`apply_pulse`] travels from
/// `PULSE_STATIONS.0` to `.1` (an initial velocity field at zero stress splits into two waves of half the
/// amplitude each). The engine's step must be set; it advances `every` steps between looks, and `look`
/// sees every state looked at.
pub fn pulse_speed(eng: &mut dyn Engine, scene: &Scene, every: u64, look: &mut dyn FnMut(&State)) -> Result<f64, String> {
    let (x1, x2) = PULSE_STATIONS;
    let (mut a, mut b) = (Crossing::new(scene, x1), Crossing::new(scene, x2));
    let level = 0.25 * PULSE_V0;
    let mut time = 0.0;
    while b.at.is_none() && time < PULSE_T_MAX {
        eng.advance(every)?;
        let st = eng.observe();
        a.see(&st, level);
        b.see(&st, level);
        look(&st);
        time = st.time;
    }
    match (a.at, b.at) {
        (Some(ta), Some(tb)) => Ok((x2 - x1) / (tb - ta)),
        _ => Err(format!("the pulse did not reach x = {x2} m by {PULSE_T_MAX} s")),
    }
}

/// The breathing period of the thin ring, `2 pi R / sqrt(E / rho)` [s].
pub fn thin_ring_period(scene: &Scene) -> f64 {
    std::f64::consts::TAU * scene.bodies[0].ring.r0 / bar_speed(scene)
}

/// The breathing period [s] of a ring started with a uniform radial velocity, measured between the zero
/// crossings of the mean radial velocity at T/4 and 5T/4 (linear interpolation between looks). The engine's
/// step must be set; it advances `every` steps between looks (up to two thin-ring periods), and `look`
/// sees every state looked at.
pub fn breathing_period(eng: &mut dyn Engine, scene: &Scene, every: u64, look: &mut dyn FnMut(&State)) -> Result<f64, String> {
    let period = thin_ring_period(scene);
    let st = eng.observe();
    let mut last = (st.time, ring_means(scene, &st, 0).radial_velocity);
    let mut crossings = Vec::new();
    while crossings.len() < 3 && last.0 < 2.0 * period {
        eng.advance(every)?;
        let st = eng.observe();
        let v = ring_means(scene, &st, 0).radial_velocity;
        if v.signum() != last.1.signum() {
            crossings.push(last.0 + (st.time - last.0) * last.1 / (last.1 - v));
        }
        look(&st);
        last = (st.time, v);
    }
    if crossings.len() < 3 {
        return Err(format!("{} zero crossings of the mean radial velocity within {:.3e} s", crossings.len(), 2.0 * period));
    }
    Ok(crossings[2] - crossings[0])
}
