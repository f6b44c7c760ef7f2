//! CPU (f64) vs GPU (f32) engines on a small ring driven by currents (SPEC §8): the loading pass alone, the
//! passes that take its results, whole steps, a long run of the loading pass alone (the compensated state
//! must not drift), and the series of the shipped 8 kV case at dx = 0.25 mm. Both current sources: the
//! coupled circuit and a measured table.
//!
//! Run with `WGPU_BACKEND=vulkan cargo test --profile ci --test equivalence_ring -- --nocapture` to see the
//! figures. Without an adapter every test prints `skipped: no GPU adapter` and passes
//! (fails, with `RINGSPH_REQUIRE_GPU=1`, as in .ci/run).

mod common;

use std::sync::Arc;

use common::{gpu_engine, rel_diff, Report};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ringsph::analysis::ring_means;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::gpu::GpuEngine;
use ringsph::engine::{Engine, Pass, State};
use ringsph::loading::BodyLoading;
use ringsph::scene::Scene;

/// Tolerance of a single pass and of the loading state after one step (as tests/equivalence.rs).
const TOL: f64 = 1e-4;
/// Tolerance of the ring's loading figures after 200 steps (the brief's 1e-4) and of the fields (1e-3, as
/// the bar's 200-step test).
const TOL_STEPS_LOADING: f64 = 1e-4;
const TOL_STEPS: f64 = 1e-3;

/// Which current source drives the ring.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source {
    Circuit,
    Table,
}

/// A measured-looking current table: a damped pulse over 12 us at irregular times (rows 0.3 to 1.5 us
/// apart), ring current opposing and lagging the coil's.
fn table_csv() -> String {
    let times = [0.0, 0.4, 1.0, 1.6, 2.1, 3.0, 3.6, 4.5, 5.2, 6.0, 7.5, 9.0, 10.5, 12.0];
    let mut text = String::from("t_s,I1_A,I2_A\n");
    for t in times {
        let w = std::f64::consts::PI * t / 8.0;
        let i1 = 9.0e4 * w.sin() * (-t / 10.0).exp();
        let i2 = -6.0e4 * (w - 0.25).sin().max(-0.2) * (-t / 8.0).exp();
        text.push_str(&format!("{:e},{i1:.3},{i2:.3}\n", t * 1e-6));
    }
    text
}

/// The small ring (dx 0.25 mm: 2 circles x 4 planes, ~3,100 particles), model6, driven by `source`.
fn ring_scene(source: Source) -> Arc<Scene> {
    // One file per test thread: the table tests may run side by side.
    let path = std::env::temp_dir().join(format!("ringsph-test-{}-{:?}-currents.csv", std::process::id(), std::thread::current().id()));
    let loading = match source {
        Source::Circuit => "currents = \"circuit\"\nvoltage = \"8 kV\"\n".to_string(),
        Source::Table => {
            std::fs::write(&path, table_csv()).expect("temp table");
            format!("currents = \"table\"\ntable = {:?}\n", path.display().to_string())
        }
    };
    let text = format!("scene = \"ring\"\nmodel = \"model6\"\n[ring]\ndx = \"0.25 mm\"\n[loading]\n{loading}");
    let scene = common::config(&text, &[]).build_scene();
    let _ = std::fs::remove_file(&path); // read into the scene
    Arc::new(scene)
}

/// The cpu state `steps` steps after `t = 0` (mid-pulse: currents of tens of kA, the ring accelerating), with
/// the temperatures raised by up to 40 K at random so that the mean temperature is no particle's, but for
/// particle 0, at the room temperature (its rise over a step is the step's Joule rise, to f32 precision).
fn mid_pulse(scene: &Arc<Scene>, steps: u64) -> State {
    let mut cpu = CpuEngine::new(scene.clone());
    cpu.set_dt(scene.stable_dt(0.0, 1.0));
    cpu.advance(steps).unwrap();
    let mut st = cpu.snapshot();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for t in &mut st.temp {
        *t += rng.random_range(0.0..40.0);
    }
    st.temp[0] = scene.mat(0).t_room;
    st
}

fn scalar(v: &[f64]) -> Vec<[f64; 1]> {
    v.iter().map(|&x| [x]).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 { a.abs() } else { (a - b).abs() / b.abs() }
}

