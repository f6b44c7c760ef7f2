//! The neighbour loops of the cpu engine (SPEC §2, §3, §4, §12) on half pairs: each pair's term is formed
//! once and added to both particles on the coloured block schedule (`schedule.rs`), then each particle's
//! sums are finished in a parallel map. Per particle the terms are added in a fixed order, so results do
//! not depend on the number of threads.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use std::marker::PhantomData;
use std::ops::Range;

use super::lanes::{self, BlockLoop, L, LANES};
use super::pairs::{Rows, Topology};
use super::schedule::{Scatter, TO_I, TO_J};
use super::stabilisation::Stabilisation;
use super::{body_force, v3, CpuEngine, Scratch, CHUNK};
use crate::physics::kinematics::{det_minus_one, GradientSums};
use crate::scene::Scene;

#[cfg(target_arch = "x86_64")]
mod rows;

/// A particle's `F` and `Fdot` sums (`GradientSums::a` of `u` and of `v`) as the deformation loop adds to
/// them: column `c` of both side by side, `cols[c] = [F[0,c], F[1,c], F[2,c], Fdot[0,c], Fdot[1,c],
/// Fdot[2,c]]`, so that a pair's term is three runs of six products (`d g_c`, `d = [du, dv]`) that the
/// compiler forms in vector registers. The same fused products and sums, element by element, as
/// `GradientSums::add` on `u` and on `v` apart.
type Cols = [[f64; 6]; 3];

/// `cols += d (x) g`: element `(r, c)` gains `d[r] * g[c]`, rounded once (`mul_add`: one FMA instruction
/// under `lanes::run_block`'s AVX2 variant; 0.80 of the unfused pass's time, measured 2026-12-21).
#[inline(always)]
fn add_cols(cols: &mut Cols, d: &[f64; 6], g: Vector3<f64>) {
    for (col, &gc) in cols.iter_mut().zip(g.iter()) {
        for (a, &dr) in col.iter_mut().zip(d) {
            *a = dr.mul_add(gc, *a);
        }
    }
}

/// The memory of each particle's `[F, Fdot]` as room for the deformation loop's [`Cols`] (both are 18
/// `f64`; the layouts differ): the pass zeroes it, sums into it as `Cols`, and then writes each particle's
/// `[F, Fdot]` over it from those sums ([`matrices_of`]).
fn as_cols(fd: &mut [[Matrix3<f64>; 2]]) -> &mut [Cols] {
    const _: () = assert!(std::mem::size_of::<[Matrix3<f64>; 2]>() == std::mem::size_of::<Cols>());
    const _: () = assert!(std::mem::align_of::<[Matrix3<f64>; 2]>() == std::mem::align_of::<Cols>());
    // SAFETY: `Matrix3<f64>` is an array of 9 `f64` (nalgebra's `ArrayStorage`, `repr(transparent)` over
    // `[[f64; 3]; 3]`), so both types are 18 `f64` of the same size and alignment (checked above), with
    // every bit pattern valid; the borrow of `fd` passes to the result.
    unsafe { std::slice::from_raw_parts_mut(fd.as_mut_ptr().cast::<Cols>(), fd.len()) }
}

/// `[F sum, Fdot sum]` as matrices.
fn matrices_of(cols: &Cols) -> [Matrix3<f64>; 2] {
    let m = |o: usize| Matrix3::from_fn(|r, c| cols[c][o + r]);
    [m(0), m(3)]
}

/// What the deformation pass sums into per particle: the [`Cols`] of `F` and `Fdot`, with the `Wt` sums
/// (`GradientSums::b` of `u` and `v`) beside them where some particle needs those.
trait DeformationSums {
    /// Whether the `Wt` sums are there ([`DeformationSums::sums`] gives them).
    const WT: bool;
    fn sums(&mut self) -> (&mut Cols, Option<&mut [Vector3<f64>; 2]>);
}

impl DeformationSums for (&mut Cols, &mut [Vector3<f64>; 2]) {
    const WT: bool = true;

    #[inline(always)]
    fn sums(&mut self) -> (&mut Cols, Option<&mut [Vector3<f64>; 2]>) {
        (&mut *self.0, Some(&mut *self.1))
    }
}

impl DeformationSums for Cols {
    const WT: bool = false;

    #[inline(always)]
    fn sums(&mut self) -> (&mut Cols, Option<&mut [Vector3<f64>; 2]>) {
        (self, None)
    }
}

