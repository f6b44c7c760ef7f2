//! The runs of `bench accuracy`: the elastic pulse, the breathing ring and the bar, one row each.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use super::{Row, Variant};
use crate::analysis::{energy_terms, waves, EnergyLedger};
use crate::config::{apply_override, Config};
use crate::engine::cpu::CpuEngine;
use crate::engine::gpu::GpuEngine;
use crate::engine::{Engine, EngineKind, State};
use crate::run::{run, RunOptions};
use crate::scene::Scene;

/// The case names of the rows.
pub const PULSE: &str = "elastic-pulse";
pub const RING: &str = "ring-elastic";
pub const BAR: &str = "bar-5k";

pub const PULSE_ERROR: &str = "|c - sqrt(E/rho)| / sqrt(E/rho), c = speed of the quarter-amplitude level of a 1 m/s pulse from x = 8 to 18 mm (tests/verification.rs)";
pub const RING_ERROR: &str = "|T - 2 pi R / sqrt(E/rho)| / (2 pi R / sqrt(E/rho)), T = time between the zero crossings of the mean radial velocity at T/4 and 5T/4 (tests/ring.rs)";
pub const BAR_ERROR: &str = "rms over the reference's output times of neck_ep - neck_ep_ref (linear interpolation in time), / max |neck_ep_ref|; reference: the finest cpu (f64) run of the same kernel mode and hourglass";
pub const BAR_FORCE_ERROR: &str = "as error, for end_force_N";

/// An engine of `kind` for a scene, without the runner's fallback: a gpu row must run on a gpu adapter.
pub fn engine(kind: EngineKind, scene: Arc<Scene>) -> Result<Box<dyn Engine>, String> {
    Ok(match kind {
        EngineKind::Cpu => Box::new(CpuEngine::new(scene)),
        EngineKind::Gpu => Box::new(GpuEngine::new(scene)?),
        EngineKind::Auto => return Err("the accuracy bench names its engines: cpu or gpu, not auto".into()),
    })
}

pub fn kind_name(kind: EngineKind) -> &'static str {
    match kind {
        EngineKind::Cpu => "cpu",
        EngineKind::Gpu => "gpu",
        EngineKind::Auto => "auto",
    }
}

fn precision(kind: EngineKind) -> &'static str {
    match kind {
        EngineKind::Cpu => "f64",
        EngineKind::Gpu => "f32",
        EngineKind::Auto => "f64 or f32",
    }
}

/// A `key="<mm> mm"` override.
fn mm(key: &str, value_mm: f64) -> String {
    format!("{key}=\"{value_mm} mm\"")
}

/// The pulse bar at spacing `dx_mm` with the variant's kernel and hourglass.
pub fn pulse_config(dx_mm: f64, v: Variant) -> Result<Config, String> {
    let mut t: toml::Table = toml::from_str(waves::PULSE_BAR).map_err(|e| e.to_string())?;
    for s in [mm("bar.dx", dx_mm)].into_iter().chain(v.sets()) {
        apply_override(&mut t, &s).map_err(|e| e.0)?;
    }
    Config::from_table(&t, PULSE).map_err(|e| e.0)
}

/// A row with the fields every case fills from its scene and engine.
fn row(case: &str, dx_mm: f64, scene: &Scene, kind: EngineKind, adapter: String, v: Variant, definition: &str) -> Row {
    Row {
        case: case.into(),
        dx_mm,
        particles: scene.len(),
        engine: kind_name(kind).into(),
        adapter,
        precision: precision(kind).into(),
        kernel_mode: v.mode.into(),
        numerics: v.label(),
        hourglass: scene.numerics.hourglass,
        wall_s: 0.0,
        steps: 0,
        simulated_s: 0.0,
        error: None,
        error_definition: definition.into(),
        error_force: None,
        measured: None,
        analytic: None,
        energy_residual: f64::NAN,
        reference: false,
        status: "completed".into(),
    }
}

