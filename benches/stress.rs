//! `cargo bench --bench stress`: the long cases of the numerical stability stress suite (issue 7) on
//! bar-5k (dx = 0.125 mm, model1 unless stated, cpu engine): 10x duration, CFL sweep, disorder 0.2,
//! v_end 1000 m/s; the paper's numerics (shepard), the same with the corrected kernel, the shipped ones. Prints a markdown table (figures, never asserted;
//! the cheap cases are asserted in tests/stress.rs).
//! Environment: `RINGSPH_STRESS_CASES` = comma-separated case names to run (default: all; `list` lists
//! them), `RINGSPH_STRESS_ENGINE` = `cpu` (default) or `gpu`.

use ringsph::config::Config;
use ringsph::engine::EngineKind;
use ringsph::run::{run, RunOptions};

/// The paper's numerics (shepard, no stabilisation).
const SHEPARD: &[&str] = &["numerics.preset=paper"];
/// The paper's numerics with the corrected kernel.
const CORRECTED: &[&str] = &["numerics.preset=paper", "kernel.mode=corrected"];
/// The shipped numerics (corrected, hourglass control, F continuous).
const DEFAULTS: &[&str] = &["numerics.preset=stabilised"];

/// `(name, overrides)`; every case adds `model=model1` first (its own `model=` wins).
fn cases() -> Vec<(String, Vec<String>)> {
    let v = |sets: &[&[&str]]| sets.concat().iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let long: &[&str] = &["time.end=\"400 us\""];
    let mut c = vec![
        ("base".to_string(), v(&[])),
        ("long-shepard".into(), v(&[SHEPARD, long])),
        ("long-corrected".into(), v(&[CORRECTED, long])),
        ("long-defaults".into(), v(&[DEFAULTS, long])),
    ];
    for cfl in ["0.9", "1.5", "1.8", "2.0"] {
        c.push((format!("cfl{cfl}-shepard"), v(&[SHEPARD, &[&format!("time.cfl={cfl}")]])));
    }
    for cfl in ["0.6", "0.9", "1.2"] {
        let set = format!("time.cfl={cfl}");
        c.push((format!("cfl{cfl}-corrected"), v(&[CORRECTED, &[&set]])));
        c.push((format!("cfl{cfl}-defaults"), v(&[DEFAULTS, &[&set]])));
    }
    for (mode, sets) in [("shepard", SHEPARD), ("corrected", CORRECTED), ("defaults", DEFAULTS)] {
        c.push((format!("disorder0.2-{mode}"), v(&[sets, &["bar.disorder=0.2"]])));
        c.push((format!("v1000-{mode}"), v(&[sets, &["bar.v_end=1000"]])));
    }
    c.push(("v1000-model6-shepard".into(), v(&[SHEPARD, &["bar.v_end=1000", "model=model6"]])));
    c.push(("v1000-model6-defaults".into(), v(&[DEFAULTS, &["bar.v_end=1000", "model=model6"]])));
    c
}

fn main() {
    let wanted: Option<Vec<String>> = std::env::var("RINGSPH_STRESS_CASES").ok().map(|s| s.split(',').map(|x| x.trim().to_string()).collect());
    let all = cases();
    if wanted.as_deref().is_some_and(|w| w == ["list"]) {
        for (n, s) in &all {
            println!("{n}: {}", s.join(" "));
        }
        return;
    }
    let engine = match std::env::var("RINGSPH_STRESS_ENGINE").as_deref() {
        Ok("gpu") => EngineKind::Gpu,
        _ => EngineKind::Cpu,
    };
    println!("| case | overrides (bar-5k, model1) | status | steps | t end [us] | energy residual | diverged: quantity / particle / step | wall [s] |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, sets) in all.iter().filter(|(n, _)| wanted.as_ref().is_none_or(|w| w.contains(n))) {
        let mut overrides = vec!["model=model1".to_string()];
        overrides.extend(sets.iter().cloned());
        let cfg = match Config::shipped("bar-5k", &overrides) {
            Ok(c) => c,
            Err(e) => {
                println!("| {name} | {} | config error: {e} | | | | | |", sets.join(" "));
                continue;
            }
        };
        let out = std::env::temp_dir().join(format!("ringsph-stress-bench-{}-{name}", std::process::id()));
        let opts = RunOptions { engine, out: out.clone(), steps: None, quiet: true };
        match run(&cfg, &opts) {
            Ok(s) => {
                let div = match (&s.diverged_quantity, s.diverged_particle, s.diverged_step) {
                    (Some(q), Some(p), Some(k)) => format!("{q} / {p} / {k}"),
                    _ => "-".into(),
                };
                println!(
                    "| {name} | {} | {} | {} | {:.2} | {:.2e} | {div} | {:.0} |",
                    sets.join(" "),
                    s.status,
                    s.steps,
                    s.end_time_s * 1e6,
                    s.energy_residual,
                    s.wall_s
                );
            }
            Err(e) => println!("| {name} | {} | error: {e} | | | | | |", sets.join(" ")),
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}