/// Every field of two loading states, relative (`mean_er`, a unit vector's mean near zero, absolute).
fn compare_loading(r: &mut Report, what: &str, g: &BodyLoading, c: &BodyLoading, tol: f64) {
    let fields = [
        ("t", g.t, c.t),
        ("q", g.q, c.q),
        ("I1", g.i1, c.i1),
        ("I2", g.i2, c.i2),
        ("peak I1", g.peak_i1, c.peak_i1),
        ("peak I2", g.peak_i2, c.peak_i2),
        ("primary Joule", g.primary_joule, c.primary_joule),
        ("ring Joule", g.ring_joule, c.ring_joule),
        ("magnetic work", g.magnetic_work, c.magnetic_work),
        ("mean radius", g.radius, c.radius),
        ("mean radial velocity", g.radial_velocity, c.radial_velocity),
        ("mean temperature", g.temperature, c.temperature),
        ("Q_r (b_r m_ring)", g.force, c.force),
    ];
    for (name, a, b) in fields {
        if b == 0.0 && a == 0.0 {
            continue; // e.g. the table source has no charge
        }
        r.check(&format!("{what}: {name}"), rel(a, b), tol);
    }
    let er = (g.mean_er[0] - c.mean_er[0]).abs().max((g.mean_er[1] - c.mean_er[1]).abs());
    r.check(&format!("{what}: mean e_r (absolute)"), er, 1e-6);
}

/// Loads `st` into both engines, runs `passes`, returns `(gpu, cpu)` snapshots.
fn run_both(gpu: &mut GpuEngine, cpu: &mut CpuEngine, st: &State, passes: &[Pass]) -> (State, State) {
    gpu.load(st);
    cpu.load(st);
    for &p in passes {
        gpu.run_pass(p);
        cpu.run_pass(p);
    }
    (gpu.snapshot(), cpu.snapshot())
}

fn trise(scene: &Scene, st: &State) -> Vec<[f64; 1]> {
    st.temp.iter().zip(&scene.material).map(|(t, &m)| [t - scene.materials[m as usize].t_room]).collect()
}

fn change1(after: &[f64], before: &[f64]) -> Vec<[f64; 1]> {
    after.iter().zip(before).map(|(a, b)| [a - b]).collect()
}

fn change<const K: usize>(after: &[[f64; K]], before: &[[f64; K]]) -> Vec<[f64; K]> {
    after.iter().zip(before).map(|(a, b)| std::array::from_fn(|k| a[k] - b[k])).collect()
}