/// The deformation sums of one block's half pairs into `A`, with the `Wt` sums (`GradientSums::b`) where
/// `A` has them. The pair `(j, i)`'s term from the pair `(i, j)`'s `d = f_j - f_i` and `gw = gradWt_ij` is
/// the term with both signs flipped, exactly: `d (x) (gw V_i)`, and `-d V_i Wt` for the `Wt` sum.
struct DeformationLoop<'a, A> {
    topo: &'a Topology<'a>,
    u: &'a [Vector3<f64>],
    v: &'a [Vector3<f64>],
    vol: &'a [f64],
    sums: PhantomData<A>,
}

impl<A: DeformationSums> BlockLoop for DeformationLoop<'_, A> {
    type Acc = A;

    #[inline(always)]
    fn block(&self, acc: &mut Scatter<A>, block: Range<usize>) {
        let DeformationLoop { topo, u, v, vol, .. } = self;
        let mut rows = Rows::default();
        for i in block {
            let (mut sa, mut sb): (Cols, [Vector3<f64>; 2]) = Default::default();
            let (ui, vi, voli) = (u[i], v[i], vol[i]);
            for p in topo.half_pairs(i, &mut rows) {
                let (du, dv) = (u[p.j] - ui, v[p.j] - vi);
                let d = [du.x, du.y, du.z, dv.x, dv.y, dv.z];
                if p.to_i {
                    let vj = vol[p.j];
                    add_cols(&mut sa, &d, p.g * vj);
                    if A::WT {
                        sb[0] += du * (vj * p.w);
                        sb[1] += dv * (vj * p.w);
                    }
                }
                if p.to_j {
                    let (a, b) = acc.at(p.j).sums();
                    add_cols(a, &d, p.g * voli);
                    if let Some(b) = b {
                        b[0] -= du * (voli * p.w);
                        b[1] -= dv * (voli * p.w);
                    }
                }
            }
            let (a, b) = acc.at(i).sums();
            for (col, own) in a.iter_mut().zip(&sa) {
                for (x, y) in col.iter_mut().zip(own) {
                    *x += y;
                }
            }
            if let Some(b) = b {
                b[0] += sb[0];
                b[1] += sb[1];
            }
        }
    }
}

impl CpuEngine {
    /// `H_i = sum_j V_j (u_j - u_i) (x) gW_ij` over the active pairs with the current kernel (SPEC §2).
    pub(super) fn displacement_gradient(&self, i: usize) -> Matrix3<f64> {
        let topo = topology!(self);
        let mut su = GradientSums::default();
        for (j, w, gw) in topo.full_row(i) {
            su.add(self.u[j] - self.u[i], self.scene.volume[j], w, gw);
        }
        su.gradient(&self.kernel[i])
    }

    /// Deformation pass (SPEC §2): `F = I + sum V_j (u_j - u_i) (x) gW_ij`, `Fdot` likewise from `v`.
    pub(super) fn deformation_pass(&mut self) {
        let topo = topology!(self);
        let (u, v, vol) = (&self.u, &self.v, &self.scene.volume);
        // The `Wt` sums meet only the `c` of the kernel correction, zero for every particle that the corrected
        // kernel did not fall back from: skipped when no particle has one (their gradient term is 0 anyway).
        let with_w = self.kernel.iter().any(|k| k.c != Vector3::zeros());
        let (kernel, mp, f_off) = (&self.kernel, &self.mp, &self.f_off);
        // `[F, Fdot]` from the `u` and `v` sums: F = I + H + F_off, where an empty F_off is zero (adding the
        // zero keeps the arithmetic, and a -0.0, as with a stored one).
        let finish = |i: usize, su: &GradientSums, sv: &GradientSums| {
            let off = if f_off.is_empty() { Matrix3::zeros() } else { f_off[i] };
            [Matrix3::identity() + su.gradient(&kernel[i]) + off, sv.gradient(&kernel[i])]
        };
        // The sums go into F and Fdot themselves, then each particle's are finished in place; the `Wt` sums,
        // where some particle needs them, into scratch of the pass's own (48 B a particle, and 16 B of
        // references pairing it with `fd`: 23 MB at 366k), freed at its end. Failed particles keep their F
        // and Fdot (they have no pairs, but their row adds zeros).
        let kept: Vec<(usize, [Matrix3<f64>; 2])> = (0..mp.len()).filter(|&i| mp[i].failed).map(|i| (i, self.fd[i])).collect();
        self.fd.par_iter_mut().with_min_len(CHUNK).for_each(|fd| *fd = [Matrix3::zeros(); 2]);
        let mut wt = Vec::new();
        let cols = as_cols(&mut self.fd);
        if with_w {
            wt = vec![[Vector3::zeros(); 2]; u.len()];
            let mut both: Vec<(&mut Cols, &mut [Vector3<f64>; 2])> = cols.iter_mut().zip(wt.iter_mut()).collect();
            let sums = DeformationLoop { topo: &topo, u, v, vol, sums: PhantomData };
            self.half.run(&mut both, |acc, block| lanes::run_block(&sums, acc, block));
        } else {
            let sums = DeformationLoop { topo: &topo, u, v, vol, sums: PhantomData };
            self.half.run(cols, |acc, block| lanes::run_block(&sums, acc, block));
        }
        self.fd.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(|(i, fd)| {
            if !mp[i].failed {
                let [a_u, a_v] = matrices_of(&as_cols(std::slice::from_mut(fd))[0]);
                let [b_u, b_v] = wt.get(i).copied().unwrap_or([Vector3::zeros(); 2]);
                *fd = finish(i, &GradientSums { a: a_u, b: b_u }, &GradientSums { a: a_v, b: b_v });
            }
        });
        for (i, fd) in kept {
            self.fd[i] = fd;
        }
    }