/// Every `every`-th look enters the energy ledger (each entry costs about one step).
struct Ledger<'a> {
    scene: &'a Scene,
    ledger: EnergyLedger,
    looks: u64,
    every: u64,
    last: Option<State>,
}

impl<'a> Ledger<'a> {
    fn new(scene: &'a Scene, start: &State, every: u64) -> Self {
        let mut ledger = EnergyLedger::default();
        ledger.add(&energy_terms(scene, start));
        Ledger { scene, ledger, looks: 0, every, last: None }
    }
    fn look(&mut self, st: &State) {
        self.looks += 1;
        if self.looks.is_multiple_of(self.every) {
            self.ledger.add(&energy_terms(self.scene, st));
        }
        self.last = Some(st.clone());
    }
    /// The largest residual, the last state included; the last state's step and time.
    fn finish(mut self) -> (f64, u64, f64) {
        let (step, time) = self.last.as_ref().map_or((0, 0.0), |s| (s.step, s.time));
        if let Some(st) = self.last.take() {
            self.ledger.add(&energy_terms(self.scene, &st));
        }
        (self.ledger.max_residual, step, time)
    }
}

/// Fills a row's measured value and its relative error against `analytic` (or the failure).
fn against_analytic(r: &mut Row, measured: Result<f64, String>, analytic: f64) {
    r.analytic = Some(analytic);
    match measured {
        Ok(x) => {
            r.measured = Some(x);
            r.error = Some((x / analytic - 1.0).abs());
        }
        Err(e) => r.status = format!("failed: {e}"),
    }
}

/// The elastic pulse at `dx_mm`: error = relative error of its speed against `sqrt(E/rho)`.
pub fn pulse(dx_mm: f64, v: Variant, kind: EngineKind) -> Result<Row, String> {
    let cfg = pulse_config(dx_mm, v)?;
    let mut scene = cfg.build_scene();
    waves::apply_pulse(&mut scene);
    let scene = Arc::new(scene);
    let mut eng = engine(kind, scene.clone())?;
    let mut r = row(PULSE, dx_mm, &scene, kind, eng.adapter(), v, PULSE_ERROR);
    eng.set_dt(scene.stable_dt(waves::PULSE_V0, 1.0));
    let c_bar = waves::bar_speed(&scene);
    let mut ledger = Ledger::new(&scene, &eng.observe(), 25);
    let t0 = Instant::now();
    let c = waves::pulse_speed(&mut *eng, &scene, 4, &mut |st| ledger.look(st));
    eng.finish();
    r.wall_s = t0.elapsed().as_secs_f64();
    (r.energy_residual, r.steps, r.simulated_s) = ledger.finish();
    against_analytic(&mut r, c, c_bar);
    Ok(r)
}

/// The breathing ring (`ring-elastic`) at `dx_mm`: error = relative error of the breathing period against
/// the thin ring's.
pub fn ring(dx_mm: f64, v: Variant, kind: EngineKind) -> Result<Row, String> {
    let mut sets = vec![mm("ring.dx", dx_mm)];
    sets.extend(v.sets());
    let cfg = Config::shipped(RING, &sets).map_err(|e| e.0)?;
    let scene = Arc::new(cfg.build_scene());
    let mut eng = engine(kind, scene.clone())?;
    let mut r = row(RING, dx_mm, &scene, kind, eng.adapter(), v, RING_ERROR);
    let v0 = cfg.loading.radial_velocity.abs();
    let dt = scene.stable_dt(v0, 1.0);
    eng.set_dt(dt);
    let period = waves::thin_ring_period(&scene);
    // About 200 looks per period: the linear interpolation of a zero crossing is then exact to ~1e-5 of T.
    let every = ((period / dt / 200.0).floor() as u64).max(1);
    let mut ledger = Ledger::new(&scene, &eng.observe(), 10);
    let t0 = Instant::now();
    let measured = waves::breathing_period(&mut *eng, &scene, every, &mut |st| ledger.look(st));
    eng.finish();
    r.wall_s = t0.elapsed().as_secs_f64();
    (r.energy_residual, r.steps, r.simulated_s) = ledger.finish();
    against_analytic(&mut r, measured, period);
    Ok(r)
}

