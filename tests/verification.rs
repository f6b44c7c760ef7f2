//! Verification of the f64 reference engine against analytic results (issue: core solver).

mod common;

use common::{arc, interior, small_bar};
use nalgebra::Matrix3;
use ringsph::analysis::{energy_terms, waves, EnergyLedger};
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, Pass, State};
use ringsph::physics::damage::DamageParams;
use ringsph::physics::material::{johnson_cook_yield, von_mises, Material};
use ringsph::physics::stress::{update_material_point, MaterialPoint, ModelSwitches};
use ringsph::scene::Scene;

/// A block wide enough to have particles with a full kernel support (3 layers inside every face).
fn block(sets: &[&str]) -> Scene {
    let mut all = vec!["bar.thickness=\"1.5 mm\"", "bar.height=\"1.5 mm\""];
    all.extend_from_slice(sets);
    small_bar(3.0, &all)
}

/// Max |F - (I + A)| over interior and surface particles, relative to |A|_max, for `u = A X`.
fn patch_errors(scene: Scene, a: Matrix3<f64>) -> (f64, f64) {
    let scene = arc(scene);
    let mut eng = CpuEngine::new(scene.clone());
    let mut st = eng.snapshot();
    for (i, x) in scene.x0.iter().enumerate() {
        let u = a * nalgebra::Vector3::new(x[0], x[1], x[2]);
        st.u[i] = [u.x, u.y, u.z];
    }
    eng.load(&st);
    eng.run_pass(Pass::Deformation);
    let st = eng.snapshot();
    let exact = Matrix3::identity() + a;
    let amax = a.abs().max();
    let (mut inner, mut surface) = (0.0f64, 0.0f64);
    for i in 0..scene.len() {
        let err = (Matrix3::from_row_slice(&st.f[i]) - exact).abs().max() / amax;
        if interior(&scene, i, 3.0) { inner = inner.max(err) } else { surface = surface.max(err) }
    }
    (inner, surface)
}

fn linear_field() -> Matrix3<f64> {
    Matrix3::new(1.0e-3, 2.0e-4, -3.0e-4, 5.0e-4, -2.0e-3, 1.0e-4, -4.0e-4, 3.0e-4, 1.5e-3)
}

#[test]
fn patch_test_corrected_is_exact() {
    let (inner, surface) = patch_errors(block(&["kernel.mode=corrected"]), linear_field());
    println!("corrected patch test: relative F error interior {inner:.3e}, surface {surface:.3e}");
    // Relative to |A| ~ 1e-3, so 1e-9 relative is 1e-12 absolute in F.
    assert!(inner * 2e-3 < 1e-12 && surface * 2e-3 < 1e-12, "{inner} {surface}");
}

#[test]
fn patch_test_shepard_errors_are_the_methods_and_do_not_grow() {
    let a = linear_field();
    let (inner, surface) = patch_errors(block(&[]), a);
    let (inner10, surface10) = patch_errors(block(&[]), a * 10.0);
    let (inner_big, surface_big) = patch_errors(
        small_bar(6.0, &["bar.thickness=\"2.0 mm\"", "bar.height=\"2.0 mm\""]),
        a,
    );
    println!("shepard patch test, relative F error: interior {inner:.3e}, surface {surface:.3e}");
    println!("  field x10: interior {inner10:.3e}, surface {surface10:.3e}");
    println!("  larger block (6 x 2 x 2 mm): interior {inner_big:.3e}, surface {surface_big:.3e}");
    // The error is linear in the field (relative error independent of its amplitude) ...
    assert!((inner10 - inner).abs() <= 1e-9 * inner.max(1e-12) + 1e-12);
    assert!((surface10 - surface).abs() <= 1e-9 * surface);
    // ... and a property of the local particle arrangement, not of the body's size.
    assert!((inner_big - inner).abs() <= 0.01 * inner + 1e-12, "{inner_big} vs {inner}");
    assert!((surface_big - surface).abs() <= 0.01 * surface, "{surface_big} vs {surface}");
    // Surfaces are where Shepard normalisation is first order only; a full support is nearly exact.
    assert!(surface > inner);
}

