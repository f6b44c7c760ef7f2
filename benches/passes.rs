//! `cargo bench --bench passes`: the cpu engine's per-pass cost on a yielded state, as process CPU time
//! (steadier than wall time on a shared machine: another tenant's load shows little in it), and a hash of
//! `u` and `v` at the end to tell a bit-identical change from one that moves results. Figures are printed,
//! never asserted.
//!
//! The case is advanced untimed to `RINGSPH_BENCH_STEPS` steps once and the state saved under
//! `target/bench-state/` (a postcard `State`), so that later runs, and builds to compare, start from the
//! same state; then `RINGSPH_BENCH_REPS` steps are run pass by pass, each pass timed alone. Environment:
//! `RINGSPH_BENCH_CASE` (default 7kv), `RINGSPH_BENCH_STEPS` (2158: 10 us of 7kv, where the ring has
//! yielded), `RINGSPH_BENCH_REPS` (100); the thread count is rayon's (`RAYON_NUM_THREADS`). Compare
//! builds by interleaving their runs, e.g. `RAYON_NUM_THREADS=1 taskset -c 1 target/release/deps/passes-*`.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use ringsph::bench::hardware::process_cpu_seconds;
use ringsph::config::Config;
use ringsph::engine::cpu::CpuEngine;
use ringsph::engine::{Engine, State, STEP_PASSES};

fn env(name: &str, default: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| default.into())
}

/// Process CPU time, or wall time where it is not read.
fn cpu_seconds() -> f64 {
    use std::sync::OnceLock;
    static START: OnceLock<Instant> = OnceLock::new();
    process_cpu_seconds().unwrap_or_else(|| START.get_or_init(Instant::now).elapsed().as_secs_f64())
}

fn main() -> Result<(), String> {
    let case = env("RINGSPH_BENCH_CASE", "7kv");
    let steps: u64 = env("RINGSPH_BENCH_STEPS", "2158").parse().map_err(|e| format!("RINGSPH_BENCH_STEPS: {e}"))?;
    let reps: usize = env("RINGSPH_BENCH_REPS", "100").parse().map_err(|e| format!("RINGSPH_BENCH_REPS: {e}"))?;
    let cfg = Config::load_prepared(None, &case, &[], |_| {}).map_err(|e| e.to_string())?;
    let scene = Arc::new(cfg.build_scene());
    let mut engine = CpuEngine::new(scene.clone());
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-state");
    let path = dir.join(format!("{case}-{steps}.postcard"));
    let state: State = match std::fs::read(&path) {
        Ok(bytes) => postcard::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))?,
        Err(_) => {
            eprintln!("advancing {case} {steps} steps untimed (once; saved to {})", path.display());
            // The run's first dt: a scene at rest, J = 1 (as `run` forms it from the first observation).
            engine.set_dt(scene.stable_dt(0.0, 1.0));
            engine.advance(steps)?;
            let st = engine.snapshot();
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            std::fs::write(&path, postcard::to_allocvec(&st).map_err(|e| e.to_string())?).map_err(|e| format!("{}: {e}", path.display()))?;
            st
        }
    };
    let baseline = std::env::var_os("RINGSPH_BENCH_BASELINE").is_some_and(|v| v == "1");
    ringsph::engine::cpu::use_baseline_simd(baseline);
    engine.load(&state);
    engine.set_dt(state.dt);
    let mut per_pass = vec![0.0f64; STEP_PASSES.len()];
    let mut per_pass_wall = vec![0.0f64; STEP_PASSES.len()];
    let (cpu0, wall0) = (cpu_seconds(), Instant::now());
    for _ in 0..reps {
        for (k, &pass) in STEP_PASSES.iter().enumerate() {
            let (t, w) = (cpu_seconds(), Instant::now());
            engine.run_pass(pass);
            per_pass[k] += cpu_seconds() - t;
            per_pass_wall[k] += w.elapsed().as_secs_f64();
        }
    }
    let (cpu, wall) = (cpu_seconds() - cpu0, wall0.elapsed().as_secs_f64());
    let end = engine.snapshot();
    let hash = end.u.iter().chain(&end.v).flatten().fold(0u64, |h, x| h.rotate_left(5) ^ x.to_bits());
    let simd = if baseline { ", baseline SIMD" } else { "" };
    println!("{case}, {} particles, from step {}, {reps} steps, {} rayon threads{simd}", scene.len(), state.step, rayon::current_num_threads());
    let per_step = |x: f64| 1e3 * x / reps as f64;
    for ((pass, t), w) in STEP_PASSES.iter().zip(&per_pass).zip(&per_pass_wall) {
        println!("  {:<12} {:8.3} ms CPU per step, {:.3} ms wall", format!("{pass:?}").to_lowercase(), per_step(*t), per_step(*w));
    }
    println!("  step         {:8.3} ms CPU, {:.3} ms wall", per_step(cpu), per_step(wall));
    println!("  hash of u, v {hash:016x}");
    Ok(())
}
