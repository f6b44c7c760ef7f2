//! The f64 reference engine: the passes of SPEC §1-§5 in plain Rust over rayon, the oracle of the
//! equivalence tests. Each pass is a parallel map over particles calling the pure functions of `physics`.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::{Engine, Pass, State, STEP_PASSES};
use crate::physics::kernel::{correction, kernel_pair, KernelCorrection, KernelSums};
use crate::physics::kinematics::{det_minus_one, pk1, GradientSums};
use crate::physics::stress::{update_material_point, MaterialPoint};
use crate::scene::Scene;

pub struct CpuEngine {
    scene: Arc<Scene>,
    x0: Vec<Vector3<f64>>,
    /// Young's modulus per material (hourglass control).
    youngs: Vec<f64>,
    step: u64,
    time: f64,
    dt: f64,
    u: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    f: Vec<Matrix3<f64>>,
    fdot: Vec<Matrix3<f64>>,
    mp: Vec<MaterialPoint>,
    /// `Q_i = P_i L_i` and `q_i = P_i c_i`, formed by the stress pass for the force pass.
    q_mat: Vec<Matrix3<f64>>,
    q_vec: Vec<Vector3<f64>>,
    wext: Vec<f64>,
    active: Vec<u32>,
    kernel: Vec<KernelCorrection>,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn m3(a: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::from_row_slice(a)
}

fn m3_out(m: &Matrix3<f64>) -> [f64; 9] {
    [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]]
}

fn sym_in(a: &[f64; 6]) -> Matrix3<f64> {
    Matrix3::new(a[0], a[3], a[5], a[3], a[1], a[4], a[5], a[4], a[2])
}

fn sym_out(m: &Matrix3<f64>) -> [f64; 6] {
    [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(1, 2)], m[(0, 2)]]
}

impl CpuEngine {
    pub fn new(scene: Arc<Scene>) -> Self {
        let x0 = scene.x0.iter().map(v3).collect();
        let youngs = scene.materials.iter().map(|m| m.youngs_modulus()).collect();
        let mut e = CpuEngine {
            x0,
            youngs,
            step: 0,
            time: 0.0,
            dt: 0.0,
            u: vec![],
            v: vec![],
            acc: vec![],
            f: vec![],
            fdot: vec![],
            mp: vec![],
            q_mat: vec![],
            q_vec: vec![],
            wext: vec![],
            active: vec![],
            kernel: vec![],
            scene: scene.clone(),
        };
        e.load(&State::initial(&scene));
        e
    }

    fn is_active(&self, k: usize) -> bool {
        self.active[k >> 5] >> (k & 31) & 1 == 1
    }

