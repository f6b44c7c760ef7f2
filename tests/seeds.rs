//! `damage.seed` drives the random initial damage (model6): the same seed reproduces a run bit for bit,
//! another seed changes it.

mod common;

use ringsph::engine::EngineKind;

fn run(seed: u64, tag: &str) -> common::RunOutput {
    let seed = format!("damage.seed={seed}");
    let sets = ["bar.length=\"3 mm\"", "bar.defect=false", "output.interval=\"0.01 us\"", &seed];
    common::run_case("bar-5k", &sets, EngineKind::Cpu, Some(40), tag)
}

#[test]
fn the_seed_changes_the_run_and_the_same_seed_reproduces_it() {
    let (a, again, b) = (run(1, "seed1"), run(1, "seed1-again"), run(2, "seed2"));
    assert!(a.rows.len() > 10, "{} rows", a.rows.len());
    assert_eq!(a.rows, again.rows, "the same seed reproduces the series");
    let changed: Vec<(String, f64)> = common::series_differences(&b, &a).into_iter().filter(|(_, d)| *d > 1e-9).collect();
    println!("seed 1 vs 2, columns that differ: {changed:?}");
    assert!(changed.iter().any(|(n, _)| n == "internal_J"), "another seed should change the run: {changed:?}");
}
