//! Config reading (src/config): units and overrides, errors that name the key and the value, model presets,
//! and the resolved config.toml reading back as the same case.

use ringsph::config::{apply_override, Config, ConfigError, SceneSpec};
use ringsph::physics::kernel::KernelMode;

type Result<T> = std::result::Result<T, ConfigError>;

fn parse(text: &str, sets: &[&str]) -> Result<Config> {
    let mut t: toml::Table = toml::from_str(text).unwrap();
    for s in sets {
        apply_override(&mut t, s)?;
    }
    Config::from_table(&t, "test")
}

#[test]
fn units_and_overrides() {
    let c = parse("[bar]\nlength = \"11 mm\"\n", &["bar.v_end=100", "time.cfl=0.2", "kernel.mode=corrected", "bar.disorder=0.2", "numerics.max_energy_residual=0.01"]).unwrap();
    let SceneSpec::Bar(b) = &c.scene else { panic!() };
    assert_eq!(b.length, 11e-3);
    assert_eq!(b.v_end, 100.0);
    assert_eq!(c.cfl, 0.2);
    assert_eq!(c.kernel_mode, KernelMode::Corrected);
    assert_eq!((b.disorder, c.max_energy_residual), (0.2, 0.01));
    let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
    assert_eq!(round, c);
}

#[test]
fn errors_name_the_key_and_value() {
    assert_eq!(parse("", &["material.density=-2700"]).unwrap_err().0, "material.density = -2700: must be positive");
    // Up to 2 so that the stress suite's CFL sweep reaches the steps at which runs diverge (tests/stress.rs).
    assert_eq!(parse("", &["time.cfl=2.5"]).unwrap_err().0, "time.cfl = 2.5: must be in (0, 2]");
    assert_eq!(parse("", &["time.cfl=0"]).unwrap_err().0, "time.cfl = 0: must be in (0, 2]");
    assert_eq!(parse("", &["bar.disorder=0.5"]).unwrap_err().0, "bar.disorder = 0.5: must be in [0, 0.5)");
    assert_eq!(parse("", &["bar.disorder=-0.1"]).unwrap_err().0, "bar.disorder = -0.1: must be in [0, 0.5)");
    assert_eq!(parse("", &["bar.defect_hardening=1.5"]).unwrap_err().0, "bar.defect_hardening = 1.5: must be in [0, 1]");
    assert_eq!(parse("", &["numerics.max_energy_residual=0"]).unwrap_err().0, "numerics.max_energy_residual = 0: must be positive");
    assert_eq!(parse("", &["bar.lenght=3"]).unwrap_err().0, "bar.lenght: unknown key");
    assert!(parse("", &["bar.length=\"3 us\""]).unwrap_err().0.starts_with("bar.length = \"3 us\": unknown unit"));
    assert_eq!(parse("", &["damage.D_c=1.2"]).unwrap_err().0, "damage.D_c = 1.2: must be in (0, 1)");
    assert!(parse("", &["model=model9"]).unwrap_err().0.starts_with("model = \"model9\""));
}

#[test]
fn ring_cases_round_trip_through_the_resolved_config() {
    for name in ["5kv", "8kv", "ring-elastic"] {
        let c = Config::shipped(name, &[]).unwrap();
        let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
        assert_eq!(round, c, "{name}");
    }
    let c = Config::shipped("7kv", &[]).unwrap();
    assert_eq!(c.loading.currents, "circuit");
    assert_eq!(c.loading.circuit.voltage, 7e3);
    assert!(c.loading.spec().is_some());
    assert!(Config::shipped("ring-elastic", &[]).unwrap().loading.spec().is_none());
}

#[test]
fn model_presets() {
    let c = parse("", &["model=model3"]).unwrap();
    assert!(c.model.damage && c.model.strain_rate_extra_term && !c.model.plastic_work_heating);
    let c = parse("[model]\npreset = \"model6\"\nplastic_work_heating = false\n", &[]).unwrap();
    assert_eq!(c.model_preset, None);
    assert!(c.model.random_initial_damage && !c.model.plastic_work_heating);
}

