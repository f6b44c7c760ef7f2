//! The electromagnetically driven ring (SPEC §8, §9, §11): circuit, 1-D model, Joule heating, breathing
//! mode, momentum, and the 3-D ring against the 1-D model.

mod common;

use std::sync::Arc;

use common::config;
use ringsph::analysis::{ring_means, waves};
use ringsph::config::Config;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::Engine;
use ringsph::loading::{BodyLoading, BodyMeans, Circuit, Conductor, CurrentSource, LoadingSpec, RingGeometry};
use ringsph::physics::em::{current_section, ring_self_inductance, ring_self_inductance_dr, Coil};
use ringsph::ring1d::{from_config, Ring1d};
use ringsph::scene::Scene;

/// A coarse ring (dx = 0.25 mm: 2 circles x 4 planes, ~3,100 particles) with `loading` TOML lines.
fn small_ring(loading: &str, sets: &[&str]) -> Config {
    ring_at("0.25 mm", loading, sets)
}

/// The ring at spacing `dx` with `loading` TOML lines.
fn ring_at(dx: &str, loading: &str, sets: &[&str]) -> Config {
    config(&format!("scene = \"ring\"\nmodel = \"model1\"\n[ring]\ndx = \"{dx}\"\n[loading]\n{loading}\n"), sets)
}

fn dt_of(scene: &Scene, v: f64) -> f64 {
    scene.stable_dt(v, 1.0)
}

#[test]
fn fixed_ring_without_resistance_is_an_lc_oscillator() {
    // Ring held at r0, R1 = R2 = 0: the ring's flux L22 I2 + M I1 is conserved (zero), so the primary sees
    // L11 - M^2 / L22 and oscillates with period 2 pi sqrt(C (L11 - M^2/L22)).
    let coil = Coil::helix(3, 11e-3, 2e-3, 0.5e-3);
    let circuit = Circuit { capacitance: 12e-6, voltage: 5e3, external_inductance: 300e-9, primary_resistance: 0.0 };
    let spec = LoadingSpec {
        coil: coil.clone(),
        currents: CurrentSource::Circuit(circuit),
        conductor: Conductor { resistivity: 0.0, resistivity_temp_coeff: 0.0, reference_temperature: 293.0 },
    };
    let ring = RingGeometry { r0: 15.5e-3, area0: 0.5e-6, mass: 1.3e-4, cp: 896.0 };
    let l11 = circuit.primary_inductance(&coil);
    let (m, l22) = (coil.mutual(ring.r0), ring_self_inductance(ring.r0, ring.area0));
    let period = std::f64::consts::TAU * (circuit.capacitance * (l11 - m * m / l22)).sqrt();
    let mut state = BodyLoading::initial(&spec, &ring, 293.0);
    let means = BodyMeans { radius: ring.r0, radial_velocity: 0.0, temperature: 293.0, mean_er: [0.0; 2] };
    let dt = period / 4000.0;
    let (mut crossings, mut last) = (Vec::new(), (0.0, state.i1));
    while crossings.len() < 5 {
        state.step(&spec, &ring, &means, dt);
        if last.1 != 0.0 && last.1.signum() != state.i1.signum() {
            // Linear interpolation of the zero crossing of I1.
            crossings.push(last.0 + dt * last.1 / (last.1 - state.i1));
        }
        last = (state.t, state.i1);
        assert!(state.t < 10.0 * period);
    }
    let measured = (crossings[4] - crossings[0]) / 2.0;
    println!("LC period: measured {measured:.9e} s, analytic {period:.9e} s, relative {:.2e}", measured / period - 1.0);
    assert!((measured / period - 1.0).abs() < 1e-4);
    // No resistance: the stored energy stays C V0^2 / 2.
    let e = circuit.stored_energy(&coil, &ring, state.q, state.i1, state.i2, ring.r0);
    let e0 = 0.5 * circuit.capacitance * circuit.voltage * circuit.voltage;
    assert!((e / e0 - 1.0).abs() < 1e-8, "{e} vs {e0}");
    // A fixed ring with flux conservation: I2 = -M I1 / L22 throughout.
    assert!((state.i2 + m * state.i1 / l22).abs() < 1e-9 * state.peak_i2, "{} {}", state.i2, -m * state.i1 / l22);
}

