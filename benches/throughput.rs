//! `cargo bench`: throughput of both engines on the 45k bar (figures printed, never asserted).
//! Environment: `RINGSPH_BENCH_CASE` (default bar-45k), `RINGSPH_BENCH_STEPS` (default 20).

use ringsph::config::Config;
use ringsph::engine::EngineKind;

fn main() {
    let case = std::env::var("RINGSPH_BENCH_CASE").unwrap_or_else(|_| "bar-45k".into());
    let steps: u64 = std::env::var("RINGSPH_BENCH_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let cfg = match Config::shipped(&case, &[]) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let mut bandwidth = ringsph::bench::Bandwidth::default();
    for (kind, name) in [(EngineKind::Cpu, "cpu"), (EngineKind::Gpu, "gpu")] {
        println!("== {name} engine ==");
        match ringsph::bench::throughput(&cfg, kind, steps, 0.0, &mut bandwidth) {
            Ok((_, report)) => println!("{report}"),
            Err(e) => println!("error: {e}"),
        }
    }
}
