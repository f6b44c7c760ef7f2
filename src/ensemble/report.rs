//! ensemble.json / ensemble.csv of one group of runs, and sweep.json / sweep.csv over groups.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::merge::{Group, Member};
use super::stats::{histogram, Bin, Distribution, Stats};
use super::Error;
use crate::output::write_atomic;

/// One seed's row: its summary's measurements.
#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunRow {
    pub seed: u64,
    pub status: String,
    pub fragments: i64,
    pub necks: i64,
    pub failed_particles: i64,
    pub max_damage: f64,
    pub first_fracture_time_s: Option<f64>,
    pub radial_velocity_40us_m_s: Option<f64>,
    pub mean_temperature_40us_K: Option<f64>,
    pub energy_residual: f64,
    pub particles: i64,
    pub steps: i64,
    pub end_time_s: f64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
}

impl RunRow {
    /// The row of a run (an error names the summary and the field it lacks).
    pub fn of(m: &Member) -> Result<RunRow, Error> {
        let s = &m.summary;
        let bad = |k: &str| Error::Refused(format!("{}: {k}: missing or not a number", m.dir.join("summary.json").display()));
        let int = |k: &str| s.get(k).and_then(|v| v.as_i64()).ok_or_else(|| bad(k));
        let num = |k: &str| s.get(k).and_then(|v| v.as_f64()).ok_or_else(|| bad(k));
        // Null or absent (a bar has no ring measurements): None.
        let opt = |k: &str| match s.get(k) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(v) => v.as_f64().map(Some).ok_or_else(|| bad(k)),
        };
        Ok(RunRow {
            seed: m.seed,
            status: m.text("status")?.to_string(),
            fragments: int("fragments")?,
            necks: int("necks")?,
            failed_particles: int("failed_particles")?,
            max_damage: num("max_damage")?,
            first_fracture_time_s: opt("first_fracture_time_s")?,
            radial_velocity_40us_m_s: opt("radial_velocity_40us_m_s")?,
            mean_temperature_40us_K: opt("mean_temperature_40us_K")?,
            energy_residual: num("energy_residual")?,
            particles: int("particles")?,
            steps: int("steps")?,
            end_time_s: num("end_time_s")?,
            wall_s: num("wall_s")?,
            particle_steps_per_s: num("particle_steps_per_s")?,
        })
    }
}

/// What the whole batch cost; the batch fields are known only where the runs ran together (not for a merge).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    pub runs: usize,
    /// The runs' own wall times, added (runs side by side share the cores: each is slower than alone).
    pub sum_run_wall_s: f64,
    pub particle_steps: f64,
    pub batch_wall_s: Option<f64>,
    /// Particle-steps of all runs over the batch's wall time.
    pub particle_steps_per_s: Option<f64>,
    /// Peak resident memory of the whole process, and that divided by the runs.
    pub peak_rss_bytes: Option<u64>,
    pub peak_rss_per_seed_bytes: Option<u64>,
    /// Threads the runs shared (cpu engine).
    pub threads: Option<usize>,
}

/// How the runs ran together (the one-shot ensemble or sweep).
#[derive(Clone, Copy, Debug)]
pub struct Batch {
    pub wall_s: f64,
    pub peak_rss_bytes: Option<u64>,
    pub threads: Option<usize>,
}

impl Timing {
    /// The timing of `rows`, with the batch's figures where known.
    pub fn of<'a>(rows: impl Iterator<Item = &'a RunRow>, batch: Option<Batch>) -> Timing {
        let mut t = Timing::default();
        for r in rows {
            t.runs += 1;
            t.sum_run_wall_s += r.wall_s;
            t.particle_steps += r.particles as f64 * r.steps as f64;
        }
        if let Some(b) = batch {
            t.batch_wall_s = Some(b.wall_s);
            t.particle_steps_per_s = Some(t.particle_steps / b.wall_s.max(1e-9));
            t.peak_rss_bytes = b.peak_rss_bytes;
            t.peak_rss_per_seed_bytes = b.peak_rss_bytes.map(|r| r / t.runs.max(1) as u64);
            t.threads = b.threads;
        }
        t
    }
}

/// The statistics of one group over its seeds (an ensemble.json without its rows; a row of sweep.json).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupStats {
    pub case: String,
    /// The grouping keys' values (`case`, a swept key) as config.toml has them.
    pub group: BTreeMap<String, serde_json::Value>,
    pub seeds: Vec<u64>,
    /// Runs per status (`completed`, `diverged`, `interrupted`).
    pub status: BTreeMap<String, usize>,
    pub stats: BTreeMap<&'static str, Stats>,
    pub histograms: BTreeMap<&'static str, Vec<Bin>>,
    pub distributions: BTreeMap<&'static str, Distribution>,
}

