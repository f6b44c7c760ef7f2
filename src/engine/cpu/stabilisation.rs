//! The stabilisation pair forces of the force pass (SPEC §12): hourglass penalty (`hourglass_pair`, four
//! half pairs at a time) and artificial viscosity, with their per-material constants.

use nalgebra::{Matrix3, Vector3};

use super::pairs::Topology;
use super::lanes::{self, L, LANES, V};
use crate::physics::stabilisation::viscosity_pair;
use crate::scene::Scene;

/// The stabilisation pair forces of a scene (SPEC §12) with their per-material constants.
pub(super) struct Stabilisation<'a> {
    pub(super) on: bool,
    hourglass: f64,
    viscosity: [f64; 2],
    /// Every material has the same Young's modulus (one material, or the bars' defect, which differs in its
    /// hardening only): a pair's mean is the lower particle's, exactly (`0.5 (E + E) = E`).
    same_youngs: bool,
    youngs: &'a [f64],
    /// Longitudinal wave speed per material at its reference density.
    wave_speed: Vec<f64>,
}

impl<'a> Stabilisation<'a> {
    pub(super) fn of(sc: &Scene, youngs: &'a [f64]) -> Self {
        let (hourglass, viscosity) = (sc.numerics.hourglass, sc.numerics.viscosity);
        Stabilisation {
            on: hourglass > 0.0 || sc.numerics.viscosity_on(),
            hourglass,
            viscosity,
            same_youngs: youngs.iter().all(|&e| e == youngs[0]),
            youngs,
            wave_speed: sc.materials.iter().map(|m| m.longitudinal_wave_speed(m.density)).collect(),
        }
    }

    /// What the pair terms read of the lower particle `i`, once per row.
    #[inline(always)]
    pub(super) fn row(&self, sc: &Scene, topo: &Topology, u: &[Vector3<f64>], v: &[Vector3<f64>], h: &[Matrix3<f64>], i: usize) -> Row {
        let mi = sc.material[i] as usize;
        Row { x: topo.x(i), u: u[i], v: v[i], h: h[i], youngs: self.youngs[mi], density: sc.materials[mi].density, wave_speed: self.wave_speed[mi] }
    }