#[test]
fn one_d_model_balances_energy() {
    for case in ["5kv", "8kv"] {
        for model in ["model1", "model6"] {
            let cfg = Config::shipped(case, &[format!("model={model}")]).unwrap();
            let m = from_config(&cfg).unwrap();
            let t0 = std::time::Instant::now();
            let s = m.simulate(120e-6, 2e-9, 100);
            let wall = t0.elapsed().as_secs_f64();
            let e0 = m.circuit_energy(&s[0]);
            let worst = s.iter().map(|x| (m.circuit_energy(x) - e0).abs() / e0).fold(0.0, f64::max);
            // The magnetic work is the ring's kinetic energy plus its plastic work.
            let mech = s.iter().map(|x| (x.magnetic_work - m.kinetic(x) - x.plastic_work).abs() / e0).fold(0.0, f64::max);
            let at = Ring1d::at(&s, 40e-6).unwrap();
            println!(
                "{case} {model}: energy residual {worst:.2e}, mechanical {mech:.2e} of C V0^2/2 = {e0:.1} J; v(40 us) {:.2} m/s, T {:.1} K; {} steps in {:.0} ms",
                at.v, at.temp, s.len() * 100, wall * 1e3
            );
            assert!(worst < 1e-6 && mech < 1e-6);
            assert!(at.v > 50.0 && at.temp > 293.0);
        }
    }
}

#[test]
fn shipped_circuit_is_the_calibration() {
    // `ringsph-gpu calibrate --write configs` from shared/data/circuit-start.toml reproduces the shipped
    // values, and the fit meets both end points.
    let cfg = Config::shipped("5kv", &[]).unwrap();
    let start = Config::load_prepared(None, "5kv", &[], ringsph::calibrate::from_circuit_start).unwrap();
    assert_eq!(start.loading.circuit.capacitance, 12e-6, "circuit-start.toml");
    let free: Vec<String> = ["circuit.capacitance", "circuit.external_inductance"].iter().map(|s| s.to_string()).collect();
    let cal = ringsph::calibrate::calibrate(&start, &free, &ringsph::calibrate::TARGETS).unwrap();
    for (volt, target, got) in &cal.residuals {
        println!("{volt} V: {got} m/s (target {target})");
        assert!((got / target - 1.0).abs() < 1e-6);
    }
    let shipped = &cfg.loading.circuit;
    let fitted = &cal.config.loading.circuit;
    assert!((fitted.capacitance / shipped.capacitance - 1.0).abs() < 1e-6, "{} {}", fitted.capacitance, shipped.capacitance);
    assert!((fitted.external_inductance / shipped.external_inductance - 1.0).abs() < 1e-6);
    for case in ["6kv", "7kv", "8kv"] {
        assert_eq!(Config::shipped(case, &[]).unwrap().loading.circuit.capacitance, shipped.capacitance, "{case}: one circuit for all voltages");
    }
}

#[test]
fn joule_heating_under_a_constant_current_is_analytic() {
    // Constant I2 with I1 chosen so that the force vanishes at r0: the ring stays at rest and its temperature
    // follows dT/dt = k (1 + alpha (T - Tref)), k = eta0 2 pi r / A I2^2 / (m Cp): T - T0 = (exp(alpha k t) - 1)/alpha.
    let probe = small_ring("currents = \"none\"", &[]).build_scene();
    let ring = probe.bodies[0].ring;
    let coil = Coil::helix(3, 11e-3, 2e-3, 0.5e-3);
    let i2 = 4000.0;
    let i1 = -0.5 * i2 * ring_self_inductance_dr(ring.r0, ring.area0, ring.r0) / coil.mutual_dr(ring.r0);
    let path = std::env::temp_dir().join(format!("ringsph-joule-{}.csv", std::process::id()));
    std::fs::write(&path, format!("t_s,I1_A,I2_A\n0,{i1:e},{i2:e}\n1,{i1:e},{i2:e}\n")).unwrap();
    let cfg = small_ring(&format!("currents = \"table\"\ntable = {:?}", path.display().to_string()), &[]);
    let scene = Arc::new(cfg.build_scene());
    let mut eng = CpuEngine::new(scene.clone());
    let dt = dt_of(&scene, 0.0);
    eng.set_dt(dt);
    let steps = 2000;
    eng.advance(steps).unwrap();
    let st = eng.snapshot();
    let c = Conductor::default();
    let k = c.resistivity * std::f64::consts::TAU * ring.r0 / current_section(ring.area0, ring.r0, ring.r0) * i2 * i2 / (ring.mass * ring.cp);
    let t = steps as f64 * dt;
    let rise = ((c.resistivity_temp_coeff * k * t).exp() - 1.0) / c.resistivity_temp_coeff;
    let means = ring_means(&scene, &st, 0);
    let got = means.temperature - 293.0;
    let spread = st.temp.iter().map(|x| (x - means.temperature).abs()).fold(0.0, f64::max);
    println!(
        "Joule: rise {got:.9} K over {:.2} us against {rise:.9} K analytic (relative {:.2e}); radius change {:.2e} m; spread {spread:.1e} K",
        t * 1e6,
        got / rise - 1.0,
        means.radius - ring.r0
    );
    assert!((got / rise - 1.0).abs() < 1e-6);
    assert!(spread < 1e-9 * rise);
    let _ = std::fs::remove_file(&path);
}

