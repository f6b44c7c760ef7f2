//! Run outputs, never half-written: every file is written beside its final name and renamed into place
//! (series.csv grows during the run one whole line at a time, see [`Series`]).

pub mod figures;
pub mod heatmap;
pub mod plot;
pub mod profile;

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

pub mod failures;
pub mod frames;
pub mod mcap_file;
pub mod vtk;

/// Writes `bytes` to `dir/name` atomically (temporary file + rename).
pub fn write_atomic(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(dir, name, |w| w.write_all(bytes))
}

/// [`write_atomic`] of what `fill` writes (buffered), for files too large to hold in memory first.
pub fn write_atomic_with(dir: &Path, name: &str, fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>) -> std::io::Result<()> {
    let tmp = dir.join(format!(".{name}.partial"));
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        fill(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    }
    std::fs::rename(&tmp, dir.join(name))
}

/// summary.json (SPEC §11 measurements and run health).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub case: String,
    /// The crate version that wrote it (`merge` refuses runs of different versions).
    pub version: String,
    pub engine: String,
    pub adapter: String,
    pub particles: usize,
    pub pairs: usize,
    pub steps: u64,
    pub dt_s: f64,
    pub end_time_s: f64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub energy_residual: f64,
    /// `completed`, `diverged` or `interrupted`.
    pub status: String,
    /// Why a run did not complete (the step, particle and quantity where it diverged).
    pub message: Option<String>,
    /// A diverged run: the step at which it was detected, the particle and the quantity named
    /// (`velocity`, ... for non-finite values, `J`, `cfl`, `energy_residual`; see `analysis::divergence`).
    /// Null otherwise.
    pub diverged_step: Option<u64>,
    pub diverged_particle: Option<usize>,
    pub diverged_quantity: Option<String>,
    /// Particles whose `corrected` kernel fell back to `shepard` (SPEC §7).
    pub kernel_fallbacks: usize,
    /// Which engine ran and why (`--engine auto|gpu|cpu`, engine::select).
    pub engine_choice: String,
    /// The passes and pair terms run, and those skipped with why (engine::plan).
    pub passes_run: Vec<String>,
    pub passes_skipped: Vec<crate::engine::plan::Skipped>,
    /// First time some section is crossed by no active pair, detected when failures happen (SPEC §11).
    pub first_fracture_time_s: Option<f64>,
    /// Where: the cut sections at that time (bar: `x` [m]; ring: angle [rad]).
    pub first_fracture_at: Vec<f64>,
    /// Resolution of `first_fracture_time_s`: the steps between failure checks times `dt` [s].
    pub first_fracture_resolution_s: f64,
    pub fragments: usize,
    pub failed_particles: usize,
    /// Largest damage of a particle that has not failed (how close the rest is to `D_c`).
    pub max_damage: f64,
    /// Necks of the final cross-section profile (SPEC §11), fractured ones included.
    pub necks: usize,
    /// Where (bar: `x` [m]; ring: reference angle [rad]).
    pub neck_at: Vec<f64>,
    /// Rings only: the loading and probe measurements.
    #[serde(flatten)]
    pub ring: Option<RingSummary>,
}

/// The ring measurements of summary.json (SPEC §8, §11).
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct RingSummary {
    /// Mean radial velocity at 40 us (interpolated between the steps around it); null if the run ended before.
    pub radial_velocity_40us_m_s: Option<f64>,
    pub mean_temperature_40us_K: Option<f64>,
    /// Largest coil and ring currents over every step [A].
    pub peak_I1_A: f64,
    pub peak_I2_A: f64,
    /// Highest particle temperature at any output row [K].
    pub max_temperature_K: f64,
    /// Reference angles of the bins of `probe_neck_ep`, `probe_near_ep`, `probe_opposite_ep` [rad].
    pub probe_angles_rad: [f64; 3],
}

/// series.csv, grown in place during the run: every row is one complete line written straight to the file
/// (no buffering), so the file can be read live and is whole after an interruption or a divergence.
pub struct Series {
    dir: PathBuf,
    file: std::fs::File,
}

impl Series {
    /// Starts series.csv with `header`.
    pub fn create(dir: &Path, header: &[&str]) -> std::io::Result<Series> {
        Series::resume(dir, header, &[])
    }

    /// Rewrites series.csv (atomically) as `header` and the `rows` so far, then goes on appending to it.
    pub fn resume(dir: &Path, header: &[&str], rows: &[Vec<f64>]) -> std::io::Result<Series> {
        write_atomic(dir, "series.csv", series_text(header, rows).as_bytes())?;
        let file = std::fs::OpenOptions::new().append(true).open(dir.join("series.csv"))?;
        Ok(Series { dir: dir.to_path_buf(), file })
    }

    /// Appends one row as one write.
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        let mut line = values.iter().map(|&v| cell(v)).collect::<Vec<_>>().join(",");
        line.push('\n');
        self.file.write_all(line.as_bytes())
    }

    /// Replaces series.csv by `header` and `rows` (atomically): the rings' end-of-run rewrite with the probe
    /// columns.
    pub fn replace(self, header: &[&str], rows: &[Vec<f64>]) -> std::io::Result<()> {
        drop(self.file);
        write_atomic(&self.dir, "series.csv", series_text(header, rows).as_bytes())
    }

    /// Ends the file (synced to disk).
    pub fn finish(self) -> std::io::Result<()> {
        self.file.sync_all()
    }
}

fn series_text(header: &[&str], rows: &[Vec<f64>]) -> String {
    let mut text = header.join(",");
    text.push('\n');
    for r in rows {
        text.push_str(&r.iter().map(|&v| cell(v)).collect::<Vec<_>>().join(","));
        text.push('\n');
    }
    text
}

/// A CSV cell: integers as integers, other numbers in the shortest exponent form that reads back exactly.
fn cell(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:e}")
    }
}