#[test]
fn radial_return_follows_johnson_cook_in_uniaxial_strain() {
    for (name, mat) in [("paper", Material::paper()), ("al6061-o", Material::al6061_o())] {
        let model = ModelSwitches { strain_rate_extra_term: true, plastic_work_heating: true, ..ModelSwitches::preset("model1").unwrap() };
        let dmg = DamageParams::default();
        let rate = 1.0e4;
        let dt = 2.0e-8;
        let mut mp = MaterialPoint::at_rest(&mat, 0.0);
        let mut strain = 0.0f64;
        let mut checked = 0;
        let mut worst = 0.0f64;
        for _ in 0..3_000 {
            // Uniaxial strain along x at a constant true strain rate: F = diag(e^eps, 1, 1).
            let f = (strain + rate * 0.5 * dt).exp();
            let h = Matrix3::from_diagonal(&nalgebra::Vector3::new(f - 1.0, 0.0, 0.0));
            let fdot = Matrix3::from_diagonal(&nalgebra::Vector3::new(rate * f, 0.0, 0.0));
            let before = mp;
            mp = update_material_point(&mp, &h, &fdot, dt, &mat, &model, &dmg);
            strain += rate * dt;
            if mp.ep > before.ep {
                // On the surface at the new plastic strain, with this step's rate and the temperature the
                // step started from (SPEC §5).
                let epdot = (2.0f64 / 3.0 * (2.0 / 3.0 * rate).powi(2) * 1.5).sqrt();
                let sy = johnson_cook_yield(&mat, mp.ep, epdot, before.temp, true);
                let err = (von_mises(&mp.s) - sy).abs() / sy;
                worst = worst.max(err);
                checked += 1;
            }
        }
        println!("{name}: {checked} plastic steps up to ep = {:.3}, T = {:.1} K; worst |s_eq - sigma_Y|/sigma_Y = {worst:.2e}", mp.ep, mp.temp);
        assert!(checked > 2_500 && mp.ep > 0.3);
        assert!(worst < 1e-6, "{name}: {worst}");
        // Uniaxial strain: the deviatoric stress keeps the shape diag(2, -1, -1)/3 * s_xx.
        let s = mp.s;
        assert!((s[(1, 1)] - s[(2, 2)]).abs() < 1e-9 * s[(0, 0)].abs() && (s[(0, 0)] + 2.0 * s[(1, 1)]).abs() < 1e-6 * s[(0, 0)].abs());
    }
}

/// Uniaxial stress `sigma` along x with the matching elastic displacement field.
fn uniaxial_tension(scene: &Scene, eng: &mut CpuEngine, sigma: f64) -> State {
    let mat = scene.materials[0];
    let (e, nu) = (mat.youngs_modulus(), mat.poisson_ratio());
    let eps = sigma / e;
    let mut st = eng.snapshot();
    for (i, x) in scene.x0.iter().enumerate() {
        st.u[i] = [eps * x[0], -nu * eps * x[1], -nu * eps * x[2]];
        st.s[i] = [2.0 / 3.0 * sigma, -sigma / 3.0, -sigma / 3.0, 0.0, 0.0, 0.0];
        st.p[i] = -sigma / 3.0;
        st.v[i] = [0.0; 3];
    }
    eng.load(&st);
    eng.run_pass(Pass::Deformation);
    eng.snapshot()
}

#[test]
fn free_end_of_a_bar_in_tension_accelerates_inward() {
    let scene = arc(small_bar(4.0, &[]));
    let mut eng = CpuEngine::new(scene.clone());
    let st = uniaxial_tension(&scene, &mut eng, 20e6);
    eng.load(&st);
    eng.run_pass(Pass::Force);
    let st = eng.snapshot();
    let xmax = scene.x0.iter().map(|x| x[0]).fold(f64::MIN, f64::max);
    let (mut right, mut left, mut inner, mut amax) = (0.0, 0.0, 0.0f64, 0.0f64);
    for (i, x) in scene.x0.iter().enumerate() {
        let a = st.acc[i][0];
        amax = amax.max(a.abs());
        if x[0] > xmax - 1e-9 { right += a } else if x[0] < 1e-4 { left += a } else if (x[0] - 2e-3).abs() < 1e-4 { inner += a }
    }
    println!("end-layer mean a_x: right {right:.3e}, left {left:.3e}, mid-length {inner:.3e}");
    assert!(right < 0.0, "the free end at +x must accelerate toward -x");
    assert!(left > 0.0, "the free end at x=0 must accelerate toward +x");
    assert!(inner.abs() < 1e-3 * amax, "mid-length is in equilibrium");
}

#[test]
fn elastic_pulse_travels_at_the_bar_speed() {
    // al6061-o: nu = 0.34, so the bar speed sqrt(E/rho) = 5085 m/s is far from the dilatational 6348 m/s.
    // The pulse (ringsph::analysis::waves, shared with `bench accuracy`): v = 1 m/s (14 MPa, elastic) over
    // the first 1.5 mm with a 1 mm cosine ramp, measured between x = 8 and 18 mm.
    let mut scene = small_bar(24.0, &["material.preset=\"al6061-o\"", "numerics.xsph_eps=0.0"]);
    waves::apply_pulse(&mut scene);
    let scene = arc(scene);
    let c_bar = waves::bar_speed(&scene);
    let mut eng = CpuEngine::new(scene.clone());
    eng.set_dt(scene.stable_dt(waves::PULSE_V0, 1.0));
    let c = waves::pulse_speed(&mut eng, &scene, 4, &mut |_| ()).unwrap();
    println!("pulse speed {c:.1} m/s; sqrt(E/rho) = {c_bar:.1} m/s; error {:.2}%", 100.0 * (c / c_bar - 1.0));
    assert!((c / c_bar - 1.0).abs() < 0.02);
}