    /// The hourglass force on `i` from the half pairs `(i, js[k])` of the lanes `k`, per unit `V_i V_j` (the
    /// force on `i` is this times `V_i V_j`; on `j`, its negative times `V_i V_j`: the term is antisymmetric),
    /// with `ri` the [`Stabilisation::row`] of `i`: `hourglass_pair` lane by lane, operation for operation.
    /// Failed particles have no pairs, so none of them enters.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn hourglass(&self, sc: &Scene, u: &[Vector3<f64>], h: &[Matrix3<f64>], ri: &Row, js: &[usize; LANES], w: L) -> V {
        let x0j = [L::gather(js, |j| sc.x0[j][0]), L::gather(js, |j| sc.x0[j][1]), L::gather(js, |j| sc.x0[j][2])];
        let xij0 = lanes::sub_v(x0j, lanes::splat_v(&ri.x));
        let du = lanes::sub_v(lanes::vectors(u, js), lanes::splat_v(&ri.u));
        let hsum = lanes::add_m(lanes::splat_m(&ri.h), lanes::matrices(h, js));
        let e = if self.same_youngs { L::splat(ri.youngs) } else { L::gather(js, |j| 0.5 * (ri.youngs + self.youngs[sc.material[j] as usize])) };
        // hourglass_pair(xij0, du, &hsum, 1.0, w, e, alpha): its `0.5 alpha vj` with `vj = 1` is `0.5 alpha`.
        let xij = lanes::add_v(xij0, du);
        let dev = lanes::sub_v(lanes::mat_vec(&hsum, &xij0), lanes::scale_v(du, L::splat(2.0)));
        let dot = lanes::dot(&dev, &xij);
        let k = L::splat(0.5 * self.hourglass) * w * e * dot / (lanes::norm_squared(&xij0) * lanes::norm_squared(&xij));
        lanes::scale_v([-xij[0], -xij[1], -xij[2]], k)
    }

    /// Whether the hourglass term is on (else [`Stabilisation::hourglass`] is not called).
    pub(super) fn hourglass_on(&self) -> bool {
        self.hourglass > 0.0
    }

    /// The viscosity force on `i` from the pair `(i, j)` per unit `V_i V_j` (antisymmetric, as the hourglass
    /// force), `None` where the viscosity is off.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn viscosity(&self, sc: &Scene, topo: &Topology, u: &[Vector3<f64>], v: &[Vector3<f64>], ri: &Row, j: usize, gw: Vector3<f64>) -> Option<Vector3<f64>> {
        let [a, b] = self.viscosity;
        if a <= 0.0 && b <= 0.0 {
            return None;
        }
        let xij0 = topo.x(j) - ri.x;
        let du = u[j] - ri.u;
        let mj = sc.material[j] as usize;
        let rho0 = 0.5 * (ri.density + sc.materials[mj].density);
        let c = 0.5 * (ri.wave_speed + self.wave_speed[mj]);
        // dWt/dr from the raw gradient: gradWt = dWt/dr (X_i - X_j)/r, so dWt/dr = -|gradWt| (dW/dr <= 0).
        Some(viscosity_pair(-(xij0 + du), ri.v - v[j], -gw.norm(), 1.0, rho0, c, sc.numerics.h, a, b))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::stabilisation::hourglass_pair;

    /// The four-lane hourglass force is `hourglass_pair` of each lane's pair, bit for bit, on a bar with
    /// displacements and displacement gradients of mixed magnitudes.
    #[test]
    fn hourglass_lanes_are_hourglass_pair_bit_for_bit() {
        let sc = crate::config::Config::shipped("bar-5k", &[]).unwrap().build_scene();
        let n = sc.len();
        let wobble = |i: usize, c: usize| ((i * 7 + c * 13) as f64 * 0.37).sin() * 10f64.powi((i + c) as i32 % 5 - 6);
        let u: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::from_fn(|c, _| wobble(i, c))).collect();
        let h: Vec<Matrix3<f64>> = (0..n).map(|i| Matrix3::from_fn(|r, c| wobble(i + r, c + 3) * 1e4)).collect();
        let shipped: Vec<f64> = sc.materials.iter().map(|m| m.youngs_modulus()).collect();
        // The bar's two materials (the defect's differs in hardening only) share E: the lanes take the lower
        // particle's; with the defect's E changed, they gather the pair's mean.
        let stiffer_defect = vec![shipped[0], 1.1 * shipped[1]];
        let (mut checked, mut mixed) = (0, 0);
        let x = |j: usize| super::super::v3(&sc.x0[j]);
        for (youngs, same) in [(&shipped, true), (&stiffer_defect, false)] {
            let stab = Stabilisation::of(&sc, youngs);
            assert!(stab.hourglass_on(), "bar-5k ships with hourglass control");
            assert_eq!(stab.same_youngs, same);
            for i in (0..n).step_by(97) {
                let ei = youngs[sc.material[i] as usize];
                let ri = Row { x: x(i), u: u[i], v: Vector3::zeros(), h: h[i], youngs: ei, density: 0.0, wave_speed: 0.0 };
                let js: Vec<usize> = sc.pairs.row(i).map(|(_, j)| j).collect();
                for chunk in js.chunks(LANES) {
                    let lanes_js: [usize; LANES] = std::array::from_fn(|k| chunk[k.min(chunk.len() - 1)]);
                    let w = L(std::array::from_fn(|k| 0.3 + 0.1 * k as f64));
                    let got = stab.hourglass(&sc, &u, &h, &ri, &lanes_js, w);
                    for (k, &j) in chunk.iter().enumerate() {
                        let e = 0.5 * (ei + youngs[sc.material[j] as usize]);
                        let want = hourglass_pair(x(j) - ri.x, u[j] - ri.u, &(ri.h + h[j]), 1.0, w.0[k], e, stab.hourglass);
                        assert_eq!(lanes::lane(&got, k).map(f64::to_bits), want.map(f64::to_bits), "pair ({i}, {j})");
                        checked += 1;
                        mixed += usize::from(sc.material[i] != sc.material[j]);
                    }
                }
            }
        }
        assert!(checked > 2000 && mixed > 0, "{checked} pairs checked, {mixed} of them across the defect's edge");
        println!("{checked} pairs checked, {mixed} of them across the defect's edge");
    }
}
