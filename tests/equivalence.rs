//! CPU (f64) vs GPU (f32) engines, pass by pass from one shared non-trivial state, in both kernel modes
//! and with hourglass control; then whole steps. Metric per field: `max_i |gpu_i - cpu_i| / max_i |cpu_i|`.
//!
//! Run with `WGPU_BACKEND=vulkan cargo test --profile ci --test equivalence -- --nocapture` to see the figures.
//! Without an adapter every test prints `skipped: no GPU adapter` and passes
//! (fails, with `RINGSPH_REQUIRE_GPU=1`, as in .ci/run). The fracture topology (SPEC §7)
//! beyond the Fracture row of the pass comparison is in tests/equivalence_fracture.rs.

mod common;

use std::sync::Arc;

use common::{gpu_engine, gpu_engine_split, rel_diff, Report};

use nalgebra::Matrix3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::gpu::GpuEngine;
use ringsph::engine::{Engine, Pass, State};
use ringsph::physics::damage::DamageParams;
use ringsph::physics::kernel::KernelMode;
use ringsph::physics::material::{johnson_cook_hardening, Material};
use ringsph::physics::stress::ModelSwitches;
use ringsph::scene::bar::{build, BarSpec};
use ringsph::scene::{Scene, Settings};

/// Tolerance of the kernel pass.
const TOL_KERNEL: f64 = 1e-5;
/// Tolerance of every other pass.
const TOL: f64 = 1e-4;

/// A 3 mm notched bar (24 x 4 x 8 = 768 particles) with grips, the defect material and all model switches on.
fn bar_scene(mode: KernelMode, hourglass: f64, viscosity: [f64; 2]) -> Arc<Scene> {
    let spec = BarSpec { length: 3.0e-3, v_end: 20.0, grip: 0.25e-3, ..BarSpec::default() };
    let set = Settings {
        name: format!("equivalence-{}", mode.as_str()),
        material: Material::paper(),
        kernel_mode: mode,
        h_over_dx: 1.3,
        xsph_eps: 0.5,
        hourglass,
        viscosity,
        cfl: 0.3,
        model: ModelSwitches::preset("model6").unwrap(),
        damage: DamageParams::default(),
        end_time: 1e-6,
    };
    Arc::new(build(&spec, &set))
}

/// A random symmetric deviator with von Mises equivalent `s_eq`.
fn deviator_with(rng: &mut ChaCha8Rng, s_eq: f64) -> [f64; 6] {
    let mut a: [f64; 6] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
    let tr = (a[0] + a[1] + a[2]) / 3.0;
    for v in &mut a[..3] {
        *v -= tr;
    }
    let ss = a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + 2.0 * (a[3] * a[3] + a[4] * a[4] + a[5] * a[5]);
    let k = s_eq / (1.5 * ss).sqrt();
    a.map(|v| v * k)
}