    /// Force pass (SPEC §3, §4, §12): `a^n` (internal, stabilisation and body forces), then `v^{n+1/2}`,
    /// prescribed velocities, and the work of the body force, the stabilisation forces and the prescribed
    /// velocities. The velocity update follows the force loop (the viscosity reads neighbours' `v^{n-1/2}`).
    pub(super) fn force_pass(&mut self) {
        if self.q_mat.len() != self.scene.len() {
            // Released by an observe and no stress pass since: formed from the stress, as a load does.
            (self.q_mat, self.q_vec) = (0..self.scene.len()).map(|i| self.stress_products(i)).unzip();
        }
        let topo = topology!(self);
        let sc = &*self.scene;
        let dt = self.dt;
        let (q_mat, q_vec, u, v) = (&self.q_mat, &self.q_vec, &self.u, &self.v);
        let stab = Stabilisation::of(sc, &self.youngs);
        // Per particle: the internal force and the stabilisation force, both per unit `V_i`, zeroed in the
        // parallel map that forms `H = F - I` for the hourglass term (not by the calling thread alone, nor in
        // a parallel map of their own: each waits for the pool's threads).
        let Scratch { h, forces, .. } = &mut self.scratch;
        // Every entry is written below: kept from the last step, not cleared.
        forces.resize(sc.len(), [Vector3::zeros(); 2]);
        if stab.on {
            h.resize(sc.len(), Matrix3::zeros());
            h.par_iter_mut().zip(forces.par_iter_mut()).zip(self.fd.par_iter()).with_min_len(CHUNK).for_each(|((h, f), fd)| {
                *h = fd[0] - Matrix3::identity();
                *f = [Vector3::zeros(); 2];
            });
        } else {
            h.clear();
            forces.par_iter_mut().with_min_len(CHUNK).for_each(|f| *f = [Vector3::zeros(); 2]);
        }
        // `q = P c` is zero wherever the corrected kernel did not fall back: its term is then skipped.
        let with_w = q_vec.iter().any(|q| *q != Vector3::zeros());
        let rows_avx2 = stab.hourglass_alone() && !with_w && self.uniform_volume && lanes::avx2();
        let force_loop = ForceLoop { topo: &topo, sc, q_mat, q_vec, u, v, h, stab: &stab, with_w, rows_avx2 };
        self.half.run(forces, |acc, block| lanes::run_block(&force_loop, acc, block));
        let loaded = sc.loading.is_some();
        let body_load = &self.body_load;
        self.acc
            .par_iter_mut()
            .zip(self.v.par_iter_mut())
            .zip(self.wext.par_iter_mut())
            .zip(self.wbody.par_iter_mut())
            .zip(self.wstab.par_iter_mut())
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(i, ((((acc, v), wext), wbody), wstab))| {
                let [force, fstab] = forces[i];
                let body = if loaded { body_force(sc, body_load, i, &u[i]) } else { Vector3::zeros() };
                let a = (force + fstab) * (sc.volume[i] / sc.mass[i]) + body;
                let fstab = fstab * sc.volume[i];
                *acc = a;
                let v_pred = *v + a * dt;
                if loaded {
                    *wbody += sc.mass[i] * dt * body.dot(&((*v + v_pred) * 0.5));
                }
                let v_new = match sc.prescribed[i] {
                    Some(vb) => {
                        let vb = v3(&vb);
                        *wext += sc.mass[i] * (vb - v_pred).dot(&((*v + vb) * 0.5));
                        vb
                    }
                    None => v_pred,
                };
                if stab.on {
                    *wstab += dt * fstab.dot(&((*v + v_new) * 0.5));
                }
                *v = v_new;
            });
    }

    /// Position pass (SPEC §4): `u += dt v_hat`, `v_hat = v + eps sum (m_j/rho_ij)(v_j - v_i) W_ij`.
    pub(super) fn position_pass(&mut self) {
        let sc = &*self.scene;
        let (dt, eps) = (self.dt, sc.numerics.xsph_eps);
        let Scratch { xsph: sums, rho, .. } = &mut self.scratch;
        if eps > 0.0 {
            let topo = topology!(self);
            let (v, fd) = (&self.v, &self.fd);
            // `rho`, and the sums zeroed, in one parallel map; every entry is written: kept from the last step.
            rho.resize(sc.len(), 0.0);
            sums.resize(sc.len(), Vector3::zeros());
            rho.par_iter_mut().zip(sums.par_iter_mut()).enumerate().with_min_len(CHUNK).for_each(|(i, (rho, sum))| {
                *rho = sc.mat(i).density / (1.0 + det_minus_one(&(fd[i][0] - Matrix3::identity())));
                *sum = Vector3::zeros();
            });
            let rho = &*rho;
            // Equal masses (`CpuEngine::uniform_mass`): the pair's two weights, `m_j / rho_ij Wt` in i's sum
            // and `m_i / rho_ij Wt` in j's, are one.
            let uniform_mass = self.uniform_mass;
            let rows_avx2 = uniform_mass && lanes::avx2();
            self.half.run(sums, |acc, block| {
                let mut rows = Rows::default();
                for i in block {
                    #[cfg(target_arch = "x86_64")]
                    if rows_avx2 {
                        // SAFETY: the CPU has AVX2 and FMA (`lanes::avx2`).
                        unsafe { rows::xsph_row_avx2(acc, i, &topo.row_slices(i, &mut rows), v, rho, sc.mass[i]) };
                        continue;
                    }
                    let mut sum = Vector3::zeros();
                    let (vi, rhoi, mi) = (v[i], rho[i], sc.mass[i]);
                    for p in topo.half_pairs(i, &mut rows) {
                        let dv = v[p.j] - vi;
                        let rho_ij = 0.5 * (rhoi + rho[p.j]);
                        let in_j = mi / rho_ij * p.w;
                        if p.to_i {
                            sum += dv * if uniform_mass { in_j } else { sc.mass[p.j] / rho_ij * p.w };
                        }
                        if p.to_j {
                            *acc.at(p.j) -= dv * in_j;
                        }
                    }
                    *acc.at(i) += sum;
                }
            });
        }
        let (v, mp, kernel) = (&self.v, &self.mp, &self.kernel);
        self.u.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(|(i, u)| {
            let mut vhat = v[i];
            if eps > 0.0 && sc.prescribed[i].is_none() && !mp[i].failed {
                vhat += sums[i] * (eps * kernel[i].inv_s);
            }
            *u += vhat * dt;
        });
    }
}

