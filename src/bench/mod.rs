//! Throughput figures (printed, never asserted): particle-steps/s, pair-interactions/s, time per pass and
//! peak resident memory, for one engine on one case.

use std::fmt::Write;
use std::sync::Arc;
use std::time::Instant;

use crate::config::Config;
use crate::engine::{EngineKind, Pass, STEP_PASSES};
use crate::run::{make_engine, speed_and_dilatation};

/// Peak resident set size of this process [bytes] (Linux `VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

pub fn throughput(cfg: &Config, kind: EngineKind, steps: u64) -> Result<String, String> {
    let t0 = Instant::now();
    let scene = Arc::new(cfg.build_scene());
    let setup = t0.elapsed().as_secs_f64();
    let mut engine = make_engine(kind, scene.clone(), false);
    let st = engine.observe();
    let (v_max, j_max) = speed_and_dilatation(&st);
    engine.set_dt(scene.stable_dt(v_max, j_max));
    drop(st);
    engine.advance(2)?; // warm-up (pipelines, caches)
    engine.finish();
    let t = Instant::now();
    engine.advance(steps)?;
    engine.finish();
    let wall = t.elapsed().as_secs_f64();
    let (n, pairs) = (scene.len() as f64, scene.pairs.len() as f64);
    let mut out = String::new();
    let _ = writeln!(out, "case {}  engine {}  adapter {}", cfg.case, engine.name(), engine.adapter());
    let _ = writeln!(out, "particles {}  pairs {}  (setup {:.2} s)", scene.len(), scene.pairs.len(), setup);
    let _ = writeln!(out, "{steps} steps in {wall:.3} s: {:.3e} particle-steps/s, {:.3e} pair-interactions/s", n * steps as f64 / wall, pairs * steps as f64 / wall);
    let reps = (steps / 4).max(1);
    let _ = writeln!(out, "time per pass ({reps} repetitions each):");
    for pass in [Pass::Kernel].into_iter().chain(STEP_PASSES) {
        let t = Instant::now();
        for _ in 0..reps {
            engine.run_pass(pass);
        }
        engine.finish();
        let _ = writeln!(out, "  {:<12} {:9.3} ms", format!("{pass:?}"), 1e3 * t.elapsed().as_secs_f64() / reps as f64);
    }
    if let Some(b) = peak_rss() {
        let _ = writeln!(out, "peak resident memory {:.0} MB", b as f64 / 1e6);
    }
    Ok(out)
}
