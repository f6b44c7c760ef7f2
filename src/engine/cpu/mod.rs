//! The f64 reference engine: the passes of SPEC §1-§5 in plain Rust over rayon, the oracle of the
//! equivalence tests. Each pass is a parallel map over particles calling the pure functions of `physics`.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

mod lanes;
mod pairs;
mod schedule;
mod stabilisation;
mod order;

use super::{Engine, Pass, State, STEP_PASSES};
use pairs::PairKernels;
use schedule::HalfPairs;
pub use pairs::PAIR_CACHE_BYTES;
use crate::loading::{body_means, BodyLoad, BodyLoading};
use crate::physics::fracture::{pairs_to_remove, touched_particles};
use crate::physics::kernel::{correction, KernelCorrection, KernelSums, Spline};
use crate::physics::kinematics::{det_minus_one, pk1};
use crate::physics::stress::{update_material_point, MaterialPoint};
use crate::scene::{Renormalisation, Scene};

/// Runs the cpu engine's four-lane loops (`lanes.rs`) as compiled for x86-64's baseline (SSE2) even where the
/// CPU has AVX2, process-wide (`true`), or as compiled for AVX2 where it has it (`false`, the default).
/// Results are the same either way (`tests/threads.rs` checks it); this exists for that check.
pub fn use_baseline_simd(on: bool) {
    lanes::BASELINE.store(on, std::sync::atomic::Ordering::Relaxed);
}

pub struct CpuEngine {
    /// The scene the passes run on: the run's scene, or for rings its copy in the engine's own order.
    scene: Arc<Scene>,
    /// The engine's particle order where it is not the scene's (`order.rs`): states are mapped at `load`
    /// and `snapshot`.
    order: Option<order::Order>,
    /// Young's modulus per material (hourglass control).
    youngs: Vec<f64>,
    /// Every particle has the same mass (the shipped layouts'): XSPH forms one weight a pair for both ends.
    uniform_mass: bool,
    /// Every particle has the same reference volume (the shipped layouts'): the force loop's AVX2 rows scale
    /// a pair's term once for both ends (`passes/rows.rs`, `ForceLoop::row_avx2`).
    uniform_volume: bool,
    spline: Spline,
    /// Each reference pair once, with the parallel schedule of the neighbour loops.
    half: HalfPairs,
    cache: Option<PairKernels>,
    step: u64,
    time: f64,
    dt: f64,
    u: Vec<Vector3<f64>>,
    v: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    /// `[F, Fdot]` of each particle, side by side: the deformation pass sums into them directly.
    fd: Vec<[Matrix3<f64>; 2]>,
    /// `F_off` (State::f_offset): `F = I + H + F_off`; empty while it is zero (no renormalisation has kept
    /// `F` continuous yet: 26 MB less at 366k).
    f_off: Vec<Matrix3<f64>>,
    mp: Vec<MaterialPoint>,
    /// `Q_i = P_i L_i` and `q_i = P_i c_i`, formed by the stress pass for the force pass.
    q_mat: Vec<Matrix3<f64>>,
    q_vec: Vec<Vector3<f64>>,
    wext: Vec<f64>,
    wbody: Vec<f64>,
    wstab: Vec<f64>,
    active: Vec<u32>,
    /// `active` per half pair (`HalfPairs::activity`).
    half_active: Vec<u8>,
    kernel: Vec<KernelCorrection>,
    /// Particles failed by the last stress pass, for the fracture pass.
    newly_failed: Vec<u32>,
    /// Particles failed since the start.
    failures: u64,
    /// Per body: the loading state, and what the loading pass of this step gave the force pass.
    loading: Vec<BodyLoading>,
    body_load: Vec<BodyLoad>,
    /// The passes' per-particle scratch, kept from step to step and released by an observe.
    scratch: Scratch,
}

