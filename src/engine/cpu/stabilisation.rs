//! The stabilisation pair forces of the force pass (SPEC §12): hourglass penalty (`hourglass_pair`) and
//! artificial viscosity (`viscosity_pair`), four half pairs at a time, with their per-material constants.

use nalgebra::{Matrix3, Vector3};

use super::pairs::Topology;
use super::lanes::{self, L, LANES, V};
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
    /// Every material has the same reference density and wave speed (the rings' one material; the bars'
    /// defect differs in its hardening only): the viscosity's pair means are the lower particle's, exactly.
    same_wave_speed: bool,
}

impl<'a> Stabilisation<'a> {
    pub(super) fn of(sc: &Scene, youngs: &'a [f64]) -> Self {
        let (hourglass, viscosity) = (sc.numerics.hourglass, sc.numerics.viscosity);
        let wave_speed: Vec<f64> = sc.materials.iter().map(|m| m.longitudinal_wave_speed(m.density)).collect();
        let same_wave_speed = sc.materials.iter().zip(&wave_speed).all(|(m, &c)| m.density == sc.materials[0].density && c == wave_speed[0]);
        Stabilisation {
            on: hourglass > 0.0 || sc.numerics.viscosity_on(),
            hourglass,
            viscosity,
            same_youngs: youngs.iter().all(|&e| e == youngs[0]),
            youngs,
            wave_speed,
            same_wave_speed,
        }
    }

    /// What the pair terms read of the lower particle `i`, once per row.
    #[inline(always)]
    pub(super) fn row(&self, sc: &Scene, topo: &Topology, u: &[Vector3<f64>], v: &[Vector3<f64>], h: &[Matrix3<f64>], i: usize) -> Row {
        let mi = sc.material[i] as usize;
        Row { x: topo.x(i), u: u[i], v: v[i], h: h[i], youngs: self.youngs[mi], density: sc.materials[mi].density, wave_speed: self.wave_speed[mi] }
    }

    /// The stabilisation force on `i` from the half pairs `(i, js[k])` of the lanes `k`, per unit `V_i V_j`
    /// (the force on `i` is this times `V_i V_j`; on `j`, its negative times `V_i V_j`: both terms are
    /// antisymmetric): `0 + hourglass + viscosity`, the terms that are on, with `ri` the
    /// [`Stabilisation::row`] of `i`, `w` the lanes' `Wt_ij` and `g` their `gradWt_ij`. Lane by lane it is
    /// `hourglass_pair` and `viscosity_pair`, operation for operation, so results are those of one pair at a
    /// time, bit for bit (tests below). The two share the current separation. Failed particles have no
    /// pairs, so none of them enters.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn forces(&self, sc: &Scene, u: &[Vector3<f64>], v: &[Vector3<f64>], h: &[Matrix3<f64>], ri: &Row, js: &[usize; LANES], w: L, g: &[Vector3<f64>; LANES]) -> V {
        let x0j = [L::gather(js, |j| sc.x0[j][0]), L::gather(js, |j| sc.x0[j][1]), L::gather(js, |j| sc.x0[j][2])];
        let xij0 = lanes::sub_v(x0j, lanes::splat_v(&ri.x));
        let du = lanes::sub_v(lanes::vectors(u, js), lanes::splat_v(&ri.u));
        // `x_j - x_i`, current.
        let xij = lanes::add_v(xij0, du);
        let mut s = [L::splat(0.0); 3];
        if self.hourglass > 0.0 {
            let hsum = lanes::add_m(lanes::splat_m(&ri.h), lanes::matrices(h, js));
            let e = if self.same_youngs { L::splat(ri.youngs) } else { L::gather(js, |j| 0.5 * (ri.youngs + self.youngs[sc.material[j] as usize])) };
            // hourglass_pair(xij0, du, &hsum, 1.0, w, e, alpha): its `0.5 alpha vj` with `vj = 1` is `0.5 alpha`.
            let dev = lanes::sub_v(lanes::mat_vec(&hsum, &xij0), lanes::scale_v(du, L::splat(2.0)));
            let dot = lanes::dot(&dev, &xij);
            let k = L::splat(0.5 * self.hourglass) * w * e * dot / (lanes::norm_squared(&xij0) * lanes::norm_squared(&xij));
            s = lanes::add_v(s, lanes::scale_v(lanes::neg_v(xij), k));
        }
        let [a, b] = self.viscosity;
        if a > 0.0 || b > 0.0 {
            // viscosity_pair(x_i - x_j, v_i - v_j, -|gradWt|, 1.0, rho0, c, h, a, b), with the pair's means of
            // the reference density and the wave speed (the lower particle's where all materials share them).
            let x = lanes::neg_v(xij);
            let vij = lanes::sub_v(lanes::splat_v(&ri.v), lanes::vectors(v, js));
            let (rho0, c) = if self.same_wave_speed {
                (L::splat(ri.density), L::splat(ri.wave_speed))
            } else {
                let mat = |j: usize| sc.material[j] as usize;
                (L::gather(js, |j| 0.5 * (ri.density + sc.materials[mat(j)].density)), L::gather(js, |j| 0.5 * (ri.wave_speed + self.wave_speed[mat(j)])))
            };
            let vr = lanes::dot(&vij, &x);
            let r2 = lanes::norm_squared(&x);
            let hk = sc.numerics.h;
            let mu = L::splat(hk) * vr / (r2 + L::splat(0.01 * hk * hk));
            let pi_rho = L::splat(-a) * c * mu + L::splat(b) * mu * mu;
            let gv = [L::from_fn(|k| g[k].x), L::from_fn(|k| g[k].y), L::from_fn(|k| g[k].z)];
            // dWt/dr from the raw gradient: gradWt = dWt/dr (X_i - X_j)/r, so dWt/dr = -|gradWt| (dW/dr <= 0).
            let dwdr = -lanes::norm_squared(&gv).sqrt();
            let f = rho0 * pi_rho * dwdr / r2.sqrt();
            // Only approaching pairs (`v_ij . x_ij < 0`); the others add `+0`, as viscosity_pair's zero does.
            let [v0, v1, v2] = lanes::scale_v(lanes::neg_v(x), f);
            let approaching = |k: usize| vr.0[k] < 0.0;
            s = lanes::add_v(s, [v0.keep_where(approaching), v1.keep_where(approaching), v2.keep_where(approaching)]);
        }
        s
    }
}

