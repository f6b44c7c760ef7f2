//! `F` across a renormalisation (SPEC §7, §12): a block in a prescribed displacement field, one interior
//! particle failed, and `J = det F` of every surviving particle before (Deformation pass) and after
//! (Fracture pass, then Deformation pass again, with `u` unchanged). With `numerics.renormalisation =
//! "recompute"` the changed kernels of the particles around the failure change their `F` (the "jump"
//! printed below, and the equation-of-state pressure jump it gives); with `"continuous"` `F` must not move.
//!
//! Two fields: the uniform stretch `u = (F0 - I) X` asked for, which the `corrected` kernel reproduces
//! exactly with any neighbour set (so it shows no jump in that mode: its jump needs a non-linear field),
//! and the same plus a quadratic part (a bending-like `u_x += b y^2`, `u_y += b x z`).
//!
//! Run with `WGPU_BACKEND=vulkan cargo test --profile ci --test renormalisation -- --nocapture` for the figures.

mod common;

use std::sync::Arc;

use common::{gpu_engine, small_bar};
use nalgebra::{Matrix3, Vector3};
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, Pass, State};
use ringsph::physics::material::mie_gruneisen_pressure;
use ringsph::scene::Scene;

/// 1% stretch along the bar with a lateral contraction and a little shear.
const F0: [f64; 9] = [1.01, 0.002, 0.0, 0.0, 0.997, 0.001, 0.0, 0.0, 0.997];
/// Coefficient of the quadratic part [1/m]: `b * (1 mm)` = 0.5%.
const QUAD: f64 = 5.0;

/// Tolerance of `|dJ|` with the remedy on the f64 engine: `F` is continuous by construction, so what
/// remains is rounding (measured ~1e-16).
const TOL_CPU: f64 = 1e-6;
/// Tolerance of `|dJ|` on the f32 engine (with the remedy; and between the engines' jumps without it): a
/// few f32 roundings of `J ~ 1`. Measured on lavapipe: 9e-15 (shepard, uniform) and 4e-14 (quadratic) with
/// the remedy, as renormalise.wgsl and deformation.wgsl form the same f32 sums; 4e-9 of f32 noise where the
/// f64 jump is zero (corrected, uniform).
const TOL_GPU: f64 = 1e-7;

/// A 2 x 1.25 x 1.25 mm block (16 x 10 x 10 particles), model1 (no damage: only the scripted failure).
fn block(mode: &str, renorm: &str) -> Arc<Scene> {
    Arc::new(small_bar(
        2.0,
        &["bar.thickness=\"1.25 mm\"", "bar.height=\"1.25 mm\"", &format!("kernel.mode={mode}"), &format!("numerics.renormalisation={renorm}")],
    ))
}

/// The particle nearest the block's centre (at least 4 spacings inside every face: its whole support and
/// that of its neighbours are inside the block).
fn centre(scene: &Scene) -> usize {
    let (lo, hi) = ringsph::scene::bounds(&scene.x0).unwrap();
    let c = Vector3::from(std::array::from_fn::<f64, 3, _>(|a| 0.5 * (lo[a] + hi[a])));
    let i = (0..scene.len()).min_by(|&a, &b| (Vector3::from(scene.x0[a]) - c).norm().total_cmp(&(Vector3::from(scene.x0[b]) - c).norm())).unwrap();
    assert!(common::interior(scene, i, 4.0), "the block's centre particle is not interior");
    i
}

fn displacement(x: &[f64; 3], quadratic: bool) -> [f64; 3] {
    let f0 = Matrix3::from_row_slice(&F0);
    let u = (f0 - Matrix3::identity()) * Vector3::from(*x);
    let q = if quadratic { QUAD } else { 0.0 };
    [u.x + q * x[1] * x[1], u.y + q * x[0] * x[2], u.z]
}

fn jacobians(st: &State) -> Vec<f64> {
    st.f.iter().map(|f| Matrix3::from_row_slice(f).determinant()).collect()
}

/// What the failure did to the survivors: `(max |dJ|, max |dp| [Pa], particles whose J moved by > 1e-12)`.
struct Jump {
    dj: f64,
    dp: f64,
    moved: usize,
}

