//! Ensembles and sweeps (README "Ensembles and sweeps"): many seeds of the random initial damage of one
//! case (`--seeds`), over cases (`--cases`) and the values of a config key (`--sweep`); their statistics
//! (ensemble.json / .csv, sweep.json / .csv / .png); a Slurm job array and `merge` for runs spread over
//! machines. The one-shot tables are built from the run directories exactly as `merge` builds them.

pub mod merge;
pub mod report;
pub mod seeds;
pub mod slurm;
pub mod stats;
pub mod sweep;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use crate::config::{Config, ConfigError};
use crate::engine::EngineKind;
use crate::output::Summary;
use crate::run::RunOptions;
use report::{Batch, GroupStats};
use sweep::Sweep;

/// An ensemble's failure: refused input (exit 2) or an I/O error.
#[derive(Debug)]
pub enum Error {
    Refused(String),
    Io(String),
}

impl From<ConfigError> for Error {
    fn from(e: ConfigError) -> Self {
        Error::Refused(e.0)
    }
}

/// What the command line asks for: `--cases` (empty: the one case given), `--seeds` (none: the case's
/// own `damage.seed`), `--sweep`.
#[derive(Clone, Debug, Default)]
pub struct Spec {
    pub cases: Vec<String>,
    pub seeds: Option<Vec<u64>>,
    pub sweep: Option<Sweep>,
}

/// One ensemble of the plan: a case and swept value, with its configs by seed.
#[derive(Clone, Debug)]
pub struct PlanGroup {
    /// The shipped case of `--cases`.
    pub case: Option<String>,
    /// `key=value` of the swept value, as written.
    pub sweep_set: Option<String>,
    /// The grouping keys' values as config.toml has them.
    pub keys: Vec<(String, toml::Value)>,
    /// Its directory (the seeds' run directories `seed-NNNN` in it).
    pub dir: PathBuf,
    pub runs: Vec<(u64, Config)>,
}

/// Every run of an ensemble or sweep, validated before anything runs.
#[derive(Clone, Debug)]
pub struct Plan {
    pub out: PathBuf,
    /// The grouping keys: `case` with `--cases`, the swept key with `--sweep` (none: one ensemble).
    pub by: Vec<String>,
    pub groups: Vec<PlanGroup>,
}

/// The run directory of a seed.
pub fn seed_dir(group: &Path, seed: u64) -> PathBuf {
    group.join(format!("seed-{seed:04}"))
}

