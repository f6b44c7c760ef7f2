//! Numerical stability stress suite, cheap cases (issue 7, item 6): CFL sweep, particle disorder, end
//! speeds, hourglass on/off, both kernel modes, on a coarse bar-5k (dx = 0.25 mm: 704 particles, model1
//! unless stated, 40 us, cpu engine). Three numerics: `shepard` (the paper's: `numerics.preset = "paper"`),
//! `corrected` (the paper's with the corrected kernel, no hourglass control) and `defaults` (the shipped
//! `numerics.preset = "stabilised"`: corrected kernel, hourglass control, continuous F). Every case either completes with its energy residual below its stated
//! limit, or ends `diverged` naming step, particle and quantity; each case asserts the outcome measured
//! (figures in the comments: 2-core dev machine, cpu engine). The long cases are `cargo bench --bench stress`.

mod common;

use ringsph::config::Config;
use ringsph::engine::EngineKind;
use ringsph::output::Summary;
use ringsph::run::{run, RunOptions};

/// What a case must give.
#[derive(Clone, Copy, Debug)]
enum Expect {
    /// `completed`, with `energy_residual` below this limit.
    Completes(f64),
    /// `diverged`, naming step, particle and quantity, before the end time.
    Diverges,
}
use Expect::*;

/// Runs the coarse bar-5k with `sets` on the cpu engine.
fn case(name: &str, sets: &[&str]) -> Summary {
    let mut all = vec!["bar.dx=\"0.25 mm\"", "model=model1", "numerics.preset=paper"];
    all.extend_from_slice(sets);
    let all: Vec<String> = all.iter().map(|s| s.to_string()).collect();
    let cfg = Config::shipped("bar-5k", &all).unwrap();
    let out = std::env::temp_dir().join(format!("ringsph-stress-{}-{name}", std::process::id()));
    let opts = RunOptions { engine: EngineKind::Cpu, out: out.clone(), steps: None, quiet: true };
    let s = run(&cfg, &opts).unwrap();
    assert!(out.join("series.csv").exists() && out.join("summary.json").exists(), "{name}: complete outputs");
    let _ = std::fs::remove_dir_all(&out);
    s
}

/// Asserts one case's outcome; returns its summary.
fn check(name: &str, sets: &[&str], expect: Expect) -> Summary {
    let s = case(name, sets);
    let what = format!("{name} {sets:?}: {} after {} steps, residual {:.3e}, {:?}", s.status, s.steps, s.energy_residual, s.message);
    eprintln!("{what}");
    match expect {
        Completes(limit) => {
            assert_eq!(s.status, "completed", "{what}");
            assert!(s.end_time_s >= 40e-6 * (1.0 - 1e-9), "{what}");
            assert!(s.energy_residual < limit, "{what}: limit {limit}");
            assert!(s.diverged_step.is_none() && s.diverged_particle.is_none() && s.diverged_quantity.is_none(), "{what}");
        }
        Diverges => {
            assert_eq!(s.status, "diverged", "{what}");
            assert!(s.end_time_s < 40e-6, "{what}: stopped before the end");
            let (step, particle) = (s.diverged_step.unwrap(), s.diverged_particle.unwrap());
            let quantity = s.diverged_quantity.clone().unwrap();
            assert_eq!(step, s.steps, "{what}");
            assert!(particle < s.particles, "{what}");
            assert!(["displacement", "velocity", "J", "cfl", "energy_residual"].contains(&quantity.as_str()), "{what}");
            let msg = s.message.clone().unwrap();
            assert!(msg.contains(&format!("at particle {particle}, detected at step {step}")) && msg.contains(&quantity), "{what}");
        }
    }
    s
}

/// Without stabilisation the energy residual of these runs is the integrator's own, below 1e-3 x CFL.
const PLAIN: f64 = 5e-3;
/// With hourglass control the ledger counts the penalty's work (SPEC §12), so the same limit holds (before
/// the penalty's work was counted: 1.7e-2 to 4.1e-2 with `numerics.hourglass = 1`).
const HOURGLASS: f64 = PLAIN;
/// The shipped numerics.
const DEFAULTS: &str = "numerics.preset=stabilised";