/// Pass by pass from a mid-pulse state: loading alone (means, force, Joule rise, state), then loading +
/// deformation + stress, then the force pass with the loading pass's body force.
fn compare_passes(source: Source) {
    let scene = ring_scene(source);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let st = mid_pulse(&scene, 120);
    let l0 = &st.loading[0];
    println!(
        "{source:?}: {} particles, t = {:.3e} s, I1 = {:.4e} A, I2 = {:.4e} A, Q_r = {:.4e} N, dt {:.3e} s",
        scene.len(),
        st.time,
        l0.i1,
        l0.i2,
        l0.force,
        st.dt
    );
    let mut r = Report::new();

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, &[Pass::Loading]);
    compare_loading(&mut r, "loading", &g.loading[0], &c.loading[0], TOL);
    r.check("loading: T - Tr", rel_diff(&trise(&scene, &g), &trise(&scene, &c)), TOL);
    r.check("loading: joule_dtemp (rise of particle 0, from Tr)", rel(g.temp[0] - st.temp[0], c.temp[0] - st.temp[0]), TOL);
    r.check("loading: change of T, every particle", rel_diff(&change1(&g.temp, &st.temp), &change1(&c.temp, &st.temp)), TOL);
    let dj = c.temp[0] - st.temp[0];
    assert!(dj > 0.0, "the step should heat the ring");
    let (gl, cl) = (&g.loading[0], &c.loading[0]);
    r.info("loading: dI1 over the step", rel(gl.i1 - l0.i1, cl.i1 - l0.i1));
    r.info("loading: dI2 over the step", rel(gl.i2 - l0.i2, cl.i2 - l0.i2));
    r.info("loading: dq over the step", rel(gl.q - l0.q, cl.q - l0.q));
    r.info("loading: d(ring Joule) over the step", rel(gl.ring_joule - l0.ring_joule, cl.ring_joule - l0.ring_joule));
    r.info("loading: d(magnetic work) over the step", rel(gl.magnetic_work - l0.magnetic_work, cl.magnetic_work - l0.magnetic_work));
    // Nothing but the temperatures and the loading moves.
    assert_eq!(g.u, gpu_only_load(&mut gpu, &st).u);

    let (g, c) = run_both(&mut gpu, &mut cpu, &st, &[Pass::Loading, Pass::Deformation, Pass::Stress]);
    r.check("loading+deformation+stress: H", rel_diff(&h_of(&g.f), &h_of(&c.f)), TOL);
    r.check("loading+deformation+stress: s", rel_diff(&g.s, &c.s), TOL);
    r.check("loading+deformation+stress: p", rel_diff(&scalar(&g.p), &scalar(&c.p)), TOL);
    r.check("loading+deformation+stress: T - Tr", rel_diff(&trise(&scene, &g), &trise(&scene, &c)), TOL);
    r.check("loading+deformation+stress: e", rel_diff(&scalar(&g.e), &scalar(&c.e)), TOL);
    r.check("loading+deformation+stress: ep", rel_diff(&scalar(&g.ep), &scalar(&c.ep)), TOL);
    for (name, gf, cf, sf) in [("T", &g.temp, &c.temp, &st.temp), ("e", &g.e, &c.e, &st.e)] {
        r.check(&format!("loading+deformation+stress: change of {name}"), rel_diff(&change1(gf, sf), &change1(cf, sf)), TOL);
    }

    // The force pass with this step's body force: the loading pass, then the state loaded again (the
    // engines keep the last body force across a load, as CpuEngine does), then the force pass alone.
    gpu.load(&st);
    cpu.load(&st);
    gpu.run_pass(Pass::Loading);
    cpu.run_pass(Pass::Loading);
    let (g, c) = run_both(&mut gpu, &mut cpu, &st, &[Pass::Force]);
    let mut plain = CpuEngine::new(scene.clone());
    plain.load(&st);
    plain.run_pass(Pass::Force);
    let p = plain.snapshot();
    let share = rel_diff(&change(&c.acc, &p.acc), &c.acc);
    println!("  (body-force share of the cpu acceleration: {share:.3e})");
    assert!(share > 1e-3, "the force test should exercise a visible body force");
    r.check("force: acc", rel_diff(&g.acc, &c.acc), TOL);
    r.check("force: v", rel_diff(&g.v, &c.v), TOL);
    r.check("force: wbody", rel_diff(&scalar(&g.wbody), &scalar(&c.wbody)), TOL);
    r.check("force: body-force part of acc", rel_diff(&change(&g.acc, &p.acc), &change(&c.acc, &p.acc)), TOL);
    r.check("force: wbody change", rel_diff(&change1(&g.wbody, &st.wbody), &change1(&c.wbody, &st.wbody)), TOL);
    let sum = |s: &State| s.wbody.iter().sum::<f64>();
    r.check("force: sum of wbody change", rel(sum(&g) - sum(&st), sum(&c) - sum(&st)), TOL);
    r.finish();
}

