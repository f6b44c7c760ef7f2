//! The stabilisation pair forces of the force pass (SPEC §12): hourglass penalty and artificial viscosity,
//! with their per-material constants.

use nalgebra::{Matrix3, Vector3};

use super::pairs::Topology;
use crate::physics::stabilisation::{hourglass_pair, viscosity_pair};
use crate::scene::Scene;

/// The stabilisation pair forces of a scene (SPEC §12) with their per-material constants.
pub(super) struct Stabilisation<'a> {
    pub(super) on: bool,
    hourglass: f64,
    viscosity: [f64; 2],
    /// One material: a pair's mean Young's modulus is the lower particle's, exactly (`0.5 (E + E) = E`).
    single: bool,
    youngs: &'a [f64],
    /// Longitudinal wave speed per material at its reference density.
    wave_speed: Vec<f64>,
}

impl<'a> Stabilisation<'a> {
    pub(super) fn of(sc: &Scene, youngs: &'a [f64]) -> Self {
        let (hourglass, viscosity) = (sc.numerics.hourglass, sc.numerics.viscosity);
        Stabilisation {
            on: hourglass > 0.0 || viscosity.iter().any(|&x| x > 0.0),
            hourglass,
            viscosity,
            single: sc.materials.len() == 1,
            youngs,
            wave_speed: sc.materials.iter().map(|m| m.longitudinal_wave_speed(m.density)).collect(),
        }
    }

    /// What [`Stabilisation::pair`] reads of the lower particle `i`, once per row.
    #[inline(always)]
    pub(super) fn row(&self, sc: &Scene, topo: &Topology, u: &[Vector3<f64>], v: &[Vector3<f64>], h: &[Matrix3<f64>], i: usize) -> Row {
        let mi = sc.material[i] as usize;
        Row { x: topo.x(i), u: u[i], v: v[i], h: h[i], youngs: self.youngs[mi], density: sc.materials[mi].density, wave_speed: self.wave_speed[mi] }
    }

    /// The hourglass and viscosity force on `i` from the pair `(i, j)` per unit `V_i V_j` (the force on `i`
    /// is this times `V_i V_j`; on `j`, its negative times `V_i V_j`: both terms are antisymmetric), with
    /// `ri` the [`Stabilisation::row`] of `i`. Failed particles have no pairs, so none of them enters.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn pair(
        &self,
        sc: &Scene,
        topo: &Topology,
        u: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: &[Matrix3<f64>],
        ri: &Row,
        j: usize,
        w: f64,
        gw: Vector3<f64>,
    ) -> Vector3<f64> {
        let xij0 = topo.x(j) - ri.x;
        let du = u[j] - ri.u;
        let mut out = Vector3::zeros();
        if self.hourglass > 0.0 {
            let e = if self.single { ri.youngs } else { 0.5 * (ri.youngs + self.youngs[sc.material[j] as usize]) };
            out += hourglass_pair(xij0, du, &(ri.h + h[j]), 1.0, w, e, self.hourglass);
        }
        let [a, b] = self.viscosity;
        if a > 0.0 || b > 0.0 {
            let mj = sc.material[j] as usize;
            let rho0 = 0.5 * (ri.density + sc.materials[mj].density);
            let c = 0.5 * (ri.wave_speed + self.wave_speed[mj]);
            // dWt/dr from the raw gradient: gradWt = dWt/dr (X_i - X_j)/r, so dWt/dr = -|gradWt| (dW/dr <= 0).
            out += viscosity_pair(-(xij0 + du), ri.v - v[j], -gw.norm(), 1.0, rho0, c, sc.numerics.h, a, b);
        }
        out
    }
}

/// The lower particle's part of a stabilisation pair term, read once per row ([`Stabilisation::row`]).
pub(super) struct Row {
    x: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    h: Matrix3<f64>,
    youngs: f64,
    density: f64,
    wave_speed: f64,
}
