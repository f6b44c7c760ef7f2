//! `ringsph-gpu`: run a case, benchmark an engine on one, calibrate the ring circuit, compare runs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use ringsph::config::{Config, ConfigError};
use ringsph::engine::EngineKind;
use ringsph::run::{checkpoint, run_with, Restart, RunOptions};

#[derive(Parser, Debug)]
#[command(name = "ringsph-gpu", version, about = "Total Lagrangian SPH for necking and fragmentation of expanding rings and bars")]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    case: CaseArgs,
    #[command(flatten)]
    ensemble: EnsembleArgs,
    /// Output directory [default: runs/<case>-<UTC time>]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated end time, overriding time.end (e.g. "30 us")
    #[arg(long, allow_hyphen_values = true)]
    end_time: Option<String>,
    /// Run exactly this many steps (instead of up to the end time)
    #[arg(long)]
    steps: Option<u64>,
    /// No progress output (nothing on stderr but errors)
    #[arg(long)]
    quiet: bool,
    /// Write a checkpoint (DIR/checkpoint.bin, the latest only) every this much simulated time, e.g. "10 us";
    /// a run stopped by --steps or Ctrl-C leaves one anyway
    #[arg(long, value_name = "TIME", allow_hyphen_values = true, conflicts_with_all = ["seeds", "cases", "sweep"])]
    checkpoint_every: Option<String>,
    /// Continue the run in DIR from its checkpoint, writing into DIR (the case is DIR/config.toml; the engine
    /// the checkpoint's unless --engine is given)
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "end_time", "seeds", "cases", "sweep"])]
    resume: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
