//! `ringsph-gpu compare RUN_DIR...`: several finished runs of one scene kind (typically one case at two or
//! more resolutions) on one figure (`compare.png`), and a table (`compare.json`, markdown on stdout) that
//! says whether they agree: first fracture time and plateau strain of each run against the last (finest)
//! run given, within [`metrics::TOLERANCE`] (issue 7).
//!
//! A run directory is read as the runner leaves it: `config.toml` (scene kind, dx, kernel, hourglass),
//! `summary.json` (written last: its presence is what makes a run finished), `series.csv` and, where the run
//! wrote one, `profile.csv` (the cross-section profile at the end; runs older than it lack the shape panels).

pub mod figure;
pub mod metrics;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use metrics::{plateau, verdict_of, Plateau, TOLERANCE};

/// Why `compare` stopped: a refused input (exit 2) or an I/O failure writing the outputs (exit 1).
#[derive(Debug)]
pub enum Error {
    Refused(String),
    Io(String),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Refused(m) | Error::Io(m) => f.write_str(m),
        }
    }
}

/// Named columns of a CSV file of numbers.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    pub names: Vec<String>,
    pub data: Vec<Vec<f64>>,
}

impl Columns {
    pub fn parse(text: &str) -> Result<Columns, String> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let names: Vec<String> = lines.next().ok_or("empty")?.split(',').map(|s| s.trim().to_string()).collect();
        let mut data = vec![Vec::new(); names.len()];
        for (k, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(format!("line {}: {} cells, the header has {}", k + 2, cells.len(), names.len()));
            }
            for (col, c) in data.iter_mut().zip(cells) {
                col.push(c.trim().parse().map_err(|_| format!("line {}: {c:?} is not a number", k + 2))?);
            }
        }
        Ok(Columns { names, data })
    }

    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|k| self.data[k].as_slice())
    }
}

/// The scene kind a run is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Bar,
    Ring,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Bar => "bar",
            Kind::Ring => "ring",
        }
    }

    /// The series columns `compare` reads: (outside strain, neck strain).
    pub fn strain_columns(self) -> (&'static str, &'static str) {
        match self {
            Kind::Bar => ("outside_ep", "neck_ep"),
            Kind::Ring => ("probe_opposite_ep", "probe_neck_ep"),
        }
    }

    pub fn required_columns(self) -> &'static [&'static str] {
        match self {
            Kind::Bar => &["t_s", "neck_ep", "outside_ep", "end_force_N"],
            Kind::Ring => &["t_s", "mean_radius_m", "radial_velocity_m_s", "probe_neck_ep", "probe_near_ep", "probe_opposite_ep"],
        }
    }
}

/// One run directory, read.
#[derive(Clone, Debug)]
pub struct RunData {
    pub dir: PathBuf,
    pub label: String,
    pub kind: Kind,
    pub config: toml::Table,
    pub summary: Value,
    pub series: Columns,
    pub profile: Option<Columns>,
}

fn refuse(dir: &Path, why: impl std::fmt::Display) -> Error {
    Error::Refused(format!("{}: {why}", dir.display()))
}

impl RunData {
    /// Reads a finished run; refuses (naming the directory) anything else.
    pub fn read(dir: &Path, label: String) -> Result<RunData, Error> {
        if !dir.exists() {
            return Err(refuse(dir, "no such directory"));
        }
        if !dir.is_dir() {
            return Err(refuse(dir, "not a directory"));
        }
        let file = |name: &str| -> Result<String, Error> {
            std::fs::read_to_string(dir.join(name)).map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => refuse(dir, format!("not a finished run (no {name})")),
                _ => refuse(dir, format!("{name}: {e}")),
            })
        };
        let summary: Value = serde_json::from_str(&file("summary.json")?).map_err(|e| refuse(dir, format!("summary.json: {e}")))?;
        let config: toml::Table = file("config.toml")?.parse().map_err(|e| refuse(dir, format!("config.toml: {e}")))?;
        let kind = match config.get("scene").and_then(|v| v.as_str()) {
            Some("bar") => Kind::Bar,
            Some("ring") => Kind::Ring,
            other => return Err(refuse(dir, format!("config.toml: scene = {other:?}: expected \"bar\" or \"ring\""))),
        };
        let series = Columns::parse(&file("series.csv")?).map_err(|e| refuse(dir, format!("series.csv: {e}")))?;
        for c in kind.required_columns() {
            if series.get(c).is_none() {
                return Err(refuse(dir, format!("series.csv has no column {c}")));
            }
        }
        for key in ["case", "particles", "engine", "wall_s", "status", "fragments", "necks"] {
            if summary.get(key).is_none() {
                return Err(refuse(dir, format!("summary.json has no {key}")));
            }
        }
        let profile = match std::fs::read_to_string(dir.join("profile.csv")) {
            Ok(t) => Some(Columns::parse(&t).map_err(|e| refuse(dir, format!("profile.csv: {e}")))?),
            Err(_) => None,
        };
        Ok(RunData { dir: dir.to_path_buf(), label, kind, config, summary, series, profile })
    }

    fn config_value(&self, table: &str, key: &str) -> Option<&toml::Value> {
        self.config.get(table)?.get(key)
    }

    pub fn dx(&self) -> Option<f64> {
        self.config_value(self.kind.name(), "dx").and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
    }

    pub fn first_fracture_time(&self) -> Option<f64> {
        self.summary.get("first_fracture_time_s").and_then(Value::as_f64)
    }

    pub fn floats(&self, key: &str) -> Vec<f64> {
        self.summary.get(key).and_then(Value::as_array).map(|a| a.iter().filter_map(Value::as_f64).collect()).unwrap_or_default()
    }

    pub fn column(&self, name: &str) -> &[f64] {
        self.series.get(name).unwrap_or(&[])
    }
}

