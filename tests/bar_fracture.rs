//! The notched bar breaking (SPEC §9, §11) on the reference engine: where and when it breaks, what the
//! release wave does, and that a run is reproducible from its seed. Each test is one or two bar-5k runs
//! (~1-2 min each on 2 cores).
//!
//! With the shipped numerics (`numerics.preset = "stabilised"`) the bar with the specified damage law does
//! not break within 100 us (README "Numerics: the defaults and why"), so the fracture machinery is checked
//! here on the paper's numerics (`PAPER`), where the localisation breaks it by 11 us, and on the shipped
//! numerics with a twenty times faster damage law (`damage.S` / 20: a test setting, not a calibration).

mod common;

use common::{run_case, RunOutput};
use ringsph::engine::EngineKind;

/// The paper's numerics (shepard, no stabilisation, F recomputed after a renormalisation).
const PAPER: &str = "numerics.preset=paper";

/// A bar-5k run with the paper's numerics and `sets`.
fn run_bar(name: &str, sets: &[&str]) -> RunOutput {
    let mut all = vec![PAPER];
    all.extend_from_slice(sets);
    run_case("bar-5k", &all, EngineKind::Cpu, None, name)
}

/// A column's value at the first row at or after `t`.
fn at_time(run: &RunOutput, name: &str, t: f64) -> f64 {
    let ts = run.column("t_s");
    let k = ts.iter().position(|&x| x >= t).unwrap_or(ts.len() - 1);
    run.column(name)[k]
}

#[test]
fn bar_5k_necks_and_breaks_at_the_defect_then_unloads() {
    let run = run_bar("model6", &["model=\"model6\"", "time.end=\"25 us\""]);
    let s = &run.summary;
    println!(
        "bar-5k model6: first fracture at {:?} s, at x = {:?} m; {} fragments, {} failed particles, energy residual {:.2e}",
        s.first_fracture_time_s, s.first_fracture_at, s.fragments, s.failed_particles, s.energy_residual
    );
    let t_f = s.first_fracture_time_s.expect("the bar breaks");
    assert!(!s.first_fracture_at.is_empty() && s.first_fracture_at.iter().all(|x| (x - 11e-3).abs() < 1e-3), "first cut within 1 mm of mid-length");
    assert_eq!(s.fragments, 2);
    // Necking at the defect: the strain there runs ahead of the strain outside it.
    let neck = at_time(&run, "neck_ep", t_f);
    let outside = at_time(&run, "outside_ep", t_f);
    println!("at first fracture: neck_ep {neck:.3}, outside_ep {outside:.3}");
    assert!(neck > 2.0 * outside);
    // After fracture the release wave unloads the bar: outside the neck the plastic strain stops growing.
    let ts = run.column("t_s");
    let ep = run.column("outside_ep");
    let end = *ts.last().unwrap();
    let a = at_time(&run, "outside_ep", end * 2.0 / 3.0);
    let b = *ep.last().unwrap();
    println!("outside_ep over the last third: {a:.5} -> {b:.5} ({:+.2}%)", 100.0 * (b / a - 1.0));
    assert!(t_f < end * 2.0 / 3.0, "the fracture happens before the last third");
    assert!((b / a - 1.0).abs() < 0.02);
}

#[test]
fn a_bar_without_defect_strains_further_before_it_breaks() {
    // Model 2 (damage, no random initial damage), no defect: the bar stays uniform longer.
    let with = run_bar("defect-m2", &["model=\"model2\"", "time.end=\"30 us\""]);
    let without = run_bar("nodefect-m2", &["model=\"model2\"", "bar.defect=false", "time.end=\"30 us\""]);
    let t_w = with.summary.first_fracture_time_s.expect("the notched bar breaks");
    let ep_w = at_time(&with, "outside_ep", t_w);
    let (t_n, ep_n) = match without.summary.first_fracture_time_s {
        Some(t) => (t, at_time(&without, "outside_ep", t)),
        None => (f64::INFINITY, *without.column("outside_ep").last().unwrap()),
    };
    println!("model2 with defect: breaks at {:.2} us with outside_ep {ep_w:.3}", t_w * 1e6);
    println!("model2 without defect: breaks at {:.2} us (inf = not within the run) with outside_ep {ep_n:.3}; cut at {:?}", t_n * 1e6, without.summary.first_fracture_at);
    assert!(t_n > t_w && ep_n > ep_w);
}