impl Stabilisation<'_> {
    /// Whether the hourglass term is the only stabilisation term on (the shipped numerics): then the force
    /// loop forms it with [`Stabilisation::hourglass_avx2`] where the CPU has AVX2.
    pub(super) fn hourglass_alone(&self) -> bool {
        self.hourglass > 0.0 && self.viscosity == [0.0, 0.0]
    }

    /// What [`Stabilisation::hourglass_avx2`] takes of the lower particle `i` and of the constants, formed
    /// once a row from its [`Stabilisation::row`] `ri`: held in locals, the compiler keeps them in
    /// registers across the row (read through references, it read them again every pair, since the row's
    /// scatters might have written them).
    ///
    /// Safety: the CPU has AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn hourglass_row(&self, ri: &Row) -> HourglassRow {
        use lanes::avx::{load3, load_columns};
        HourglassRow {
            h: load_columns(ri.h.as_ptr()),
            x: load3(ri.x.as_ptr()),
            u: load3(ri.u.as_ptr()),
            half_alpha: 0.5 * self.hourglass,
            youngs: ri.youngs,
            same_youngs: self.same_youngs,
        }
    }

    /// The hourglass force on `i` from the half pair `(i, j)` per unit `V_i V_j`, in lanes 0-2 (x, y, z) of
    /// one AVX2 register: what [`Stabilisation::forces`] gives with the viscosity off, `0 + hourglass_pair`,
    /// for one pair, with the pair's 3-vectors in one register each, where `forces` takes four pairs a
    /// lane each and spends most of its instructions moving each neighbour's 15 numbers into the lanes
    /// (docs/speed-history.md, 2026-12-21). The same IEEE operations in the same order, so the same bits
    /// (tests below); no fused multiply-add. `r` is [`Stabilisation::hourglass_row`] of `i`, `w` the
    /// pair's `Wt_ij`; `x0`, `u` and `h` the particles' reference positions, displacements and `H`.
    ///
    /// Safety: the CPU has AVX2 and FMA; `j` is an index of `x0`, `u` and `h`.
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn hourglass_avx2(&self, sc: &Scene, x0: &[[f64; 3]], u: &[Vector3<f64>], h: &[Matrix3<f64>], r: &HourglassRow, j: usize, w: f64) -> std::arch::x86_64::__m256d {
        use lanes::avx::{add_columns, load3, mat_vec, sum3};
        use std::arch::x86_64::*;
        let xij0 = _mm256_sub_pd(load3(x0.as_ptr().add(j).cast()), r.x);
        let du = _mm256_sub_pd(load3(u.as_ptr().add(j).cast()), r.u);
        let xij = _mm256_add_pd(xij0, du);
        let hsum = add_columns(&r.h, h.as_ptr().add(j).cast());
        // `du * 2` is `du + du` exactly.
        let dev = _mm256_sub_pd(mat_vec(&hsum, xij0), _mm256_add_pd(du, du));
        let dot = sum3(_mm256_mul_pd(dev, xij));
        // nalgebra's `norm_squared` is `0 + dot`: left out, exactly, since a sum of squares is never -0.
        let (r0, r1) = (sum3(_mm256_mul_pd(xij0, xij0)), sum3(_mm256_mul_pd(xij, xij)));
        let e = if r.same_youngs { r.youngs } else { 0.5 * (r.youngs + self.youngs[sc.material[j] as usize]) };
        let k = r.half_alpha * w * e * dot / (r0 * r1);
        // `0 + (-x_ij) k`, which is `0 - x_ij k` exactly (a zero lane gives +0 either way).
        _mm256_sub_pd(_mm256_setzero_pd(), _mm256_mul_pd(xij, _mm256_set1_pd(k)))
    }
}

