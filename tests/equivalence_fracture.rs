//! CPU (f64) vs GPU (f32) fracture topology (SPEC §7): from one shared state, the set of active pairs after
//! pruning must be identical and the renormalised kernels agree to 1e-5; the failures may be scripted in
//! the loaded state or found by the GPU's own stress pass; and over 200 steps in which particles fail.
//!
//! Run with `WGPU_BACKEND=vulkan cargo test --profile ci --test equivalence_fracture -- --nocapture` to see the
//! figures. Without an adapter every test prints `skipped: no GPU adapter` and passes
//! (fails, with `RINGSPH_REQUIRE_GPU=1`, as in .ci/run).

mod common;

use std::sync::Arc;

use common::{gpu_engine, rel_diff, scripted_failure_with};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::gpu::GpuEngine;
use ringsph::engine::{Engine, Pass, State};
use ringsph::scene::Scene;

/// Tolerance of the renormalised kernels (that of the kernel pass in tests/equivalence.rs).
const TOL_KERNEL: f64 = 1e-5;
/// Tolerance of the force pass that follows.
const TOL: f64 = 1e-4;

/// The state from which `small_bar(3.0, ...)` stretches at 200 m/s end to end with plastic strain 0.2, a
/// tenth of its particles (seeded) just below `D_c`, so that several fail within a few tens of steps.
fn failing_bar_state(scene: &Scene) -> State {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut st = State::initial(scene);
    for i in 0..scene.len() {
        let x = scene.x0[i];
        st.v[i] = [200.0 * (x[0] / 3e-3 - 0.5), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        st.ep[i] = 0.2;
        if rng.random_bool(0.1) {
            st.d[i] = scene.damage.d_c - rng.random_range(1e-4..3e-2);
        }
    }
    st.dt = scene.stable_dt(100.0, 1.0);
    st
}

/// The paper's numerics (shepard) and the shipped ones (corrected, hourglass control, F continuous across a
/// renormalisation).
const MODES: [&str; 2] = ["numerics.preset=paper", "numerics.preset=stabilised"];

fn active_count(s: &State) -> usize {
    s.active.iter().map(|w| w.count_ones() as usize).sum()
}

/// The pairs active on one engine only, as `(i, j, active on gpu)`.
fn differing_pairs(scene: &Scene, g: &State, c: &State) -> Vec<(usize, u32, bool)> {
    (0..scene.len())
        .flat_map(|i| scene.pairs.range(i).map(move |k| (i, k)))
        .filter(|&(_, k)| g.pair_active(k) != c.pair_active(k))
        .map(|(i, k)| (i, scene.pairs.neighbour(i, k) as u32, g.pair_active(k)))
        .collect()
}

/// Particles whose kernel the cpu fracture pass changed (`before` -> `after`).
fn renormalised(before: &State, after: &State) -> Vec<usize> {
    (0..after.len()).filter(|&i| after.kernel[i] != before.kernel[i]).collect()
}

/// Asserts identical activity and prints/asserts the kernel differences, overall and over the particles
/// the cpu renormalised. Returns the number of pairs removed (cpu).
fn check_topology(label: &str, scene: &Scene, before: &State, g: &State, c: &State) -> usize {
    let diff = differing_pairs(scene, g, c);
    let removed = active_count(before) - active_count(c);
    let touched = renormalised(before, c);
    let l = |s: &State, ids: &[usize]| ids.iter().map(|&i| std::array::from_fn::<f64, 9, _>(|q| s.kernel[i].l[(q / 3, q % 3)])).collect::<Vec<_>>();
    let cv = |s: &State, ids: &[usize]| ids.iter().map(|&i| [s.kernel[i].c.x, s.kernel[i].c.y, s.kernel[i].c.z]).collect::<Vec<_>>();
    let inv_s = |s: &State, ids: &[usize]| ids.iter().map(|&i| [s.kernel[i].inv_s]).collect::<Vec<_>>();
    let all: Vec<usize> = (0..scene.len()).collect();
    let figures = [
        ("L", rel_diff(&l(g, &all), &l(c, &all)), rel_diff(&l(g, &touched), &l(c, &touched))),
        ("c", rel_diff(&cv(g, &all), &cv(c, &all)), rel_diff(&cv(g, &touched), &cv(c, &touched))),
        ("1/S", rel_diff(&inv_s(g, &all), &inv_s(c, &all)), rel_diff(&inv_s(g, &touched), &inv_s(c, &touched))),
    ];
    let fallback_diff = g.kernel.iter().zip(&c.kernel).filter(|(a, b)| a.fallback != b.fallback).count();
    println!(
        "  {label}: {removed} directed pairs removed, {} particles renormalised; pairs differing {}; fallback flags differing {fallback_diff}",
        touched.len(),
        diff.len()
    );
    for (name, every, only) in figures {
        println!("    kernel {name:<4} all {every:9.3e}  renormalised {only:9.3e}  (tol {TOL_KERNEL:.0e})");
        assert!(every <= TOL_KERNEL && only <= TOL_KERNEL, "{label}: kernel {name} differs by {every:e} / {only:e}");
    }
    assert!(diff.is_empty(), "{label}: pairs active on one engine only (i, j, active on gpu): {:?}", &diff[..diff.len().min(20)]);
    assert_eq!(g.active, c.active);
    assert_eq!(fallback_diff, 0, "{label}: fallback flags differ");
    assert!(removed > 0 && !touched.is_empty(), "{label}: the fracture pass removed nothing");
    removed
}

/// A force pass on both engines from where they are: `Q`, `q` of the renormalised particles enter it.
fn check_force(label: &str, gpu: &mut GpuEngine, cpu: &mut CpuEngine) {
    gpu.run_pass(Pass::Force);
    cpu.run_pass(Pass::Force);
    let (g, c) = (gpu.snapshot(), cpu.snapshot());
    let acc = rel_diff(&g.acc, &c.acc);
    println!("    force after pruning: acc {acc:9.3e}  (tol {TOL:.0e})");
    assert!(acc <= TOL, "{label}: acceleration after pruning differs by {acc:e}");
}

/// Failures scripted in the loaded state (failed, pairs still active): load, fracture pass, compare.
#[test]
fn scripted_failures_prune_like_cpu() {
    for set in MODES {
        for slabs in [1, 2] {
            let (scene, st, mid) = scripted_failure_with(slabs, &[set]);
            let Some(mut gpu) = gpu_engine(&scene) else { return };
            let mut cpu = CpuEngine::new(scene.clone());
            gpu.load(&st);
            cpu.load(&st);
            println!("{set}, {slabs} failed slab(s) ({} particles), cone table {:?} entries", mid.len(), gpu.cone_table_entries());
            gpu.run_pass(Pass::Fracture);
            cpu.run_pass(Pass::Fracture);
            let (g, c) = (gpu.snapshot(), cpu.snapshot());
            check_topology(&format!("{set}, {slabs} slab(s)"), &scene, &st, &g, &c);
            assert!(mid.iter().all(|&f| scene.pairs.range(f).all(|k| !g.pair_active(k))), "a failed particle keeps a pair");
            check_force(set, &mut gpu, &mut cpu);
            // A second fracture pass has nothing to do on either engine.
            gpu.run_pass(Pass::Fracture);
            assert_eq!(gpu.snapshot().active, c.active, "a second fracture pass changed the gpu's pairs");
        }
    }
}

/// Failures found by the GPU's own stress pass: particles loaded at `D = D_c` but not failed (two slabs and
/// every 41st particle) fail in the stress pass on both engines; then the fracture pass prunes and
/// renormalises. Compared after Stress + Fracture.
#[test]
fn stress_failures_prune_like_cpu() {
    for set in MODES {
        let (scene, mut st, mid) = scripted_failure_with(2, &[set]);
        let Some(mut gpu) = gpu_engine(&scene) else { return };
        let mut cpu = CpuEngine::new(scene.clone());
        let mut doomed = mid.clone();
        doomed.extend((0..scene.len()).filter(|i| i % 41 == 7 && !mid.contains(i)));
        for &i in &doomed {
            st.failed[i] = false;
            st.d[i] = scene.damage.d_c;
        }
        gpu.load(&st);
        cpu.load(&st);
        gpu.run_pass(Pass::Stress);
        cpu.run_pass(Pass::Stress);
        let (gs, cs) = (gpu.snapshot(), cpu.snapshot());
        let newly = cs.failed.iter().filter(|&&f| f).count();
        let failed_diff = gs.failed.iter().zip(&cs.failed).filter(|(a, b)| a != b).count();
        println!("{set}: {newly} particles failed in the stress pass ({} at D_c), flags differing {failed_diff}", doomed.len());
        assert_eq!(failed_diff, 0);
        assert!(newly >= doomed.len());
        assert_eq!(gs.active, st.active, "the stress pass alone removes nothing");
        gpu.run_pass(Pass::Fracture);
        cpu.run_pass(Pass::Fracture);
        let (g, c) = (gpu.snapshot(), cpu.snapshot());
        check_topology(set, &scene, &st, &g, &c);
        check_force(set, &mut gpu, &mut cpu);
    }
}

/// A 3 mm bar stretched at ~7e4 1/s, plastic from the start (ep = 0.2 > the damage threshold), with 10% of
/// the particles loaded at `D = D_c - delta`, delta up to 3e-2: they fail one by one during 200 steps, and
/// pairs go. Every 10 steps both engines must hold the same failed particles and the same active pairs. The
/// last run splits the gpu engine's rows between 4 threads a particle (`RINGSPH_GPU_THREADS_PER_PARTICLE`).
#[test]
fn steps_with_failures_match() {
    let runs = MODES.iter().map(|&set| (set, 1)).chain([(MODES[0], 4)]);
    for (set, threads) in runs {
        let scene = Arc::new(common::small_bar(3.0, &["model=model6", set]));
        let Some(mut gpu) = common::gpu_engine_split(&scene, threads) else { return };
        let mut cpu = CpuEngine::new(scene.clone());
        let st = failing_bar_state(&scene);
        gpu.load(&st);
        cpu.load(&st);
        println!("{set}, {threads} threads a particle: {} particles, {} at D_c - delta, dt {:.3e} s", scene.len(), st.d.iter().filter(|&&d| d > 0.49).count(), st.dt);
        let mut first_mismatch = None;
        for chunk in 1..=20 {
            gpu.advance(10).unwrap();
            cpu.advance(10).unwrap();
            let (g, c) = (gpu.snapshot(), cpu.snapshot());
            let failed = c.failed.iter().filter(|&&f| f).count();
            let failed_diff: Vec<usize> = (0..scene.len()).filter(|&i| g.failed[i] != c.failed[i]).collect();
            let pair_diff = differing_pairs(&scene, &g, &c);
            println!(
                "  step {:3}: {failed:3} failed, {} active pairs; failed differing {:?}, pairs differing {}",
                10 * chunk,
                active_count(&c),
                failed_diff,
                pair_diff.len()
            );
            if first_mismatch.is_none() && (!failed_diff.is_empty() || !pair_diff.is_empty()) {
                let d: Vec<(usize, f64, f64)> = failed_diff.iter().map(|&i| (i, g.d[i], c.d[i])).collect();
                first_mismatch = Some(format!("step {}: failed differing (i, D gpu, D cpu) {d:?}, {} pairs differing", 10 * chunk, pair_diff.len()));
            }
            if chunk == 20 {
                assert!(failed > 5, "the test should fail several particles, failed {failed}");
                assert!(active_count(&c) < active_count(&st), "the test should remove pairs");
                let u = rel_diff(&g.u, &c.u);
                println!("  after 200 steps: u differs by {u:.3e} (tol 1e-3)");
                assert!(u <= 1e-3);
            }
        }
        assert!(first_mismatch.is_none(), "{set}: {}", first_mismatch.unwrap());
    }
}

/// The shipped bar-5k (notch, grips; its positions put ~87k triples exactly on cone surfaces, where f32
/// and f64 roundings disagree and the gpu takes the host's f64 decision): a failed cross-section at
/// mid-length and every 53rd particle failed by script, pruned on both engines.
#[test]
fn bar_5k_scripted_failures_prune_like_cpu() {
    use ringsph::config::Config;
    let cfg = Config::shipped("bar-5k", &["model=model6".to_string()]).unwrap();
    let scene = Arc::new(cfg.build_scene());
    let Some(mut gpu) = gpu_engine(&scene) else { return };
    let mut cpu = CpuEngine::new(scene.clone());
    let mut st = cpu.snapshot();
    let dx = scene.numerics.dx;
    let xs: Vec<f64> = scene.x0.iter().map(|x| x[0]).collect();
    let mid_x = xs.iter().cloned().fold(f64::INFINITY, f64::min) + 0.5 * (xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - xs.iter().cloned().fold(f64::INFINITY, f64::min));
    let plane = xs.iter().cloned().min_by(|a, b| (a - mid_x).abs().total_cmp(&(b - mid_x).abs())).unwrap();
    let failed: Vec<usize> = (0..scene.len()).filter(|&i| (xs[i] - plane).abs() < 1e-3 * dx || i % 53 == 11).collect();
    for &i in &failed {
        st.failed[i] = true;
        st.d[i] = scene.damage.d_c;
    }
    gpu.load(&st);
    cpu.load(&st);
    println!("bar-5k: {} particles, {} failed by script, cone table {:?} entries", scene.len(), failed.len(), gpu.cone_table_entries());
    gpu.run_pass(Pass::Fracture);
    cpu.run_pass(Pass::Fracture);
    let (g, c) = (gpu.snapshot(), cpu.snapshot());
    check_topology("bar-5k", &scene, &st, &g, &c);
}

/// No adapter needed: the cone table covers every triple the gpu cannot decide from its f32 margins. For
/// every triple of bar-5k, with positions split into f32 hi + lo parts as the gpu holds them and the margins
/// evaluated in f32 op by op (IEEE) and with fused multiply-adds (what a shader compiler may emit): each
/// margin is within a tenth of the band of its f64 value, and the triple is either decided by signs clear of
/// the band, the same way as `hidden_behind`, or found in the table with `hidden_behind`'s decision.
#[test]
fn cone_table_covers_what_f32_cannot_decide() {
    use nalgebra::Vector3;
    use ringsph::config::Config;
    use ringsph::engine::gpu::fracture::{cone_margins, cone_table};
    use ringsph::engine::gpu::layout::CONE_BAND;
    use ringsph::physics::fracture::hidden_behind;
    type V = [f32; 3];
    fn margins(axis: V, rel: V, c: f32, fma: bool) -> (f32, f32) {
        let dot = |a: V, b: V| if fma { a[2].mul_add(b[2], a[1].mul_add(b[1], a[0] * b[0])) } else { a[0] * b[0] + a[1] * b[1] + a[2] * b[2] };
        let d = dot(axis, axis).sqrt();
        let a = axis.map(|x| x / d);
        let s = dot(rel, a);
        let p: V = std::array::from_fn(|k| if fma { (-a[k]).mul_add(s, rel[k]) } else { rel[k] - a[k] * s });
        (s - d, dot(p, p).sqrt() - 0.5 * c * s / d)
    }
    // SPEC §7's cone (diameter dx: many lattice triples on its surface, decided by the table) and the
    // stabilised preset's (numerics::CONE_SPHERE dx).
    for sets in [&["numerics.cone_diameter=1"][..], &[]] {
        check_cone_table(sets);
    }
    fn check_cone_table(sets: &[&str]) {
        let cfg = Config::shipped("bar-5k", &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        let scene = cfg.build_scene();
        let (n, dx, cone, pairs) = (scene.len(), scene.numerics.dx, scene.numerics.cone_diameter, &scene.pairs);
        let table = cone_table(&scene).unwrap();
        // buffers.rs: X - (bounding-box centre), as f32 hi + f32 lo.
        let c: [f64; 3] = std::array::from_fn(|a| {
            let (lo, hi) = scene.x0.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x[a]), h.max(x[a])));
            0.5 * (lo + hi)
        });
        let hi: Vec<V> = scene.x0.iter().map(|x| std::array::from_fn(|a| (x[a] - c[a]) as f32)).collect();
        let lo: Vec<V> = scene.x0.iter().zip(&hi).map(|(x, h)| std::array::from_fn(|a| ((x[a] - c[a]) - h[a] as f64) as f32)).collect();
        let rel = |a: usize, b: usize| -> V { std::array::from_fn(|k| (hi[b][k] - hi[a][k]) + (lo[b][k] - lo[a][k])) };
        let v = |i: usize| Vector3::from(scene.x0[i]);
        let band = (CONE_BAND * dx) as f32;
        let (mut looked_up, mut worst, mut triples) = (0usize, 0.0f64, 0usize);
        for i in 0..n {
            let row: Vec<u32> = pairs.js(i, pairs.range(i)).map(|j| j as u32).collect();
            let entries = &table[n + 1 + table[i] as usize..n + 1 + table[i + 1] as usize];
            for (fs, &f) in row.iter().enumerate() {
                for (js, &j) in row.iter().enumerate() {
                    if j == f {
                        continue;
                    }
                    triples += 1;
                    let want = hidden_behind(v(i), v(f as usize), v(j as usize), cone);
                    let (ms64, mr64) = cone_margins(v(i), v(f as usize), v(j as usize), cone);
                    for fma in [false, true] {
                        let (ms, mr) = margins(rel(i, f as usize), rel(i, j as usize), cone as f32, fma);
                        worst = worst.max((ms as f64 - ms64).abs().max((mr as f64 - mr64).abs()) / dx);
                        if ms <= -band || mr >= band || (ms >= band && mr <= -band) {
                            assert_eq!(ms > 0.0 && mr <= 0.0, want, "triple ({i}, {f}, {j}) decided clear of the band, wrongly");
                        } else {
                            let key = ((fs as u32) << 15) | js as u32;
                            let e = entries.binary_search_by_key(&key, |e| e >> 1).unwrap_or_else(|_| panic!("triple ({i}, {f}, {j}) not in the table"));
                            assert_eq!(entries[e] & 1 == 1, want);
                            looked_up += !fma as usize;
                        }
                    }
                }
            }
        }
        let entries = table.len() - n - 1;
        println!("bar-5k, cone {:.4} dx: {triples} triples, {entries} in the cone table, {looked_up} undecided in f32; max |m32 - m64| {worst:.2e} dx (band {CONE_BAND:.0e} dx)", cone / dx);
        assert!(worst < 0.1 * CONE_BAND);
        if sets.is_empty() {
            assert!((cone / dx - ringsph::config::numerics::CONE_SPHERE).abs() < 1e-12, "the default cone is the stabilised preset's");
        } else {
            assert!(looked_up > 0, "SPEC's cone puts lattice triples on its surface");
        }
    }
}