/// The shared state: strains ~1e-2 with noise, velocities ~10 m/s, stresses near yield, plastic strains up
/// to 0.3 (half above the damage threshold), damage up to 0.2, a few particles about to fail and a few
/// failed; `F`, `Fdot` and the kernels from the cpu engine so that they are consistent with `u`, `v`.
fn shared_state(scene: &Arc<Scene>) -> State {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut st = State::initial(scene);
    let n = scene.len();
    let dx = scene.numerics.dx;
    let c: [f64; 3] = std::array::from_fn(|a| scene.x0.iter().map(|x| x[a]).sum::<f64>() / n as f64);
    for i in 0..n {
        let x = scene.x0[i];
        let r = [x[0] - c[0], x[1] - c[1], x[2] - c[2]];
        let wave = (x[0] / (8.0 * dx)).sin();
        st.u[i] = std::array::from_fn(|a| {
            let strain = [1.0e-2, -3.0e-3, -3.0e-3][a];
            strain * r[a] + 2.0e-3 * dx * wave + 1.0e-3 * dx * rng.random_range(-1.0..1.0)
        });
        for a in 0..3 {
            st.v[i][a] += 3.0 * wave + rng.random_range(-2.0..2.0);
        }
        let mat = scene.mat(i);
        let ep = rng.random_range(0.0..0.3);
        let d = (scene.d0[i] + rng.random_range(0.0..0.2)).min(0.45);
        st.ep[i] = ep;
        st.d[i] = d;
        let sy = (1.0 - d) * johnson_cook_hardening(mat, ep).0;
        let over = rng.random_range(0.9..1.05);
        st.s[i] = deviator_with(&mut rng, sy * over);
        st.p[i] = rng.random_range(-5.0e7..5.0e7);
        st.temp[i] = mat.t_room + rng.random_range(0.0..100.0);
        st.e[i] = rng.random_range(0.0..2.0e4);
        st.wp[i] = rng.random_range(0.0..2.0e4);
        st.epdot[i] = rng.random_range(0.0..1.0e4);
        st.wext[i] = rng.random_range(-1.0e-6..1.0e-6);
        st.acc[i] = std::array::from_fn(|_| rng.random_range(-1.0e8..1.0e8));
        if i % 97 == 13 {
            st.failed[i] = true;
            st.s[i] = [0.0; 6];
            st.p[i] = 0.0;
            st.d[i] = 0.5;
        } else if i % 101 == 50 && scene.prescribed[i].is_none() {
            // Plastic and on the brink of failure: this step's damage increment crosses D_c on both engines.
            st.ep[i] = 0.2;
            // D_c - 2e-5 (representable in f32), trial at 3x the degraded yield stress: dD ~ 8e-5.
            st.d[i] = 0.5 - 2e-5;
            let sy = 0.5 * johnson_cook_hardening(mat, 0.2).0;
            st.s[i] = deviator_with(&mut rng, 3.0 * sy);
        }
    }
    // Removed pairs (SPEC §7), symmetric: every pair of a few particles (which then fall back to shepard in
    // corrected mode) and about 3% of all others.
    let pairs = &scene.pairs;
    let remove = |st: &mut State, i: usize, j: usize| {
        for (a, b) in [(i, j), (j, i)] {
            let k = pairs.find(a, b).expect("symmetric pairs");
            st.active[k / 32] &= !(1u32 << (k % 32));
        }
    };
    for i in 0..n {
        for k in pairs.range(i) {
            let j = pairs.neighbour(i, k);
            if j > i && (i % 89 == 3 || j % 89 == 3 || rng.random_bool(0.03)) {
                remove(&mut st, i, j);
            }
        }
    }
    st.dt = scene.stable_dt(30.0, 1.0);
    let mut cpu = CpuEngine::new(scene.clone());
    cpu.load(&st);
    cpu.run_pass(Pass::Deformation);
    let mut shared = cpu.snapshot();
    // Stress and scalars as drawn above (the deformation pass touches only F, Fdot).
    shared.s = st.s;
    shared.p = st.p;
    shared
}

fn scalar(v: &[f64]) -> Vec<[f64; 1]> {
    v.iter().map(|&x| [x]).collect()
}

fn h_of(f: &[[f64; 9]]) -> Vec<[f64; 9]> {
    f.iter().map(|f| std::array::from_fn(|k| f[k] - if k % 4 == 0 { 1.0 } else { 0.0 })).collect()
}

fn change<const K: usize>(after: &[[f64; K]], before: &[[f64; K]]) -> Vec<[f64; K]> {
    after.iter().zip(before).map(|(a, b)| std::array::from_fn(|k| a[k] - b[k])).collect()
}

fn change1(after: &[f64], before: &[f64]) -> Vec<[f64; 1]> {
    after.iter().zip(before).map(|(a, b)| [a - b]).collect()
}

/// The change of a scalar field over a pass (or run), gpu against cpu, relative to the change's own scale:
/// `max_i |(g_i - g0_i) - (c_i - s0_i)| / max_i |c_i - s0_i|`, `g0` being the gpu's loaded state (its f32
/// copy of `s0`), so that the totals the state was loaded with do not hide an error in the change. Allowed:
/// `tol` plus the f32 storage of the gpu's totals (one rounding, `eps_f32 max_i |g_i|`, on that scale).
fn check_change(r: &mut Report, label: &str, tol: f64, (g, g0): (&[f64], &[f64]), (c, s0): (&[f64], &[f64])) {
    let dg = change1(g, g0);
    let dc = change1(c, s0);
    let scale = dc.iter().map(|d| d[0].abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        // Unchanged on the cpu (e.g. D before any particle reaches the damage threshold): so on the gpu.
        r.check(&format!("{label} (none on the cpu: gpu change, absolute)"), dg.iter().map(|d| d[0].abs()).fold(0.0, f64::max), 0.0);
        return;
    }
    let storage = f32::EPSILON as f64 * g.iter().map(|x| x.abs()).fold(0.0, f64::max) / scale;
    r.check(&format!("{label} (f32 storage {storage:.1e})"), rel_diff(&dg, &dc), tol + storage);
}

