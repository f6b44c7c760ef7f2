//! The cpu engine gives the same numbers, to the last bit, on 1 and 2 threads: its neighbour loops add
//! each particle's pair terms in a fixed order (a coloured block schedule), whatever the pool. And on
//! either variant of its four-lane loops (AVX2 or x86-64's baseline, SSE2).

mod common;

use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, EngineKind, Pass, State};

fn pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool").install(f)
}

/// A 6 mm bar (1536 particles: several blocks per colour) pulled at 3000 m/s with a weak damage law, so
/// that particles fail and the fracture pass prunes pairs while the loops run.
#[test]
fn bar_with_failures_is_bit_identical_on_one_and_two_threads() {
    let sets = ["bar.length=\"6 mm\"", "bar.v_end=\"3000 m/s\"", "damage.S=\"0.1 MPa\"", "output.interval=\"0.02 us\""];
    let run = |k: usize| pool(k, || common::run_case("bar-5k", &sets, EngineKind::Cpu, Some(200), &format!("threads{k}")));
    let (one, two) = (run(1), run(2));
    let failed = one.column("failed_particles");
    println!("{} rows; failed particles at the end: {}", one.rows.len(), failed.last().unwrap());
    assert!(one.rows.len() > 30, "{} rows", one.rows.len());
    assert!(*failed.last().unwrap() > 0.0, "the run should fail particles");
    assert!(one.column("kinetic_J").iter().any(|&k| k > 0.0));
    assert_eq!(one.rows, two.rows, "series.csv differs between 1 and 2 threads");
    assert_eq!(one.summary.failed_particles, two.summary.failed_particles);
}

/// The engine state itself (not only the series' sums), on the scripted-failure bar with the stabilised
/// numerics (hourglass, XSPH): pair masks, kinematics, stress and the work ledgers.
#[test]
fn engine_state_is_bit_identical_on_one_and_two_threads() {
    let (scene, st, _) = common::scripted_failure_with(2, &["numerics.preset=stabilised", "numerics.xsph_eps=0.5", "bar.length=\"6 mm\""]);
    let run = |k: usize| -> State {
        pool(k, || {
            let mut e = CpuEngine::new(scene.clone());
            e.load(&st);
            e.run_pass(Pass::Fracture);
            e.set_dt(scene.stable_dt(25.0, 1.0));
            e.advance(30).unwrap();
            e.snapshot()
        })
    };
    let (a, b) = (run(1), run(2));
    assert_ne!(a.active, st.active, "the fracture pass should prune pairs");
    assert!(a.u.iter().any(|u| u != &[0.0; 3]));
    assert_eq!(a.active, b.active);
    assert_eq!(a.u, b.u);
    assert_eq!(a.v, b.v);
    assert_eq!(a.acc, b.acc);
    assert_eq!(a.f, b.f);
    assert_eq!(a.s, b.s);
    assert_eq!((&a.p, &a.ep, &a.d, &a.e), (&b.p, &b.ep, &b.d, &b.e));
    assert_eq!((&a.wext, &a.wstab), (&b.wext, &b.wstab));
}

/// A small 5 kV ring (coarse, 388 particles) on its circuit: loading pass, body force, Joule heating.
#[test]
fn small_ring_is_bit_identical_on_one_and_two_threads() {
    let sets = ["ring.dx=\"0.5 mm\"", "output.interval=\"0.5 us\""];
    let run = |k: usize| pool(k, || common::run_case("5kv", &sets, EngineKind::Cpu, Some(150), &format!("ring{k}")));
    let (one, two) = (run(1), run(2));
    assert!(one.rows.len() > 5, "{} rows", one.rows.len());
    assert!(one.column("kinetic_J").iter().any(|&k| k > 0.0), "the ring should move");
    assert_eq!(one.header, two.header);
    assert_eq!(one.rows, two.rows, "series.csv differs between 1 and 2 threads");
}