/// `numerics.hourglass_length = l` sets the coefficient `(l / h)^2` at each resolution (h = h_over_dx dx), so
/// that the penalty's length stays fixed under refinement; the resolved config.toml (the coefficient) reads
/// back as the same case; keys that disagree, a non-positive length, or a length with `shepard` are refused
/// by name.
#[test]
fn hourglass_length_sets_the_coefficient_per_resolution() {
    let l = 0.3f64.sqrt() * 1.3 * 0.125e-3;
    for (dx, want) in [(0.125e-3, 0.3), (0.0625e-3, 1.2), (0.03125e-3, 4.8)] {
        let c = parse("", &[&format!("bar.dx={dx}"), &format!("numerics.hourglass_length={l}")]).unwrap();
        assert!((c.hourglass - want).abs() < 1e-12 * want, "dx {dx}: coefficient {} (want {want})", c.hourglass);
        let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
        assert_eq!(round, c);
    }
    // With units, at the default bar.dx (0.125 mm) and kernel.h_over_dx = 1.6.
    let c = parse("", &["numerics.hourglass_length=0.089 mm", "kernel.h_over_dx=1.6"]).unwrap();
    assert!((c.hourglass - (0.089f64 / (1.6 * 0.125)).powi(2)).abs() < 1e-12, "{}", c.hourglass);
    let e = parse("", &["numerics.hourglass_length=0.089 mm", "numerics.hourglass=1"]).unwrap_err().0;
    assert!(e.starts_with("numerics.hourglass = 1 and numerics.hourglass_length = 0.000089 m disagree"), "{e}");
    assert_eq!(parse("", &["numerics.hourglass_length=0"]).unwrap_err().0, "numerics.hourglass_length = 0: must be positive");
    let e = parse("", &["numerics.hourglass_length=0.089 mm", "kernel.mode=shepard"]).unwrap_err().0;
    assert!(e.contains("(from numerics.hourglass_length) with kernel.mode = \"shepard\""), "{e}");
}

/// The stabilised preset (the default) holds the penalty's length where that asks for more than its
/// coefficient 0.3: the same at dx = 0.125 mm, (l / h)^2 at finer dx, 0.3 at coarser dx. An explicit
/// coefficient, or the paper's numerics, take no length.
#[test]
fn the_default_penalty_keeps_its_length_below_dx_0_125_mm() {
    use ringsph::config::HOURGLASS_LENGTH;
    for (dx, want) in [(0.125e-3, 0.3), (0.0625e-3, 1.2), (0.03125e-3, 4.8), (0.25e-3, 0.3)] {
        let c = parse("", &[&format!("bar.dx={dx}")]).unwrap();
        assert!((c.hourglass - want).abs() < 1e-9 * want, "dx {dx}: coefficient {} (want {want})", c.hourglass);
        if want > 0.3 {
            assert_eq!(c.hourglass, (HOURGLASS_LENGTH / (1.3 * dx)).powi(2));
        }
        let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
        assert_eq!(round, c);
    }
    let c = parse("", &["bar.dx=0.0625e-3", "numerics.hourglass=0.5"]).unwrap();
    assert_eq!(c.hourglass, 0.5);
    let c = parse("", &["bar.dx=0.0625e-3", "numerics.preset=paper"]).unwrap();
    assert_eq!(c.hourglass, 0.0);
    let e = parse("", &["bar.dx=0.0625e-3", "kernel.mode=shepard"]).unwrap_err().0;
    assert!(e.contains("(from the penalty length 0.0890 mm of numerics.preset = \"stabilised\") with kernel.mode = \"shepard\""), "{e}");
    // The rings at their shipped 0.125 mm and refined.
    let ring = "scene = \"ring\"\n";
    assert_eq!(parse(ring, &[]).unwrap().hourglass, 0.3);
    assert!((parse(ring, &["ring.dx=0.0625e-3"]).unwrap().hourglass - 1.2).abs() < 1e-9);
}

/// SPEC §12: the hourglass penalty is refused with the `shepard` kernel (it would act on the kernel's own
/// surface error); the message names both keys. With `corrected` it is taken, and so is the viscosity.
#[test]
fn hourglass_needs_the_corrected_kernel() {
    let e = parse("", &["kernel.mode=shepard", "numerics.hourglass=1"]).unwrap_err().0;
    assert!(e.starts_with("numerics.hourglass = 1 with kernel.mode = \"shepard\""), "{e}");
    assert!(e.contains("kernel.mode = \"corrected\""), "{e}");
    let c = parse("", &["kernel.mode=corrected", "numerics.hourglass=1", "numerics.viscosity_alpha=1", "numerics.viscosity_beta=2"]).unwrap();
    assert_eq!((c.hourglass, c.viscosity_alpha, c.viscosity_beta), (1.0, 1.0, 2.0));
    let round = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x").unwrap();
    assert_eq!(round, c);
    assert_eq!(parse("", &["numerics.viscosity_alpha=-1"]).unwrap_err().0, "numerics.viscosity_alpha = -1: must not be negative");
}
