//! Conversion between the host `State` (f64) and the GPU buffers (f32): `F` travels as `H = F - I` and
//! `T` as `T - Tr`, both for f32 accuracy near the reference state; the loading state (SPEC §8) as
//! compensated f32 pairs (layout::GpuBodyState), so that it goes through a load and back to ~1e-15.

use nalgebra::{Matrix3, Vector3};

use super::buffers::{Buffers, Part, Readback, Staged, Uploader};
use super::device::Gpu;
use super::layout::{body_t_room, particle_flags, GpuBodyState, COUNTERS, COUNTER_FAILURES, FLAG_FAILED, KERN_ROWS, MAT_ROWS, STRESS_ROWS};
use crate::engine::State;
use crate::loading::BodyLoading;
use crate::physics::kernel::KernelCorrection;
use crate::physics::kinematics::det_minus_one;
use crate::scene::Scene;

/// One `vec4<f32>` of a WGSL storage buffer.
type V4 = glam::Vec4;

fn v4(a: &[f64; 3], w: f64) -> V4 {
    V4::new(a[0] as f32, a[1] as f32, a[2] as f32, w as f32)
}

/// Row `r` of `F - I` (`identity = 1`) or of `Fdot` (`identity = 0`) from a row-major tensor.
fn row_minus(t: &[f64; 9], r: usize, identity: f64) -> V4 {
    let d = |c: usize| t[3 * r + c] - if r == c { identity } else { 0.0 };
    V4::new(d(0) as f32, d(1) as f32, d(2) as f32, 0.0)
}

/// Row `r` of a row-major tensor from a buffer row, `F` from `H` where `plus_identity` (`Fdot`, `F_off`
/// as they are): [`row_minus`] undone.
fn row_plus(t: &mut [f64; 9], r: usize, x: V4, plus_identity: bool) {
    for (c, &v) in x.to_array()[..3].iter().enumerate() {
        t[3 * r + c] = if plus_identity { v as f64 + if r == c { 1.0 } else { 0.0 } } else { v as f64 };
    }
}

/// Uploads the evolving state (all of it but `kernel` when `st.kernel` is empty). Returns whether the
/// kernel was uploaded.
pub fn upload_state(gpu: &Gpu, b: &Buffers, scene: &Scene, st: &State) -> bool {
    let n = scene.len();
    assert_eq!(st.len(), n, "state of {} particles loaded into a scene of {n}", st.len());
    let mut up = Uploader::new(gpu);
    up.items(&b.disp, n, |i| v4(&st.u[i], scene.mass[i]));
    // The current density rides in the spare slots of H's first row and of the velocity (see buffers.rs).
    let rho = |i: usize| {
        let h = Matrix3::from_row_slice(&st.f[i]) - Matrix3::identity();
        scene.mat(i).density / (1.0 + det_minus_one(&h))
    };
    up.items(&b.vel, n, |i| v4(&st.v[i], rho(i)));
    up.items(&b.acc, n, |i| v4(&st.acc[i], st.wstab[i]));
    up.items(&b.hdef, MAT_ROWS * n, |e| {
        let (i, r) = (e / MAT_ROWS, e % MAT_ROWS);
        let mut row = row_minus(&st.f[i], r, 1.0);
        if r == 0 {
            row[3] = rho(i) as f32;
        }
        row
    });
    // An observation has no Fdot (Engine::observe): the next deformation pass forms it. Where `fdot` is the
    // placeholder, the engine has made sure that the state brings none (GpuEngine::load).
    if b.fdot_full {
        let with_fdot = st.fdot.len() == n;
        up.items(&b.fdot, MAT_ROWS * n, |e| if with_fdot { row_minus(&st.fdot[e / MAT_ROWS], e % MAT_ROWS, 0.0) } else { V4::ZERO });
    }
    if b.f_off_full {
        let with_offset = st.f_offset.len() == n;
        up.items(&b.f_off, MAT_ROWS * n, |e| if with_offset { row_minus(&st.f_offset[e / MAT_ROWS], e % MAT_ROWS, 0.0) } else { V4::ZERO });
    }
    up.items(&b.stress, STRESS_ROWS * n, |e| {
        let (i, s) = (e / STRESS_ROWS, &st.s[e / STRESS_ROWS]);
        if e % STRESS_ROWS == 0 {
            [s[0] as f32, s[1] as f32, s[2] as f32, s[3] as f32]
        } else {
            [s[4] as f32, s[5] as f32, st.p[i] as f32, 0.0]
        }
    });
    up.items(&b.scal, n, |i| {
        [st.ep[i] as f32, st.d[i] as f32, (st.temp[i] - scene.mat(i).t_room) as f32, st.e[i] as f32]
    });
    up.items(&b.scal2, n, |i| [st.wp[i] as f32, st.epdot[i] as f32, st.wext[i] as f32, st.wbody[i] as f32]);
    up.items(&b.flags, n, |i| particle_flags(scene, i, st.failed[i]));
    up.bytes(&b.active, 0, bytemuck::cast_slice(&st.active));
    let mut counters = [0u32; COUNTERS];
    counters[COUNTER_FAILURES] = st.failed.iter().filter(|&&f| f).count() as u32;
    up.bytes(&b.counters, 0, bytemuck::cast_slice(&counters));
    if scene.loading.is_some() {
        // A state without loading (e.g. built by hand) starts its bodies' currents from t = 0.
        let initial;
        let loading = if st.loading.len() == scene.bodies.len() {
            &st.loading
        } else {
            initial = State::initial_loading(scene);
            &initial
        };
        upload_loading(&mut up, b, scene, loading);
    }
    let with_kernel = !st.kernel.is_empty();
    if with_kernel {
        up.items(&b.kern, KERN_ROWS * n, |e| {
            let (i, r) = (e / KERN_ROWS, e % KERN_ROWS);
            let k = &st.kernel[i];
            if r < 3 {
                [k.l[(r, 0)] as f32, k.l[(r, 1)] as f32, k.l[(r, 2)] as f32, k.c[r] as f32]
            } else {
                let count = scene.pairs.range(i).filter(|&p| st.pair_active(p)).count();
                [k.inv_s as f32, k.fallback as u32 as f32, count as f32, 0.0]
            }
        });
    }
    up.flush();
    with_kernel
}