/// Loads `st` into both engines, runs `pass`, returns `(gpu, cpu)` snapshots.
fn run_both(gpu: &mut GpuEngine, cpu: &mut CpuEngine, st: &State, pass: Pass) -> (State, State) {
    gpu.load(st);
    cpu.load(st);
    gpu.run_pass(pass);
    cpu.run_pass(pass);
    (gpu.snapshot(), cpu.snapshot())
}

fn compare_passes(mode: KernelMode, hourglass: f64, viscosity: [f64; 2]) {
    compare_passes_on(bar_scene(mode, hourglass, viscosity), mode, hourglass, viscosity, 1);
}

/// [`compare_passes`] on `scene`, built with `mode`, `hourglass` and `viscosity`, the gpu engine's pair
/// loops at `threads` threads a particle.
fn compare_passes_on(scene: Arc<Scene>, mode: KernelMode, hourglass: f64, viscosity: [f64; 2], threads: u32) {
    let Some(mut gpu) = gpu_engine_split(&scene, threads) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let st = shared_state(&scene);
    let fallbacks = st.kernel.iter().filter(|k| k.fallback).count();
    let active = (0..scene.pairs.len()).filter(|&k| st.pair_active(k)).count();
    println!(
        "mode {}, hourglass {hourglass}, viscosity {viscosity:?}: {} particles, {active} of {} pairs active, {} cpu fallbacks, dt {:.3e} s",
        mode.as_str(),
        scene.len(),
        scene.pairs.len(),
        fallbacks,
        st.dt
    );
    let mut r = Report::new();

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, Pass::Kernel);
    let l = |s: &State| s.kernel.iter().map(|k| std::array::from_fn::<f64, 9, _>(|q| k.l[(q / 3, q % 3)])).collect::<Vec<_>>();
    let cv = |s: &State| s.kernel.iter().map(|k| [k.c.x, k.c.y, k.c.z]).collect::<Vec<_>>();
    let inv_s = |s: &State| s.kernel.iter().map(|k| [k.inv_s]).collect::<Vec<_>>();
    r.check("kernel: L", rel_diff(&l(&g), &l(&c)), TOL_KERNEL);
    r.check("kernel: c", rel_diff(&cv(&g), &cv(&c)), TOL_KERNEL);
    r.check("kernel: 1/S", rel_diff(&inv_s(&g), &inv_s(&c)), TOL_KERNEL);
    let fb_diff = g.kernel.iter().zip(&c.kernel).filter(|(a, b)| a.fallback != b.fallback).count();
    r.check("kernel: fallback flags differing", fb_diff as f64, 0.0);

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, Pass::Deformation);
    r.check("deformation: F", rel_diff(&g.f, &c.f), TOL);
    r.check("deformation: H = F - I", rel_diff(&h_of(&g.f), &h_of(&c.f)), TOL);
    r.check("deformation: Fdot", rel_diff(&g.fdot, &c.fdot), TOL);

    gpu.load(&st);
    let g0 = gpu.snapshot();
    let (g, c) = run_both(&mut gpu, &mut cpu, &st, Pass::Stress);
    let trise = |s: &State| s.temp.iter().zip(&scene.material).map(|(t, &m)| [t - scene.materials[m as usize].t_room]).collect::<Vec<_>>();
    r.check("stress: s", rel_diff(&g.s, &c.s), TOL);
    r.check("stress: p", rel_diff(&scalar(&g.p), &scalar(&c.p)), TOL);
    r.check("stress: ep", rel_diff(&scalar(&g.ep), &scalar(&c.ep)), TOL);
    r.check("stress: D", rel_diff(&scalar(&g.d), &scalar(&c.d)), TOL);
    r.check("stress: T - Tr", rel_diff(&trise(&g), &trise(&c)), TOL);
    r.check("stress: e", rel_diff(&scalar(&g.e), &scalar(&c.e)), TOL);
    r.check("stress: wp", rel_diff(&scalar(&g.wp), &scalar(&c.wp)), TOL);
    r.check("stress: epdot", rel_diff(&scalar(&g.epdot), &scalar(&c.epdot)), TOL);
    let failed_diff = g.failed.iter().zip(&c.failed).filter(|(a, b)| a != b).count();
    let newly = c.failed.iter().zip(&st.failed).filter(|(a, b)| **a && !**b).count();
    r.check(&format!("stress: failed flags differing ({newly} new)"), failed_diff as f64, 0.0);
    assert!(newly > 0, "the shared state should make some particles fail");
    // The changes over the pass, which the loaded totals (ep to 0.3, e and wp to 2e4) would otherwise hide.
    check_change(&mut r, "stress: change of ep", TOL, (&g.ep, &g0.ep), (&c.ep, &st.ep));
    check_change(&mut r, "stress: change of D", TOL, (&g.d, &g0.d), (&c.d, &st.d));
    check_change(&mut r, "stress: change of T", TOL, (&g.temp, &g0.temp), (&c.temp, &st.temp));
    check_change(&mut r, "stress: change of e", TOL, (&g.e, &g0.e), (&c.e, &st.e));
    check_change(&mut r, "stress: change of wp", TOL, (&g.wp, &g0.wp), (&c.wp, &st.wp));

    // Fracture after that stress pass (SPEC §7): the loaded failures and the stress pass's own.
    gpu.run_pass(Pass::Fracture);
    cpu.run_pass(Pass::Fracture);
    let (g, c) = (gpu.snapshot(), cpu.snapshot());
    let removed: u32 = st.active.iter().zip(&c.active).map(|(a, b)| (a & !b).count_ones()).sum();
    let differing: u32 = g.active.iter().zip(&c.active).map(|(a, b)| (a ^ b).count_ones()).sum();
    r.check(&format!("fracture: pairs differing ({removed} removed)"), differing as f64, 0.0);
    assert!(removed > 0, "the fracture pass should remove pairs");
    r.check("fracture: kernel L", rel_diff(&l(&g), &l(&c)), TOL_KERNEL);
    r.check("fracture: kernel c", rel_diff(&cv(&g), &cv(&c)), TOL_KERNEL);
    r.check("fracture: kernel 1/S", rel_diff(&inv_s(&g), &inv_s(&c)), TOL_KERNEL);

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, Pass::Force);
    let stabilised = hourglass > 0.0 || viscosity.iter().any(|&x| x > 0.0);
    if stabilised {
        let mut plain = Scene::clone(&scene);
        plain.numerics.hourglass = 0.0;
        plain.numerics.viscosity = [0.0; 2];
        let mut cpu0 = CpuEngine::new(Arc::new(plain));
        cpu0.load(&st);
        cpu0.run_pass(Pass::Force);
        let share = rel_diff(&change(&c.acc, &cpu0.snapshot().acc), &c.acc);
        println!("  (stabilisation share of the cpu acceleration: {share:.3e})");
        assert!(share > 1e-2, "the stabilised test should exercise a visible stabilisation force");
        let work: f64 = c.wstab.iter().zip(&st.wstab).map(|(a, b)| a - b).sum();
        assert!(work != 0.0, "the stabilisation forces should do work");
        r.check("force: wstab change", rel_diff(&change1(&g.wstab, &st.wstab), &change1(&c.wstab, &st.wstab)), TOL);
        let sum = |s: &State| s.wstab.iter().sum::<f64>();
        r.check("force: sum of wstab change", ((sum(&g) - sum(&st)) - (sum(&c) - sum(&st))).abs() / (sum(&c) - sum(&st)).abs(), TOL);
    }
    r.check("force: acc", rel_diff(&g.acc, &c.acc), TOL);
    r.check("force: v", rel_diff(&g.v, &c.v), TOL);
    r.check("force: wext", rel_diff(&scalar(&g.wext), &scalar(&c.wext)), TOL);
    // The changes over the pass, which the loaded totals would otherwise hide (measured 6e-7 to 4e-6 for `dv`,
    // 8e-6 to 9e-6 for `du`; an XSPH weight with the wrong mass gives `du` 3e-3 while `u` stays at 2e-5).
    r.check("force: dv", rel_diff(&change(&g.v, &st.v), &change(&c.v, &st.v)), TOL);

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, Pass::Position);
    r.check("position: u", rel_diff(&g.u, &c.u), TOL);
    r.check("position: du", rel_diff(&change(&g.u, &st.u), &change(&c.u, &st.u)), TOL);
    r.finish();
}