    /// Active neighbours of `i` with the raw kernel pair values `(j, Wt_ij, gradWt_ij)`.
    fn pairs_of(&self, i: usize) -> impl Iterator<Item = (usize, f64, Vector3<f64>)> + '_ {
        let h = self.scene.numerics.h;
        self.scene.pairs.range(i).filter(move |&k| self.is_active(k)).map(move |k| {
            let j = self.scene.pairs.neighbours[k] as usize;
            let (w, gw) = kernel_pair(self.x0[i] - self.x0[j], h);
            (j, w, gw)
        })
    }

    /// Kernel pass (SPEC §1): per-particle normalisation from the active pairs.
    fn kernel_pass(&mut self) {
        let sc = &self.scene;
        let h = sc.numerics.h;
        let kernel: Vec<KernelCorrection> = (0..sc.len())
            .into_par_iter()
            .map(|i| {
                let mut sums = KernelSums::new(sc.volume[i], h);
                for k in sc.pairs.range(i).filter(|&k| self.is_active(k)) {
                    let j = sc.pairs.neighbours[k] as usize;
                    sums.add(self.x0[i] - self.x0[j], sc.volume[j], h);
                }
                correction(&sums, sc.numerics.kernel_mode)
            })
            .collect();
        self.kernel = kernel;
    }

    /// Deformation pass (SPEC §2): `F = I + sum V_j (u_j - u_i) (x) gW_ij`, `Fdot` likewise from `v`.
    fn deformation_pass(&mut self) {
        let sc = &self.scene;
        let (f, fdot): (Vec<_>, Vec<_>) = (0..sc.len())
            .into_par_iter()
            .map(|i| {
                if self.mp[i].failed {
                    return (self.f[i], self.fdot[i]);
                }
                let (mut su, mut sv) = (GradientSums::default(), GradientSums::default());
                for (j, w, gw) in self.pairs_of(i) {
                    su.add(self.u[j] - self.u[i], sc.volume[j], w, gw);
                    sv.add(self.v[j] - self.v[i], sc.volume[j], w, gw);
                }
                let k = &self.kernel[i];
                (Matrix3::identity() + su.gradient(k), sv.gradient(k))
            })
            .unzip();
        self.f = f;
        self.fdot = fdot;
    }

    /// Stress pass (SPEC §5, §6, §3): the material update, then `Q = P L`, `q = P c` for the force pass.
    fn stress_pass(&mut self) {
        let sc = &self.scene;
        let dt = self.dt;
        let out: Vec<(MaterialPoint, Matrix3<f64>, Vector3<f64>)> = (0..sc.len())
            .into_par_iter()
            .map(|i| {
                let h = self.f[i] - Matrix3::identity();
                let mp = update_material_point(&self.mp[i], &h, &self.fdot[i], dt, sc.mat(i), &sc.model, &sc.damage);
                if mp.failed {
                    return (mp, Matrix3::zeros(), Vector3::zeros());
                }
                let p = pk1(&mp.cauchy(), &self.f[i], 1.0 + det_minus_one(&h));
                let k = &self.kernel[i];
                (mp, p * k.l, p * k.c)
            })
            .collect();
        for (i, (mp, qm, qv)) in out.into_iter().enumerate() {
            self.mp[i] = mp;
            self.q_mat[i] = qm;
            self.q_vec[i] = qv;
        }
    }

    /// Internal (and hourglass) force on particle `i` (SPEC §3, §12).
    fn force_on(&self, i: usize) -> Vector3<f64> {
        let sc = &self.scene;
        let alpha = sc.numerics.hourglass;
        let mut f = Vector3::zeros();
        for (j, w, gw) in self.pairs_of(i) {
            let mut fij = ((self.q_mat[i] + self.q_mat[j]) * gw + (self.q_vec[i] - self.q_vec[j]) * w) * sc.volume[j];
            if alpha > 0.0 {
                // Ganzenmuller (2015): penalise the pair's deviation from the linear field of F_i and F_j.
                let xij0 = self.x0[j] - self.x0[i];
                let du = self.u[j] - self.u[i];
                let xij = xij0 + du;
                let r = xij.norm();
                let hi = self.f[i] - Matrix3::identity();
                let hj = self.f[j] - Matrix3::identity();
                let delta = ((hi + hj) * xij0 - du * 2.0).dot(&xij) / r;
                let e = 0.5 * (self.youngs[sc.material[i] as usize] + self.youngs[sc.material[j] as usize]);
                fij -= xij * (0.5 * alpha * sc.volume[j] * w * e / xij0.norm_squared() * delta / r);
            }
            f += fij;
        }
        f * sc.volume[i]
    }

    /// Force pass (SPEC §3, §4): `a^n`, `v^{n+1/2}`, prescribed velocities and their work.
    fn force_pass(&mut self) {
        let sc = &self.scene;
        let dt = self.dt;
        let out: Vec<(Vector3<f64>, Vector3<f64>, f64)> = (0..sc.len())
            .into_par_iter()
            .map(|i| {
                let acc = self.force_on(i) / sc.mass[i];
                let v_pred = self.v[i] + acc * dt;
                match sc.prescribed[i] {
                    Some(vb) => {
                        let vb = v3(&vb);
                        let work = sc.mass[i] * (vb - v_pred).dot(&((self.v[i] + vb) * 0.5));
                        (acc, vb, self.wext[i] + work)
                    }
                    None => (acc, v_pred, self.wext[i]),
                }
            })
            .collect();
        for (i, (a, v, w)) in out.into_iter().enumerate() {
            self.acc[i] = a;
            self.v[i] = v;
            self.wext[i] = w;
        }
    }

    /// Position pass (SPEC §4): `u += dt v_hat`, `v_hat = v + eps sum (m_j/rho_ij)(v_j - v_i) W_ij`.
    fn position_pass(&mut self) {
        let sc = &self.scene;
        let dt = self.dt;
        let eps = sc.numerics.xsph_eps;
        let rho = |i: usize| sc.mat(i).density / (1.0 + det_minus_one(&(self.f[i] - Matrix3::identity())));
        let u: Vec<Vector3<f64>> = (0..sc.len())
            .into_par_iter()
            .map(|i| {
                let mut vhat = self.v[i];
                if eps > 0.0 && sc.prescribed[i].is_none() && !self.mp[i].failed {
                    let rho_i = rho(i);
                    let mut sum = Vector3::zeros();
                    for (j, w, _) in self.pairs_of(i) {
                        sum += (self.v[j] - self.v[i]) * (sc.mass[j] / (0.5 * (rho_i + rho(j))) * w);
                    }
                    vhat += sum * (eps * self.kernel[i].inv_s);
                }
                self.u[i] + vhat * dt
            })
            .collect();
        self.u = u;
    }
}