/// One row of the comparison (compare.json's `runs`).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub label: String,
    pub dir: String,
    pub case: String,
    pub status: String,
    pub particles: u64,
    pub dx_m: Option<f64>,
    pub engine: String,
    pub kernel_mode: Option<String>,
    pub hourglass: Option<f64>,
    pub end_time_s: Option<f64>,
    pub first_fracture_time_s: Option<f64>,
    /// Bar: x [m]; ring: reference angle [rad].
    pub first_fracture_at: Vec<f64>,
    pub fragments: u64,
    pub necks: u64,
    pub neck_at: Vec<f64>,
    /// The outside strain's column (bars `outside_ep`, rings `probe_opposite_ep`), its end value and growth.
    pub plateau_column: String,
    pub plateau: Option<Plateau>,
    /// `plateau` or `still rising` (growth over the last third above 2% of the end value).
    pub plateau_state: String,
    /// Largest value of the neck strain column (bars `neck_ep`, rings `probe_neck_ep`).
    pub max_neck_ep: Option<f64>,
    pub wall_s: f64,
    /// Against the reference (the last run): `(x - x_ref) / |x_ref|` and the verdicts.
    pub first_fracture_time_rel_diff: Option<f64>,
    pub first_fracture_time_verdict: String,
    pub plateau_strain_rel_diff: Option<f64>,
    pub plateau_strain_verdict: String,
}

/// compare.json.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub kind: Kind,
    /// The run every other is compared with (the last given).
    pub reference: String,
    pub tolerance: f64,
    /// Every non-reference run within the tolerance on both first fracture time and plateau strain.
    pub agree: bool,
    pub runs: Vec<Row>,
}

fn row(r: &RunData, reference: Option<&RunData>) -> Row {
    let s = &r.summary;
    let text = |k: &str| s.get(k).and_then(Value::as_str).unwrap_or("").to_string();
    let int = |k: &str| s.get(k).and_then(Value::as_u64).unwrap_or(0);
    let (outside, neck) = r.kind.strain_columns();
    let p = plateau(r.column("t_s"), r.column(outside));
    let max_neck = r.column(neck).iter().copied().filter(|v| v.is_finite()).fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let (ff_rel, ff_verdict, pl_rel, pl_verdict) = match reference {
        None => (Some(0.0), "reference".to_string(), Some(0.0), "reference".to_string()),
        Some(refr) => {
            let (a, b) = verdict_of(r.first_fracture_time(), refr.first_fracture_time(), TOLERANCE);
            let ref_plateau = plateau(refr.column("t_s"), refr.column(outside)).map(|p| p.strain);
            let (c, d) = verdict_of(p.map(|p| p.strain), ref_plateau, TOLERANCE);
            (a, b, c, d)
        }
    };
    Row {
        label: r.label.clone(),
        dir: r.dir.display().to_string(),
        case: text("case"),
        status: text("status"),
        particles: int("particles"),
        dx_m: r.dx(),
        engine: text("engine"),
        kernel_mode: r.config_value("kernel", "mode").and_then(|v| v.as_str()).map(str::to_string),
        hourglass: r.config_value("numerics", "hourglass").and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64))),
        end_time_s: s.get("end_time_s").and_then(Value::as_f64),
        first_fracture_time_s: r.first_fracture_time(),
        first_fracture_at: r.floats("first_fracture_at"),
        fragments: int("fragments"),
        necks: int("necks"),
        neck_at: r.floats("neck_at"),
        plateau_column: outside.to_string(),
        plateau_state: p.map_or("n/a".to_string(), |p| p.state().to_string()),
        plateau: p,
        max_neck_ep: max_neck,
        wall_s: s.get("wall_s").and_then(Value::as_f64).unwrap_or(f64::NAN),
        first_fracture_time_rel_diff: ff_rel,
        first_fracture_time_verdict: ff_verdict,
        plateau_strain_rel_diff: pl_rel,
        plateau_strain_verdict: pl_verdict,
    }
}

