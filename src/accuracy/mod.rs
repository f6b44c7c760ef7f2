//! `ringsph-gpu bench accuracy`: run time against error. The analytic cases (elastic pulse, breathing
//! ring) and the bar, at 2-3 resolutions, both kernel modes, f64 (cpu) and f32 (gpu), each row with its
//! wall time and its error against the analytic answer or the finest f64 run. Writes `accuracy.json`,
//! `accuracy.md` and `accuracy.png` (a Pareto plot).

pub mod cases;
mod report;

use std::path::PathBuf;

use serde::Serialize;

use crate::engine::EngineKind;

/// One kernel mode with its stabilisation (`shepard` always without hourglass: the config refuses both).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub mode: &'static str,
    /// A fixed hourglass coefficient at every resolution, or `None`: the shipped numerics
    /// (`numerics.preset = "stabilised"`, whose coefficient holds the penalty length below dx = 0.125 mm).
    pub hourglass: Option<f64>,
}

impl Variant {
    pub fn sets(&self) -> Vec<String> {
        let numerics = match self.hourglass {
            Some(h) => format!("numerics.hourglass={h:?}"),
            None => "numerics.preset=\"stabilised\"".into(),
        };
        vec![format!("kernel.mode=\"{}\"", self.mode), numerics]
    }

    pub fn label(&self) -> String {
        match self.hourglass {
            Some(h) => format!("{} hg {h}", self.mode),
            None => format!("{} shipped", self.mode),
        }
    }
}

/// `shepard` (the paper's numerics), `corrected` without stabilisation, and `corrected` with the shipped
/// numerics (hourglass control as the shipped cases have it at each resolution).
pub fn variants() -> Vec<Variant> {
    vec![
        Variant { mode: "shepard", hourglass: Some(0.0) },
        Variant { mode: "corrected", hourglass: Some(0.0) },
        Variant { mode: "corrected", hourglass: None },
    ]
}

/// The cases of the bench.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    Pulse,
    Ring,
    Bar,
}

impl Case {
    pub fn parse(s: &str) -> Result<Case, String> {
        match s {
            "pulse" | "elastic-pulse" => Ok(Case::Pulse),
            "ring" | "ring-elastic" => Ok(Case::Ring),
            "bar" | "bar-5k" => Ok(Case::Bar),
            _ => Err(format!("unknown accuracy case {s:?}: pulse, ring or bar")),
        }
    }

    /// Resolutions [mm], coarse to fine; `--quick` keeps the two coarsest.
    pub fn resolutions(self, quick: bool) -> Vec<f64> {
        let all: &[f64] = match self {
            Case::Pulse => &[0.25, 1.0 / 6.0, 0.125],
            Case::Ring => &[0.25, 1.0 / 6.0],
            Case::Bar => &[0.25, 0.125, 0.0625],
        };
        all.iter().copied().take(if quick { 2 } else { all.len() }).collect()
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Options {
    pub out: PathBuf,
    pub quick: bool,
    pub cases: Vec<Case>,
    pub engines: Vec<EngineKind>,
    /// Simulated time of the bar runs [s].
    pub bar_end: f64,
    /// The command line, recorded in the JSON.
    pub command: String,
}

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub dx_mm: f64,
    pub particles: usize,
    pub engine: String,
    pub adapter: String,
    pub precision: String,
    pub kernel_mode: String,
    /// The variant ([`Variant::label`]): `shepard hg 0`, `corrected hg 0`, `corrected shipped`.
    pub numerics: String,
    /// The hourglass coefficient the run used.
    pub hourglass: f64,
    /// Wall time of the steps and the measurement's looks at the state (setup excluded) [s].
    pub wall_s: f64,
    pub steps: u64,
    pub simulated_s: f64,
    /// Null for the reference rows (and failed runs).
    pub error: Option<f64>,
    pub error_definition: String,
    /// Bar rows: the error of `end_force_N` (definition as `error`).
    pub error_force: Option<f64>,
    /// Pulse: the measured speed [m/s]; ring: the measured period [s].
    pub measured: Option<f64>,
    /// Pulse: `sqrt(E/rho)` [m/s]; ring: `2 pi R / sqrt(E/rho)` [s].
    pub analytic: Option<f64>,
    /// Largest energy residual seen (SPEC §11).
    pub energy_residual: f64,
    /// The bar's reference (finest cpu run of its variant).
    pub reference: bool,
    /// `completed`, or why not.
    pub status: String,
}

/// The whole table.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub command: String,
    pub quick: bool,
    pub cpu_threads: usize,
    /// The gpu adapter, or null when the gpu rows were skipped.
    pub gpu_adapter: Option<String>,
    /// Why the gpu rows are missing (no adapter, or not asked for); null when they ran.
    pub gpu_skipped: Option<String>,
    pub bar_end_s: f64,
    pub rows: Vec<Row>,
}

