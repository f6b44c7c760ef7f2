//! `ringsph-gpu`: run a case, benchmark an engine on one, calibrate the ring circuit, compare runs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::parser::ValueSource;
use clap::{CommandFactory, FromArgMatches, ValueEnum};

mod args;
use args::{BenchMode, CaseArgs, Cli, Command, EngineArg, EnsembleArgs};
use ringsph::config::{Config, ConfigError};
use ringsph::engine::EngineKind;
use ringsph::run::{checkpoint, run_with, Restart, RunOptions};

fn load(case: &CaseArgs, extra: &[String]) -> Result<Config, ConfigError> {
    let mut sets = case.set.clone();
    sets.extend_from_slice(extra);
    match (&case.case, &case.config) {
        (Some(name), _) => Config::shipped(name, &sets),
        (None, Some(p)) => Config::load(p, &sets),
        (None, None) => Err(ConfigError("give a case: --case NAME or --config FILE".into())),
    }
}

fn utc_stamp() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string().replace(['-', ':'], "")
}

/// glibc's malloc raises its mmap threshold each time a large block is freed (up to 32 MiB), after which
/// arrays of a few MB come from the heap and their pages stay with the process when freed: the host copies
/// of a state (~270 B a particle, a dozen arrays of 3-26 MB at 366k) then stack up in the resident set.
/// A fixed threshold of 1 MiB keeps every such array in its own mapping, returned to the OS when freed
/// (bar-366k on lavapipe, `--steps 3`: peak 610 -> 583 MB).
fn fix_malloc_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; called before any thread is started.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