/// The pair loops with each row split between several threads (`RINGSPH_GPU_THREADS_PER_PARTICLE`), with
/// every pair term on and the pairs the fracture pass removes: 4 threads a particle, and 64 (a workgroup a
/// particle, where lanes beyond a row's ~60 pairs sum nothing). Same tolerances as one thread a particle.
#[test]
fn passes_match_with_rows_split_between_threads() {
    for threads in [4, 64] {
        println!("{threads} threads a particle:");
        compare_passes_on(bar_scene(KernelMode::Corrected, 2.0, [1.0, 2.0]), KernelMode::Corrected, 2.0, [1.0, 2.0], threads);
    }
}

#[test]
fn passes_match_shepard() {
    compare_passes(KernelMode::Shepard, 0.0, [0.0; 2]);
}

#[test]
fn passes_match_corrected() {
    compare_passes(KernelMode::Corrected, 0.0, [0.0; 2]);
}

#[test]
fn passes_match_with_hourglass() {
    compare_passes(KernelMode::Corrected, 2.0, [0.0; 2]);
}

/// Monaghan viscosity (with the hourglass penalty, as the stabilised numerics run them).
#[test]
fn passes_match_with_viscosity() {
    compare_passes(KernelMode::Corrected, 1.0, [1.0, 2.0]);
}