fn progress(r: &Row) {
    eprintln!(
        "  {:<13} dx {:.4} mm {:>6} particles  {} {} {:<17} (hg {}): {:8.2} s, {} steps, error {}{}  [{}]",
        r.case,
        r.dx_mm,
        r.particles,
        r.engine,
        r.precision,
        r.numerics,
        crate::output::plot::tick(r.hourglass),
        r.wall_s,
        r.steps,
        r.error.map_or("-".into(), |e| format!("{e:.3e}")),
        r.error_force.map_or(String::new(), |e| format!(" (force {e:.3e})")),
        r.status
    );
}

/// Runs the bench and writes its outputs; returns the report and its markdown table.
pub fn bench(opts: &Options) -> Result<(Report, String), String> {
    let io = |e: std::io::Error| format!("{}: {e}", opts.out.display());
    std::fs::create_dir_all(&opts.out).map_err(io)?;
    let mut engines = opts.engines.clone();
    let (mut gpu_adapter, mut gpu_skipped) = (None, None);
    if engines.contains(&EngineKind::Gpu) {
        let scene = std::sync::Arc::new(cases::pulse_config(0.25, variants()[0])?.build_scene());
        match cases::engine(EngineKind::Gpu, scene) {
            Ok(e) => gpu_adapter = Some(e.adapter()),
            Err(why) => {
                eprintln!("notice: no gpu adapter ({why}): the gpu rows are skipped");
                gpu_skipped = Some(format!("no gpu adapter: {why}"));
                engines.retain(|k| *k != EngineKind::Gpu);
            }
        }
    } else {
        gpu_skipped = Some("not asked for (--engines)".into());
    }
    let mut rows = Vec::new();
    for &case in &opts.cases {
        let dxs = case.resolutions(opts.quick);
        match case {
            Case::Pulse | Case::Ring => {
                for v in variants() {
                    for &kind in &engines {
                        for &dx in &dxs {
                            let r = if case == Case::Pulse { cases::pulse(dx, v, kind)? } else { cases::ring(dx, v, kind)? };
                            progress(&r);
                            rows.push(r);
                        }
                    }
                }
            }
            Case::Bar => rows.extend(bar_rows(opts, &engines, &dxs)?),
        }
    }
    let report = Report {
        command: opts.command.clone(),
        quick: opts.quick,
        cpu_threads: rayon::current_num_threads(),
        gpu_adapter,
        gpu_skipped,
        bar_end_s: opts.bar_end,
        rows,
    };
    let table = report::markdown(&report);
    let json = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    crate::output::write_atomic(&opts.out, "accuracy.json", json.as_bytes()).map_err(io)?;
    crate::output::write_atomic(&opts.out, "accuracy.md", table.as_bytes()).map_err(io)?;
    report::plot(&report, &opts.out)?;
    Ok((report, table))
}

/// The bar rows of every variant: the finest cpu run first (the reference), then the coarser cpu runs
/// and the gpu runs at the resolutions coarser than the reference's.
fn bar_rows(opts: &Options, engines: &[EngineKind], dxs: &[f64]) -> Result<Vec<Row>, String> {
    let runs = opts.out.join("runs");
    let mut rows = Vec::new();
    let Some((&finest, coarser)) = dxs.split_last() else { return Ok(rows) };
    for v in variants() {
        let (mut reference, ref_series) = cases::bar(finest, v, EngineKind::Cpu, opts.bar_end, &runs)?;
        reference.reference = true;
        reference.error_definition = "reference (error 0 by definition)".into();
        progress(&reference);
        let ep: Vec<(f64, f64)> = ref_series.iter().map(|p| (p.0, p.1)).collect();
        let force: Vec<(f64, f64)> = ref_series.iter().map(|p| (p.0, p.2)).collect();
        let mut variant_rows = vec![reference];
        for &kind in engines {
            for &dx in coarser {
                let (mut r, series) = cases::bar(dx, v, kind, opts.bar_end, &runs)?;
                let run_ep: Vec<(f64, f64)> = series.iter().map(|p| (p.0, p.1)).collect();
                let run_force: Vec<(f64, f64)> = series.iter().map(|p| (p.0, p.2)).collect();
                r.error = Some(cases::rms_relative(&run_ep, &ep));
                r.error_force = Some(cases::rms_relative(&run_force, &force));
                progress(&r);
                variant_rows.push(r);
            }
        }
        rows.extend(variant_rows);
    }
    Ok(rows)
}