/// The force loop's stabilisation terms, four pairs at a time (hourglass and viscosity) or, with the
/// hourglass term alone, one pair at a time in AVX2 registers, and the deformation sums are compiled for
/// AVX2 and FMA where the CPU has both and for the baseline (SSE2) otherwise; both do the same IEEE
/// operations (the deformation sums' fused multiply-adds are one FMA instruction in the first and libm's
/// exactly rounded `fma` in the second), so the state after 30 steps of the stabilised scripted-failure
/// bar is the same to the last bit. (Other tests of this binary running meanwhile take the baseline while
/// it is forced: the same results, by what this checks.) `scene` and `st` are `scripted_failure_with`'s;
/// returns the AVX2 run's state.
fn avx2_against_baseline(scene: &std::sync::Arc<ringsph::scene::Scene>, st: &State) -> State {
    let run = |baseline: bool| -> State {
        ringsph::engine::cpu::use_baseline_simd(baseline);
        let mut e = CpuEngine::new(scene.clone());
        e.load(st);
        e.run_pass(Pass::Fracture);
        e.set_dt(scene.stable_dt(25.0, 1.0));
        e.advance(30).unwrap();
        let s = e.snapshot();
        ringsph::engine::cpu::use_baseline_simd(false);
        s
    };
    let (avx2, baseline) = (run(false), run(true));
    #[cfg(target_arch = "x86_64")]
    println!("AVX2 and FMA on this CPU: {} (without them both runs take the baseline)", std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"));
    assert!(avx2.u.iter().any(|u| u != &[0.0; 3]));
    assert!(avx2.active.iter().any(|&w| w != u32::MAX), "the failed slabs should have taken pairs out");
    assert_eq!(avx2.active, baseline.active);
    assert_eq!((&avx2.u, &avx2.v, &avx2.acc, &avx2.f), (&baseline.u, &baseline.v, &baseline.acc, &baseline.f));
    assert_eq!((&avx2.s, &avx2.p, &avx2.ep, &avx2.d), (&baseline.s, &baseline.p, &baseline.ep, &baseline.d));
    assert_eq!((&avx2.wext, &avx2.wstab), (&baseline.wext, &baseline.wstab));
    avx2
}

/// With the viscosity on: the four-lane stabilisation forces.
#[test]
fn engine_state_is_bit_identical_on_the_avx2_and_baseline_loops() {
    let sets = ["numerics.preset=stabilised", "numerics.xsph_eps=0.5", "numerics.viscosity_alpha=1", "numerics.viscosity_beta=2", "bar.length=\"6 mm\""];
    let (scene, st, _) = common::scripted_failure_with(2, &sets);
    assert!(scene.numerics.hourglass > 0.0 && scene.numerics.viscosity_on(), "the check needs both terms on");
    avx2_against_baseline(&scene, &st);
}

/// With the hourglass term alone (the shipped numerics), equal volumes (the shipped layouts') and no kernel
/// fallback (no `q = P c` term): the force loop's one-pair-at-a-time AVX2 rows against the baseline's four
/// lanes.
#[test]
fn engine_state_is_bit_identical_on_the_avx2_and_baseline_loops_with_the_hourglass_alone() {
    let sets = ["numerics.preset=stabilised", "numerics.xsph_eps=0.5", "bar.length=\"6 mm\""];
    let (scene, st, _) = common::scripted_failure_with(2, &sets);
    assert!(scene.numerics.hourglass > 0.0 && !scene.numerics.viscosity_on(), "the check needs the hourglass term alone");
    assert!(scene.volume.iter().all(|&v| v == scene.volume[0]), "unequal volumes: the force loop takes its lanes, not the rows this checks");
    let end = avx2_against_baseline(&scene, &st);
    assert!(end.kernel.iter().all(|k| k.c == nalgebra::Vector3::zeros()), "a kernel fallback: the force loop takes its lanes, not the rows this checks");
}