/// A ring step whose deformation and stress passes are one dispatch that also does the loading pass's Joule
/// heating (`deformation_stress.wgsl` with `HEAT`, where the adapter binds its 18 storage buffers) is the
/// step with the loading pass's three dispatches and the two passes apart: 100 steps mid-pulse (the state of
/// `mid_pulse`, temperatures spread by 40 K), with the same f32 operations, so the states and the circuit's
/// state agree to f32 rounding (the shader compiler may contract multiply-adds differently in the bigger
/// shader; measured on lavapipe, 2026-12-21: the same bit for bit. The tolerance 1e-5 is ~100 f32
/// roundings, while steps not heated in the fused pass move the rise of T by its whole size, 1.0, and the
/// stress by 3.8e-2, tried).
#[test]
fn fused_heating_steps_are_the_split_steps() {
    const TOL_FUSED: f64 = 1e-5;
    let scene = ring_scene(Source::Circuit);
    let Some(mut fused) = gpu_engine(&scene) else { return };
    if !fused.fuses_deformation_and_stress() {
        println!("skipped: steps keep the passes apart here (fewer than 18 storage buffers a stage, or more than one thread a particle)");
        return;
    }
    let mut split = gpu_engine(&scene).expect("a second engine on the adapter");
    split.split_steps();
    // Loading 3 dispatches (reduction, circuit, heating) and deformation, stress apart, against 2 and 1.
    assert_eq!(fused.dispatches_per_step().unwrap().0 + 2, split.dispatches_per_step().unwrap().0);
    let st = mid_pulse(&scene, 100);
    fused.load(&st);
    split.load(&st);
    fused.advance(100).unwrap();
    split.advance(100).unwrap();
    let (f, s) = (fused.snapshot(), split.snapshot());
    let mut r = Report::new();
    common::check_state_fields(&mut r, "fused", &f, &s, TOL_FUSED);
    r.check("fused: change of T", rel_diff(&change1(&f.temp, &st.temp), &change1(&s.temp, &st.temp)), TOL_FUSED);
    r.check("fused: change of e", rel_diff(&change1(&f.e, &st.e), &change1(&s.e, &st.e)), TOL_FUSED);
    r.check("fused: wbody", rel_diff(&scalar(&f.wbody), &scalar(&s.wbody)), TOL_FUSED);
    let rise = s.temp[0] - st.temp[0];
    assert!(rise > 0.0, "the steps should heat the ring: {rise}");
    compare_loading(&mut r, "fused: loading", &f.loading[0], &s.loading[0], TOL_FUSED);
    r.finish();
}

/// The gpu state right after a load (to check what the loading pass leaves alone).
fn gpu_only_load(gpu: &mut GpuEngine, st: &State) -> State {
    gpu.load(st);
    gpu.snapshot()
}

fn h_of(f: &[[f64; 9]]) -> Vec<[f64; 9]> {
    f.iter().map(|f| std::array::from_fn(|k| f[k] - if k % 4 == 0 { 1.0 } else { 0.0 })).collect()
}

#[test]
fn passes_match_circuit() {
    compare_passes(Source::Circuit);
}

#[test]
fn passes_match_table() {
    compare_passes(Source::Table);
}

/// A load carries the loading state (compensated pairs: ~48 bits) and a snapshot gives it back.
#[test]
fn loading_round_trip() {
    let scene = ring_scene(Source::Circuit);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let st = mid_pulse(&scene, 40);
    gpu.load(&st);
    let back = gpu.snapshot();
    assert_eq!(back.loading.len(), 1);
    let (g, c) = (&back.loading[0], &st.loading[0]);
    let mut r = Report::new();
    for (name, a, b) in [("t", g.t, c.t), ("q", g.q, c.q), ("I1", g.i1, c.i1), ("I2", g.i2, c.i2), ("ring Joule", g.ring_joule, c.ring_joule)] {
        r.check(&format!("round trip: {name}"), rel(a, b), 1e-13);
    }
    r.check("round trip: Q_r", rel(g.force, c.force), 1e-7);
    assert_eq!(gpu.loading(), back.loading);
    // A new engine starts from the initial loading.
    let mut fresh = gpu_engine(&scene).expect("adapter");
    let (g, c) = (fresh.loading()[0], State::initial(&scene).loading[0]);
    r.check("new engine: q", rel(g.q, c.q), 1e-13);
    r.check("new engine: I1, I2, t (absolute)", g.i1.abs().max(g.i2.abs()).max(g.t.abs()), 0.0);
    r.check("new engine: radius", rel(g.radius, c.radius), 1e-7);
    r.finish();
}