#[test]
fn same_seed_same_fracture() {
    let sets = ["model=\"model6\"", "time.end=\"14 us\""];
    let (ra, rb) = (run_bar("seed-a", &sets), run_bar("seed-b", &sets));
    let (a, b) = (&ra.summary, &rb.summary);
    assert!(a.first_fracture_time_s.is_some());
    assert_eq!(a.first_fracture_time_s, b.first_fracture_time_s);
    assert_eq!(a.first_fracture_at, b.first_fracture_at);
    assert_eq!((a.fragments, a.failed_particles), (b.fragments, b.failed_particles));
    assert_eq!(ra.rows, rb.rows, "the whole series, bit for bit");
    // First fracture is detected at the step it happens, not at output rows: a run with five times fewer
    // rows finds it at the same time (to rounding of the time sum) and place.
    let sparse = run_bar("seed-sparse", &["model=\"model6\"", "time.end=\"14 us\"", "output.interval=\"1 us\""]);
    let (t, ts) = (a.first_fracture_time_s.unwrap(), sparse.summary.first_fracture_time_s.unwrap());
    println!("first fracture {t:.9e} s (rows every 0.2 us), {ts:.9e} s (rows every 1 us); dt {:.3e} s", a.dt_s);
    assert!((t - ts).abs() <= 1e-12 * t, "{t} vs {ts}");
    assert!(a.first_fracture_resolution_s <= a.dt_s * 1.000001);
    assert_eq!(a.first_fracture_at, sparse.summary.first_fracture_at);
}

/// The shipped numerics with a faster damage law (`damage.S` = 0.03125 MPa, 1/20 of SPEC §6's): the bar
/// breaks at the defect, into two pieces, with the energy ledger still closing (F continuous across the
/// renormalisations: no pressure jumps feed a cascade), and the release wave stops the strain outside.
#[test]
fn with_the_shipped_numerics_and_a_fast_damage_law_the_bar_breaks_cleanly_at_the_defect() {
    let run = run_case("bar-5k", &["model=\"model6\"", "damage.S=\"0.03125 MPa\"", "time.end=\"36 us\""], EngineKind::Cpu, None, "shipped-fast");
    let s = &run.summary;
    println!(
        "bar-5k model6, S/20, shipped numerics: first fracture at {:?} s, at x = {:?} m; {} fragments, {} failed particles, energy residual {:.2e}",
        s.first_fracture_time_s, s.first_fracture_at, s.fragments, s.failed_particles, s.energy_residual
    );
    // Measured: 15.145 us at x = 10.875 mm, 2 fragments, 59 failed, residual 1.7e-4 (with SPEC §7's cone,
    // numerics.cone_diameter = 1: 26.27 us and 83 failed, the last links being diagonal pairs at the kernel's
    // edge; README "What the crack criterion sees").
    let t_f = s.first_fracture_time_s.expect("the bar breaks");
    assert!(!s.first_fracture_at.is_empty() && s.first_fracture_at.iter().all(|x| (x - 11e-3).abs() < 1e-3), "first cut within 1 mm of mid-length");
    assert_eq!(s.fragments, 2);
    assert!(s.failed_particles < 200, "no cascade: {} failed", s.failed_particles);
    assert!(s.energy_residual < 1e-3, "{:.2e}", s.energy_residual);
    // The strain outside the neck stops once the release from the cut has reached it: the neck's load is
    // below 10% 0.7 us after the cut (benches/neck_force.py), and the quarter-length section is 5.5 mm away,
    // 1.1 us at the bar wave speed sqrt(E / rho) = 5.1 km/s. Measured: 0.1213 3 us before the cut, 0.16376
    // 3 us after it and at the end.
    let (before, a) = (at_time(&run, "outside_ep", t_f - 3e-6), at_time(&run, "outside_ep", t_f + 3e-6));
    let b = *run.column("outside_ep").last().unwrap();
    println!("outside_ep 3 us before the first fracture, 3 us after it, at the end: {before:.5}, {a:.5}, {b:.5}");
    assert!(t_f < 30e-6 && a / before > 1.1 && (b / a - 1.0).abs() < 0.01);
}
