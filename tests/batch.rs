//! Batched realisations (README "Ensembles and sweeps", "Batched on the gpu engine"): N seeds run as one
//! scene give, seed by seed, the outputs of N single runs on the same engine: bit for bit on the cpu engine
//! (which checks the batching itself), the same fragments and first fracture and the series to f32
//! round-off on the gpu engine. Tiny scenes (a 388-particle ring, a 768-particle bar), about a second a run.

mod common;

use std::path::{Path, PathBuf};

use ringsph::config::Config;
use ringsph::engine::EngineKind;
use ringsph::output::Summary;
use ringsph::run::batch::{run_batch, BatchOptions};
use ringsph::run::{run, RunOptions};

/// A coarse 5 kV ring with a damage law fast enough that particles fail and the ring is cut by ~7 us.
const RING: [&str; 7] = [
    "ring.dx=\"0.5 mm\"",
    "time.end=\"12 us\"",
    "output.interval=\"1 us\"",
    "damage.S=\"0.02 MPa\"",
    "damage.ep_threshold=0",
    "damage.weibull_mean=0.1",
    "damage.weibull_sd=0.1",
];

/// A 3 mm notched bar (768 particles) whose particles fail from step ~270 on (tests/restart.rs).
const BAR: [&str; 4] = ["bar.length=\"3 mm\"", "damage.S=\"0.002 MPa\"", "time.end=\"4 us\"", "output.interval=\"0.2 us\""];

fn configs(case: &str, sets: &[&str], seeds: &[u64]) -> Vec<Config> {
    seeds
        .iter()
        .map(|s| {
            let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            all.push(format!("damage.seed={s}"));
            Config::shipped(case, &all).unwrap()
        })
        .collect()
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

fn rows(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = read(dir, "series.csv");
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect())
}

/// A summary as JSON without its wall-time fields.
fn but_wall(s: &Summary) -> serde_json::Value {
    let mut v = serde_json::to_value(s).unwrap();
    let m = v.as_object_mut().unwrap();
    m.remove("wall_s");
    m.remove("particle_steps_per_s");
    v
}

/// Runs `cfgs` batched into `root/batch-k` and singly into `root/single-k`; returns both summaries.
fn batch_and_singles(cfgs: &[Config], engine: EngineKind, root: &Path) -> (Vec<Summary>, Vec<Summary>, Vec<(PathBuf, PathBuf)>) {
    let dirs: Vec<(PathBuf, PathBuf)> = (0..cfgs.len()).map(|k| (root.join(format!("batch-{k}")), root.join(format!("single-{k}")))).collect();
    let outs: Vec<PathBuf> = dirs.iter().map(|d| d.0.clone()).collect();
    let t = std::time::Instant::now();
    let batched = run_batch(cfgs, &outs, &BatchOptions { engine, quiet: true, steps: None }).unwrap();
    println!("batch of {}: {:.2} s", cfgs.len(), t.elapsed().as_secs_f64());
    let t = std::time::Instant::now();
    let singles = cfgs
        .iter()
        .zip(&dirs)
        .map(|(c, d)| run(c, &RunOptions { engine, out: d.1.clone(), steps: None, quiet: true }).unwrap())
        .collect();
    println!("{} single runs: {:.2} s", cfgs.len(), t.elapsed().as_secs_f64());
    (batched, singles, dirs)
}