/// Uploads `State::initial(scene)` without building it on the host (it would be a transient copy of every
/// array): at rest in the reference configuration, moving at `v0`, damage `d0`, all pairs active. Buffers
/// start zeroed, so only the non-zero fields are written. The kernel is left to the kernel pass.
pub fn upload_initial(gpu: &Gpu, b: &Buffers, scene: &Scene) {
    let n = scene.len();
    let mut up = Uploader::new(gpu);
    up.items(&b.disp, n, |i| [0.0, 0.0, 0.0, scene.mass[i] as f32]);
    up.items(&b.vel, n, |i| v4(&scene.v0[i], scene.mat(i).density));
    up.items(&b.hdef, MAT_ROWS * n, |e| {
        let rho = if e % MAT_ROWS == 0 { scene.mat(e / MAT_ROWS).density } else { 0.0 };
        [0.0, 0.0, 0.0, rho as f32]
    });
    up.items(&b.scal, n, |i| [0.0, scene.d0[i] as f32, 0.0, 0.0]);
    up.items(&b.flags, n, |i| particle_flags(scene, i, false));
    let npairs = scene.pairs.len();
    let words = npairs.div_ceil(32);
    up.items(&b.active, words, |k| if k + 1 == words && !npairs.is_multiple_of(32) { (1u32 << (npairs % 32)) - 1 } else { u32::MAX });
    if scene.loading.is_some() {
        upload_loading(&mut up, b, scene, &State::initial_loading(scene));
    }
    up.flush();
}

/// Writes the bodies' loading state (f64 into compensated f32 pairs).
fn upload_loading(up: &mut Uploader, b: &Buffers, scene: &Scene, loading: &[BodyLoading]) {
    let rows: Vec<GpuBodyState> =
        scene.bodies.iter().zip(loading).map(|(body, l)| GpuBodyState::from_loading(l, body_t_room(scene, body))).collect();
    up.bytes(&b.body_state, 0, bytemuck::cast_slice(&rows));
}

/// The bodies' loading state (empty without currents): a few hundred bytes.
pub fn download_loading(gpu: &Gpu, b: &Buffers, scene: &Scene) -> Vec<BodyLoading> {
    if scene.loading.is_none() {
        return Vec::new();
    }
    let nb = scene.bodies.len();
    let rb = Readback::new(gpu, (nb * std::mem::size_of::<GpuBodyState>()) as u64);
    let mut out = vec![BodyLoading::default(); nb];
    rb.read(gpu, &mut loading_part(b, scene, &mut out));
    out
}