/// The pair terms' general paths: the defect's shear modulus changed (so its Young's modulus and wave speed
/// differ from the bar's: the gpu's `SHARED_ELASTICITY` and the cpu's `same_youngs` are off) and the masses
/// unequal (the gpu's `UNIFORM_MASS` and the cpu's shared XSPH weight are off), with hourglass and viscosity.
#[test]
fn passes_match_with_unequal_masses_and_moduli() {
    let (hourglass, viscosity) = (1.0, [1.0, 2.0]);
    let mut scene = Scene::clone(&bar_scene(KernelMode::Corrected, hourglass, viscosity));
    assert_eq!(scene.materials.len(), 2, "the bar and its defect");
    scene.materials[1].shear_modulus *= 1.25;
    for (i, m) in scene.mass.iter_mut().enumerate() {
        *m *= 1.0 + 0.1 * ((i * 7919 % 13) as f64 / 12.0 - 0.5);
    }
    compare_passes_on(Arc::new(scene), KernelMode::Corrected, hourglass, viscosity, 1);
}

/// A load followed by a snapshot gives back the state to f32 precision.
#[test]
fn load_snapshot_round_trip() {
    let scene = bar_scene(KernelMode::Corrected, 0.0, [0.0; 2]);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let st = shared_state(&scene);
    gpu.load(&st);
    let back = gpu.snapshot();
    let mut r = Report::new();
    r.check("round trip: u", rel_diff(&back.u, &st.u), 1e-7);
    r.check("round trip: H", rel_diff(&h_of(&back.f), &h_of(&st.f)), 1e-7);
    r.check("round trip: s", rel_diff(&back.s, &st.s), 1e-7);
    r.check("round trip: T", rel_diff(&scalar(&back.temp), &scalar(&st.temp)), 1e-7);
    r.check("round trip: failed differing", back.failed.iter().zip(&st.failed).filter(|(a, b)| a != b).count() as f64, 0.0);
    assert_eq!(back.active, st.active);
    assert_eq!(back.step, st.step);
    r.finish();
}