struct CaseArgs {
    /// A shipped case (embedded copies of configs/): 5kv, 6kv, 7kv, 8kv, ring-elastic, bar-5k, bar-45k, bar-366k
    #[arg(long, conflicts_with = "config")]
    case: Option<String>,
    /// A case file
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a field: dotted.key=value (repeatable), e.g. --set bar.v_end=150 --set kernel.mode=corrected
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Engine: auto (a hardware GPU where there is one, else cpu: on software adapters such as lavapipe the
    /// cpu engine is faster), gpu (WGSL on wgpu on any adapter; falls back to cpu when none) or cpu (f64)
    #[arg(long, value_enum, default_value = "auto")]
    engine: EngineArg,
}

/// Ensembles and sweeps (README "Ensembles and sweeps").
#[derive(Args, Debug, Clone)]
struct EnsembleArgs {
    /// Seeds of the random initial damage (damage.seed), one run each: 1-32, 1,4,9 or 1-4,9; writes
    /// DIR/seed-NNNN/ (every run's outputs) and DIR/ensemble.json, ensemble.csv
    #[arg(long, value_name = "LIST")]
    seeds: Option<String>,
    /// Several shipped cases, comma-separated (e.g. 5kv,6kv,7kv,8kv): DIR/<case>/ each, and DIR/sweep.json,
    /// sweep.csv, sweep.png
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["case", "config"])]
    cases: Vec<String>,
    /// Sweep a config key: key=v1,v2,... (each value read as --set key=value): DIR/[<case>/]<key>=<value>/
    #[arg(long, value_name = "KEY=V1,V2,...")]
    sweep: Option<String>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Throughput of engines on cases (DIR/bench.json and a printed table): particle-steps/s,
    /// pair-interactions/s, bytes moved against the copy bandwidth, time per pass, peak memory; or `bench accuracy`: run time against error (elastic pulse, breathing ring, bar; both kernel modes,
    /// cpu f64 and gpu f32), written to DIR/accuracy.json, accuracy.md and accuracy.png
    Bench {
        /// `accuracy`: the run time against error table instead of a throughput figure
        #[arg(value_enum)]
        mode: Option<BenchMode>,
        #[command(flatten)]
        case: CaseArgs,
        /// Timed steps
        #[arg(long, default_value_t = 50)]
        steps: u64,
        /// Throughput: the shipped cases (comma-separated), unless --case or --config names one
        #[arg(long, value_delimiter = ',', default_value = "bar-5k,bar-45k,bar-366k,7kv")]
        cases: Vec<String>,
        /// Output directory [default: runs/bench-<UTC time>, accuracy: runs/accuracy-<UTC time>]
        #[arg(long)]
        out: Option<PathBuf>,
        /// accuracy: the two coarsest resolutions of each case only (a smoke test)
        #[arg(long)]
        quick: bool,
        /// accuracy: the cases (comma-separated): pulse, ring, bar
        #[arg(long, value_delimiter = ',', default_value = "pulse,ring,bar")]
        only: Vec<String>,
        /// The engines (comma-separated): accuracy: cpu (f64), gpu (f32; skipped when no adapter); throughput:
        /// one row per engine [default there: --engine]
        #[arg(long, value_enum, value_delimiter = ',', default_value = "cpu,gpu")]
        engines: Vec<EngineArg>,
        /// accuracy: simulated time of the bar runs (the 0.0625 mm cpu reference costs ~45 s of 2 cores per us)
        #[arg(long, default_value = "3 us", allow_hyphen_values = true)]
        bar_end: String,
    },
    /// Fit the circuit to the published expansion speeds (80 m/s at 5 kV, 200 m/s at 8 kV, at 40 us) with
    /// the 1-D ring model, starting from a ring case's circuit; prints the fit and the 1-D predictions
    Calibrate {
        /// The ring case whose ring, material, model, coil and conductor are used, and whose circuit is the start
        #[arg(long, default_value = "5kv", conflicts_with = "config")]
        case: String,
        /// A ring case file instead
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a field of the case: dotted.key=value (repeatable)
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The free parameters ([loading] keys), comma-separated
        #[arg(long, value_delimiter = ',', default_value = "circuit.capacitance,circuit.external_inductance")]
        free: Vec<String>,
        /// Rewrite the calibrated block of DIR/{5,6,7,8}kv.toml with the fitted circuit (e.g. --write configs)
        #[arg(long, value_name = "DIR")]
        write: Option<PathBuf>,
        /// Start from the case's own circuit and coil instead of shared/data/circuit-start.toml's
        #[arg(long)]
        start_from_case: bool,
    },
    /// Finished runs of one scene kind (e.g. one case at two resolutions) on one figure (DIR/compare.png) and
    /// a table (DIR/compare.json, markdown on stdout): first fracture, plateau of the outside strain, neck
    /// strain and shape, and the relative differences against the last (finest) run given
    Compare {
        /// Run directories (each with config.toml, summary.json, series.csv; profile.csv for the shape)
        #[arg(required = true, value_name = "RUN_DIR")]
        runs: Vec<PathBuf>,
        /// Output directory [default: runs/compare-<UTC time>]
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// One label per run, comma-separated [default: the directories' names]
        #[arg(long, value_delimiter = ',')]
        labels: Vec<String>,
    },

    /// `sweep --emit-slurm FILE`: a Slurm job-array script for an ensemble or sweep (the same --case(s), --seeds,
    /// --sweep, --out), one array task per case x swept value x block of seeds, each an ensemble run into
    /// DIR/<group>/block-NNN/; then `merge` builds the tables
    Sweep {
        #[command(flatten)]
        case: CaseArgs,
        #[command(flatten)]
        ensemble: EnsembleArgs,
        /// The script to write
        #[arg(long, value_name = "FILE", required = true)]
        emit_slurm: PathBuf,
        /// Output directory of the runs [default: runs/sweep-<UTC time>]
        #[arg(long)]
        out: Option<PathBuf>,
        /// Simulated end time, overriding time.end (e.g. "30 us")
        #[arg(long, allow_hyphen_values = true)]
        end_time: Option<String>,
        /// Run exactly this many steps
        #[arg(long)]
        steps: Option<u64>,
        /// Seeds per array task
        #[arg(long, value_name = "K", default_value_t = 1)]
        seeds_per_task: usize,
    },
    /// ensemble.json / ensemble.csv (and with --by: per group, plus sweep.json, sweep.csv, sweep.png) from
    /// finished run directories (searched for config.toml with summary.json), e.g. a Slurm array's pieces
    Merge {
        /// Directories holding run directories
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// Output directory
        #[arg(long, value_name = "DIR", required = true)]
        out: PathBuf,
        /// Grouping keys, comma-separated: `case` (runs of several cases), a swept config key (e.g. damage.S)
        #[arg(long, value_delimiter = ',')]
        by: Vec<String>,
    },
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum BenchMode {
    Accuracy,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum EngineArg {
    Auto,
    Gpu,
    Cpu,
}

impl From<EngineArg> for EngineKind {
    fn from(e: EngineArg) -> Self {
        match e {
            EngineArg::Gpu => EngineKind::Gpu,
            EngineArg::Cpu => EngineKind::Cpu,
            EngineArg::Auto => EngineKind::Auto,
        }
    }
}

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

fn main() -> ExitCode {
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let engine_given = matches.value_source("engine") == Some(ValueSource::CommandLine);
    match cli.command {
        Some(Command::Bench { mode: Some(BenchMode::Accuracy), out, quick, only, engines, bar_end, .. }) => {
            accuracy(out, quick, &only, &engines, &bar_end)
        }
        Some(Command::Bench { mode: None, case, steps, cases, out, engines, .. }) => {
            let sub = matches.subcommand_matches("bench");
            let given = |id: &str| sub.and_then(|m| m.value_source(id)) == Some(ValueSource::CommandLine);
            throughput(&case, steps, &cases, out, if given("engines") { engines } else { vec![case.engine] })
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

fn throughput(case: &CaseArgs, steps: u64, cases: &[String], out: Option<PathBuf>, engines: Vec<EngineArg>) -> ExitCode {
    if steps == 0 {
        return config_error(ConfigError("--steps = 0: must be positive".into()));
    }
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
    match ringsph::bench::bench(&cfgs, &engines, steps, &out, &command) {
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