fn main() -> ExitCode {
    fix_malloc_threshold();
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let engine_given = matches.value_source("engine") == Some(ValueSource::CommandLine);
    match cli.command {
        Some(Command::Bench { mode: Some(BenchMode::Accuracy), out, quick, only, engines, bar_end, .. }) => {
            accuracy(out, quick, &only, &engines, &bar_end)
        }
        Some(Command::Bench { mode: None, case, steps, from, cases, out, engines, .. }) => {
            let sub = matches.subcommand_matches("bench");
            let given = |id: &str| sub.and_then(|m| m.value_source(id)) == Some(ValueSource::CommandLine);
            throughput(&case, steps, from.as_deref(), &cases, out, if given("engines") { engines } else { vec![case.engine] })
        }
        Some(Command::Calibrate { case, config, set, free, write, start_from_case }) => {
            let prepare = |t: &mut toml::Table| {
                if !start_from_case {
                    ringsph::calibrate::from_circuit_start(t)
                }
            };
            let cfg = match Config::load_prepared(config.as_deref(), &case, &set, prepare) {
                Ok(c) => c,
                Err(e) => return config_error(e),
            };
            let command = std::iter::once("ringsph-gpu".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
            match ringsph::calibrate::calibrate(&cfg, &free, &ringsph::calibrate::TARGETS).and_then(|cal| {
                let report = ringsph::calibrate::report(&cal, &command)?;
                println!("{report}");
                if let Some(dir) = &write {
                    for name in ringsph::calibrate::WRITTEN_CASES {
                        let path = dir.join(format!("{name}.toml"));
                        ringsph::calibrate::write_block(&path, &cal, &command)?;
                        println!("wrote {}", path.display());
                    }
                }
                Ok(())
            }) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) if e.starts_with("calibrate: ") => config_error(ConfigError(e)),
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(Command::Compare { runs, out, labels }) => {
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("compare-{}", utc_stamp())));
            match ringsph::compare::compare(&runs, &labels, &out) {
                Ok((_, table)) => {
                    print!("{table}");
                    println!("wrote {} and {}", out.join("compare.png").display(), out.join("compare.json").display());
                    ExitCode::SUCCESS
                }
                Err(ringsph::compare::Error::Refused(e)) => config_error(ConfigError(format!("compare: {e}"))),
                Err(ringsph::compare::Error::Io(e)) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(Command::Sweep { case, ensemble, emit_slurm, out, end_time, steps, seeds_per_task }) => {
            emit(&case, &ensemble, &emit_slurm, out, end_time, steps, seeds_per_task)
        }
        Some(Command::Merge { dirs, out, by }) => match ringsph::ensemble::merge(&dirs, &by, &out) {
            Ok(o) => {
                print!("{}", ringsph::ensemble::table(&o));
                println!("  outputs in {}", out.display());
                ExitCode::SUCCESS
            }
            Err(e) => ensemble_error(e),
        },
        None => {
            if cli.steps == Some(0) {
                return config_error(ConfigError("--steps = 0: must be positive".into()));
            }
            if cli.ensemble.cases.len() + cli.ensemble.seeds.iter().len() + cli.ensemble.sweep.iter().len() > 0 {
                let plan = match plan(&cli.case, &cli.ensemble, &cli.end_time, cli.out.clone()) {
                    Ok(p) => p,
                    Err(e) => return config_error(e),
                };
                return match ringsph::ensemble::run(&plan, cli.case.engine.into(), cli.steps, cli.quiet) {
                    Ok(o) => {
                        print!("{}", ringsph::ensemble::table(&o));
                        println!("  outputs in {}", plan.out.display());
                        if o.diverged { ExitCode::from(3) } else { ExitCode::SUCCESS }
                    }
                    Err(e) => ensemble_error(e),
                };
            }
            let every = match cli.checkpoint_every.as_deref().map(|t| (t, ringsph::config::units::Dim::Time.parse(t))) {
                None => None,
                Some((_, Ok(t))) if t > 0.0 => Some(t),
                Some((t, Ok(_))) => return config_error(ConfigError(format!("--checkpoint-every {t}: must be positive"))),
                Some((_, Err(e))) => return config_error(ConfigError(format!("--checkpoint-every: {e}"))),
            };
            let (cfg, out, from) = match &cli.resume {
                Some(dir) => match resume(&cli.case, dir) {
                    Ok((cfg, ck)) => (cfg, dir.clone(), Some(ck)),
                    Err(e) => return config_error(e),
                },
                None => {
                    let extra: Vec<String> = cli.end_time.iter().map(|t| format!("time.end={t}")).collect();
                    let cfg = match load(&cli.case, &extra) {
                        Ok(c) => c,
                        Err(e) => return config_error(e),
                    };
                    let out = cli.out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-{}", cfg.case, utc_stamp())));
                    (cfg, out, None)
                }
            };
            let engine = match &from {
                Some(ck) if !engine_given => ck.engine(),
                _ => cli.case.engine.into(),
            };
            let opts = RunOptions { engine, out: out.clone(), steps: cli.steps, quiet: cli.quiet };
            match run_with(&cfg, &opts, Restart { every, from }) {
                Ok(s) => {
                    println!(
                        "{}: {} after {} steps ({:.3} us) on {} [{}]; {:.3e} particle-steps/s; energy residual {:.2e}; fragments {}, failed particles {}, first fracture {}",
                        s.case,
                        s.status,
                        s.steps,
                        s.end_time_s * 1e6,
                        s.engine,
                        s.adapter,
                        s.particle_steps_per_s,
                        s.energy_residual,
                        s.fragments,
                        s.failed_particles,
                        s.first_fracture_time_s.map_or("none".to_string(), |t| format!("{:.3} us", t * 1e6)),
                    );
                    if let Some(m) = &s.message {
                        println!("  {m}");
                    }
                    println!("  outputs in {}", out.display());
                    if s.status == "diverged" { ExitCode::from(3) } else { ExitCode::SUCCESS }
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

fn throughput(case: &CaseArgs, steps: u64, from: Option<&str>, cases: &[String], out: Option<PathBuf>, engines: Vec<EngineArg>) -> ExitCode {
    if steps == 0 {
        return config_error(ConfigError("--steps = 0: must be positive".into()));
    }
    let from = match from.map(|t| ringsph::config::units::Dim::Time.parse(t)) {
        None => 0.0,
        Some(Ok(t)) if t >= 0.0 => t,
        Some(Ok(t)) => return config_error(ConfigError(format!("--from = {t:e} s: must not be negative"))),
        Some(Err(e)) => return config_error(ConfigError(format!("--from: {e}"))),
    };
    let cfgs = match (&case.case, &case.config) {
        (None, None) => cases.iter().map(|name| Config::shipped(name, &case.set)).collect::<Result<Vec<_>, _>>(),
        _ => load(case, &[]).map(|c| vec![c]),
    };
    let cfgs = match cfgs {
        Ok(c) => c,
        Err(e) => return config_error(e),
    };
    let command = std::iter::once("ringsph-gpu".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("bench-{}", utc_stamp())));
    let engines: Vec<EngineKind> = engines.into_iter().map(Into::into).collect();
    match ringsph::bench::bench(&cfgs, &engines, steps, from, &out, &command) {
        Ok(_) => {
            println!("wrote {}", out.join("bench.json").display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn accuracy(out: Option<PathBuf>, quick: bool, only: &[String], engines: &[EngineArg], bar_end: &str) -> ExitCode {
    use ringsph::accuracy::{bench, Case, Options};
    if engines.iter().any(|e| matches!(e, EngineArg::Auto)) {
        return config_error(ConfigError("bench accuracy --engines auto: name the engines, cpu or gpu".into()));
    }
    let cases = match only.iter().map(|c| Case::parse(c)).collect::<Result<Vec<_>, _>>() {
        Ok(c) => c,
        Err(e) => return config_error(ConfigError(e)),
    };
    let bar_end = match ringsph::config::units::Dim::Time.parse(bar_end) {
        Ok(t) if t > 0.0 => t,
        Ok(_) => return config_error(ConfigError(format!("--bar-end {bar_end}: must be positive"))),
        Err(e) => return config_error(ConfigError(format!("--bar-end: {e}"))),
    };
    let command = std::iter::once("ringsph-gpu".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("accuracy-{}", utc_stamp())));
    let opts = Options { out: out.clone(), quick, cases, engines: engines.iter().map(|&e| e.into()).collect(), bar_end, command };
    match bench(&opts) {
        Ok((_, table)) => {
            println!("{table}");
            println!("outputs in {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The case and checkpoint of `--resume DIR`: the case is DIR/config.toml (or `case` where it names one,
/// which must then be the same case), and the checkpoint must be of it.
fn resume(case: &CaseArgs, dir: &std::path::Path) -> Result<(Config, checkpoint::Checkpoint), ConfigError> {
    checkpoint::path(dir).map_err(ConfigError)?;
    let cfg = match (&case.case, &case.config) {
        (None, None) => Config::load(&dir.join("config.toml"), &case.set)?,
        _ => load(case, &[])?,
    };
    let ck = checkpoint::read(dir, &cfg.to_toml()).map_err(ConfigError)?;
    Ok((cfg, ck))
}

/// The plan of an ensemble or sweep (`--seeds`, `--cases`, `--sweep`), every run's case validated.
fn plan(case: &CaseArgs, ens: &EnsembleArgs, end_time: &Option<String>, out: Option<PathBuf>) -> Result<ringsph::ensemble::Plan, ConfigError> {
    use ringsph::ensemble::{seeds, sweep::Sweep, Plan, Spec};
    let spec = Spec {
        cases: ens.cases.clone(),
        seeds: ens.seeds.as_deref().map(seeds::parse).transpose().map_err(ConfigError)?,
        sweep: ens.sweep.as_deref().map(Sweep::parse).transpose().map_err(ConfigError)?,
    };
    let kind = if spec.cases.is_empty() && spec.sweep.is_none() { "ensemble" } else { "sweep" };
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{kind}-{}", utc_stamp())));
    let end: Vec<String> = end_time.iter().map(|t| format!("time.end={t}")).collect();
    Plan::new(&spec, &out, |name, more| {
        let extra = [end.clone(), more.to_vec()].concat();
        match name {
            Some(n) => Config::shipped(n, &[case.set.clone(), extra].concat()),
            None => load(case, &extra),
        }
    })
}

/// `sweep --emit-slurm FILE`.
fn emit(case: &CaseArgs, ens: &EnsembleArgs, file: &std::path::Path, out: Option<PathBuf>, end_time: Option<String>, steps: Option<u64>, per_task: usize) -> ExitCode {
    if per_task == 0 || steps == Some(0) {
        let what = if per_task == 0 { "--seeds-per-task 0" } else { "--steps 0" };
        return config_error(ConfigError(format!("{what}: must be positive")));
    }
    let plan = match plan(case, ens, &end_time, out) {
        Ok(p) => p,
        Err(e) => return config_error(e),
    };
    let mut common: Vec<String> = Vec::new();
    let mut add = |k: &str, v: String| common.extend([k.to_string(), v]);
    match (&case.case, &case.config) {
        _ if !ens.cases.is_empty() => {}
        (Some(n), _) => add("--case", n.clone()),
        (None, Some(p)) => add("--config", p.display().to_string()),
        (None, None) => {}
    }
    case.set.iter().for_each(|s| add("--set", s.clone()));
    add("--engine", case.engine.to_possible_value().expect("engine name").get_name().to_string());
    end_time.into_iter().for_each(|t| add("--end-time", t));
    steps.into_iter().for_each(|n| add("--steps", n.to_string()));
    let command = std::iter::once("ringsph-gpu".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
    match ringsph::ensemble::slurm::emit(&plan, &common, per_task, file, &command) {
        Ok((tasks, merge)) => {
            println!("wrote {}: {tasks} array tasks into {}\n  submit: sbatch {}\n  then:   {merge}", file.display(), plan.out.display(), file.display());
            ExitCode::SUCCESS
        }
        Err(e) => ensemble_error(e),
    }
}

fn ensemble_error(e: ringsph::ensemble::Error) -> ExitCode {
    match e {
        ringsph::ensemble::Error::Refused(m) => config_error(ConfigError(m)),
        ringsph::ensemble::Error::Io(m) => {
            eprintln!("error: {m}");
            ExitCode::FAILURE
        }
    }
}

fn config_error(e: ConfigError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}