/// Whole steps from rest with the bar's initial velocity field: 200 steps in both engines, both kernels, and
/// the stabilised numerics (corrected, hourglass, viscosity); the last two with the gpu engine's rows split
/// between 2 and 8 threads a particle (without viscosity the force pass's `main` writes the velocities, with
/// it `integrate` does).
#[test]
fn steps_match() {
    let cases = [(KernelMode::Shepard, 0.0, [0.0; 2], 1), (KernelMode::Corrected, 0.0, [0.0; 2], 1), (KernelMode::Corrected, 1.0, [1.0, 2.0], 1), (KernelMode::Corrected, 1.0, [0.0; 2], 2), (KernelMode::Corrected, 1.0, [1.0, 2.0], 8)];
    for (mode, hourglass, viscosity, threads) in cases {
        let scene = bar_scene(mode, hourglass, viscosity);
        let Some(mut gpu) = gpu_engine_split(&scene, threads) else { return };
        let mut cpu = CpuEngine::new(scene.clone());
        let (g0, c0) = (gpu.snapshot(), cpu.snapshot());
        let dt = scene.stable_dt(30.0, 1.0);
        gpu.set_dt(dt);
        cpu.set_dt(dt);
        let steps = 200;
        gpu.advance(steps).unwrap();
        cpu.advance(steps).unwrap();
        let (g, c) = (gpu.snapshot(), cpu.snapshot());
        assert_eq!(g.step, steps);
        assert!((g.time - c.time).abs() <= 1e-12 * c.time);
        let max_ep = c.ep.iter().cloned().fold(0.0, f64::max);
        println!("mode {}, hourglass {hourglass}, viscosity {viscosity:?}, {threads} threads a particle, after {steps} steps (t = {:.3e} s, max ep {max_ep:.3e}):", mode.as_str(), c.time);
        let mut r = Report::new();
        r.check("steps: u", rel_diff(&g.u, &c.u), 1e-3);
        r.check("steps: v", rel_diff(&g.v, &c.v), 1e-3);
        r.check("steps: H", rel_diff(&h_of(&g.f), &h_of(&c.f)), 1e-3);
        r.check("steps: s", rel_diff(&g.s, &c.s), 1e-3);
        r.check("steps: p", rel_diff(&scalar(&g.p), &scalar(&c.p)), 1e-3);
        r.check("steps: wext", rel_diff(&scalar(&g.wext), &scalar(&c.wext)), 1e-3);
        assert!(max_ep > 0.0, "the 200 steps should be plastic");
        r.check("steps: ep", rel_diff(&scalar(&g.ep), &scalar(&c.ep)), 1e-3);
        // D from its random initial values (model6), T from room temperature, e from zero.
        r.check("steps: D", rel_diff(&scalar(&g.d), &scalar(&c.d)), 1e-3);
        check_change(&mut r, "steps: change of D", 1e-3, (&g.d, &g0.d), (&c.d, &c0.d));
        check_change(&mut r, "steps: change of T", 1e-3, (&g.temp, &g0.temp), (&c.temp, &c0.temp));
        check_change(&mut r, "steps: change of e", 1e-3, (&g.e, &g0.e), (&c.e, &c0.e));
        if hourglass > 0.0 {
            let sum = |s: &State| s.wstab.iter().sum::<f64>();
            assert!(sum(&c) < 0.0, "the stabilisation forces should have done (negative) work: {}", sum(&c));
            r.check("steps: sum of wstab", (sum(&g) - sum(&c)).abs() / sum(&c).abs(), 1e-3);
        }
        r.finish();
    }
}

