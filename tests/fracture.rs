//! Damage, failure and cracks on the reference engine (issue: damage and fracture).

mod common;

use common::scripted_failure;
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

#[test]
fn one_failed_cross_section_leaves_diagonal_bridges() {
    // SPEC §7's cone has a diameter of dx at the failed particle: a pair such as (0,0,0)-(2,1,1) (in units of
    // dx, length 2.45 dx < 2h = 2.6 dx) passes beside every failed particle of one slab and survives, so one
    // failed slab does not cut the bar. Two adjacent failed slabs do (next test).
    let (scene, st, mid) = scripted_failure(1);
    let mut eng = CpuEngine::new(scene.clone());
    eng.load(&st);
    eng.run_pass(Pass::Fracture);
    let pruned = eng.snapshot();
    let plane = 12.5 * scene.numerics.dx;
    let bridges = (0..scene.len())
        .flat_map(|i| scene.pairs.range(i).map(move |k| (i, k)))
        .filter(|&(i, k)| {
            let j = scene.pairs.neighbours[k] as usize;
            pruned.pair_active(k) && scene.x0[i][0] < plane - 1e-9 && scene.x0[j][0] > plane + 1e-9
        })
        .count();
    println!("one failed slab of {}: {bridges} active pairs still bridge it", mid.len());
    assert!(bridges > 0);
    assert!(ringsph::analysis::fracture::cut_sections(&scene, &pruned.active).is_empty());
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
            let j = pairs.neighbours[k] as usize;
            let back = pairs.find(j, i as u32).unwrap();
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
    let cuts = ringsph::analysis::fracture::cut_sections(&scene, &pruned.active);
    let dx = scene.numerics.dx;
    assert_eq!(cuts.len(), 3, "{cuts:?}");
    assert!(cuts.iter().all(|&x| x > 11.9 * dx && x < 14.1 * dx), "{cuts:?}");
    assert_eq!(ringsph::analysis::fracture::fragments(&scene, &pruned.active, 0.01), 2);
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