/// The force loop's pair terms (SPEC §3, §12) on one block of the schedule, four half pairs at a time
/// (`lanes.rs`).
struct ForceLoop<'a> {
    topo: &'a Topology<'a>,
    sc: &'a Scene,
    q_mat: &'a [Matrix3<f64>],
    q_vec: &'a [Vector3<f64>],
    u: &'a [Vector3<f64>],
    v: &'a [Vector3<f64>],
    /// `H = F - I` per particle (empty without stabilisation).
    h: &'a [Matrix3<f64>],
    stab: &'a Stabilisation<'a>,
    /// With the `q = P c` term (some particle's kernel fell back).
    with_w: bool,
    /// Rows by [`ForceLoop::row_avx2`]: the hourglass term alone, no `q = P c` term, equal volumes, AVX2 and
    /// FMA.
    rows_avx2: bool,
}

impl BlockLoop for ForceLoop<'_> {
    /// `[internal, stabilisation]` force per unit `V_i`.
    type Acc = [Vector3<f64>; 2];

    #[inline(always)]
    fn block(&self, acc: &mut Scatter<[Vector3<f64>; 2]>, block: Range<usize>) {
        let ForceLoop { topo, sc, q_mat, q_vec, u, v, h, stab, with_w, rows_avx2 } = *self;
        let mut rows = Rows::default();
        // The row's stabilisation forces per unit `V_i V_j`, formed four pairs at a time before the pairs'
        // internal forces are: two loops a row, measured faster than one loop doing both (~14% of the pass,
        // docs/speed-history.md). With the hourglass term alone on a CPU with AVX2 (the shipped numerics),
        // `row_avx2` takes the row instead, one pair at a time in one loop (the pass ~22% faster again on 7kv).
        let mut stab_row: Vec<Vector3<f64>> = Vec::new();
        for i in block {
            let row = topo.row_slices(i, &mut rows);
            #[cfg(target_arch = "x86_64")]
            if rows_avx2 {
                let ri = stab.row(sc, topo, u, v, h, i);
                // SAFETY: the CPU has AVX2 and FMA (`rows_avx2`, `lanes::avx2`).
                unsafe { self.row_avx2(acc, i, &row, &ri) };
                continue;
            }
            let (mut force, mut fstab) = (Vector3::zeros(), Vector3::zeros());
            let (qmi, qvi, voli) = (q_mat[i], q_vec[i], sc.volume[i]);
            let len = row.j.len();
            stab_row.clear();
            if stab.on {
                let ri = stab.row(sc, topo, u, v, h, i);
                // The row's half pairs four at a time; a short last batch repeats its last pair in the
                // unused lanes, whose results are dropped. A pair active neither way (activity 0) is
                // computed and not added.
                let mut start = 0;
                while start < len {
                    let n = (len - start).min(LANES);
                    let at = |k: usize| start + k.min(n - 1);
                    let js: [usize; LANES] = std::array::from_fn(|k| row.j[at(k)] as usize);
                    let w = L::from_fn(|k| row.w[at(k)]);
                    let g = std::array::from_fn(|k| row.g[at(k)]);
                    // `0 + hourglass + viscosity` (the terms that are on).
                    let s = stab.forces(sc, u, v, h, &ri, &js, w, &g);
                    stab_row.extend((0..n).map(|k| lanes::lane(&s, k)));
                    start += n;
                }
            } else {
                stab_row.resize(len, Vector3::zeros());
            }
            for ((((&j, &a), &gw), &wt), &s) in row.j.iter().zip(row.a).zip(row.g).zip(row.w).zip(&stab_row) {
                let j = j as usize;
                let volj = sc.volume[j];
                // The internal force, one pair at a time (its few operations a pair gain nothing in lanes,
                // measured); antisymmetric in the raw gradient: the term of `(j, i)` is `-t`.
                let t = if with_w { (qmi + q_mat[j]) * gw + (qvi - q_vec[j]) * wt } else { (qmi + q_mat[j]) * gw };
                if a & TO_I != 0 {
                    force += t * volj;
                    fstab += s * volj;
                }
                if a & TO_J != 0 {
                    let out = acc.at(j);
                    out[0] -= t * voli;
                    out[1] -= s * voli;
                }
            }
            let out = acc.at(i);
            out[0] += force;
            out[1] += fstab;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The loop's six-wide sums are `GradientSums::add` on `u` and on `v` apart, bit for bit, over a row of
    /// terms of mixed magnitudes, also when formed in the memory of an `[F, Fdot]` (`as_cols`).
    #[test]
    fn six_wide_sums_are_the_gradient_sums_bit_for_bit() {
        let wobble = |k: usize| ((k * 7 + 3) as f64 * 0.37).sin() * 10f64.powi(k as i32 % 9 - 4);
        let (mut su, mut sv) = (GradientSums::default(), GradientSums::default());
        let mut fd = vec![[Matrix3::identity(), Matrix3::repeat(2.0)]];
        let cols = &mut as_cols(&mut fd)[0];
        *cols = [[0.0; 6]; 3];
        for p in 0..40 {
            let v3 = |o: usize| Vector3::new(wobble(p * 9 + o), wobble(p * 9 + o + 1), wobble(p * 9 + o + 2));
            let (du, dv, gw, vj) = (v3(0), v3(3), v3(6), 1e-12 * (1.0 + wobble(p)));
            su.add(du, vj, 0.0, gw);
            sv.add(dv, vj, 0.0, gw);
            add_cols(cols, &[du.x, du.y, du.z, dv.x, dv.y, dv.z], gw * vj);
        }
        let [a_u, a_v] = matrices_of(cols);
        assert_eq!(a_u.map(f64::to_bits), su.a.map(f64::to_bits));
        assert_eq!(a_v.map(f64::to_bits), sv.a.map(f64::to_bits));
    }
}