impl GroupStats {
    fn of(case: &str, keys: &[(String, toml::Value)], rows: &[RunRow]) -> GroupStats {
        let col = |f: fn(&RunRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
        let mut status = BTreeMap::new();
        for r in rows {
            *status.entry(r.status.clone()).or_insert(0) += 1;
        }
        let group = keys.iter().map(|(k, v)| (k.clone(), serde_json::to_value(v).expect("config value as JSON"))).collect();
        GroupStats {
            case: case.to_string(),
            group,
            seeds: rows.iter().map(|r| r.seed).collect(),
            status,
            stats: BTreeMap::from([
                ("fragments", Stats::of(&col(|r| r.fragments as f64))),
                ("necks", Stats::of(&col(|r| r.necks as f64))),
                ("failed_particles", Stats::of(&col(|r| r.failed_particles as f64))),
                ("max_damage", Stats::of(&col(|r| r.max_damage))),
            ]),
            histograms: BTreeMap::from([
                ("fragments", histogram(&rows.iter().map(|r| r.fragments).collect::<Vec<_>>())),
                ("necks", histogram(&rows.iter().map(|r| r.necks).collect::<Vec<_>>())),
            ]),
            distributions: BTreeMap::from([
                ("first_fracture_time_s", Distribution::of(&rows.iter().map(|r| r.first_fracture_time_s).collect::<Vec<_>>())),
                ("radial_velocity_40us_m_s", Distribution::of(&rows.iter().map(|r| r.radial_velocity_40us_m_s).collect::<Vec<_>>())),
            ]),
        }
    }
}

/// ensemble.json.
#[derive(Serialize)]
struct EnsembleFile<'a> {
    version: &'a str,
    engine: &'a str,
    #[serde(flatten)]
    stats: &'a GroupStats,
    runs: &'a [RunRow],
    timing: Timing,
}

/// sweep.json.
#[derive(Serialize)]
struct SweepFile<'a> {
    version: &'a str,
    engine: &'a str,
    /// The grouping keys (`case`, the swept key).
    by: &'a [String],
    groups: &'a [GroupStats],
    timing: Timing,
}

fn csv_opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

fn io(dir: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::Io(format!("{}: {e}", dir.display()))
}

/// Writes `dir/ensemble.json` and `dir/ensemble.csv` of a group; `batch` where its runs ran as one batch.
pub fn write_ensemble(dir: &Path, g: &Group, batch: Option<Batch>) -> Result<GroupStats, Error> {
    let rows = g.members.iter().map(RunRow::of).collect::<Result<Vec<_>, _>>()?;
    let first = &g.members[0];
    let stats = GroupStats::of(first.config.get("case").and_then(|c| c.as_str()).unwrap_or(""), &g.keys, &rows);
    let file = EnsembleFile { version: first.text("version")?, engine: first.text("engine")?, stats: &stats, runs: &rows, timing: Timing::of(rows.iter(), batch) };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let json = serde_json::to_string_pretty(&file).expect("serialisable ensemble");
    write_atomic(dir, "ensemble.json", json.as_bytes()).map_err(io(dir))?;
    let mut csv = String::from(
        "seed,status,fragments,necks,failed_particles,max_damage,first_fracture_time_s,radial_velocity_40us_m_s,mean_temperature_40us_K,energy_residual,particles,steps,end_time_s,wall_s,particle_steps_per_s\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.seed,
            r.status,
            r.fragments,
            r.necks,
            r.failed_particles,
            r.max_damage,
            csv_opt(r.first_fracture_time_s),
            csv_opt(r.radial_velocity_40us_m_s),
            csv_opt(r.mean_temperature_40us_K),
            r.energy_residual,
            r.particles,
            r.steps,
            r.end_time_s,
            r.wall_s,
            r.particle_steps_per_s
        );
    }
    write_atomic(dir, "ensemble.csv", csv.as_bytes()).map_err(io(dir))?;
    Ok(stats)
}

/// Writes `dir/sweep.json` and `dir/sweep.csv`: one row per group.
pub fn write_sweep(dir: &Path, by: &[String], groups: &[Group], stats: &[GroupStats], batch: Option<Batch>) -> Result<(), Error> {
    let first = &groups[0].members[0];
    let rows = groups.iter().flat_map(|g| &g.members).map(RunRow::of).collect::<Result<Vec<_>, _>>()?;
    let file = SweepFile { version: first.text("version")?, engine: first.text("engine")?, by, groups: stats, timing: Timing::of(rows.iter(), batch) };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let json = serde_json::to_string_pretty(&file).expect("serialisable sweep");
    write_atomic(dir, "sweep.json", json.as_bytes()).map_err(io(dir))?;
    let mut csv = by.join(",");
    csv.push_str(",runs,completed");
    for s in ["fragments", "necks"] {
        let _ = write!(csv, ",{s}_mean,{s}_sd,{s}_min,{s}_max");
    }
    for d in ["first_fracture_time_s", "radial_velocity_40us_m_s"] {
        let _ = write!(csv, ",{d}_mean,{d}_sd,{d}_min,{d}_max,{d}_nulls");
    }
    csv.push('\n');
    for g in stats {
        let keys: Vec<String> = by.iter().map(|k| super::sweep::label(&g.group[k])).collect();
        let _ = write!(csv, "{},{},{}", keys.join(","), g.seeds.len(), g.status.get("completed").copied().unwrap_or(0));
        for s in ["fragments", "necks"] {
            let st = &g.stats[s];
            let _ = write!(csv, ",{},{},{},{}", csv_opt(st.mean), csv_opt(st.sd), csv_opt(st.min), csv_opt(st.max));
        }
        for d in ["first_fracture_time_s", "radial_velocity_40us_m_s"] {
            let st = &g.distributions[d];
            let s = &st.stats;
            let _ = write!(csv, ",{},{},{},{},{}", csv_opt(s.mean), csv_opt(s.sd), csv_opt(s.min), csv_opt(s.max), st.nulls);
        }
        csv.push('\n');
    }
    write_atomic(dir, "sweep.csv", csv.as_bytes()).map_err(io(dir))
}