/// Per-particle scratch of the force and position passes, kept across steps. Allocated afresh in every
/// step, the allocator handed its pages back to the system and faulted them in again: 7kv to 3 us (~650
/// steps) took 256,300 minor page faults and 1.0-1.2 s of system time, 38,100 and 0.4-0.7 s with the scratch
/// kept, and 7.4-10.3 s against 6.9-9.0 s (four interleaved rounds, 2 threads). An observe releases it, so
/// that the host copy does not sit on top of it (55 MB at 366k).
#[derive(Default)]
struct Scratch {
    /// `H = F - I` (the hourglass term).
    h: Vec<Matrix3<f64>>,
    /// The force loop's `[internal, stabilisation]` sums.
    forces: Vec<[Vector3<f64>; 2]>,
    /// The XSPH sums.
    xsph: Vec<Vector3<f64>>,
    /// `rho` (XSPH).
    rho: Vec<f64>,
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

/// The topology of an engine, borrowing only the fields it names (so passes may write the others).
macro_rules! topology {
    ($e:expr) => {
        $crate::engine::cpu::pairs::Topology { scene: &$e.scene, half: &$e.half, active: &$e.active, half_active: &$e.half_active, spline: $e.spline, cache: &$e.cache }
    };
}

mod passes;

/// Minimum particles per rayon task (keeps scheduling overhead small against ~50-80 pairs each).
const CHUNK: usize = 256;

impl CpuEngine {
    pub fn new(scene: Arc<Scene>) -> Self {
        let outer = scene;
        let (order, scene) = match order::Order::of(&outer) {
            Some((o, s)) => (Some(o), Arc::new(s)),
            None => (None, outer.clone()),
        };
        let youngs = scene.materials.iter().map(|m| m.youngs_modulus()).collect();
        let spline = Spline::new(scene.numerics.h);
        let half = HalfPairs::build(&scene);
        let mut e = CpuEngine {
            order,
            cache: PairKernels::build(&scene, &half, spline),
            half,
            youngs,
            uniform_mass: scene.mass.iter().all(|&m| m == scene.mass[0]),
            uniform_volume: scene.volume.iter().all(|&v| v == scene.volume[0]),
            spline,
            step: 0,
            time: 0.0,
            dt: 0.0,
            u: vec![],
            v: vec![],
            acc: vec![],
            fd: vec![],
            f_off: vec![],
            mp: vec![],
            q_mat: vec![],
            q_vec: vec![],
            wext: vec![],
            wbody: vec![],
            wstab: vec![],
            active: vec![],
            half_active: vec![],
            kernel: vec![],
            newly_failed: vec![],
            failures: 0,
            loading: vec![],
            body_load: vec![BodyLoad::default(); scene.bodies.len()],
            scratch: Scratch::default(),
            scene: scene.clone(),
        };
        // Fdot and F_off start at zero, which load reads from empty arrays: so F_off stays empty until a
        // renormalisation needs it (26 MB at 366k).
        let mut st = State::initial(&outer);
        (st.fdot, st.f_offset) = Default::default();
        e.load(&st);
        e
    }

    /// The normalisation of particle `i` from its active pairs (SPEC §1).
    fn kernel_of(&self, i: usize) -> KernelCorrection {
        let sc = &self.scene;
        let h = sc.numerics.h;
        let mut sums = KernelSums::new(sc.volume[i], h);
        for (_, j) in sc.pairs.row(i).filter(|&(k, _)| self.active[k >> 5] >> (k & 31) & 1 == 1) {
            sums.add(v3(&sc.x0[i]) - v3(&sc.x0[j]), sc.volume[j], h);
        }
        correction(&sums, sc.numerics.kernel_mode)
    }

    /// Kernel pass (SPEC §1): every particle's normalisation.
    fn kernel_pass(&mut self) {
        self.kernel = (0..self.scene.len()).into_par_iter().with_min_len(CHUNK).map(|i| self.kernel_of(i)).collect();
    }

    /// A host copy of the state in the scene's order; `Fdot` only `with_fdot` ([`Engine::observe`] leaves it out).
    fn host_copy(&self, with_fdot: bool) -> State {
        let o3 = |v: &Vector3<f64>| [v.x, v.y, v.z];
        let st = State {
            step: self.step,
            time: self.time,
            dt: self.dt,
            u: self.u.iter().map(o3).collect(),
            v: self.v.iter().map(o3).collect(),
            acc: self.acc.iter().map(o3).collect(),
            f: self.fd.iter().map(|x| m3_out(&x[0])).collect(),
            fdot: if with_fdot { self.fd.iter().map(|x| m3_out(&x[1])).collect() } else { Vec::new() },
            f_offset: self.f_off.iter().map(m3_out).collect(),
            s: self.mp.iter().map(|m| sym_out(&m.s)).collect(),
            p: self.mp.iter().map(|m| m.p).collect(),
            ep: self.mp.iter().map(|m| m.ep).collect(),
            d: self.mp.iter().map(|m| m.d).collect(),
            temp: self.mp.iter().map(|m| m.temp).collect(),
            e: self.mp.iter().map(|m| m.e).collect(),
            wp: self.mp.iter().map(|m| m.wp).collect(),
            epdot: self.mp.iter().map(|m| m.epdot).collect(),
            wext: self.wext.clone(),
            wbody: self.wbody.clone(),
            wstab: self.wstab.clone(),
            failed: self.mp.iter().map(|m| m.failed).collect(),
            active: self.active.clone(),
            kernel: self.kernel.clone(),
            loading: self.loading.clone(),
        };
        match &self.order {
            Some(o) => o.to_scene(&st),
            None => st,
        }
    }