/// The cpu engine on a batched scene gives each realisation's single run bit for bit: every output file
/// (summary but wall time, series, failures, first failure, profile, ep bins), and the realisations differ.
fn cpu_bit_identical(case: &str, sets: &[&str], seeds: &[u64], files: &[&str]) {
    let root = common::scratch(&format!("batch-cpu-{case}"));
    let cfgs = configs(case, sets, seeds);
    let (batched, singles, dirs) = batch_and_singles(&cfgs, EngineKind::Cpu, &root);
    for (k, ((b, s), (db, ds))) in batched.iter().zip(&singles).zip(&dirs).enumerate() {
        println!("  seed {}: {} fragments, {} failed, first fracture {:?}", seeds[k], b.fragments, b.failed_particles, b.first_fracture_time_s);
        assert_eq!(but_wall(b), but_wall(s), "seed {}: summaries differ", seeds[k]);
        for f in files {
            assert_eq!(read(db, f), read(ds, f), "seed {}: {f} differs", seeds[k]);
        }
    }
    // Something failed, and the seeds give different runs (so equality above is not trivial).
    assert!(singles.iter().all(|s| s.failed_particles > 0 && s.first_fracture_time_s.is_some()));
    assert_ne!(read(&dirs[0].1, "series.csv"), read(&dirs[1].1, "series.csv"));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn cpu_ring_batch_equals_single_runs_bit_for_bit() {
    let files = ["series.csv", "failures.csv", "first_failure.csv", "profile.csv", "ep_bins.csv"];
    cpu_bit_identical("5kv", &RING, &[1, 2, 3], &files);
}

#[test]
fn cpu_bar_batch_equals_single_runs_bit_for_bit() {
    cpu_bit_identical("bar-5k", &BAR, &[1, 2], &["series.csv", "failures.csv", "first_failure.csv", "profile.csv"]);
}

#[test]
fn gpu_ring_batch_equals_single_runs_to_f32_round_off() {
    let cfgs = configs("5kv", &RING, &[1, 2, 3]);
    let probe = std::sync::Arc::new(cfgs[0].build_scene());
    if common::gpu_engine(&probe).is_none() {
        return;
    }
    let root = common::scratch("batch-gpu-ring");
    let (batched, singles, dirs) = batch_and_singles(&cfgs, EngineKind::Gpu, &root);
    for (k, ((b, s), (db, ds))) in batched.iter().zip(&singles).zip(&dirs).enumerate() {
        assert_eq!(b.engine, "gpu");
        println!("  seed {k}: {} / {} fragments, first fracture {:?} / {:?}", b.fragments, s.fragments, b.first_fracture_time_s, s.first_fracture_time_s);
        assert_eq!(b.fragments, s.fragments);
        assert_eq!(b.first_fracture_time_s, s.first_fracture_time_s);
        assert_eq!(b.first_fracture_at, s.first_fracture_at);
        assert_eq!(b.steps, s.steps);
        let ((hb, rb), (hs, rs)) = (rows(db), rows(ds));
        assert_eq!(hb, hs);
        assert_eq!(rb.len(), rs.len());
        let mut largest = 0.0f64;
        for (c, name) in hb.iter().enumerate() {
            let scale = rs.iter().map(|r| r[c].abs()).fold(0.0, f64::max).max(1e-30);
            let diff = rb.iter().zip(&rs).map(|(x, y)| (x[c] - y[c]).abs()).fold(0.0, f64::max);
            let tol = if name == "energy_residual" { 1e-5 * scale.max(1.0) } else { 1e-4 * scale };
            assert!(diff <= tol, "seed {k}, {name}: batch differs from the single run by {diff:e} of {scale:e}");
            largest = largest.max(diff / scale);
        }
        println!("  seed {k}: largest relative series difference {largest:.2e}");
    }
    assert!(singles.iter().all(|s| s.failed_particles > 0 && s.first_fracture_time_s.is_some()));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn configs_that_cannot_share_a_scene_are_refused() {
    let root = common::scratch("batch-refused");
    let mut cfgs = configs("5kv", &RING, &[1, 2]);
    let outs = vec![root.join("a"), root.join("b")];
    let opts = BatchOptions { engine: EngineKind::Cpu, quiet: true, steps: None };
    let refused = |cfgs: &[Config], outs: &[PathBuf]| run_batch(cfgs, outs, &opts).unwrap_err();
    assert!(refused(&cfgs, &outs[..1]).contains("2 configs but 1 output directories"));
    assert!(refused(&[], &[]).contains("no configs"));
    cfgs[1] = configs("6kv", &RING, &[2]).remove(0);
    assert!(refused(&cfgs, &outs).contains("differs from scene 0 (5kv) in loading"), "{}", refused(&cfgs, &outs));
    let mut sets = RING.to_vec();
    sets.push("time.dt_update_every=10");
    cfgs[1] = configs("5kv", &sets, &[2]).remove(0);
    assert!(refused(&cfgs, &outs).contains("time.dt_update_every = 10"));
    assert!(!root.exists(), "nothing written for a refused batch");
}