/// [`Stabilisation::hourglass_row`]: the lower particle's `H` (its columns), `X` and `u` in registers,
/// `0.5 alpha`, its Young's modulus and whether every material shares it.
#[cfg(target_arch = "x86_64")]
pub(super) struct HourglassRow {
    h: [std::arch::x86_64::__m256d; 3],
    x: std::arch::x86_64::__m256d,
    u: std::arch::x86_64::__m256d,
    half_alpha: f64,
    youngs: f64,
    same_youngs: bool,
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
    use crate::physics::stabilisation::{hourglass_pair, viscosity_pair};

    /// The four-lane stabilisation force (and, with the hourglass alone on AVX2, the one-pair-at-a-time
    /// `hourglass_avx2`) is `0 + hourglass_pair + viscosity_pair` of each lane's pair, bit for
    /// bit (the scalar loop's `0 + hourglass`, then `+= viscosity`, zero for pairs not approaching), on a bar
    /// with displacements, velocities and displacement gradients of mixed magnitudes: each term alone and
    /// both, with the materials' shared constants and with a defect of its own stiffness and density (the
    /// gathered means).
    #[test]
    fn stabilisation_lanes_are_the_pair_functions_bit_for_bit() {
        let wobble = |i: usize, c: usize| ((i * 7 + c * 13) as f64 * 0.37).sin() * 10f64.powi((i + c) as i32 % 5 - 6);
        let (mut checked, mut mixed, mut approaching, mut one_at_a_time) = (0, 0, 0, 0);
        for (hourglass, viscosity) in [("0.3", "0"), ("0", "1"), ("0.3", "1")] {
            let set = [format!("numerics.hourglass={hourglass}"), format!("numerics.viscosity_alpha={viscosity}"), format!("numerics.viscosity_beta={viscosity}")];
            let shipped_scene = crate::config::Config::shipped("bar-5k", &set).unwrap().build_scene();
            let mut denser_defect = shipped_scene.clone();
            denser_defect.materials[1].density *= 1.05;
            let n = shipped_scene.len();
            let u: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::from_fn(|c, _| wobble(i, c))).collect();
            // Velocities of either sign along every direction, so that some pairs approach and some part.
            let v: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::from_fn(|c, _| wobble(i + 3, c + 1) * 1e6)).collect();
            let h: Vec<Matrix3<f64>> = (0..n).map(|i| Matrix3::from_fn(|r, c| wobble(i + r, c + 3) * 1e4)).collect();
            let shipped: Vec<f64> = shipped_scene.materials.iter().map(|m| m.youngs_modulus()).collect();
            // The bar's two materials (the defect's differs in hardening only) share E, density and wave speed:
            // the lanes take the lower particle's; with the defect's changed, they gather the pair's means.
            let stiffer_defect = vec![shipped[0], 1.1 * shipped[1]];
            for (sc, youngs, same) in [(&shipped_scene, &shipped, true), (&denser_defect, &stiffer_defect, false)] {
                let stab = Stabilisation::of(sc, youngs);
                assert!(stab.on);
                assert_eq!((stab.same_youngs, stab.same_wave_speed), (same, same));
                let spline = crate::physics::kernel::Spline::new(sc.numerics.h);
                let x = |j: usize| super::super::v3(&sc.x0[j]);
                for i in (0..n).step_by(97) {
                    let mi = sc.material[i] as usize;
                    let ei = youngs[mi];
                    let ri = Row { x: x(i), u: u[i], v: v[i], h: h[i], youngs: ei, density: sc.materials[mi].density, wave_speed: stab.wave_speed[mi] };
                    let js: Vec<usize> = sc.pairs.row(i).map(|(_, j)| j).collect();
                    for chunk in js.chunks(LANES) {
                        let lanes_js: [usize; LANES] = std::array::from_fn(|k| chunk[k.min(chunk.len() - 1)]);
                        let w = L(std::array::from_fn(|k| 0.3 + 0.1 * k as f64));
                        let d: Vec<Vector3<f64>> = lanes_js.iter().map(|&j| x(i) - x(j)).collect();
                        let (mut ws, mut gs) = (vec![0.0; LANES], vec![Vector3::zeros(); LANES]);
                        spline.rows(&d, &mut ws, &mut gs);
                        let g: [Vector3<f64>; LANES] = std::array::from_fn(|k| gs[k]);
                        let got = stab.forces(sc, &u, &v, &h, &ri, &lanes_js, w, &g);
                        for (k, &j) in chunk.iter().enumerate() {
                            let mj = sc.material[j] as usize;
                            let mut want = Vector3::zeros();
                            if stab.hourglass > 0.0 {
                                let e = 0.5 * (ei + youngs[mj]);
                                want += hourglass_pair(x(j) - ri.x, u[j] - ri.u, &(ri.h + h[j]), 1.0, w.0[k], e, stab.hourglass);
                            }
                            if stab.viscosity != [0.0, 0.0] {
                                let rho0 = 0.5 * (ri.density + sc.materials[mj].density);
                                let c = 0.5 * (ri.wave_speed + stab.wave_speed[mj]);
                                let [a, b] = stab.viscosity;
                                let f = viscosity_pair(-((x(j) - ri.x) + (u[j] - ri.u)), ri.v - v[j], -g[k].norm(), 1.0, rho0, c, sc.numerics.h, a, b);
                                approaching += usize::from(f != Vector3::zeros());
                                want += f;
                            }
                            assert_eq!(lanes::lane(&got, k).map(f64::to_bits), want.map(f64::to_bits), "pair ({i}, {j}), hourglass {hourglass}, viscosity {viscosity}");
                            #[cfg(target_arch = "x86_64")]
                            if stab.hourglass_alone() && lanes::avx2() {
                                // SAFETY: AVX2 and FMA are there; j is a particle of the scene, u and h hold one entry each.
                                let one = unsafe { stab.hourglass_avx2(sc, &sc.x0, &u, &h, &stab.hourglass_row(&ri), j, w.0[k]) };
                                let mut lanes3 = [0.0; 4];
                                // SAFETY: four f64 written to an array of four.
                                unsafe { std::arch::x86_64::_mm256_storeu_pd(lanes3.as_mut_ptr(), one) };
                                assert_eq!(Vector3::new(lanes3[0], lanes3[1], lanes3[2]).map(f64::to_bits), want.map(f64::to_bits), "pair ({i}, {j}) one at a time");
                                one_at_a_time += 1;
                            }
                            checked += 1;
                            mixed += usize::from(sc.material[i] != sc.material[j]);
                        }
                    }
                }
            }
        }
        assert!(checked > 6000 && mixed > 0 && approaching > 1000, "{checked} pairs checked, {mixed} of them across the defect's edge, {approaching} approaching");
        assert!(one_at_a_time > 1000 || !lanes::avx2(), "{one_at_a_time} pairs checked one at a time");
        println!("{checked} pairs checked, {mixed} of them across the defect's edge, {approaching} with a viscous force, {one_at_a_time} also one at a time (AVX2)");
    }
}