/// bar-5k on the shipped numerics to just after it breaks, through the runner on both engines: every series
/// column within 1e-3 up to the first failure (measured: <= 6.8e-4, zero_energy_max; the stabilisation
/// work 6.3e-4), the first fracture at the same time to the gpu engine's resolution (it looks for cuts once
/// per submission of `check_every` steps, the cpu engine every step) and place, the same fragments and the
/// failed particles within 2%. About two minutes on lavapipe.
/// The run goes to 18 us, past the last change of the fragment count on either engine: the fifth fragment
/// comes off at 14.25 us on the cpu engine and at 15.0-15.06 us on lavapipe (between its rows at 14.86 and
/// 15.06 us; 2026-12-21). The run ended at 15 us before, on that transition: a first version of the fused
/// deformation and stress pass, whose f32 results differed from the passes apart at rounding level, had it
/// at 15.26 us and failed here, and GL (4 fragments at 15 us) failed here for the same reason.
#[test]
fn bar_5k_breaks_alike_on_both_engines() {
    use ringsph::engine::EngineKind;
    let cfg = ringsph::config::Config::shipped("bar-5k", &[]).unwrap();
    if gpu_engine(&Arc::new(cfg.build_scene())).is_none() {
        return;
    }
    // The shipped numerics (corrected, hourglass control, F continuous across renormalisation) with a twenty
    // times faster damage law and 500 m/s, so that the bar breaks within a short run (measured on cpu: first
    // fracture 7.87 us at the defect, 207 failed by 18 us); with the specified damage law it does not break
    // in 100 us.
    let sets = ["damage.S=\"0.03125 MPa\"", "bar.v_end=\"500 m/s\"", "time.end=\"18 us\""];
    let cpu = common::run_case("bar-5k", &sets, EngineKind::Cpu, None, "break-cpu");
    let gpu = common::run_case("bar-5k", &sets, EngineKind::Gpu, None, "break-gpu");
    let (c, g) = (&cpu.summary, &gpu.summary);
    println!("cpu: first fracture {:?} at {:?}, {} failed; gpu: {:?} at {:?}, {} failed", c.first_fracture_time_s, c.first_fracture_at, c.failed_particles, g.first_fracture_time_s, g.first_fracture_at, g.failed_particles);
    let (Some(tc), Some(tg)) = (c.first_fracture_time_s, g.first_fracture_time_s) else { panic!("the bar breaks within the run on both engines") };
    println!("first fracture: gpu - cpu = {:.3e} s, gpu resolution {:.3e} s, cpu {:.3e} s", tg - tc, g.first_fracture_resolution_s, c.first_fracture_resolution_s);
    // The gpu engine looks for the cut once per submission of `check_every` steps. The failures that lead to
    // it are decided in f32 against f64 near D = D_c (below), so either engine can reach it a few steps
    // first: the two times are within one submission of each other (measured: the gpu 10 cpu steps, 4.4e-8
    // s, earlier; a submission is 2.8e-7 s), at the same sections.
    assert!((tg - tc).abs() <= g.first_fracture_resolution_s + 1e-15, "first fracture at {tc:e} s (cpu), {tg:e} s (gpu)");
    assert_eq!(c.first_fracture_at, g.first_fracture_at);
    // Up to the first failure the runs are the same computation in f64 and f32: every column agrees.
    let (fc, fg) = (cpu.column("failed_particles"), gpu.column("failed_particles"));
    let intact = fc.iter().zip(&fg).take_while(|(a, b)| **a == 0.0 && **b == 0.0).count();
    assert!(intact > 10, "rows before the first failure: {intact}");
    let head = |r: &common::RunOutput| common::RunOutput { summary: r.summary.clone(), header: r.header.clone(), rows: r.rows[..intact].to_vec() };
    for (name, figure) in common::series_differences(&head(&gpu), &head(&cpu)) {
        let tol = common::series_tolerance(&head(&cpu), &name, 1e-3);
        println!("  series {name} before the first failure: {figure:.2e} (tol {tol:.1e})");
        assert!(figure <= tol, "{name}: {figure}");
    }
    // After it, which particle fails at which step is decided in f32 against f64 near D = D_c, and the
    // failures feed each other: measured 207 (cpu) against 206 (gpu) failed at the end, at most 3 apart in a
    // row, 5 fragments on both. The outcome agrees: the same fragments, failed particles within 2%.
    let worst_rows = fc.iter().zip(&fg).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("failed particles: cpu {} gpu {}; largest difference in a row {worst_rows}; fragments {} / {}", c.failed_particles, g.failed_particles, c.fragments, g.fragments);
    common::assert_same_breakup(c, g);
}