/// A step with the deformation and stress passes fused in one dispatch (`deformation_stress.wgsl`, where the
/// adapter binds its 18 storage buffers) is the step with the two passes apart: 20 steps from the shared
/// state (failures in the first step, removed pairs, kernel fallbacks; model6, corrected kernel with
/// hourglass and viscosity); an engine with 4 threads a particle steps apart. The fused shader runs the
/// same f32 operations, but its compiler may contract multiplies and adds into fused ones where the passes'
/// compilers do not: on lavapipe (2026-12-21) the states are the same bit for bit. A first version, which
/// called the stress update in both arms of a branch, differed after one step in `u` by 3.9e-9 (the density
/// that XSPH weighs by, `rho0 / J`, rounded differently), after 20 by at most 6.8e-7 (`s`; `v` 5.6e-7). The
/// tolerance, 1e-5, is ~100 f32 roundings; an `Fdot` off by 1e-3 in the fused pass moves `v`, `s` and
/// `epdot` by 3-10e-4 (tried).
#[test]
fn fused_deformation_and_stress_steps_are_the_split_steps() {
    const TOL_FUSED: f64 = 1e-5;
    let scene = bar_scene(KernelMode::Corrected, 1.0, [1.0, 2.0]);
    // With more threads a particle than one, steps keep the passes apart (DeformationStressPass::used).
    if let Some(four) = gpu_engine_split(&scene, 4) {
        assert!(!four.fuses_deformation_and_stress(), "4 threads a particle should step the passes apart");
    }
    let threads = 1;
    let Some(mut fused) = gpu_engine_split(&scene, threads) else { return };
    if !fused.fuses_deformation_and_stress() {
        println!("skipped: steps keep the passes apart here (fewer than 18 storage buffers a stage, or more than one thread a particle)");
        return;
    }
    let mut split = gpu_engine_split(&scene, threads).expect("a second engine on the adapter");
    let fused_bytes = split.device_bytes().unwrap();
    split.split_steps();
    assert!(!split.fuses_deformation_and_stress());
    // Split steps store `Fdot`: room for it, 48 B a particle, that a fused engine leaves out.
    let n = scene.len() as u64;
    let split_bytes = split.device_bytes().unwrap();
    println!("device memory: fused {fused_bytes} B, split {split_bytes} B ({n} particles)");
    assert!(split_bytes >= fused_bytes + 48 * (n - 1), "fused {fused_bytes} B, split {split_bytes} B");
    assert_eq!(fused.dispatches_per_step().unwrap().0 + 1, split.dispatches_per_step().unwrap().0);
    let st = shared_state(&scene);
    fused.load(&st);
    split.load(&st);
    let g0 = fused.snapshot();
    fused.advance(20).unwrap();
    split.advance(20).unwrap();
    let (f, s) = (fused.snapshot(), split.snapshot());
    let newly = s.failed.iter().zip(&st.failed).filter(|(a, b)| **a && !**b).count();
    assert!(newly > 0, "the shared state should make some particles fail");
    println!("{threads} threads a particle, 20 steps, {newly} particles failed in them:");
    let mut r = Report::new();
    common::check_state_fields(&mut r, "fused", &f, &s, TOL_FUSED);
    r.check("fused: D", rel_diff(&scalar(&f.d), &scalar(&s.d)), TOL_FUSED);
    r.check("fused: e", rel_diff(&scalar(&f.e), &scalar(&s.e)), TOL_FUSED);
    r.check("fused: wp", rel_diff(&scalar(&f.wp), &scalar(&s.wp)), TOL_FUSED);
    r.check("fused: epdot", rel_diff(&scalar(&f.epdot), &scalar(&s.epdot)), TOL_FUSED);
    // T is stored as T - Tr in f32, whose rounding at the loaded temperatures is most of its small change.
    check_change(&mut r, "fused: change of T", TOL_FUSED, (&f.temp, &g0.temp), (&s.temp, &g0.temp));
    r.check("fused: failed flags differing", f.failed.iter().zip(&s.failed).filter(|(a, b)| a != b).count() as f64, 0.0);
    r.check("fused: pairs differing", f.active.iter().zip(&s.active).map(|(a, b)| (a ^ b).count_ones()).sum::<u32>() as f64, 0.0);
    assert_eq!(fused.failures(), split.failures());
    r.finish();
}

/// The kernel pass alone reproduces `L = G^-T` to f32 precision: `sum_j V_j (X_j - X_i) (x) gW_ij = I`.
#[test]
fn corrected_kernel_reproduces_identity() {
    let scene = bar_scene(KernelMode::Corrected, 0.0, [0.0; 2]);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let st = gpu.snapshot();
    let h = scene.numerics.h;
    let mut worst = 0.0f64;
    for i in 0..scene.len() {
        let k = &st.kernel[i];
        if k.fallback {
            continue;
        }
        let mut m = Matrix3::zeros();
        for p in scene.pairs.range(i) {
            let j = scene.pairs.neighbour(i, p);
            let xi = nalgebra::Vector3::from(scene.x0[i]);
            let xj = nalgebra::Vector3::from(scene.x0[j]);
            let (w, gw) = ringsph::physics::kernel::kernel_pair(xi - xj, h);
            m += (xj - xi) * k.grad(w, gw).transpose() * scene.volume[j];
        }
        worst = worst.max((m - Matrix3::identity()).abs().max());
    }
    println!("max |sum V (X_j - X_i) (x) gW - I| with gpu kernels: {worst:.3e}");
    assert!(worst < 1e-5, "{worst}");
}

