//! `cargo bench --bench batch`: the wall time of N seeds batched in one scene ([`run_batch`]) against N single
//! runs of the same seeds on the same engine (figures printed, never asserted), and how many realisations
//! of the coarse and the full ring fit the adapter's storage-binding limit. Environment:
//! `RINGSPH_BENCH_CASE` (default 5kv), `RINGSPH_BENCH_SEEDS` (8), `RINGSPH_BENCH_DX` ("0.5 mm"),
//! `RINGSPH_BENCH_END` ("10 us"), `RINGSPH_BENCH_ENGINE` (gpu).

use std::path::PathBuf;
use std::time::Instant;

use ringsph::bench::hardware::process_cpu_seconds;
use ringsph::config::Config;
use ringsph::engine::gpu::fracture::cone_table;
use ringsph::engine::gpu::layout::{KERN_ROWS, MAX_BODIES};
use ringsph::engine::EngineKind;
use ringsph::run::batch::{run_batch, BatchOptions};
use ringsph::run::{run, RunOptions};

fn env(name: &str, default: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| default.into())
}

/// The largest storage binding of one realisation [bytes] (as the gpu engine checks them: the pair
/// neighbours, 4 bytes a pair; the kernel rows, `KERN_ROWS` vec4 a particle; the fracture cone table).
fn binding_bytes(cfg: &Config) -> Result<(usize, usize, u64), String> {
    let s = cfg.build_scene();
    let cone = cone_table(&s)?.len() as u64 * 4;
    Ok((s.len(), s.pairs.len(), (s.pairs.len() as u64 * 4).max(s.len() as u64 * KERN_ROWS as u64 * 16).max(cone)))
}

fn main() -> Result<(), String> {
    let case = env("RINGSPH_BENCH_CASE", "5kv");
    let seeds: u64 = env("RINGSPH_BENCH_SEEDS", "8").parse().map_err(|e| format!("RINGSPH_BENCH_SEEDS: {e}"))?;
    let dx = env("RINGSPH_BENCH_DX", "0.5 mm");
    let end = env("RINGSPH_BENCH_END", "10 us");
    let engine = match env("RINGSPH_BENCH_ENGINE", "gpu").as_str() {
        "cpu" => EngineKind::Cpu,
        "gpu" => EngineKind::Gpu,
        other => return Err(format!("RINGSPH_BENCH_ENGINE = {other:?}: expected cpu or gpu")),
    };
    let cfgs: Vec<Config> = (1..=seeds)
        .map(|s| Config::shipped(&case, &[format!("ring.dx=\"{dx}\""), format!("time.end=\"{end}\""), format!("damage.seed={s}")]))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let root = std::env::temp_dir().join(format!("ringsph-bench-batch-{}", std::process::id()));
    let outs: Vec<PathBuf> = (1..=seeds).map(|s| root.join(format!("batch-{s}"))).collect();
    let (t, c) = (Instant::now(), process_cpu_seconds());
    let batched = run_batch(&cfgs, &outs, &BatchOptions { engine, quiet: true, steps: None })?;
    let batch_wall = t.elapsed().as_secs_f64();
    let batch_cpu = c.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    let (t, c) = (Instant::now(), process_cpu_seconds());
    for (k, cfg) in cfgs.iter().enumerate() {
        run(cfg, &RunOptions { engine, out: root.join(format!("single-{k}")), steps: None, quiet: true })?;
    }
    let single_wall = t.elapsed().as_secs_f64();
    let single_cpu = c.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    let cpu = |x: Option<f64>| x.map_or(String::new(), |x| format!(", cpu time {x:.2} s"));
    let s = &batched[0];
    println!("{case}, ring.dx = {dx}, to {end}: {} particles a seed, {} steps; engine {} on {}", s.particles, s.steps, s.engine, s.adapter);
    println!("  batch of {seeds}: {batch_wall:.2} s ({:.3} s a seed){}", batch_wall / seeds as f64, cpu(batch_cpu));
    println!("  {seeds} single runs: {single_wall:.2} s ({:.3} s a seed){}", single_wall / seeds as f64, cpu(single_cpu));
    println!("  speed-up {:.2}x", single_wall / batch_wall);
    let _ = std::fs::remove_dir_all(&root);
    // What fits one scene: the 128 MiB binding of lavapipe (and the loading pass's MAX_BODIES).
    let limit: u64 = 128 << 20;
    for (name, dx) in [("coarse", "0.5 mm"), ("full", "0.125 mm")] {
        let (n, pairs, bytes) = binding_bytes(&Config::shipped(&case, &[format!("ring.dx=\"{dx}\"")]).map_err(|e| e.to_string())?)?;
        println!(
            "  {name} ring (dx {dx}): {n} particles, {pairs} pairs, largest binding {:.2} MiB a ring: {} rings fit 128 MiB (the loading pass takes {MAX_BODIES})",
            bytes as f64 / (1 << 20) as f64,
            limit / bytes
        );
    }
    Ok(())
}