/// Reads `dirs` (labels: `labels`, or each directory's name), checks they are finished runs of one scene kind.
pub fn read_runs(dirs: &[PathBuf], labels: &[String]) -> Result<Vec<RunData>, Error> {
    if dirs.is_empty() {
        return Err(Error::Refused("compare: give at least one run directory".into()));
    }
    if !labels.is_empty() && labels.len() != dirs.len() {
        return Err(Error::Refused(format!("--labels: {} labels for {} run directories", labels.len(), dirs.len())));
    }
    let mut runs = Vec::new();
    for (k, d) in dirs.iter().enumerate() {
        let label = labels.get(k).cloned().unwrap_or_else(|| d.file_name().map_or(d.display().to_string(), |n| n.to_string_lossy().into_owned()));
        runs.push(RunData::read(d, label)?);
    }
    if let Some(other) = runs.iter().find(|r| r.kind != runs[0].kind) {
        return Err(refuse(&other.dir, format!("a {} run, but {} is a {} run: compare runs of one scene kind", other.kind.name(), runs[0].dir.display(), runs[0].kind.name())));
    }
    Ok(runs)
}

/// The comparison of `runs` against the last of them.
pub fn report(runs: &[RunData]) -> Report {
    let last = runs.len() - 1;
    let rows: Vec<Row> = runs.iter().enumerate().map(|(k, r)| row(r, (k != last).then(|| &runs[last]))).collect();
    let agree = rows[..last].iter().all(|r| r.first_fracture_time_verdict.starts_with("within") && r.plateau_strain_verdict.starts_with("within"));
    Report { kind: runs[0].kind, reference: runs[last].label.clone(), tolerance: TOLERANCE, agree, runs: rows }
}

/// Reads, compares, writes `out/compare.png` and `out/compare.json`; returns the report and its markdown.
pub fn compare(dirs: &[PathBuf], labels: &[String], out: &Path) -> Result<(Report, String), Error> {
    let runs = read_runs(dirs, labels)?;
    let rep = report(&runs);
    let io = |e: String| Error::Io(format!("{}: {e}", out.display()));
    std::fs::create_dir_all(out).map_err(|e| io(e.to_string()))?;
    figure::write(out, &runs, &rep).map_err(io)?;
    let json = serde_json::to_string_pretty(&rep).expect("serialisable report");
    crate::output::write_atomic(out, "compare.json", json.as_bytes()).map_err(|e| io(e.to_string()))?;
    let md = markdown(&rep);
    Ok((rep, md))
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("-".into(), f)
}

fn pct(v: Option<f64>) -> String {
    opt(v, |x| format!("{:+.1}%", 100.0 * x))
}

/// The report as markdown: one table of the runs, one of the agreement with the reference, a verdict line.
pub fn markdown(rep: &Report) -> String {
    let (pos_unit, pos) = match rep.kind {
        Kind::Bar => ("mm", 1e3),
        Kind::Ring => ("deg", 180.0 / std::f64::consts::PI),
    };
    let list = |v: &[f64]| if v.is_empty() { "-".to_string() } else { v.iter().map(|x| format!("{:.2}", x * pos)).collect::<Vec<_>>().join(" ") };
    let mut s = String::new();
    let outside = rep.runs.first().map_or("", |r| r.plateau_column.as_str());
    let _ = writeln!(s, "| run | case | status | particles | dx [mm] | engine | kernel | hourglass | first fracture [us] | at [{pos_unit}] | fragments | necks | necks at [{pos_unit}] | {outside} end | growth, last third | max neck ep | wall [s] |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rep.runs {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} |",
            r.label,
            r.case,
            r.status,
            r.particles,
            opt(r.dx_m, |d| format!("{:.4}", d * 1e3)),
            r.engine,
            r.kernel_mode.as_deref().unwrap_or("-"),
            opt(r.hourglass, crate::output::plot::tick),
            opt(r.first_fracture_time_s, |t| format!("{:.3}", t * 1e6)),
            list(&r.first_fracture_at),
            r.fragments,
            r.necks,
            list(&r.neck_at),
            opt(r.plateau.map(|p| p.strain), |x| format!("{x:.4}")),
            r.plateau.map_or("-".into(), |p| format!("{:+.4} ({})", p.growth_last_third, r.plateau_state)),
            opt(r.max_neck_ep, |x| format!("{x:.4}")),
            r.wall_s,
        );
    }
    let _ = writeln!(s, "\nAgainst the reference `{}` (the last run given), tolerance {}%:\n", rep.reference, rep.tolerance * 100.0);
    let _ = writeln!(s, "| run | first fracture time | verdict | plateau strain | verdict |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for r in &rep.runs {
        let _ = writeln!(s, "| {} | {} | {} | {} | {} |", r.label, pct(r.first_fracture_time_rel_diff), r.first_fracture_time_verdict, pct(r.plateau_strain_rel_diff), r.plateau_strain_verdict);
    }
    let _ = writeln!(s, "\nResolutions agree (first fracture time and plateau strain within {}% of the reference): {}", rep.tolerance * 100.0, if rep.agree { "yes" } else { "no" });
    s
}