/// 200 whole steps from a mid-pulse cpu state: the loading figures within 1e-4, the fields within 1e-3.
fn compare_steps(source: Source) {
    let scene = ring_scene(source);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let st = mid_pulse(&scene, 80);
    gpu.load(&st);
    cpu.load(&st);
    let steps = 200;
    gpu.advance(steps).unwrap();
    cpu.advance(steps).unwrap();
    let (g, c) = (gpu.snapshot(), cpu.snapshot());
    assert_eq!(g.step, st.step + steps);
    let (gl, cl) = (&g.loading[0], &c.loading[0]);
    let (gm, cm) = (ring_means(&scene, &g, 0), ring_means(&scene, &c, 0));
    println!(
        "{source:?}: 200 steps from t = {:.3e} s to {:.3e} s: I1 {:.4e} A, I2 {:.4e} A, mean radius {:.6e} m, mean v_r {:.4e} m/s, mean T {:.3} K",
        st.time, c.time, cl.i1, cl.i2, cm.radius, cm.radial_velocity, cm.temperature
    );
    let mut r = Report::new();
    r.check("steps: mean radius", rel(gm.radius, cm.radius), TOL_STEPS_LOADING);
    r.check("steps: mean radius - r0", rel(gm.radius - scene.bodies[0].ring.r0, cm.radius - scene.bodies[0].ring.r0), TOL_STEPS);
    r.check("steps: mean radial velocity", rel(gm.radial_velocity, cm.radial_velocity), TOL_STEPS);
    let tr = scene.materials[0].t_room;
    r.check("steps: mean temperature - Tr", rel(gm.temperature - tr, cm.temperature - tr), TOL_STEPS_LOADING);
    r.check("steps: I1", rel(gl.i1, cl.i1), TOL_STEPS_LOADING);
    r.check("steps: I2", rel(gl.i2, cl.i2), TOL_STEPS_LOADING);
    r.check("steps: Q_r (BodyLoading.force)", rel(gl.force, cl.force), TOL_STEPS_LOADING);
    let sum = |s: &State| s.wbody.iter().sum::<f64>();
    r.check("steps: sum of wbody", rel(sum(&g), sum(&c)), TOL_STEPS_LOADING);
    r.check("steps: sum of wbody over the 200 steps", rel(sum(&g) - sum(&st), sum(&c) - sum(&st)), TOL_STEPS_LOADING);
    compare_loading(&mut r, "steps", gl, cl, TOL_STEPS_LOADING);
    r.check("steps: u", rel_diff(&g.u, &c.u), TOL_STEPS);
    r.check("steps: v", rel_diff(&g.v, &c.v), TOL_STEPS);
    r.check("steps: H", rel_diff(&h_of(&g.f), &h_of(&c.f)), TOL_STEPS);
    r.check("steps: s", rel_diff(&g.s, &c.s), TOL_STEPS);
    r.check("steps: p", rel_diff(&scalar(&g.p), &scalar(&c.p)), TOL_STEPS);
    r.check("steps: T - Tr", rel_diff(&trise(&scene, &g), &trise(&scene, &c)), TOL_STEPS);
    r.check("steps: wbody", rel_diff(&scalar(&g.wbody), &scalar(&c.wbody)), TOL_STEPS);
    r.finish();
}

#[test]
fn steps_match_circuit() {
    compare_steps(Source::Circuit);
}

#[test]
fn steps_match_table() {
    compare_steps(Source::Table);
}

/// The loading pass alone, 25,000 times from one mid-pulse state (the mechanics frozen, the ring heated
/// every step; 25,000 steps is a whole 8 kV run's count at dx = 0.125 mm): the compensated f32 state must not
/// drift from the f64 one. Figures per quantity: `max_k |gpu_k - cpu_k| / max_k |cpu_k|` over checkpoints
/// every 500 steps.
#[test]
fn loading_alone_does_not_drift() {
    let scene = ring_scene(Source::Circuit);
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let st = mid_pulse(&scene, 40);
    gpu.load(&st);
    cpu.load(&st);
    let (total, every) = (25_000, 500);
    let tr = scene.materials[0].t_room;
    let fields = |l: &BodyLoading| [l.t, l.q, l.i1, l.i2, l.primary_joule, l.ring_joule, l.magnetic_work, l.temperature - tr];
    let names = ["t", "q", "I1", "I2", "primary Joule", "ring Joule", "magnetic work", "mean T - Tr"];
    let (mut num, mut den) = ([0.0f64; 8], [0.0f64; 8]);
    for k in 1..=total {
        gpu.run_pass(Pass::Loading);
        cpu.run_pass(Pass::Loading);
        if k % every == 0 {
            let (g, c) = (fields(&gpu.loading()[0]), fields(&cpu.loading()[0]));
            for q in 0..8 {
                num[q] = num[q].max((g[q] - c[q]).abs());
                den[q] = den[q].max(c[q].abs());
            }
        }
    }
    let c = cpu.loading()[0];
    println!("loading pass alone x {total}: t = {:.3e} s, q = {:.4e} C, ring Joule {:.4e} J, mean T {:.2} K", c.t, c.q, c.ring_joule, c.temperature);
    let mut r = Report::new();
    for q in 0..8 {
        r.check(&format!("{total} loading steps: {}", names[q]), num[q] / den[q], TOL);
    }
    r.finish();
}

