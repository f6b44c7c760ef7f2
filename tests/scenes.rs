//! Scene layouts (SPEC §9): the shipped bars' particle counts, the ring generator.

mod common;

use ringsph::config::Config;
use ringsph::scene::ring::{layout, RingSpec};

#[test]
fn shipped_bars_match_the_papers_counts() {
    for (case, paper) in [("bar-5k", 5_664.0), ("bar-45k", 44_800.0), ("bar-366k", 365_864.0)] {
        let cfg = Config::shipped(case, &[]).unwrap();
        let ringsph::config::SceneSpec::Bar(bar) = &cfg.scene else { panic!("{case} is not a bar") };
        let dx = bar.dx;
        let n = ["length", "thickness", "height"]
            .iter()
            .zip([bar.length, bar.thickness, bar.height])
            .map(|(_, l)| ringsph::scene::bar::cells(l, dx))
            .product::<usize>() as f64;
        println!("{case}: {n} particles (paper {paper}), length {} mm", bar.length * 1e3);
        assert!((n / paper - 1.0).abs() < 0.05);
    }
    // The smallest one built for real: defect, grips and probes where SPEC §9 puts them.
    let scene = Config::shipped("bar-5k", &[]).unwrap().build_scene();
    assert_eq!(scene.len(), 176 * 4 * 8);
    let defect: Vec<usize> = (0..scene.len()).filter(|&i| scene.material[i] == 1).collect();
    assert_eq!(defect.len(), 2 * 2 * 8, "0.25 mm x 0.25 mm x full height at dx = 0.125 mm");
    assert!(defect.iter().all(|&i| (scene.x0[i][0] - 11e-3).abs() < 0.125e-3 && scene.x0[i][1] < 0.25e-3));
    assert_eq!(scene.materials[1].jc_b, 0.0);
    // The diagnostic defect that keeps a fraction of B (README "Refinement"); the rest of the material as it was.
    let half = Config::shipped("bar-5k", &["bar.defect_hardening=0.5".to_string()]).unwrap().build_scene();
    assert_eq!(half.materials[1].jc_b, 0.5 * scene.materials[0].jc_b);
    assert_eq!(ringsph::physics::material::Material { jc_b: 0.0, ..half.materials[1] }, scene.materials[1]);
    assert_eq!(scene.probes.neck.len(), 2 * 32);
    assert_eq!(scene.probes.moving_end.len(), 2 * 32);
    let masses: Vec<f64> = scene.mass.clone();
    assert!(masses.iter().all(|&m| m == masses[0]));
}

#[test]
fn ring_layout_of_the_paper() {
    let spec = RingSpec::default();
    let a = layout(&spec, 1);
    println!("ring: {} particles at dx = 0.125 mm (paper 24,904)", a.len());
    assert!((a.len() as f64 / 24_904.0 - 1.0).abs() < 0.01);
    // Every particle inside the section, on its circle, at height within the ring.
    for p in &a {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        assert!((r - spec.radius).abs() < 0.5 * spec.thickness && p[2].abs() < 0.5 * spec.height);
    }
    // Per-circle random start angles: the same seed gives the same layout, another seed another.
    assert_eq!(a, layout(&spec, 1));
    let b = layout(&spec, 2);
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(p, q)| p[2] == q[2]));
    let first_angle = |x: &[[f64; 3]], k: usize| x[k][1].atan2(x[k][0]);
    // The first particle of the first two circles of plane 0 start at different angles.
    let n0 = (std::f64::consts::TAU * (spec.radius - 0.1875e-3) / spec.dx) as usize;
    assert_ne!(first_angle(&a, 0), first_angle(&a, n0));
    assert_ne!(first_angle(&a, 0), first_angle(&b, 0));
    // Equal masses summing to rho0 times the ring's volume.
    let cfg = common::config("scene = \"ring\"\n[time]\nend = \"1 us\"\n", &[]);
    let scene = cfg.build_scene();
    let total: f64 = scene.mass.iter().sum();
    let volume = std::f64::consts::TAU * spec.radius * spec.thickness * spec.height;
    assert!((total / (scene.materials[0].density * volume) - 1.0).abs() < 1e-12);
    assert!(scene.mass.iter().all(|&m| m == scene.mass[0]));
    let per = scene.pairs.len() as f64 / scene.len() as f64;
    println!("ring: {} pairs, {per:.1} per particle", scene.pairs.len());
}