impl Engine for CpuEngine {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        format!("native f64, {} threads", rayon::current_num_threads())
    }

    fn load(&mut self, st: &State) {
        let sc = self.scene.clone();
        self.step = st.step;
        self.time = st.time;
        self.dt = st.dt;
        self.u = st.u.iter().map(v3).collect();
        self.v = st.v.iter().map(v3).collect();
        self.acc = st.acc.iter().map(v3).collect();
        self.f = st.f.iter().map(m3).collect();
        self.fdot = st.fdot.iter().map(m3).collect();
        self.mp = (0..st.len())
            .map(|i| MaterialPoint {
                s: sym_in(&st.s[i]),
                p: st.p[i],
                ep: st.ep[i],
                d: st.d[i],
                temp: st.temp[i],
                e: st.e[i],
                wp: st.wp[i],
                epdot: st.epdot[i],
                failed: st.failed[i],
            })
            .collect();
        self.wext = st.wext.clone();
        self.active = st.active.clone();
        if st.kernel.is_empty() {
            self.kernel_pass();
        } else {
            self.kernel = st.kernel.clone();
        }
        // Q and q of the loaded stress, so that a force pass may follow a load directly.
        let (qm, qv): (Vec<_>, Vec<_>) = (0..sc.len())
            .map(|i| {
                if self.mp[i].failed {
                    return (Matrix3::zeros(), Vector3::zeros());
                }
                let h = self.f[i] - Matrix3::identity();
                let p = pk1(&self.mp[i].cauchy(), &self.f[i], 1.0 + det_minus_one(&h));
                (p * self.kernel[i].l, p * self.kernel[i].c)
            })
            .unzip();
        self.q_mat = qm;
        self.q_vec = qv;
    }

    fn snapshot(&mut self) -> State {
        let o3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
        State {
            step: self.step,
            time: self.time,
            dt: self.dt,
            u: self.u.iter().map(o3).collect(),
            v: self.v.iter().map(o3).collect(),
            acc: self.acc.iter().map(o3).collect(),
            f: self.f.iter().map(m3_out).collect(),
            fdot: self.fdot.iter().map(m3_out).collect(),
            s: self.mp.iter().map(|m| sym_out(&m.s)).collect(),
            p: self.mp.iter().map(|m| m.p).collect(),
            ep: self.mp.iter().map(|m| m.ep).collect(),
            d: self.mp.iter().map(|m| m.d).collect(),
            temp: self.mp.iter().map(|m| m.temp).collect(),
            e: self.mp.iter().map(|m| m.e).collect(),
            wp: self.mp.iter().map(|m| m.wp).collect(),
            epdot: self.mp.iter().map(|m| m.epdot).collect(),
            wext: self.wext.clone(),
            failed: self.mp.iter().map(|m| m.failed).collect(),
            active: self.active.clone(),
            kernel: self.kernel.clone(),
        }
    }

    fn set_dt(&mut self, dt: f64) {
        self.dt = dt;
    }

    fn advance(&mut self, steps: u64) -> Result<(), String> {
        for _ in 0..steps {
            for pass in STEP_PASSES {
                self.run_pass(pass);
            }
            self.step += 1;
            self.time += self.dt;
        }
        Ok(())
    }

    fn run_pass(&mut self, pass: Pass) {
        match pass {
            Pass::Kernel => self.kernel_pass(),
            Pass::Deformation => self.deformation_pass(),
            Pass::Stress => self.stress_pass(),
            Pass::Force => self.force_pass(),
            Pass::Position => self.position_pass(),
        }
    }
}
