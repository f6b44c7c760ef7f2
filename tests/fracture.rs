//! Damage, failure and cracks on the reference engine (issue: damage and fracture).

mod common;

use common::scripted_failure;
use ringsph::analysis::fracture;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, Pass};
use ringsph::physics::damage::{initial_damage, DamageParams};

#[test]
fn weibull_initial_damage_is_seeded_with_the_specs_moments() {
    let n = 25_000;
    let a = initial_damage(&DamageParams::default(), n);
    let b = initial_damage(&DamageParams { seed: 2, ..DamageParams::default() }, n);
    assert_eq!(a, initial_damage(&DamageParams::default(), n), "same seed, same field");
    assert!(a.iter().zip(&b).filter(|(x, y)| x != y).count() > n - 10, "another seed, another field");
    for (seed, d) in [(1, &a), (2, &b)] {
        let mean = d.iter().sum::<f64>() / n as f64;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        println!("seed {seed}: mean {mean:.5} (0.0024), sd {sd:.5} (0.00397), max {:.4}", d.iter().cloned().fold(0.0, f64::max));
        assert!((mean / 0.0024 - 1.0).abs() < 0.05 && (sd / 0.00397 - 1.0).abs() < 0.05);
        assert!(d.iter().all(|&x| (0.0..=0.99 * 0.5).contains(&x)));
    }
}

/// One failed slab of the scripted bar pruned by the fracture pass with the config overrides `sets`: the
/// pruned state and the active pairs that still join the two sides of it.
fn one_failed_slab(sets: &[&str]) -> (std::sync::Arc<ringsph::scene::Scene>, ringsph::engine::State, usize) {
    let (scene, st, mid) = common::scripted_failure_with(1, sets);
    let mut eng = CpuEngine::new(scene.clone());
    eng.load(&st);
    eng.run_pass(Pass::Fracture);
    let pruned = eng.snapshot();
    let plane = 12.5 * scene.numerics.dx;
    let bridges = (0..scene.len())
        .flat_map(|i| scene.pairs.range(i).map(move |k| (i, k)))
        .filter(|&(i, k)| {
            let j = scene.pairs.neighbour(i, k);
            pruned.pair_active(k) && scene.x0[i][0] < plane - 1e-9 && scene.x0[j][0] > plane + 1e-9
        })
        .count();
    println!("{sets:?}: one failed slab of {}: {bridges} active pairs still bridge it", mid.len());
    (scene, pruned, bridges)
}

#[test]
fn one_failed_cross_section_leaves_diagonal_bridges_with_specs_cone() {
    // SPEC §7's cone has a diameter of dx at the failed particle: a pair such as (0,0,0)-(2,1,1) (in units of
    // dx, length 2.45 dx < 2h = 2.6 dx) passes beside every failed particle of one slab and survives (hiding
    // it behind (1,1,1) needs a diameter of 1.2247 dx), so one failed slab does not cut the bar. Two
    // adjacent failed slabs do (next test).
    let (scene, pruned, bridges) = one_failed_slab(&["numerics.cone_diameter=1"]);
    assert!(bridges > 0);
    assert!(fracture::cut_sections(&scene, &pruned.active).is_empty());
    assert!(!fracture::cut_through(&scene, &pruned.active));
    assert_eq!(fracture::fragments(&scene, &pruned.active, 0.01), 1);
}