/// The shipped 8 kV case at dx = 0.25 mm, 200 steps from t = 0 through the runner on both engines: every
/// series column within 1e-3 relative (`energy_residual` too, beyond what f32 resolves of it:
/// `common::series_tolerance`), as the bar-5k test.
#[test]
fn ring_8kv_series_match_after_200_steps() {
    use ringsph::engine::EngineKind;
    let sets = ["ring.dx=0.25 mm"];
    let sets_owned: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = ringsph::config::Config::shipped("8kv", &sets_owned).unwrap();
    if gpu_engine(&Arc::new(cfg.build_scene())).is_none() {
        return;
    }
    let cpu = common::run_case("8kv", &sets, EngineKind::Cpu, Some(200), "ring200-cpu");
    let gpu = common::run_case("8kv", &sets, EngineKind::Gpu, Some(200), "ring200-gpu");
    assert_eq!((cpu.summary.engine.as_str(), gpu.summary.engine.as_str()), ("cpu", "gpu"));
    assert_eq!((cpu.summary.steps, gpu.summary.steps), (200, 200));
    println!("8kv at dx 0.25 mm, 200 steps, {} rows:", cpu.rows.len());
    let mut r = Report::new();
    for (name, figure) in common::series_differences(&gpu, &cpu) {
        r.check(&format!("series: {name}"), figure, common::series_tolerance(&cpu, &name, 1e-3));
    }
    let (g, c) = (gpu.summary.ring.as_ref().unwrap(), cpu.summary.ring.as_ref().unwrap());
    r.check("summary: peak I1", rel(g.peak_I1_A, c.peak_I1_A), TOL_STEPS_LOADING);
    r.check("summary: peak I2", rel(g.peak_I2_A, c.peak_I2_A), TOL_STEPS_LOADING);
    r.finish();
}

/// A ring that breaks, on the default adapter (where a Vulkan one binds it, the fused deformation and stress
/// pass, which heats): the coarse 5 kV ring with the fast damage law of `gl_backend.rs` (~340 particles fail
/// in bursts by 12 us, with the loading, heating and fracture passes all running), run to 12 us on both
/// engines, gives the same break-up (`common::assert_same_breakup`: the same fragments, failed particles
/// within 2%). Measured on lavapipe (fused): cpu 341 failed, 16 fragments; gpu 340, 16.
#[test]
fn fast_damage_ring_breaks_alike_on_both_engines() {
    use ringsph::engine::EngineKind;
    let sets: Vec<String> = common::FAST_DAMAGE_RING.iter().map(|s| s.to_string()).collect();
    let cfg = ringsph::config::Config::shipped("5kv", &sets).unwrap();
    let Some(gpu) = gpu_engine(&Arc::new(cfg.build_scene())) else { return };
    let fused = gpu.fuses_deformation_and_stress();
    drop(gpu);
    let cpu = common::run_case("5kv", &common::FAST_DAMAGE_RING, EngineKind::Cpu, None, "fail-cpu");
    let gpu = common::run_case("5kv", &common::FAST_DAMAGE_RING, EngineKind::Gpu, None, "fail-gpu");
    let (c, g) = (&cpu.summary, &gpu.summary);
    println!(
        "5kv at 0.25 mm with fast damage to 12 us: cpu {} failed, {} fragments; gpu ({}, fused deformation and stress: {fused}) {} failed, {} fragments",
        c.failed_particles, c.fragments, g.adapter, g.failed_particles, g.fragments
    );
    assert!(c.failed_particles > 100, "the run should fail many particles: {}", c.failed_particles);
    common::assert_same_breakup(c, g);
}