/// A bar run's `(t, neck_ep, end_force_N)` series.
pub type BarSeries = Vec<(f64, f64, f64)>;

/// bar-5k with model1 and al6061-o (no damage) at `dx_mm` to `end_s`, through the runner (outputs in
/// `runs/`). The error is filled in against the reference later.
pub fn bar(dx_mm: f64, v: Variant, kind: EngineKind, end_s: f64, runs: &Path) -> Result<(Row, BarSeries), String> {
    let mut sets = vec!["model=model1".to_string(), "material.preset=\"al6061-o\"".into(), mm("bar.dx", dx_mm), format!("time.end={end_s}")];
    sets.extend(v.sets());
    let cfg = Config::shipped(BAR, &sets).map_err(|e| e.0)?;
    let out = runs.join(format!("bar-{}-dx{:.4}mm-{}", v.label().replace(' ', "-"), dx_mm, kind_name(kind)));
    let s = run(&cfg, &RunOptions { engine: kind, out: out.clone(), steps: None, quiet: true })?;
    if s.engine != kind_name(kind) {
        return Err(format!("the bar ran on the {} engine, not {}", s.engine, kind_name(kind)));
    }
    let scene = cfg.build_scene();
    let mut r = row(BAR, dx_mm, &scene, kind, s.adapter.clone(), v, BAR_ERROR);
    r.wall_s = s.wall_s;
    r.steps = s.steps;
    r.simulated_s = s.end_time_s;
    r.energy_residual = s.energy_residual;
    r.status = s.status.clone();
    if let Some(m) = s.message {
        r.status = format!("{}: {m}", s.status);
    }
    Ok((r, read_series(&out.join("series.csv"))?))
}

/// `t_s`, `neck_ep` and `end_force_N` of a series.csv.
pub fn read_series(path: &Path) -> Result<BarSeries, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or(format!("{}: no column {name}", path.display()));
    let (t, ep, f) = (col("t_s")?, col("neck_ep")?, col("end_force_N")?);
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap_or(f64::NAN)).collect();
            Ok((v[t], v[ep], v[f]))
        })
        .collect()
}

/// `y` of the polyline `points` (sorted by `x`) at `x`, clamped to its ends.
fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    let k = points.partition_point(|p| p.0 < x);
    if k == 0 {
        return points[0].1;
    }
    if k == points.len() {
        return points[k - 1].1;
    }
    let (a, b) = (points[k - 1], points[k]);
    if b.0 == a.0 { b.1 } else { a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0) }
}

/// RMS over the reference's times (up to the end of both) of `run - reference`, relative to the reference's
/// largest magnitude.
pub fn rms_relative(run: &[(f64, f64)], reference: &[(f64, f64)]) -> f64 {
    let (Some(last_run), Some(last_ref)) = (run.last(), reference.last()) else { return f64::NAN };
    let t_end = last_run.0.min(last_ref.0) * (1.0 + 1e-9);
    let scale = reference.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let d: Vec<f64> = reference.iter().filter(|p| p.0 <= t_end).map(|p| interpolate(run, p.0) - p.1).collect();
    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt() / scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_relative_of_a_shifted_series() {
        let reference: Vec<(f64, f64)> = (0..=10).map(|k| (k as f64, 2.0 * k as f64)).collect();
        let run: Vec<(f64, f64)> = (0..=20).map(|k| (0.5 * k as f64, k as f64 + 0.2)).collect();
        // run(t) = 2 t + 0.2 everywhere: rms 0.2 over a reference maximum of 20.
        assert!((rms_relative(&run, &reference) - 0.01).abs() < 1e-12);
        assert_eq!(rms_relative(&reference, &reference), 0.0);
        assert_eq!(interpolate(&run, 100.0), 20.2);
    }
}