#[test]
fn the_stabilised_cone_cuts_the_bar_at_one_failed_cross_section() {
    // numerics::CONE_SPHERE = (6/pi)^(1/3) = 1.2407 dx, the sphere of a particle's volume, hides the diagonal
    // pairs that SPEC's dx leaves (previous test): the failed slab alone cuts the bar, at the planes on
    // either side of it. (The scripted bar is otherwise the paper's numerics, SPEC's cone included.)
    let (scene, pruned, bridges) = one_failed_slab(&["numerics.preset=stabilised"]);
    assert!((scene.numerics.cone_diameter / scene.numerics.dx - ringsph::config::numerics::CONE_SPHERE).abs() < 1e-12);
    assert_eq!(bridges, 0);
    let dx = scene.numerics.dx;
    let cuts = fracture::cut_sections(&scene, &pruned.active);
    assert_eq!(cuts, fracture::first_cut(&scene, &pruned.active).unwrap());
    assert_eq!(cuts.len(), 2, "{cuts:?}");
    assert!(cuts.iter().all(|&x| x > 11.9 * dx && x < 13.1 * dx), "{cuts:?}");
    assert_eq!(fracture::fragments(&scene, &pruned.active, 0.01), 2);
}

#[test]
fn a_slanted_crack_cuts_the_bar_though_every_section_is_crossed() {
    // Every pair across the plane x = x_c + 1.5 (y - y_c) removed (a crack at 56 degrees to the axis, over
    // 1.5 mm of the 3 mm bar): two pieces, yet every cross-section x = k dx is still crossed by pairs on
    // either side of the crack, so SPEC §11's section criterion alone does not see the cut.
    let scene = common::small_bar(3.0, &["model=model6"]);
    let (lo, hi) = ringsph::scene::bounds(&scene.x0).unwrap();
    let (xc, yc) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let side = |i: usize| scene.x0[i][0] - xc - 1.5 * (scene.x0[i][1] - yc) > 0.0;
    let mut st = ringsph::engine::State::initial(&scene);
    let mut crossing = Vec::new();
    for i in 0..scene.len() {
        for k in scene.pairs.range(i) {
            if side(i) != side(scene.pairs.neighbour(i, k)) {
                st.active[k / 32] &= !(1 << (k % 32));
                crossing.push(k);
            }
        }
    }
    assert!(fracture::cut_sections(&scene, &st.active).is_empty());
    assert_eq!(fracture::fragments(&scene, &st.active, 0.01), 2);
    let at = fracture::first_cut(&scene, &st.active).expect("cut through");
    let span = 1.5 * (hi[1] - lo[1]);
    println!("slanted crack: {} directed pairs removed; narrowest sections {at:?} (crack over x_c +- {:.2e} m)", crossing.len(), 0.5 * span);
    assert!(!at.is_empty() && at.iter().all(|&x| (x - xc).abs() <= 0.5 * span), "{at:?}");
    // One pair (both directions) left across the crack: whole again.
    let k = crossing[crossing.len() / 2];
    let i = (0..scene.len()).find(|&i| scene.pairs.range(i).contains(&k)).unwrap();
    let j = scene.pairs.neighbour(i, k);
    for kk in [k, scene.pairs.find(j, i).unwrap()] {
        st.active[kk / 32] |= 1 << (kk % 32);
    }
    assert_eq!(fracture::fragments(&scene, &st.active, 0.01), 1);
    assert!(!fracture::cut_through(&scene, &st.active));
    assert!(fracture::first_cut(&scene, &st.active).is_none());
}