    /// `Q = P L`, `q = P c` of particle `i` from its current stress and kernel (SPEC §3).
    fn stress_products(&self, i: usize) -> (Matrix3<f64>, Vector3<f64>) {
        if self.mp[i].failed {
            return (Matrix3::zeros(), Vector3::zeros());
        }
        let h = self.fd[i][0] - Matrix3::identity();
        let p = pk1(&self.mp[i].cauchy(), &self.fd[i][0], 1.0 + det_minus_one(&h));
        (p * self.kernel[i].l, p * self.kernel[i].c)
    }

    /// Fracture pass (SPEC §7), only where the stress pass failed particles: remove their pairs and the
    /// pairs hidden behind them, then renormalise the kernels (and `Q`, `q`) of the particles touched.
    fn fracture_pass(&mut self) {
        if self.newly_failed.is_empty() {
            return;
        }
        let failed = std::mem::take(&mut self.newly_failed);
        let sc = self.scene.clone();
        let active = &self.active;
        let removed = pairs_to_remove(&sc.pairs, &sc.x0, |k| active[k >> 5] >> (k & 31) & 1 == 1, &failed, sc.numerics.cone_diameter);
        for (a, r) in self.active.iter_mut().zip(removed.words()) {
            *a &= !r;
        }
        for k in removed.iter() {
            let i = sc.pairs.owner(k);
            self.half.remove(&mut self.half_active, i, sc.pairs.neighbour(i, k));
        }
        let continuous = sc.numerics.renormalisation == Renormalisation::Continuous;
        for i in touched_particles(&sc.pairs, &removed) {
            let i = i as usize;
            self.kernel[i] = self.kernel_of(i);
            if continuous && !self.mp[i].failed {
                // F stays continuous (SPEC §12): `F - I - F_off` is `H_old`, this step's deformation pass
                // with the old kernel and the current u (the fracture pass follows it with u unchanged);
                // F_off takes up `H_old - H_new`, so that `I + H_new + F_off` is the F of before.
                let h_new = self.displacement_gradient(i);
                if self.f_off.is_empty() {
                    self.f_off = vec![Matrix3::zeros(); sc.len()];
                }
                self.f_off[i] = self.fd[i][0] - Matrix3::identity() - h_new;
            }
            (self.q_mat[i], self.q_vec[i]) = self.stress_products(i);
        }
    }

    /// Loading pass (SPEC §8), scenes with currents only: each body's mass-weighted mean radius, radial
    /// velocity and temperature at the step's start, one step of its currents, and the step's Joule heating
    /// added to every particle of the body. The body force goes to the force pass in `body_load`.
    fn loading_pass(&mut self) {
        let sc = self.scene.clone();
        let Some(spec) = &sc.loading else { return };
        for (b, body) in sc.bodies.iter().enumerate() {
            let (u, v, mp) = (&self.u, &self.v, &self.mp);
            let means = body_means(body.range.clone(), |i| {
                let x = [sc.x0[i][0] + u[i].x - body.axis[0], sc.x0[i][1] + u[i].y - body.axis[1]];
                (x, [v[i].x, v[i].y], sc.mass[i], mp[i].temp)
            });
            let load = self.loading[b].step(spec, &body.ring, &means, self.dt);
            self.mp[body.range.clone()].par_iter_mut().with_min_len(CHUNK).for_each(|m| m.temp += load.joule_dtemp);
            self.body_load[b] = load;
        }
    }

    /// Stress pass (SPEC §5, §6, §3): the material update, then `Q = P L`, `q = P c` for the force pass.
    fn stress_pass(&mut self) {
        let sc = &self.scene;
        let (dt, fd, kernel) = (self.dt, &self.fd, &self.kernel);
        let newly = std::sync::Mutex::new(Vec::new());
        // Released by an observe: every entry is written below.
        self.q_mat.resize(sc.len(), Matrix3::zeros());
        self.q_vec.resize(sc.len(), Vector3::zeros());
        self.mp
            .par_iter_mut()
            .zip(self.q_mat.par_iter_mut())
            .zip(self.q_vec.par_iter_mut())
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(i, ((mp, qm), qv))| {
                let [f, fdot] = &fd[i];
                let h = f - Matrix3::identity();
                let was_failed = mp.failed;
                *mp = update_material_point(mp, &h, fdot, dt, sc.mat(i), &sc.model, &sc.damage);
                if mp.failed && !was_failed {
                    newly.lock().unwrap().push(i as u32);
                }
                if mp.failed {
                    *qm = Matrix3::zeros();
                    *qv = Vector3::zeros();
                } else {
                    let p = pk1(&mp.cauchy(), f, 1.0 + det_minus_one(&h));
                    *qm = p * kernel[i].l;
                    *qv = p * kernel[i].c;
                }
                // Kept by its upper triangle, as State and the gpu engine hold it: the Jaumann rotation leaves
                // a rounding-level asymmetry that a snapshot would drop, so that a loaded state would not
                // continue bit for bit.
                mp.s = sym_in(&sym_out(&mp.s));
            });
        let mut newly = newly.into_inner().unwrap();
        newly.sort_unstable();
        self.failures += newly.len() as u64;
        self.newly_failed.extend(newly);
    }
}