/// The shipped `bar-5k` case, 200 steps through the runner on both engines: every series column within
/// 1e-3 relative (`max_rows |gpu - cpu| / max_rows |cpu|`), `energy_residual` too (beyond what f32 resolves
/// of it: `common::series_tolerance`).
#[test]
fn bar_5k_series_match_after_200_steps() {
    use ringsph::engine::EngineKind;
    let cfg = ringsph::config::Config::shipped("bar-5k", &[]).unwrap();
    if gpu_engine(&Arc::new(cfg.build_scene())).is_none() {
        return;
    }
    let cpu = common::run_case("bar-5k", &[], EngineKind::Cpu, Some(200), "eq200-cpu");
    let gpu = common::run_case("bar-5k", &[], EngineKind::Gpu, Some(200), "eq200-gpu");
    assert_eq!((cpu.summary.engine.as_str(), gpu.summary.engine.as_str()), ("cpu", "gpu"));
    assert_eq!((cpu.summary.steps, gpu.summary.steps), (200, 200));
    println!("bar-5k, 200 steps, {} rows:", cpu.rows.len());
    let mut r = Report::new();
    for (name, figure) in common::series_differences(&gpu, &cpu) {
        r.check(&format!("series: {name}"), figure, common::series_tolerance(&cpu, &name, 1e-3));
    }
    r.finish();
}

/// A new engine holds `State::initial` (uploaded without building it on the host) and the kernel pass's
/// kernels.
#[test]
fn new_engine_starts_from_the_initial_state() {
    let scene = bar_scene(KernelMode::Corrected, 0.0, [0.0; 2]);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let g = gpu.snapshot();
    let mut cpu = CpuEngine::new(scene.clone());
    let c = cpu.snapshot();
    let want = State::initial(&scene);
    assert_eq!(g.active, want.active);
    assert_eq!(g.failed, want.failed);
    assert!(g.u.iter().chain(&g.acc).all(|x| *x == [0.0; 3]));
    assert!(g.f == want.f && g.fdot == want.fdot && g.s == want.s);
    assert!(g.p.iter().chain(&g.ep).chain(&g.e).chain(&g.wp).chain(&g.epdot).chain(&g.wext).all(|&x| x == 0.0));
    assert_eq!(g.temp, want.temp);
    let mut r = Report::new();
    r.check("initial: v", rel_diff(&g.v, &want.v), 1e-7);
    r.check("initial: D", rel_diff(&scalar(&g.d), &scalar(&want.d)), 1e-7);
    let l = |s: &State| s.kernel.iter().map(|k| std::array::from_fn::<f64, 9, _>(|q| k.l[(q / 3, q % 3)])).collect::<Vec<_>>();
    r.check("initial: kernel L", rel_diff(&l(&g), &l(&c)), TOL_KERNEL);
    r.finish();
}

/// The cheap read-backs: the cumulative failure count (set by a load, counted by the stress pass) and the
/// active-pair bits alone match the cpu engine's and the full snapshot's; `check_every` is the submission
/// batch.
#[test]
fn failure_count_and_active_pairs() {
    let scene = bar_scene(KernelMode::Corrected, 0.0, [0.0; 2]);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let st = shared_state(&scene);
    gpu.load(&st);
    cpu.load(&st);
    let loaded = st.failed.iter().filter(|&&f| f).count() as u64;
    assert!(loaded > 0);
    assert_eq!((gpu.failures(), cpu.failures()), (loaded, loaded));
    gpu.run_pass(Pass::Stress);
    cpu.run_pass(Pass::Stress);
    assert!(cpu.failures() > loaded, "the shared state should make some particles fail");
    assert_eq!(gpu.failures(), cpu.failures());
    gpu.run_pass(Pass::Fracture);
    cpu.run_pass(Pass::Fracture);
    let active = gpu.active_pairs();
    assert_eq!(active, gpu.snapshot().active);
    assert_eq!(active, cpu.active_pairs());
    assert_eq!(gpu.check_every(), ringsph::engine::gpu::STEPS_PER_SUBMIT);
    println!("failures: {loaded} loaded, {} after the stress pass; {} active pair words", cpu.failures(), active.len());
}