#[test]
fn cfl_sweep_shepard_completes_to_1_5_and_diverges_at_2() {
    // Measured residuals: 3.0e-4, 5.9e-4, 8.9e-4, 1.18e-3, 1.48e-3 (it grows with the step, ~1e-3 x CFL);
    // 1.7 completes too (1.7e-3), 1.8 diverges at step 716 (38.8 us).
    for cfl in ["0.3", "0.6", "0.9", "1.2", "1.5"] {
        check(&format!("shepard-cfl{cfl}"), &[&format!("time.cfl={cfl}")], Completes(PLAIN));
    }
    // Measured: energy_residual 0.33 at step 570 (34.3 us), free particle 347 at 1.04 km/s; the rows
    // before it stay at ~1.5e-3, then the residual jumps within one output interval (a growing mode).
    let s = check("shepard-cfl2", &["time.cfl=2.0"], Diverges);
    assert!(s.steps > 100, "at CFL 2 the shepard bar runs for a while before it breaks: {}", s.steps);
}

#[test]
fn cfl_sweep_corrected_completes_to_0_6_and_diverges_from_0_9() {
    // The corrected kernel without hourglass control breaks at a lower CFL number than shepard.
    // Measured: 0.3 and 0.6 complete (3.0e-4, 5.9e-4); 0.9 diverges at step 1288 (34.9 us), 1.2 at
    // step 546 (19.7 us), 1.5 at step 28 (1.3 us): each as energy_residual.
    for cfl in ["0.3", "0.6"] {
        check(&format!("corrected-cfl{cfl}"), &["kernel.mode=corrected", &format!("time.cfl={cfl}")], Completes(PLAIN));
    }
    let mut last = u64::MAX;
    for cfl in ["0.9", "1.2", "1.5"] {
        let s = check(&format!("corrected-cfl{cfl}"), &["kernel.mode=corrected", &format!("time.cfl={cfl}")], Diverges);
        assert!(s.end_time_s < 36e-6, "corrected CFL {cfl}: {} us", s.end_time_s * 1e6);
        assert!(s.steps < last, "a larger step breaks sooner");
        last = s.steps;
    }
}

#[test]
fn hourglass_control_keeps_the_corrected_kernel_stable_to_cfl_1() {
    // The defaults (hourglass 0.3): 0.3, 0.6, 1.0 complete where the plain corrected kernel diverges from
    // 0.9; 1.2, 1.5 and 2.0 diverge (measured: energy_residual at steps 600, 28, 3).
    for cfl in ["0.3", "0.6", "1.0"] {
        check(&format!("defaults-cfl{cfl}"), &[DEFAULTS, &format!("time.cfl={cfl}")], Completes(HOURGLASS));
    }
    for cfl in ["1.2", "1.5", "2.0"] {
        check(&format!("defaults-cfl{cfl}"), &[DEFAULTS, &format!("time.cfl={cfl}")], Diverges);
    }
}

#[test]
fn disorder_up_to_20_percent_of_dx_completes() {
    // Measured: shepard 2.9e-4 (0.1), 2.8e-4 (0.2); corrected + hourglass 2.88e-4, 2.90e-4.
    for d in ["0.1", "0.2"] {
        let dis = format!("bar.disorder={d}");
        check(&format!("disorder{d}-shepard"), &[&dis], Completes(PLAIN));
        check(&format!("disorder{d}-defaults"), &[&dis, DEFAULTS], Completes(HOURGLASS));
    }
}

