//! The command line of `ringsph-gpu` (clap): the flags of a run, the subcommands, the engine names.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use ringsph::engine::EngineKind;

#[derive(Parser, Debug)]
#[command(name = "ringsph-gpu", version, about = "Total Lagrangian SPH for necking and fragmentation of expanding rings and bars")]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Option<Command>,
    #[command(flatten)]
    pub(crate) case: CaseArgs,
    #[command(flatten)]
    pub(crate) ensemble: EnsembleArgs,
    /// Output directory [default: runs/<case>-<UTC time>]
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Simulated end time, overriding time.end (e.g. "30 us")
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) end_time: Option<String>,
    /// Run exactly this many steps (instead of up to the end time)
    #[arg(long)]
    pub(crate) steps: Option<u64>,
    /// No progress output (nothing on stderr but errors)
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Write a checkpoint (DIR/checkpoint.bin, the latest only) every this much simulated time, e.g. "10 us";
    /// a run stopped by --steps or Ctrl-C leaves one anyway
    #[arg(long, value_name = "TIME", allow_hyphen_values = true, conflicts_with_all = ["seeds", "cases", "sweep"])]
    pub(crate) checkpoint_every: Option<String>,
    /// Continue the run in DIR from its checkpoint, writing into DIR (the case is DIR/config.toml; the engine
    /// the checkpoint's unless --engine is given)
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "end_time", "seeds", "cases", "sweep"])]
    pub(crate) resume: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
pub(crate) struct CaseArgs {
    /// A shipped case (embedded copies of configs/): 5kv, 6kv, 7kv, 8kv, ring-elastic, bar-5k, bar-45k, bar-366k
    #[arg(long, conflicts_with = "config")]
    pub(crate) case: Option<String>,
    /// A case file
    #[arg(long)]
    pub(crate) config: Option<PathBuf>,
    /// Override a field: dotted.key=value (repeatable), e.g. --set bar.v_end=150 --set kernel.mode=corrected
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Engine: auto (a hardware GPU where there is one, else cpu: on software adapters such as lavapipe the
    /// cpu engine is faster), gpu (WGSL on wgpu on any adapter; falls back to cpu when none) or cpu (f64)
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) engine: EngineArg,
}

/// Ensembles and sweeps (README "Ensembles and sweeps").
#[derive(Args, Debug, Clone)]
pub(crate) struct EnsembleArgs {
    /// Seeds of the random initial damage (damage.seed), one run each: 1-32, 1,4,9 or 1-4,9; writes
    /// DIR/seed-NNNN/ (every run's outputs) and DIR/ensemble.json, ensemble.csv
    #[arg(long, value_name = "LIST")]
    pub(crate) seeds: Option<String>,
    /// Several shipped cases, comma-separated (e.g. 5kv,6kv,7kv,8kv): DIR/<case>/ each, and DIR/sweep.json,
    /// sweep.csv, sweep.png
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["case", "config"])]
    pub(crate) cases: Vec<String>,
    /// Sweep a config key: key=v1,v2,... (each value read as --set key=value): DIR/[<case>/]<key>=<value>/
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub(crate) sweep: Option<String>,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Command {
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
        /// Throughput: advance each case untimed to this simulated time before the timed steps (e.g.
        /// "10 us": a ring yielding, not its elastic start) [default: 0]
        #[arg(long, value_name = "TIME")]
        from: Option<String>,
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
pub(crate) enum BenchMode {
    Accuracy,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub(crate) enum EngineArg {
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