/// Deformation pass, fail the centre particle, Fracture pass, Deformation pass; the change of J and of
/// the EOS pressure `p(mu = 1/J - 1, e = 0)` over the particles that have not failed.
fn measure(engine: &mut dyn Engine, scene: &Scene, quadratic: bool) -> Jump {
    let mut st = State::initial(scene);
    st.v = vec![[0.0; 3]; scene.len()];
    st.u = scene.x0.iter().map(|x| displacement(x, quadratic)).collect();
    engine.load(&st);
    engine.run_pass(Pass::Deformation);
    let mut before = engine.snapshot();
    let c = centre(scene);
    before.failed[c] = true;
    engine.load(&before);
    engine.run_pass(Pass::Fracture);
    engine.run_pass(Pass::Deformation);
    let after = engine.snapshot();
    assert!(after.active.iter().map(|w| w.count_ones()).sum::<u32>() < before.active.iter().map(|w| w.count_ones()).sum::<u32>(), "no pair was removed");
    let (j0, j1) = (jacobians(&before), jacobians(&after));
    let p = |i: usize, j: f64| mie_gruneisen_pressure(scene.mat(i), 1.0 / j - 1.0, 0.0);
    let mut jump = Jump { dj: 0.0, dp: 0.0, moved: 0 };
    for i in (0..scene.len()).filter(|&i| !after.failed[i]) {
        let dj = (j1[i] - j0[i]).abs();
        jump.dj = jump.dj.max(dj);
        jump.dp = jump.dp.max((p(i, j1[i]) - p(i, j0[i])).abs());
        jump.moved += (dj > 1e-12) as usize;
    }
    jump
}

fn report(engine: &str, mode: &str, field: &str, renorm: &str, j: &Jump) {
    println!("  {engine} {mode:<9} {field:<9} {renorm:<10}  max|dJ| {:9.3e}  max|dp| {:9.3e} Pa  J moved in {} particles", j.dj, j.dp, j.moved);
}

const FIELDS: [(&str, bool); 2] = [("uniform", false), ("quadratic", true)];

#[test]
fn continuous_renormalisation_keeps_j_on_cpu() {
    for mode in ["shepard", "corrected"] {
        for (field, quadratic) in FIELDS {
            let mut jumps = Vec::new();
            for renorm in ["recompute", "continuous"] {
                let scene = block(mode, renorm);
                let j = measure(&mut CpuEngine::new(scene.clone()), &scene, quadratic);
                report("cpu", mode, field, renorm, &j);
                jumps.push(j);
            }
            let (recompute, continuous) = (&jumps[0], &jumps[1]);
            assert!(continuous.dj < TOL_CPU, "cpu {mode} {field}: |dJ| = {:e} with the remedy", continuous.dj);
            // Without the remedy the failure must show a jump, except the corrected kernel in a linear field
            // (its first-order consistency reproduces it with any neighbour set).
            if mode == "shepard" || quadratic {
                assert!(recompute.dj > 10.0 * TOL_CPU, "cpu {mode} {field}: no jump without the remedy ({:e}): the measurement sees nothing", recompute.dj);
            } else {
                assert!(recompute.dj < 1e-9, "cpu corrected uniform: the corrected kernel should reproduce a linear field ({:e})", recompute.dj);
            }
        }
    }
}

#[test]
fn continuous_renormalisation_keeps_j_on_gpu() {
    for mode in ["shepard", "corrected"] {
        for (field, quadratic) in FIELDS {
            for renorm in ["recompute", "continuous"] {
                let scene = block(mode, renorm);
                let Some(mut gpu) = gpu_engine(&scene) else { return };
                let g = measure(&mut gpu, &scene, quadratic);
                let c = measure(&mut CpuEngine::new(scene.clone()), &scene, quadratic);
                report("gpu", mode, field, renorm, &g);
                if renorm == "continuous" {
                    assert!(g.dj < TOL_GPU, "gpu {mode} {field}: |dJ| = {:e} with the remedy", g.dj);
                } else {
                    // The jump itself is the f64 one to f32 accuracy.
                    assert!((g.dj - c.dj).abs() < TOL_GPU + 1e-3 * c.dj, "gpu {mode} {field}: jump {:e} against the cpu's {:e}", g.dj, c.dj);
                }
            }
        }
    }
}

#[test]
fn renormalisation_key_is_validated_written_back_and_carried_into_the_scene() {
    use ringsph::config::{apply_override, Config};
    use ringsph::scene::Renormalisation;
    let base = "scene = \"bar\"\n[bar]\nlength = \"2 mm\"\n";
    let mut t: toml::Table = toml::from_str(base).unwrap();
    let c = Config::from_table(&t, "x").unwrap();
    assert_eq!(c.renormalisation, Renormalisation::Continuous, "the default (numerics.preset = stabilised)");
    let mut paper = t.clone();
    apply_override(&mut paper, "numerics.preset=paper").unwrap();
    assert_eq!(Config::from_table(&paper, "x").unwrap().renormalisation, Renormalisation::Recompute, "the paper's");
    apply_override(&mut t, "numerics.renormalisation=sideways").unwrap();
    let e = Config::from_table(&t, "x").unwrap_err().to_string();
    assert!(e.contains("numerics.renormalisation") && e.contains("sideways") && e.contains("continuous"), "{e}");
    apply_override(&mut t, "numerics.renormalisation=continuous").unwrap();
    let c = Config::from_table(&t, "x").unwrap();
    let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
    assert_eq!(round.renormalisation, Renormalisation::Continuous);
    assert_eq!(c.build_scene().numerics.renormalisation, Renormalisation::Continuous);
}