/// The body force per unit mass on particle `i` (SPEC §8): `b_r` of its body along its current radial
/// direction less the body's mean radial direction (so the force is self-balanced).
fn body_force(sc: &Scene, body_load: &[BodyLoad], i: usize, u: &Vector3<f64>) -> Vector3<f64> {
    let b = sc.body[i] as usize;
    let (load, axis) = (&body_load[b], sc.bodies[b].axis);
    let (x, y) = (sc.x0[i][0] + u.x - axis[0], sc.x0[i][1] + u.y - axis[1]);
    let r = (x * x + y * y).sqrt();
    if r == 0.0 {
        return Vector3::zeros();
    }
    Vector3::new(x / r - load.mean_er[0], y / r - load.mean_er[1], 0.0) * load.force_per_mass
}

impl Engine for CpuEngine {
    fn name(&self) -> &'static str {
        "cpu"
    }

    fn adapter(&self) -> String {
        format!("native f64, {} threads", rayon::current_num_threads())
    }

    fn load(&mut self, st: &State) {
        let mapped;
        let st = match &self.order {
            Some(o) => {
                mapped = o.to_engine(st);
                &mapped
            }
            None => st,
        };
        let sc = self.scene.clone();
        self.step = st.step;
        self.time = st.time;
        self.dt = st.dt;
        self.u = st.u.iter().map(v3).collect();
        self.v = st.v.iter().map(v3).collect();
        self.acc = st.acc.iter().map(v3).collect();
        // An observation has no Fdot (Engine::observe): the next deformation pass forms it.
        let with_fdot = st.fdot.len() == st.len();
        self.fd = (0..st.len()).map(|i| [m3(&st.f[i]), if with_fdot { m3(&st.fdot[i]) } else { Matrix3::zeros() }]).collect();
        self.f_off = if st.f_offset.len() == st.len() { st.f_offset.iter().map(m3).collect() } else { Vec::new() };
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
        self.wbody = st.wbody.clone();
        self.wstab = st.wstab.clone();
        self.loading = st.loading.clone();
        self.failures = st.failed.iter().filter(|&&f| f).count() as u64;
        self.active = st.active.clone();
        self.half_active = self.half.activity(&sc, |k| st.pair_active(k));
        if st.kernel.is_empty() {
            self.kernel_pass();
        } else {
            self.kernel = st.kernel.clone();
        }
        // Q and q of the loaded stress, so that a force pass may follow a load directly.
        (self.q_mat, self.q_vec) = (0..sc.len()).map(|i| self.stress_products(i)).unzip();
        // Particles loaded as failed but with pairs still active are pruned by the next fracture pass.
        self.newly_failed = (0..sc.len())
            .filter(|&i| st.failed[i] && sc.pairs.range(i).any(|k| st.pair_active(k)))
            .map(|i| i as u32)
            .collect();
    }

    fn observe(&mut self) -> State {
        // Not copied: the kernels (derived from `active`) and `Fdot` (the next deformation pass forms it).
        // Released while the copy lives: `Q`, `q` (the next stress pass forms them; a force pass that comes
        // first forms them from the stress) and the passes' scratch. At 366k: 26 MB less in the copy, 35 MB
        // and 55 MB less in the engine.
        let kernel = std::mem::take(&mut self.kernel);
        (self.q_mat, self.q_vec) = Default::default();
        self.scratch = Scratch::default();
        let st = self.host_copy(false);
        self.kernel = kernel;
        st
    }

    fn kernel_fallbacks(&mut self) -> usize {
        self.kernel.iter().filter(|k| k.fallback).count()
    }

    fn loading(&mut self) -> Vec<BodyLoading> {
        self.loading.clone()
    }

    fn failures(&mut self) -> u64 {
        self.failures
    }

    fn active_pairs(&mut self) -> Vec<u32> {
        match &self.order {
            Some(o) => o.active_to_scene(&self.active),
            None => self.active.clone(),
        }
    }

    fn snapshot(&mut self) -> State {
        self.host_copy(true)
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
            Pass::Loading => self.loading_pass(),
            Pass::Deformation => self.deformation_pass(),
            Pass::Stress => self.stress_pass(),
            Pass::Fracture => self.fracture_pass(),
            Pass::Force => self.force_pass(),
            Pass::Position => self.position_pass(),
        }
    }
}