/// The breathing period of `ring-elastic` at spacing `dx`, measured between the zero crossings of the mean
/// radial velocity at T/4 and 5T/4, relative to `2 pi R / sqrt(E/rho)`.
fn breathing_period_error(dx: &str) -> f64 {
    let cfg = ring_at(dx, "currents = \"none\"\nradial_velocity = \"0.5 m/s\"", &[]);
    let scene = Arc::new(cfg.build_scene());
    let period = waves::thin_ring_period(&scene);
    let mut eng = CpuEngine::new(scene.clone());
    eng.set_dt(dt_of(&scene, 0.5));
    let measured = waves::breathing_period(&mut eng, &scene, 1, &mut |_| ()).unwrap();
    println!("dx {dx}: breathing period {:.4} us against 2 pi R / sqrt(E/rho) = {:.4} us ({:+.2}%)", measured * 1e6, period * 1e6, 100.0 * (measured / period - 1.0));
    measured / period - 1.0
}

#[test]
fn breathing_mode_has_the_thin_ring_period() {
    // Measured (cpu): -2.01% at dx = 0.25 mm (2 particles across the thickness), -1.25% at 1/6 mm (3 across),
    // -1.02% at the shipped 0.125 mm (`ring-elastic` to 26 us): the discretisation's error (the ring is
    // stiffer than a thin hoop), shrinking with dx. The test holds 1/6 mm to the 2% and checks that
    // refinement reduces the error (0.25 mm alone does not meet 2%).
    let coarse = breathing_period_error("0.25 mm");
    let finer = breathing_period_error("0.16666666666666666 mm");
    assert!(finer.abs() < 0.02, "{finer}");
    assert!(finer.abs() < coarse.abs());
}

#[test]
fn driven_ring_keeps_zero_momentum() {
    let cfg = small_ring("currents = \"circuit\"\nvoltage = \"8 kV\"", &["model=model6"]);
    let scene = Arc::new(cfg.build_scene());
    let mut eng = CpuEngine::new(scene.clone());
    eng.set_dt(dt_of(&scene, 250.0));
    eng.advance(600).unwrap();
    let st = eng.snapshot();
    let p = common::momentum(&scene, &st);
    let radial: f64 = (0..scene.len())
        .map(|i| {
            let x = [scene.x0[i][0] + st.u[i][0], scene.x0[i][1] + st.u[i][1]];
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            scene.mass[i] * ((st.v[i][0] * x[0] + st.v[i][1] * x[1]) / r).abs()
        })
        .sum();
    let rel = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() / radial;
    println!("momentum |sum m v| / sum m |v_r| = {rel:.2e} (radial momentum {radial:.3e} kg m/s)");
    assert!(radial > 1e-4, "the ring moves");
    assert!(rel < 1e-10);
}

/// The coarse 8 kV ring of the 3-D vs 1-D comparison.
fn ring_8kv() -> (Config, Arc<Scene>) {
    let cfg = small_ring("currents = \"circuit\"\nvoltage = \"8 kV\"", &["model=model6", "time.end=\"20 us\""]);
    let scene = Arc::new(cfg.build_scene());
    (cfg, scene)
}

/// The 3-D ring against the 1-D model with the same circuit: mean radial velocity from the time the 1-D ring
/// reaches 20 m/s until necking starts (the first failure) or 20 us; returns the worst relative difference.
fn compare_with_1d(cfg: &Config, scene: &Arc<Scene>, eng: &mut dyn Engine, tag: &str) -> f64 {
    let one_d = from_config(cfg).unwrap().simulate(21e-6, 2e-9, 1);
    let dt = dt_of(scene, 250.0);
    eng.set_dt(dt);
    let mut worst = 0.0f64;
    let mut t = 0.0;
    let mut compared = 0;
    while t < 20e-6 {
        eng.advance(20).unwrap();
        t += 20.0 * dt;
        let st = eng.observe();
        if st.failed.iter().any(|&f| f) {
            break;
        }
        let v3 = ring_means(scene, &st, 0).radial_velocity;
        let v1 = Ring1d::at(&one_d, st.time).unwrap().v;
        if v1 >= 20.0 {
            worst = worst.max((v3 / v1 - 1.0).abs());
            compared += 1;
        }
    }
    println!("{tag}: 3-D vs 1-D mean radial velocity, worst relative difference {worst:.4} over {compared} samples to {:.2} us", t * 1e6);
    assert!(compared > 20);
    worst
}

#[test]
fn three_d_ring_follows_the_one_d_model_until_necking() {
    let (cfg, scene) = ring_8kv();
    let mut eng = CpuEngine::new(scene.clone());
    assert!(compare_with_1d(&cfg, &scene, &mut eng, "cpu") < 0.05);
}

#[test]
fn three_d_ring_on_the_gpu_engine_follows_the_one_d_model_until_necking() {
    let (cfg, scene) = ring_8kv();
    let Some(mut eng) = common::gpu_engine(&scene) else { return };
    assert!(compare_with_1d(&cfg, &scene, &mut eng, "gpu") < 0.05);
}