/// The bodies' loading states as a read-back part, into `out` (one per body where the sink is called).
fn loading_part<'a>(b: &'a Buffers, scene: &'a Scene, out: &'a mut [BodyLoading]) -> Part<'a> {
    Part::new(&b.body_state, scene.bodies.len(), move |k, s: GpuBodyState| out[k] = s.to_loading(body_t_room(scene, &scene.bodies[k])))
}

/// The cumulative failure count (one word).
pub fn download_failures(gpu: &Gpu, b: &Buffers) -> u64 {
    let rb = Readback::new(gpu, 16);
    let mut count = 0;
    rb.items(gpu, &b.counters, COUNTER_FAILURES + 1, |k, x: u32| {
        if k == COUNTER_FAILURES {
            count = x as u64;
        }
    });
    count
}

/// The active-pair bits alone (as `State::active`).
pub fn download_active(gpu: &Gpu, b: &Buffers, scene: &Scene) -> Vec<u32> {
    let words = scene.pairs.len().div_ceil(32);
    let rb = Readback::new(gpu, (words * 4) as u64);
    let mut active = vec![0; words];
    rb.items(gpu, &b.active, words, |k, x: u32| active[k] = x);
    active
}

/// Reads the state back (`step`, `time`, `dt` are the engine's): with `kernel` where `full`, else left empty
/// as `Engine::observe` allows; with `fdot` only where `fdot` (else left empty, as the next deformation pass
/// forms it; `fdot` needs `full`); `F_off` only where `f_off` (else left empty, which a load reads as zero:
/// the caller knows it is zero).
#[allow(clippy::too_many_arguments)]
pub fn download_state(gpu: &Gpu, b: &Buffers, scene: &Scene, step: u64, time: f64, dt: f64, full: bool, fdot: bool, f_off: bool) -> State {
    let n = scene.len();
    let rb = Readback::new(gpu, (n * KERN_ROWS * 16).max(scene.pairs.len().div_ceil(32) * 4) as u64);
    let fdot = full && fdot && b.fdot_full;
    let mut st = skeleton(scene, step, time, dt, full, fdot, f_off);
    for mut part in state_parts(b, scene, &mut st, full, fdot, f_off) {
        rb.read(gpu, &mut part);
    }
    st
}

/// The state of [`download_state`] without `full`, copied now ([`StagedState::read`] takes it to the host):
/// work submitted in between does not change it.
pub struct StagedState {
    at: (u64, f64, f64),
    f_off: bool,
    copy: Staged,
}

impl StagedState {
    /// Records and submits the copy; the host's state is allocated only by [`StagedState::read`] (the parts'
    /// sinks are not called here, so they may write into an empty state).
    pub fn copy(gpu: &Gpu, b: &Buffers, scene: &Scene, step: u64, time: f64, dt: f64, f_off: bool) -> StagedState {
        let copy = Staged::copy(gpu, &state_parts(b, scene, &mut State::default(), false, false, f_off));
        StagedState { at: (step, time, dt), f_off, copy }
    }

    pub fn read(self, gpu: &Gpu, b: &Buffers, scene: &Scene) -> State {
        let StagedState { at: (step, time, dt), f_off, copy } = self;
        let mut st = skeleton(scene, step, time, dt, false, false, f_off);
        copy.read(gpu, &mut state_parts(b, scene, &mut st, false, false, f_off));
        st
    }
}

/// A state of `scene`'s size to read into (see [`download_state`] for `full`, `fdot` and `f_off`).
#[allow(clippy::too_many_arguments)]
fn skeleton(scene: &Scene, step: u64, time: f64, dt: f64, full: bool, fdot: bool, f_off: bool) -> State {
    let n = scene.len();
    State {
        step,
        time,
        dt,
        u: vec![[0.0; 3]; n],
        v: vec![[0.0; 3]; n],
        acc: vec![[0.0; 3]; n],
        f: vec![[0.0; 9]; n],
        fdot: if fdot { vec![[0.0; 9]; n] } else { Vec::new() },
        f_offset: if f_off { vec![[0.0; 9]; n] } else { Vec::new() },
        s: vec![[0.0; 6]; n],
        p: vec![0.0; n],
        ep: vec![0.0; n],
        d: vec![0.0; n],
        temp: vec![0.0; n],
        e: vec![0.0; n],
        wp: vec![0.0; n],
        epdot: vec![0.0; n],
        wext: vec![0.0; n],
        wbody: vec![0.0; n],
        wstab: vec![0.0; n],
        failed: vec![false; n],
        active: vec![0; scene.pairs.len().div_ceil(32)],
        loading: if scene.loading.is_some() { vec![BodyLoading::default(); scene.bodies.len()] } else { Vec::new() },
        kernel: if full {
            vec![KernelCorrection { l: Matrix3::zeros(), c: Vector3::zeros(), inv_s: 0.0, fallback: false }; n]
        } else {
            Vec::new()
        },
    }
}