#[test]
fn a_failure_removes_pairs_symmetrically_and_conserves_momentum() {
    let (scene, st, mid) = scripted_failure(2);
    let mut eng = CpuEngine::new(scene.clone());
    eng.load(&st);
    let p0 = common::momentum(&scene, &st);
    let scale: f64 = (0..scene.len()).map(|i| scene.mass[i] * st.v[i].iter().map(|v| v * v).sum::<f64>().sqrt()).sum();
    eng.run_pass(Pass::Fracture);
    let pruned = eng.snapshot();
    let pairs = &scene.pairs;
    let mut removed = 0;
    for i in 0..scene.len() {
        for k in pairs.range(i) {
            let j = pairs.neighbour(i, k);
            let back = pairs.find(j, i).unwrap();
            assert_eq!(pruned.pair_active(k), pruned.pair_active(back), "pair ({i}, {j}) removed one way only");
            if !pruned.pair_active(k) {
                removed += 1;
            }
        }
    }
    for &f in &mid {
        assert!(pairs.range(f).all(|k| !pruned.pair_active(k)), "a failed particle keeps no pair");
    }
    println!("failing {} particles removed {} directed pairs", mid.len(), removed);
    // The cut: no active pair crosses the failed slabs (the planes before, between and after them).
    let cuts = fracture::cut_sections(&scene, &pruned.active);
    let dx = scene.numerics.dx;
    assert_eq!(cuts.len(), 3, "{cuts:?}");
    assert!(cuts.iter().all(|&x| x > 11.9 * dx && x < 14.1 * dx), "{cuts:?}");
    assert_eq!(fracture::first_cut(&scene, &pruned.active), Some(cuts));
    assert_eq!(fracture::fragments(&scene, &pruned.active, 0.01), 2);
    eng.advance(200).unwrap();
    let st = eng.snapshot();
    let p1 = common::momentum(&scene, &st);
    let dp = (0..3).map(|a| (p1[a] - p0[a]).abs()).fold(0.0, f64::max) / scale;
    println!("momentum drift through the fracture: {dp:.2e}");
    assert!(dp < 1e-10);
    // Debris keeps its mass and flies at constant velocity, stress-free.
    for &f in &mid {
        assert!(st.s[f].iter().all(|&c| c == 0.0) && st.p[f] == 0.0);
        assert_eq!(st.v[f], pruned.v[f]);
    }
}

#[test]
fn on_the_ring_one_failed_particle_per_circle_leaves_bridges_with_either_cone() {
    // The ring's circles start at random angles (SPEC §9), so a band one particle wide (the particle of each
    // circle nearest an angle) is staggered, and pairs pass between its particles whatever the cone: the
    // stabilised cone leaves fewer than SPEC's (measured on 5kv: 99 and 54), neither cuts; a band two
    // particles wide cuts with both.
    use ringsph::analysis::necks::wrap_to_pi;
    let mut bridges = Vec::new();
    for cone in ["1", "1.2407009817988002"] {
        let cfg = ringsph::config::Config::shipped("5kv", &[format!("numerics.cone_diameter={cone}")]).unwrap();
        let scene = std::sync::Arc::new(cfg.build_scene());
        let off = |i: usize| wrap_to_pi(scene.x0[i][1].atan2(scene.x0[i][0]) - 1.0);
        for width in [1.0, 2.0] {
            let mut st = ringsph::engine::State::initial(&scene);
            for i in 0..scene.len() {
                // This particle's circle: `int(2 pi r / dx)` particles (scene::ring::layout).
                let count = (std::f64::consts::TAU * scene.x0[i][0].hypot(scene.x0[i][1]) / scene.numerics.dx).floor();
                let spacing = std::f64::consts::TAU / count;
                if (-0.5 * width * spacing..0.5 * width * spacing).contains(&off(i)) {
                    st.failed[i] = true;
                    st.d[i] = 0.5;
                }
            }
            let mut eng = CpuEngine::new(scene.clone());
            eng.load(&st);
            eng.run_pass(Pass::Fracture);
            let p = eng.snapshot();
            let across = (0..scene.len())
                .flat_map(|i| scene.pairs.range(i).map(move |k| (i, k)))
                .filter(|&(i, k)| {
                    let oj = off(scene.pairs.neighbour(i, k));
                    p.pair_active(k) && off(i) < 0.0 && oj > 0.0 && oj < 0.1
                })
                .count();
            let cut = fracture::cut_through(&scene, &p.active);
            println!("5kv, cone {cone} dx, a band {width} particle(s) wide: {across} active pairs across it, cut through {cut}");
            if width == 1.0 {
                assert!(across > 0 && !cut);
                bridges.push(across);
            } else {
                assert!(across == 0 && cut);
            }
        }
    }
    assert!(bridges[1] < bridges[0], "{bridges:?}");
}