/// CPU (f64) vs GPU (f32) offsets after a renormalisation in a moving, deforming bar: a mid-length slab
/// failed by script (common::scripted_failure_with), then Deformation (so that the stored F is that of the
/// current u, as within a step), Fracture and Deformation on both engines from one state.
#[test]
fn offsets_agree_between_engines() {
    for mode in ["kernel.mode=shepard", "kernel.mode=corrected"] {
        let (scene, st, _) = common::scripted_failure_with(1, &[mode, "numerics.renormalisation=continuous"]);
        let Some(mut gpu) = gpu_engine(&scene) else { return };
        let mut cpu = CpuEngine::new(scene.clone());
        let mut out = Vec::new();
        for e in [&mut cpu as &mut dyn Engine, &mut gpu] {
            e.load(&st);
            e.run_pass(Pass::Deformation);
            let f_before = e.snapshot().f;
            e.run_pass(Pass::Fracture);
            e.run_pass(Pass::Deformation);
            let s = e.snapshot();
            let df = s.f.iter().zip(&f_before).flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs())).fold(0.0, f64::max);
            out.push((s, df));
        }
        let ((c, c_df), (g, g_df)) = (&out[0], &out[1]);
        let largest = c.f_offset.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        assert_eq!(g.f_offset.len(), c.f_offset.len(), "{mode}: the gpu snapshot left the offsets out");
        let diff = common::rel_diff(&g.f_offset, &c.f_offset);
        println!("  {mode}: largest |F_off| {largest:.3e}; gpu vs cpu {diff:.3e} (relative); max |dF| over the failure cpu {c_df:.3e}, gpu {g_df:.3e}");
        assert!(largest > 1e-4, "{mode}: the failure left no offset ({largest:e})");
        assert!(diff < 1e-4, "{mode}: offsets differ by {diff:e}");
        assert!(*c_df < 1e-12 && *g_df < 1e-6, "{mode}: F moved across the renormalisation (cpu {c_df:e}, gpu {g_df:e})");
        // The offsets go through a load and back on both engines (f32 on the gpu).
        gpu.load(c);
        cpu.load(c);
        let (gs, cs) = (gpu.snapshot(), cpu.snapshot());
        assert_eq!(cs.f_offset, c.f_offset, "{mode}: cpu load/snapshot changed the offsets");
        let trip = common::rel_diff(&gs.f_offset, &c.f_offset);
        assert!(trip < 1e-6, "{mode}: gpu load/snapshot changed the offsets by {trip:e}");
    }
}

/// A `recompute` scene's gpu engine stores no `F_off` (one placeholder row: nothing in it writes one) until
/// a loaded state brings one, here a `continuous` run's: then it takes it, as the cpu engine does, and both
/// form `F = I + H + F_off` with it.
#[test]
fn a_recompute_engine_takes_a_loaded_offset() {
    let (cont, st, _) = common::scripted_failure_with(1, &["kernel.mode=corrected", "numerics.renormalisation=continuous"]);
    let mut cpu = CpuEngine::new(cont);
    cpu.load(&st);
    cpu.run_pass(Pass::Deformation);
    cpu.run_pass(Pass::Fracture);
    let with_offsets = cpu.snapshot();
    let largest = with_offsets.f_offset.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(largest > 1e-4, "the failure left no offset ({largest:e})");
    let (rec, _, _) = common::scripted_failure_with(1, &["kernel.mode=corrected", "numerics.renormalisation=recompute"]);
    let Some(mut gpu) = gpu_engine(&rec) else { return };
    let mut cpu = CpuEngine::new(rec);
    let mut out = Vec::new();
    for e in [&mut cpu as &mut dyn Engine, &mut gpu] {
        e.load(&with_offsets);
        e.run_pass(Pass::Deformation);
        out.push(e.snapshot());
    }
    let (c, g) = (&out[0], &out[1]);
    assert_eq!(c.f_offset, with_offsets.f_offset, "cpu: the loaded offsets");
    assert_eq!(g.f_offset.len(), c.f_offset.len(), "gpu: the loaded offsets left out of the snapshot");
    let (df_off, df) = (common::rel_diff(&g.f_offset, &c.f_offset), common::rel_diff(&g.f, &c.f));
    println!("  recompute engines with a loaded F_off (largest {largest:.3e}): gpu vs cpu F_off {df_off:.3e}, F {df:.3e}");
    assert!(df_off < 1e-6 && df < 1e-6, "gpu vs cpu: F_off {df_off:e}, F {df:e}");
}