/// Runs `steps` steps, returning the largest energy residual seen (checked every `every` steps).
fn energy_run(eng: &mut CpuEngine, scene: &Scene, steps: u64, every: u64) -> f64 {
    let mut ledger = EnergyLedger::default();
    let st = eng.snapshot();
    ledger.add(&energy_terms(scene, &st));
    let mut done = 0;
    while done < steps {
        eng.advance(every).unwrap();
        done += every;
        ledger.add(&energy_terms(scene, &eng.snapshot()));
    }
    ledger.max_residual
}

#[test]
fn free_vibration_conserves_energy_and_momentum() {
    // The fundamental free-free mode of a 5.5 mm bar, u ~ cos(pi x / L): period 2L/c.
    let length = 5.5e-3;
    for eps in [0.0, 0.5] {
        let xsph = format!("numerics.xsph_eps={eps}");
        let mut scene = small_bar(length * 1e3, &["material.preset=\"al6061-o\"", &xsph]);
        for (i, x) in scene.x0.iter().enumerate() {
            // 1 m/s amplitude (elastic), plus a rigid drift and lateral noise so that momentum is non-trivial.
            let k = i as f64;
            scene.v0[i] = [(std::f64::consts::PI * x[0] / length).cos() + 0.3, 0.05 * (k * 1.7).sin(), 0.05 * (k * 2.3).cos()];
        }
        let scene = arc(scene);
        let mat = scene.materials[0];
        let period = 2.0 * length / (mat.youngs_modulus() / mat.density).sqrt();
        let mut eng = CpuEngine::new(scene.clone());
        let dt = scene.stable_dt(1.5, 1.0);
        eng.set_dt(dt);
        let st0 = eng.snapshot();
        let p0 = common::momentum(&scene, &st0);
        let scale: f64 = (0..scene.len()).map(|i| scene.mass[i] * st0.v[i].iter().map(|v| v * v).sum::<f64>().sqrt()).sum();
        let steps = (10.0 * period / dt).ceil() as u64;
        let residual = energy_run(&mut eng, &scene, steps, 50);
        let p1 = common::momentum(&scene, &eng.snapshot());
        let dp = (0..3).map(|a| (p1[a] - p0[a]).abs()).fold(0.0, f64::max) / scale;
        let ep_max = eng.snapshot().ep.iter().cloned().fold(0.0, f64::max);
        println!("xsph eps {eps}: {steps} steps (10 periods of {:.2} us): energy residual {residual:.3e}, momentum drift {dp:.2e}, max ep {ep_max:.1e}", period * 1e6);
        assert_eq!(ep_max, 0.0, "the vibration must stay elastic");
        assert!(dp < 1e-10, "momentum drift {dp}");
        // Measured: 9.24e-5 (XSPH off), 9.49e-5 (XSPH on); the limit is ~2.6x that.
        assert!(residual < 2.5e-4, "xsph eps {eps}: energy residual {residual}");
    }
}

#[test]
fn uniform_tension_stays_uniform() {
    // A bar held at uniform elastic tension by both grips. A tensile instability would make F_xx clump and
    // grow; what remains is a stationary ripple near the grips. The spread of F_xx is taken relative to the
    // strain F_xx - 1 (3e-4 here), not to F_xx: measured 10.3% (step 250) and 10.6% (step 1000) of the strain
    // with `corrected`, 4.3% and 4.5% with `shepard`; the limits are ~2.3x those.
    for (mode, limit) in [("corrected", 0.25), ("shepard", 0.1)] {
        let m = format!("kernel.mode={mode}");
        let mut scene = small_bar(6.0, &[&m, "bar.grip=\"0.25 mm\""]);
        for v in scene.v0.iter_mut() {
            *v = [0.0; 3];
        }
        for p in scene.prescribed.iter_mut().flatten() {
            *p = [0.0; 3];
        }
        let scene = arc(scene);
        let mut eng = CpuEngine::new(scene.clone());
        let st = uniaxial_tension(&scene, &mut eng, 20e6);
        eng.load(&st);
        eng.set_dt(scene.stable_dt(0.0, 1.0));
        let free: Vec<usize> = (0..scene.len()).filter(|&i| scene.prescribed[i].is_none()).collect();
        let mut spreads = Vec::new();
        for steps in [250, 750] {
            eng.advance(steps).unwrap();
            eng.run_pass(Pass::Deformation);
            let st = eng.snapshot();
            let fxx: Vec<f64> = free.iter().map(|&i| st.f[i][0]).collect();
            let mean = fxx.iter().sum::<f64>() / fxx.len() as f64;
            let spread = fxx.iter().cloned().fold(f64::MIN, f64::max) - fxx.iter().cloned().fold(f64::MAX, f64::min);
            println!(
                "{mode}: after {} steps F_xx mean {mean:.7}, spread {spread:.3e} = {:.4}% of the mean, {:.1}% of the mean strain",
                st.step,
                100.0 * spread / mean,
                100.0 * spread / (mean - 1.0)
            );
            assert!(spread < limit * (mean - 1.0), "{mode}: spread {spread:e} against the strain {:e}", mean - 1.0);
            spreads.push(spread / (mean - 1.0));
        }
        assert!(spreads[1] < 1.5 * spreads[0], "{mode}: the non-uniformity grows: {spreads:?}");
    }
}