/// The device's neighbour list shared (the host's shared rows, what the bars get), packed (16-bit offsets
/// `j - i`, what the rings get) and plain (u32 indices, for scenes whose offsets do not fit) drive every
/// pair loop (kernel, deformation, force, XSPH, fracture, renormalisation) to the same f32 arithmetic: 100
/// steps of the failing bar of `steps_with_failures_match` give bit-identical states.
#[test]
fn shared_packed_and_plain_neighbour_lists_agree_bit_for_bit() {
    use ringsph::engine::gpu::NeighbourList;
    let scene = Arc::new(common::small_bar(3.0, &["model=model6", "numerics.preset=stabilised"]));
    assert_eq!(NeighbourList::of(&scene.pairs), NeighbourList::Shared, "a bar's lattice rows are shared");
    let Some(mut shared) = gpu_engine(&scene) else { return };
    let st = failing_bar_state(&scene);
    shared.load(&st);
    shared.advance(100).unwrap();
    let a = shared.snapshot();
    drop(shared);
    let failed = a.failed.iter().filter(|&&f| f).count();
    println!("{} particles, {failed} failed, {} of {} pairs active after 100 steps", scene.len(), active_count(&a), scene.pairs.len());
    assert!(failed > 5, "the test should fail several particles, failed {failed}");
    for layout in [NeighbourList::Packed, NeighbourList::Plain] {
        let mut other = GpuEngine::with_neighbours(scene.clone(), layout).expect("the layout fits");
        other.load(&st);
        other.advance(100).unwrap();
        let b = other.snapshot();
        assert_eq!(a.failed, b.failed, "{layout:?}");
        assert_eq!(a.active, b.active, "{layout:?}");
        for (name, x, y) in [("u", &a.u, &b.u), ("v", &a.v, &b.v), ("acc", &a.acc, &b.acc)] {
            assert!(x == y, "{layout:?}: {name} differs: {:.3e}", rel_diff(x, y));
        }
        assert!(a.f == b.f && a.s == b.s && a.d == b.d && a.ep == b.ep, "{layout:?}: F, s, D or ep differ");
    }
}
