//! The cpu engine's two ways to the pair kernels: cached once per pair (total Lagrangian, while they fit
//! `PAIR_CACHE_BYTES`, 256 MB) and evaluated on the fly row by row (the largest scenes). Forced on a small
//! scene with the cache limit set to 0: the same steps, with failures and pruned pairs, give the same state.

mod common;

use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, Pass, State};

#[test]
fn on_the_fly_kernels_match_the_cached_ones() {
    // A deforming 3 mm bar (model6, stabilised numerics) with one mid-length slab failed: its pairs are
    // pruned by the fracture pass, so the active-pair masks of both paths are exercised too.
    let (scene, st, failed) = common::scripted_failure_with(1, &["numerics.preset=stabilised", "numerics.xsph_eps=0.5"]);
    let mut cached = CpuEngine::new(scene.clone());
    let mut fly = CpuEngine::with_pair_cache_bytes(scene.clone(), 0);
    assert!(cached.pair_kernels_cached() && !fly.pair_kernels_cached());
    let run = |e: &mut CpuEngine| -> State {
        e.load(&st);
        e.run_pass(Pass::Fracture);
        e.set_dt(scene.stable_dt(25.0, 1.0));
        e.advance(30).unwrap();
        e.snapshot()
    };
    let (a, b) = (run(&mut cached), run(&mut fly));
    let removed: u32 = st.active.iter().zip(&a.active).map(|(x, y)| (x & !y).count_ones()).sum();
    println!("{} particles, {} failed by script, {removed} pairs pruned; 30 steps on each path", scene.len(), failed.len());
    assert!(removed > 0, "the scripted failure should prune pairs");
    assert_eq!(a.active, b.active);
    assert_eq!(a.failed, b.failed);
    // The same kernel function on the same separations: the same numbers, to the last bit.
    assert!(a.u.iter().any(|u| u != &[0.0; 3]));
    assert_eq!(a.u, b.u);
    assert_eq!(a.v, b.v);
    assert_eq!(a.f, b.f);
    assert_eq!(a.s, b.s);
    assert_eq!((&a.ep, &a.d, &a.e, &a.wstab), (&b.ep, &b.d, &b.e, &b.wstab));
    assert_eq!(a.kernel.iter().map(|k| k.l).collect::<Vec<_>>(), b.kernel.iter().map(|k| k.l).collect::<Vec<_>>());
}
