//! Necking that is the physics, not the method's (issue 7, SPEC §9, §12): the notched bar-5k without a
//! failure model (model1, Al 6061-O) must keep carrying its load with the shipped numerics. One bar-5k run to
//! 40 us (~40 s on 2 cores).

mod common;

use common::run_case;
use ringsph::engine::EngineKind;

#[test]
fn without_a_failure_model_the_bar_necks_but_does_not_come_apart() {
    let run = run_case("bar-5k", &["model=model1", "material.preset=al6061-o", "time.end=\"40 us\""], EngineKind::Cpu, None, "model1");
    let s = &run.summary;
    let (t, force, outside, neck) = (run.column("t_s"), run.column("end_force_N"), run.column("outside_ep"), run.column("neck_ep"));
    let (zmax, zmean) = (run.column("zero_energy_max"), run.column("zero_energy_mean"));
    let n = t.len();
    let peak_k = (0..n).max_by(|&a, &b| force[a].total_cmp(&force[b])).unwrap();
    let peak = force[peak_k];
    let low = force[peak_k..].iter().copied().fold(f64::INFINITY, f64::min);
    // outside_ep 5 us before the end.
    let k35 = t.iter().position(|&x| x >= t[n - 1] - 5e-6).unwrap();
    println!(
        "bar-5k model1: end force peak {peak:.1} N at {:.1} us, lowest after it {low:.1} N; outside_ep {:.4} -> {:.4} over the last 5 us; \
         neck_ep {:.3}; zero-energy content mean {:.2e}, max {:.2e}; energy residual {:.2e}; status {}",
        t[peak_k] * 1e6,
        outside[k35],
        outside[n - 1],
        neck[n - 1],
        zmean[n - 1],
        zmax.iter().copied().fold(0.0, f64::max),
        s.energy_residual,
        s.status
    );
    assert_eq!(s.status, "completed");
    assert!((t[n - 1] - 40e-6).abs() < 1e-9);
    assert!(s.first_fracture_time_s.is_none() && s.fragments == 1 && s.failed_particles == 0);
    // SPEC §9: the end force stays within 10% of its own peak from the peak to 40 us (with the paper's
    // numerics, shepard without stabilisation, it falls from 60 N to -5 N by 30 us: the neck runs away).
    assert!(low > 0.9 * peak, "end force fell to {low:.1} N from a peak of {peak:.1} N");
    // The strain at a quarter of the length is still rising at 40 us (the release wave of a separated neck
    // would have stopped it): by more than 5% over the last 5 us (nominal rate 1e4 1/s: ~0.05 in 5 us).
    assert!(outside[n - 1] > 1.05 * outside[k35], "outside_ep {:.4} -> {:.4}", outside[k35], outside[n - 1]);
    // The neck is a neck: it runs ahead of the outside strain.
    assert!(neck[n - 1] > 1.2 * outside[n - 1]);
    // Every stabilisation the defaults switch on is in the ledger: the residual stays a health figure.
    assert!(s.energy_residual < 1e-3, "energy residual {:.2e}", s.energy_residual);
    // The zero-energy content (the pairs' deviation from their particles' linear fields) stays small: with
    // the paper's numerics it grows to a mean of 0.31 and a max of 11.8 by 40 us.
    assert!(zmax.iter().all(|&z| z < 0.05), "zero-energy content up to {:.3}", zmax.iter().copied().fold(0.0, f64::max));
}