/// The buffers that make up the state, each with how its items go into `st` (a [`skeleton`] of the same
/// `full`, `with_fdot` and `f_off`, where the sinks are called).
fn state_parts<'a>(b: &'a Buffers, scene: &'a Scene, st: &'a mut State, full: bool, with_fdot: bool, f_off: bool) -> Vec<Part<'a>> {
    let n = scene.len();
    let xyz = |x: V4| [x[0] as f64, x[1] as f64, x[2] as f64];
    let State { u, v, acc, f, fdot, f_offset, s, p, ep, d, temp, e, wp, epdot, wext, wbody, wstab, failed, active, loading, kernel, .. } = st;
    let mut parts = vec![
        Part::new(&b.disp, n, move |i, x: V4| u[i] = xyz(x)),
        Part::new(&b.vel, n, move |i, x: V4| v[i] = xyz(x)),
        Part::new(&b.acc, n, move |i, x: V4| {
            acc[i] = xyz(x);
            wstab[i] = x[3] as f64;
        }),
        Part::new(&b.hdef, MAT_ROWS * n, move |el, x: V4| row_plus(&mut f[el / MAT_ROWS], el % MAT_ROWS, x, true)),
    ];
    if with_fdot {
        parts.push(Part::new(&b.fdot, MAT_ROWS * n, move |el, x: V4| row_plus(&mut fdot[el / MAT_ROWS], el % MAT_ROWS, x, false)));
    }
    if f_off {
        parts.push(Part::new(&b.f_off, MAT_ROWS * n, move |el, x: V4| row_plus(&mut f_offset[el / MAT_ROWS], el % MAT_ROWS, x, false)));
    }
    parts.push(Part::new(&b.stress, STRESS_ROWS * n, move |el, x: V4| {
        let i = el / STRESS_ROWS;
        if el % STRESS_ROWS == 0 {
            s[i][..4].copy_from_slice(&x.to_array().map(|v| v as f64));
        } else {
            s[i][4] = x[0] as f64;
            s[i][5] = x[1] as f64;
            p[i] = x[2] as f64;
        }
    }));
    parts.push(Part::new(&b.scal, n, move |i, x: V4| {
        ep[i] = x[0] as f64;
        d[i] = x[1] as f64;
        temp[i] = scene.mat(i).t_room + x[2] as f64;
        e[i] = x[3] as f64;
    }));
    parts.push(Part::new(&b.scal2, n, move |i, x: V4| {
        wp[i] = x[0] as f64;
        epdot[i] = x[1] as f64;
        wext[i] = x[2] as f64;
        wbody[i] = x[3] as f64;
    }));
    parts.push(Part::new(&b.flags, n, move |i, x: u32| failed[i] = x & FLAG_FAILED != 0));
    parts.push(Part::new(&b.active, scene.pairs.len().div_ceil(32), move |k, x: u32| active[k] = x));
    if scene.loading.is_some() {
        parts.push(loading_part(b, scene, loading));
    }
    if full {
        parts.push(Part::new(&b.kern, KERN_ROWS * n, move |el, x: V4| {
            let (i, r) = (el / KERN_ROWS, el % KERN_ROWS);
            let k = &mut kernel[i];
            if r < 3 {
                for (c, &l) in x.to_array()[..3].iter().enumerate() {
                    k.l[(r, c)] = l as f64;
                }
                k.c[r] = x[3] as f64;
            } else {
                k.inv_s = x[0] as f64;
                k.fallback = x[1] != 0.0;
            }
        }));
    }
    parts
}

/// How many particles' kernels fell back to `shepard` (the flag in each particle's last kernel row).
pub fn count_fallbacks(gpu: &Gpu, b: &Buffers, n: usize) -> usize {
    let rb = Readback::new(gpu, (n * KERN_ROWS * 16) as u64);
    let mut count = 0;
    rb.items(gpu, &b.kern, KERN_ROWS * n, |e, x: V4| {
        if e % KERN_ROWS == KERN_ROWS - 1 && x[1] != 0.0 {
            count += 1;
        }
    });
    count
}
