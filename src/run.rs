//! One run of a case: scene, engine, the step loop with periodic snapshots, measurements and outputs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::analysis::{first_non_finite, series_row, EnergyLedger, SeriesRow};
use crate::config::Config;
use crate::engine::cpu::CpuEngine;
use crate::engine::gpu::GpuEngine;
use crate::engine::{Engine, EngineKind, State};
use crate::output::{write_atomic, Series, Summary};
use crate::scene::Scene;

/// How to run a case (the CLI's flags other than the config itself).
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub engine: EngineKind,
    pub out: PathBuf,
    /// Run exactly this many steps instead of up to the case's end time.
    pub steps: Option<u64>,
    pub quiet: bool,
}

/// Set by Ctrl-C; the loop stops at the next snapshot with status `interrupted`.
fn interrupted() -> &'static AtomicBool {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // A second handler cannot be installed (e.g. inside a test harness): then Ctrl-C just kills.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
}

/// The engine of `kind` for a scene; `gpu` falls back to `cpu` with a printed notice when no adapter exists.
pub fn make_engine(kind: EngineKind, scene: Arc<Scene>, quiet: bool) -> Box<dyn Engine> {
    match kind {
        EngineKind::Cpu => Box::new(CpuEngine::new(scene)),
        EngineKind::Gpu => match GpuEngine::new(scene.clone()) {
            Ok(e) => Box::new(e),
            Err(why) => {
                if !quiet {
                    eprintln!("notice: gpu engine unavailable ({why}); running the cpu engine");
                }
                Box::new(CpuEngine::new(scene))
            }
        },
    }
}

/// Largest particle speed and largest `J` of a state (for the CFL step).
pub(crate) fn speed_and_dilatation(st: &State) -> (f64, f64) {
    let v = st.v.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max);
    let j = st
        .f
        .iter()
        .map(|f| nalgebra::Matrix3::from_row_slice(f).determinant())
        .filter(|j| j.is_finite())
        .fold(1.0, f64::max);
    (v, j)
}

/// Runs a validated case to its end time (or `opts.steps`), writing `config.toml`, `series.csv` and
/// `summary.json` into `opts.out`. I/O errors are returned as messages.
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<Summary, String> {
    let io = |e: std::io::Error| format!("{}: {e}", opts.out.display());
    let scene = Arc::new(cfg.build_scene());
    std::fs::create_dir_all(&opts.out).map_err(io)?;
    write_atomic(&opts.out, "config.toml", cfg.to_toml().as_bytes()).map_err(io)?;

    let mut engine = make_engine(opts.engine, scene.clone(), opts.quiet);
    if !opts.quiet {
        eprintln!(
            "{}: {} particles, {} pairs; engine {} on {}",
            cfg.case,
            scene.len(),
            scene.pairs.len(),
            engine.name(),
            engine.adapter()
        );
    }
    let flag = interrupted();
    let started = Instant::now();

    let mut state = engine.observe();
    let (v_max, j_max) = speed_and_dilatation(&state);
    let mut dt = scene.stable_dt(v_max, j_max);
    engine.set_dt(dt);
    // Steps left: a fixed count with --steps, else up to the end time at the current dt (which may change).
    let steps_left = |done: u64, time: f64, dt: f64| match opts.steps {
        Some(total) => total - done,
        None => ((cfg.end_time - time) / dt - 1e-9).ceil().max(0.0) as u64,
    };
    let every = ((cfg.output_interval / dt).round() as u64).max(1);
    let chunk = if cfg.dt_update_every > 0 { every.min(cfg.dt_update_every) } else { every };

    let mut series = Series::create(&opts.out, &SeriesRow::header(&scene)).map_err(io)?;
    let mut ledger = EnergyLedger::default();
    let intact = crate::analysis::fracture::fragments(&scene, &state, 0.01);
    let mut row = series_row(&scene, &state, intact);
    series.row(&row.values(&scene, ledger.add(&row))).map_err(io)?;

    let mut first_fracture = None;
    let mut status = "completed";
    let mut message = None;
    let mut done = 0u64;
    let mut last_dt_update = 0u64;
    let mut last_print = Instant::now();
    loop {
        let left = steps_left(done, state.time, dt);
        if left == 0 {
            break;
        }
        let n = chunk.min(left);
        engine.advance(n)?;
        done += n;
        drop(std::mem::take(&mut state)); // one host copy at a time (the 366k bar's is ~0.2 GB)
        state = engine.observe();
        if let Some((what, i)) = first_non_finite(&state) {
            status = "diverged";
            message = Some(format!("non-finite {what} at particle {i}, detected at step {}", state.step));
            break;
        }
        row = series_row(&scene, &state, intact);
        if first_fracture.is_none() && !row.cuts.is_empty() {
            first_fracture = Some((state.time, row.cuts.clone()));
        }
        series.row(&row.values(&scene, ledger.add(&row))).map_err(io)?;
        if cfg.dt_update_every > 0 && done - last_dt_update >= cfg.dt_update_every {
            let (v_max, j_max) = speed_and_dilatation(&state);
            dt = scene.stable_dt(v_max, j_max);
            engine.set_dt(dt);
            last_dt_update = done;
        }
        if !opts.quiet && last_print.elapsed().as_secs_f64() > 5.0 {
            last_print = Instant::now();
            let el = started.elapsed().as_secs_f64();
            let left = steps_left(done, state.time, dt);
            eprintln!(
                "  step {done} of ~{}  t = {:.3} us  {:.0}%  elapsed {el:.0} s, about {:.0} s left",
                done + left,
                state.time * 1e6,
                100.0 * done as f64 / (done + left) as f64,
                el * left as f64 / done as f64
            );
        }
        if flag.load(Ordering::SeqCst) {
            status = "interrupted";
            message = Some(format!("interrupted at step {}", state.step));
            break;
        }
    }
    series.finish().map_err(io)?;
    let wall = started.elapsed().as_secs_f64();
    let (steps, time) = (state.step, state.time);
    drop(state);
    let summary = Summary {
        case: cfg.case.clone(),
        engine: engine.name().to_string(),
        adapter: engine.adapter(),
        particles: scene.len(),
        pairs: scene.pairs.len(),
        steps,
        dt_s: dt,
        end_time_s: time,
        wall_s: wall,
        particle_steps_per_s: scene.len() as f64 * steps as f64 / wall.max(1e-9),
        energy_residual: ledger.max_residual,
        status: status.to_string(),
        message,
        kernel_fallbacks: engine.kernel_fallbacks(),
        first_fracture_time_s: first_fracture.as_ref().map(|f| f.0),
        first_fracture_at: first_fracture.map(|f| f.1).unwrap_or_default(),
        fragments: row.fragments,
        failed_particles: row.failed_particles,
    };
    let json = serde_json::to_string_pretty(&summary).expect("serialisable summary");
    write_atomic(&opts.out, "summary.json", json.as_bytes()).map_err(io)?;
    Ok(summary)
}