impl Plan {
    /// The plan of `spec` into `out`; `load(case, extra)` reads the case (`case`: one of `--cases`, else the
    /// case the command line gives) with `extra` overrides after the user's (each value goes through the
    /// config reader, so an unknown sweep key or a bad value is refused here, naming it).
    pub fn new(spec: &Spec, out: &Path, load: impl Fn(Option<&str>, &[String]) -> Result<Config, ConfigError>) -> Result<Plan, ConfigError> {
        let cases: Vec<Option<&str>> = if spec.cases.is_empty() { vec![None] } else { spec.cases.iter().map(|c| Some(c.as_str())).collect() };
        let sets: Vec<Option<String>> = match &spec.sweep {
            Some(s) => s.values.iter().map(|v| Some(format!("{}={v}", s.key))).collect(),
            None => vec![None],
        };
        let mut by = Vec::new();
        if !spec.cases.is_empty() {
            by.push("case".to_string());
        }
        if let Some(s) = &spec.sweep {
            by.push(s.key.clone());
        }
        let mut groups: Vec<PlanGroup> = Vec::new();
        for case in &cases {
            for set in &sets {
                let extra: Vec<String> = set.iter().cloned().collect();
                let named = |e: ConfigError| match set {
                    Some(s) => ConfigError(format!("--sweep {s}: {e}")),
                    None => e,
                };
                let base = load(*case, &extra).map_err(named)?;
                let resolved: toml::Table = toml::from_str(&base.to_toml()).expect("config.toml reads back");
                let mut keys = Vec::new();
                for k in &by {
                    let v = merge::value_at(&resolved, k).ok_or_else(|| {
                        ConfigError(format!("--sweep {k}: not a key of the resolved case (config.toml); sweep one it has, e.g. damage.S"))
                    })?;
                    keys.push((k.clone(), v));
                }
                if let Some(g) = groups.iter().find(|g| g.keys == keys) {
                    return Err(ConfigError(match (&g.sweep_set, set) {
                        (Some(a), Some(b)) => format!("--sweep: {a} and {b} give the same case ({} with {})", base.case, keys.last().map_or(String::new(), |(_, v)| v.to_string())),
                        _ => format!("--cases: {} twice", base.case),
                    }));
                }
                let seeds = spec.seeds.clone().unwrap_or_else(|| vec![base.damage.seed]);
                let runs = seeds
                    .iter()
                    .map(|&s| {
                        let mut e = extra.clone();
                        e.push(format!("damage.seed={s}"));
                        load(*case, &e).map(|c| (s, c)).map_err(named)
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let dir = sweep::group_dir(out, &keys);
                groups.push(PlanGroup { case: case.map(str::to_string), sweep_set: set.clone(), keys, dir, runs });
            }
        }
        Ok(Plan { out: out.to_path_buf(), by, groups })
    }

    /// Runs on all groups together.
    pub fn len(&self) -> usize {
        self.groups.iter().map(|g| g.runs.len()).sum()
    }

    /// Whether the plan has no runs (never: every group has a seed).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What an ensemble or sweep leaves: the groups' statistics, and whether some run diverged.
pub struct Outcome {
    pub groups: Vec<GroupStats>,
    pub by: Vec<String>,
    pub diverged: bool,
    pub batch: Option<Batch>,
}

/// The gpu engine's seeds of one group: side by side in one batched scene ([`crate::run::batch::run_batch`];
/// unless `quiet`, it says which engine and adapter run it, with the batch's progress).
fn run_seeds_gpu(cfgs: &[Config], outs: &[PathBuf], steps: Option<u64>, quiet: bool) -> Result<Vec<Summary>, String> {
    crate::run::batch::run_batch(cfgs, outs, &crate::run::batch::BatchOptions { engine: EngineKind::Gpu, quiet, steps })
}

/// Runs every seed of `plan` (cpu: side by side over rayon's threads; gpu: [`run_seeds_gpu`] per group),
/// each into its run directory, printing one line per finished seed unless `quiet`, then writes the
/// tables ([`aggregate`]).
pub fn run(plan: &Plan, engine: EngineKind, steps: Option<u64>, quiet: bool) -> Result<Outcome, Error> {
    use rayon::prelude::*;
    let total = plan.len();
    let finished = AtomicUsize::new(0);
    let line = |g: &PlanGroup, seed: u64, s: &Summary| {
        if quiet {
            return;
        }
        let k = finished.fetch_add(1, Ordering::SeqCst) + 1;
        let group: Vec<String> = g.keys.iter().map(|(key, v)| if key == "case" { sweep::toml_label(v) } else { format!("{key}={}", sweep::toml_label(v)) }).collect();
        let group = if group.is_empty() { String::new() } else { format!("[{}] ", group.join(" ")) };
        let ff = s.first_fracture_time_s.map_or("none".to_string(), |t| format!("{:.3} us", t * 1e6));
        eprintln!("{group}seed {seed} ({k}/{total}): {}, fragments {}, necks {}, first fracture {ff}, {:.2} s", s.status, s.fragments, s.necks, s.wall_s);
    };
    let started = Instant::now();
    let engine = match engine {
        EngineKind::Auto => crate::engine::select::auto_choice(&crate::engine::select::adapters()).0,
        kind => kind,
    };
    match engine {
        EngineKind::Cpu | EngineKind::Auto => {
            let jobs: Vec<(&PlanGroup, u64, &Config)> = plan.groups.iter().flat_map(|g| g.runs.iter().map(move |(s, c)| (g, *s, c))).collect();
            jobs.par_iter()
                .map(|&(g, seed, cfg)| {
                    let opts = RunOptions { engine, out: seed_dir(&g.dir, seed), steps, quiet: true };
                    let s = crate::run::run(cfg, &opts)?;
                    line(g, seed, &s);
                    Ok(())
                })
                .collect::<Result<Vec<()>, String>>()
                .map_err(Error::Io)?;
        }
        EngineKind::Gpu => {
            for g in &plan.groups {
                let cfgs: Vec<Config> = g.runs.iter().map(|(_, c)| c.clone()).collect();
                let outs: Vec<PathBuf> = g.runs.iter().map(|(s, _)| seed_dir(&g.dir, *s)).collect();
                let summaries = run_seeds_gpu(&cfgs, &outs, steps, quiet).map_err(Error::Io)?;
                for ((seed, _), s) in g.runs.iter().zip(&summaries) {
                    line(g, *seed, s);
                }
            }
        }
    }
    let threads = matches!(engine, EngineKind::Cpu).then(rayon::current_num_threads);
    let batch = Batch { wall_s: started.elapsed().as_secs_f64(), peak_rss_bytes: crate::bench::peak_rss(), threads };
    let dirs: Vec<PathBuf> = plan.groups.iter().flat_map(|g| g.runs.iter().map(|(s, _)| seed_dir(&g.dir, *s))).collect();
    let members = dirs.iter().map(|d| merge::Member::read(d)).collect::<Result<Vec<_>, _>>()?;
    aggregate(&plan.out, members, &plan.by, Some(batch))
}

/// `ringsph-gpu merge DIRS... --out OUT --by KEYS`: the run directories under `dirs` (see
/// [`merge::collect`]) as one ensemble (`by` empty) or a sweep grouped by `by`.
pub fn merge(dirs: &[PathBuf], by: &[String], out: &Path) -> Result<Outcome, Error> {
    let members = merge::collect(dirs)?;
    aggregate(out, members, by, None)
}

/// Groups and checks `members` ([`merge::group`]) and writes each group's ensemble.json / .csv (in `out`
/// itself without grouping keys, else in the group's directory under it) and, for a sweep, sweep.json,
/// sweep.csv and sweep.png in `out`. `batch`: how the runs ran together (none for a merge).
pub fn aggregate(out: &Path, members: Vec<merge::Member>, by: &[String], batch: Option<Batch>) -> Result<Outcome, Error> {
    let groups = merge::group(members, by)?;
    let one = by.is_empty();
    let stats = groups.iter().map(|g| report::write_ensemble(&g.dir(out), g, if one { batch } else { None })).collect::<Result<Vec<_>, _>>()?;
    if !one {
        report::write_sweep(out, by, &groups, &stats, batch)?;
        if let Err(e) = sweep::figure(out, by, &stats) {
            eprintln!("error: sweep.png not written: {e}");
        }
    }
    let diverged = stats.iter().any(|g| g.status.contains_key("diverged"));
    Ok(Outcome { groups: stats, by: by.to_vec(), diverged, batch })
}

/// A short table of the groups (markdown, for the terminal).
pub fn table(o: &Outcome) -> String {
    use std::fmt::Write as _;
    let fmt = |s: &stats::Stats, scale: f64| match (s.mean, s.sd) {
        (Some(m), Some(sd)) => format!("{:.3} ± {:.3}", m * scale, sd * scale),
        (Some(m), None) => format!("{:.3}", m * scale),
        _ => "-".into(),
    };
    let mut t = String::new();
    let keys = if o.by.is_empty() { "case".to_string() } else { o.by.join(" | ") };
    let _ = writeln!(t, "| {keys} | seeds | completed | fragments | necks | first fracture [us] (nulls) | v(40 us) [m/s] (nulls) |");
    let _ = writeln!(t, "|{}", "---|".repeat(6 + o.by.len().max(1)));
    for g in &o.groups {
        let k: Vec<String> = if o.by.is_empty() { vec![g.case.clone()] } else { o.by.iter().map(|k| sweep::label(&g.group[k])).collect() };
        let (ff, v) = (&g.distributions["first_fracture_time_s"], &g.distributions["radial_velocity_40us_m_s"]);
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} ({}) | {} ({}) |",
            k.join(" | "),
            g.seeds.len(),
            g.status.get("completed").copied().unwrap_or(0),
            fmt(&g.stats["fragments"], 1.0),
            fmt(&g.stats["necks"], 1.0),
            fmt(&ff.stats, 1e6),
            ff.nulls,
            fmt(&v.stats, 1.0),
            v.nulls
        );
    }
    if let Some(b) = o.batch {
        let rss = b.peak_rss_bytes.map_or("unknown".to_string(), |r| format!("{:.1} MiB", r as f64 / 1048576.0));
        let _ = writeln!(t, "wall {:.2} s for {} runs; peak RSS {rss}", b.wall_s, o.groups.iter().map(|g| g.seeds.len()).sum::<usize>());
    }
    t
}