#[test]
fn end_speeds_up_to_1000_m_s_complete_in_both_kernel_modes() {
    // 40 us at 1000 m/s is a nominal strain of 1.9 (model1: no failure). Measured residuals: shepard
    // 1.45e-4 (500), 7.6e-5 (1000); corrected 1.47e-4, 7.2e-5; corrected + hourglass 1.55e-4, 8.9e-5.
    for v in ["500", "1000"] {
        let end = format!("bar.v_end={v}");
        check(&format!("v{v}-shepard"), &[&end], Completes(PLAIN));
        check(&format!("v{v}-corrected"), &[&end, "kernel.mode=corrected"], Completes(PLAIN));
        check(&format!("v{v}-defaults"), &[&end, DEFAULTS], Completes(HOURGLASS));
    }
    // With the paper's final model (model6) the bar fractures (2 fragments, 651 failed particles, first
    // cut 8.5 us); the failed particles' released energy shows in the residual: measured 2.4e-2.
    let s = check("v1000-model6", &["bar.v_end=1000", "model=model6"], Completes(0.05));
    assert!(s.first_fracture_time_s.is_some() && s.fragments >= 2, "{s:?}");
    // With the defaults the same bar has not broken by 40 us (no particle failed; measured residual 1.0e-4).
    check("v1000-model6-defaults", &["bar.v_end=1000", "model=model6", DEFAULTS], Completes(PLAIN));
}

#[test]
fn disorder_moves_particles_within_its_bound_deterministically_keeping_masses_and_sets() {
    let build = |sets: &[&str]| {
        let mut all = vec!["bar.dx=\"0.25 mm\"".to_string()];
        all.extend(sets.iter().map(|s| s.to_string()));
        Config::shipped("bar-5k", &all).unwrap().build_scene()
    };
    let lattice = build(&[]);
    let a = build(&["bar.disorder=0.2"]);
    let again = build(&["bar.disorder=0.2"]);
    let other = build(&["bar.disorder=0.2", "damage.seed=2"]);
    assert_eq!(a.x0, again.x0, "same seed, same scene");
    assert_ne!(a.x0, other.x0, "another seed, another scene");
    let bound = 0.2 * 0.25e-3 * (1.0 + 1e-12);
    let mut largest = 0.0f64;
    for (p, q) in a.x0.iter().zip(&lattice.x0) {
        for k in 0..3 {
            largest = largest.max((p[k] - q[k]).abs());
        }
    }
    assert!(largest <= bound && largest > 0.9 * bound, "largest displacement {largest:e} of the bound {bound:e}");
    assert_eq!(a.mass, lattice.mass, "equal masses (SPEC §1)");
    assert_eq!(a.material, lattice.material, "defect decided on the lattice");
    assert_eq!(a.prescribed, lattice.prescribed, "grips decided on the lattice");
    assert_eq!((&a.probes.neck, &a.probes.moving_end), (&lattice.probes.neck, &lattice.probes.moving_end));
    assert_ne!(a.pairs.len(), lattice.pairs.len(), "neighbours found on the displaced positions");
    // The initial damage draws are not the disorder draws (another stream of the same seed).
    let d = build(&["bar.disorder=0.2", "model=model6"]);
    let d0 = build(&["model=model6"]);
    assert_eq!(d.d0, d0.d0);
}

/// Monaghan viscosity on top of the defaults: the run completes, and its dissipated work is in the ledger
/// (the residual without the `stabilisation_work_J` column would be far larger). Measured: residual 8.8e-5,
/// stabilisation work -0.278 J, residual without it 5.1e-2.
#[test]
fn viscosity_work_is_counted_by_the_ledger() {
    let sets = ["bar.dx=\"0.25 mm\"", "model=model1", "bar.v_end=1000", "numerics.viscosity_alpha=1", "numerics.viscosity_beta=2"];
    let run = common::run_case("bar-5k", &sets, EngineKind::Cpu, None, "stress-viscosity");
    let s = &run.summary;
    let (k, u, w, ws) = (run.column("kinetic_J"), run.column("internal_J"), run.column("external_work_J"), run.column("stabilisation_work_J"));
    let n = k.len() - 1;
    let scale = k[n].max(u[n]).max(w[n].abs());
    let uncounted = (k[n] + u[n] - k[0] - u[0] - w[n]).abs() / scale;
    println!("viscosity: residual {:.2e}; stabilisation work {:.3e} J; residual without it {uncounted:.2e}", s.energy_residual, ws[n]);
    assert_eq!(s.status, "completed");
    assert!(ws[n] < 0.0, "viscosity and hourglass forces dissipate: {}", ws[n]);
    assert!(s.energy_residual < PLAIN, "{:.2e}", s.energy_residual);
    assert!(uncounted > 10.0 * s.energy_residual, "the stabilisation work matters to the balance: {uncounted:.2e}");
}
