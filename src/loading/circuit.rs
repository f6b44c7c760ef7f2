//! The coupled two-loop circuit of SPEC §8: a capacitor bank `C` charged to `V0` discharging through the
//! primary (`R1`, `L11` = external + coil inductance) coupled by `M(r)` to the ring (`R2`, `L22(r)`):
//! `L11 dI1/dt + d(M I2)/dt + R1 I1 = q/C`, `dq/dt = -I1`, `d(L22 I2)/dt + d(M I1)/dt + R2 I2 = 0`.

use serde::{Deserialize, Serialize};

use super::RingGeometry;
use crate::physics::em::{current_section, ring_self_inductance, ring_self_inductance_dr, Coil};

/// The bank and the primary (config `[loading.circuit]` plus `loading.voltage`), SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circuit {
    /// Bank capacitance [F].
    pub capacitance: f64,
    /// Charging voltage `V0` [V].
    pub voltage: f64,
    /// Bank, switch and leads, in series with the coil [H].
    pub external_inductance: f64,
    /// Primary resistance `R1` [Ohm].
    pub primary_resistance: f64,
}

impl Circuit {
    /// `L11` = external inductance + the coil's own (SPEC §8).
    pub fn primary_inductance(&self, coil: &Coil) -> f64 {
        self.external_inductance + coil.self_inductance()
    }

    /// `(dq/dt, dI1/dt, dI2/dt)` of the circuit at radius `r` moving at `rdot` (`motion = (r, rdot)`), ring resistance `r2`
    /// (SPEC §8): the 2x2 inductance system solved for the current rates, with
    /// `d(M I)/dt = M dI/dt + (dM/dr) rdot I` and `d(L22 I2)/dt = L22 dI2/dt + (dL22/dr) rdot I2`.
    pub fn derivatives(&self, coil: &Coil, l11: f64, r2: f64, ring: &RingGeometry, y: [f64; 3], motion: (f64, f64)) -> [f64; 3] {
        let [q, i1, i2] = y;
        let (r, rdot) = motion;
        let m = coil.mutual(r);
        let dm = coil.mutual_dr(r);
        let l22 = ring_self_inductance(r, current_section(ring.area0, ring.r0, r));
        let dl22 = ring_self_inductance_dr(r, ring.area0, ring.r0);
        let b1 = q / self.capacitance - self.primary_resistance * i1 - dm * rdot * i2;
        let b2 = -r2 * i2 - dl22 * rdot * i2 - dm * rdot * i1;
        let det = l11 * l22 - m * m;
        [-i1, (l22 * b1 - m * b2) / det, (l11 * b2 - m * b1) / det]
    }

    /// Energy stored in the capacitor and the magnetic field at radius `r` [J].
    pub fn stored_energy(&self, coil: &Coil, ring: &RingGeometry, q: f64, i1: f64, i2: f64, r: f64) -> f64 {
        let l11 = self.primary_inductance(coil);
        let l22 = ring_self_inductance(r, current_section(ring.area0, ring.r0, r));
        q * q / (2.0 * self.capacitance) + 0.5 * l11 * i1 * i1 + coil.mutual(r) * i1 * i2 + 0.5 * l22 * i2 * i2
    }
}
