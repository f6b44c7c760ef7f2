//! One run of a case: scene, engine, the step loop with periodic snapshots, measurements and outputs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::analysis::divergence::{check_energy, check_state, Divergence};
use crate::analysis::{energy_terms, necks, ring_means, series_row_of, zero_energy, EnergyLedger, EnergyTerms, SeriesRow};
use crate::bench::hardware::memtrace;
use crate::config::Config;
use crate::engine::{EngineKind, State};
use crate::loading::BodyMeans;
use crate::output::failures::FailureLog;
use crate::output::frames::{Mark, Recorder};
use crate::output::{write_atomic, Series, Summary};
use crate::scene::{Scene, SceneKind};

pub mod batch;
pub mod checkpoint;
mod finish;
mod progress;
mod watch;

use checkpoint::Checkpoint;
use progress::Progress;
use watch::FractureWatch;
use serde::{Deserialize, Serialize};

/// How to run a case (the CLI's flags other than the config itself).
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub engine: EngineKind,
    pub out: PathBuf,
    /// Run exactly this many steps instead of up to the case's end time.
    pub steps: Option<u64>,
    pub quiet: bool,
}

/// Set by Ctrl-C; the loop stops at the next output row with status `interrupted` (leaving a checkpoint).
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

/// The ring measurement time of SPEC §11 (`radial_velocity_40us`, the paper's nominal expansion speed).
pub const RING_MEASURE_TIME: f64 = 40e-6;

/// The steps to advance from `time` at `dt`, at most `n`, so that a ring stops at the last step before
/// [`RING_MEASURE_TIME`] and at the first after it (past it, `n`).
pub(crate) fn ring_stop(n: u64, time: f64, dt: f64) -> u64 {
    let before = ((RING_MEASURE_TIME - time) / dt).floor();
    if before == 0.0 {
        1
    } else if before >= 1.0 && (before as u64) < n {
        before as u64
    } else {
        n
    }
}

/// Checkpointing of a long run (README "Long runs"): `--checkpoint-every` and `--resume`.
#[derive(Default)]
pub struct Restart {
    /// Simulated time between checkpoints [s]; a run stopped by `--steps` or Ctrl-C leaves one anyway.
    pub every: Option<f64>,
    /// The checkpoint to continue from ([`checkpoint::read`] of `RunOptions::out`).
    pub from: Option<Checkpoint>,
}

/// Everything of the run loop that goes on from one output row to the next: with the engine's state, what a
/// checkpoint holds.
#[derive(Serialize, Deserialize)]
pub(crate) struct RunState {
    /// Fragments of the intact scene (the series' reference).
    intact: usize,
    /// Steps between output rows (at most `dt_update_every`), fixed at the start.
    chunk: u64,
    dt: f64,
    /// Steps done, the step of the next output row, the step of the last dt update.
    done: u64,
    next_row: u64,
    last_dt_update: u64,
    /// series.csv's rows so far (rings: without the probe columns) and, for rings, each row's ep per bin.
    rows: Vec<Vec<f64>>,
    ep_rows: Vec<(f64, Vec<f64>)>,
    ledger: EnergyLedger,
    failure_log: FailureLog,
    watch: FractureWatch,
    /// Rings: the last stop at or before 40 us, then the interpolated measurement.
    at_measure: Option<(f64, BodyMeans)>,
    measured: Option<BodyMeans>,
    max_temperature: f64,
    /// Of the last output row.
    fragments: usize,
    failed_particles: usize,
    /// Wall time of the run's segments before a resume [s].
    wall: f64,
    /// How far run.mcap and frames/ had gone at the checkpoint.
    recorded: Mark,
}

impl RunState {
    /// The bookkeeping of a run of `cfg` starting from `state` at `dt`, its fracture watch checking every
    /// `check` steps from `failures` failed particles (`Engine::check_every`, `Engine::failures`).
    fn start(cfg: &Config, scene: &Scene, state: &State, dt: f64, check: u64, failures: u64, out: &std::path::Path) -> std::io::Result<RunState> {
        let every = ((cfg.output_interval / dt).round() as u64).max(1);
        let chunk = if cfg.dt_update_every > 0 { every.min(cfg.dt_update_every) } else { every };
        Ok(RunState {
            intact: crate::analysis::fracture::fragments(scene, &state.active, 0.01),
            chunk,
            dt,
            done: 0,
            next_row: chunk,
            last_dt_update: 0,
            rows: Vec::new(),
            ep_rows: Vec::new(),
            ledger: EnergyLedger::default(),
            failure_log: FailureLog::new(out)?,
            watch: FractureWatch { check, failures, first: None, on: scene.model.damage },
            at_measure: None,
            measured: None,
            max_temperature: f64::NEG_INFINITY,
            fragments: 0,
            failed_particles: 0,
            wall: 0.0,
            recorded: Mark::default(),
        })
    }

    /// The row of the initial `state`, which starts series.csv (it grows row by row; rings: without the
    /// probe columns, added at the end) and the recordings in `out`.
    fn first_row(&mut self, cfg: &Config, scene: &Scene, state: &State, bins: &necks::Bins, out: &std::path::Path) -> std::io::Result<(Series, Recorder)> {
        let header = SeriesRow::header(scene);
        let mut series = Series::create(out, &header)?;
        let mut recorder = Recorder::create(out, scene, cfg.frame_every, &header)?;
        let (mut rest, _) = self.begin_row(cfg, scene, state);
        rest.record = true; // the first row is not checked for divergence (its residual is zero)
        let done = rest.form(scene, state, bins, &mut series, &mut recorder, &mut self.failure_log)?;
        self.end_row(done);
        Ok((series, recorder))
    }

    /// An output row at `state` (step `done`), first what the run's next decisions need: the energy terms,
    /// the energy residual and the next row's step; `Some` divergence where the residual says the run
    /// diverged. The rest of the row ([`RowRest::form`], then [`RunState::end_row`]) needs only the state and
    /// the failure history: the run forms it while the engine takes its next steps where the engine runs them
    /// on a device of its own ([`Engine::overlaps_rows`]).
    fn begin_row(&mut self, cfg: &Config, scene: &Scene, state: &State) -> (RowRest, Option<Divergence>) {
        self.next_row = self.done + self.chunk;
        let energy = energy_terms(scene, state);
        let residual = self.ledger.add(&energy);
        let diverged = check_energy(scene, state, residual, cfg.max_energy_residual);
        (RowRest { energy, residual, intact: self.intact, record: diverged.is_none() }, diverged)
    }

    /// [`RunState::begin_row`], [`RowRest::form`] and [`RunState::end_row`] in one.
    fn output_row(&mut self, cfg: &Config, scene: &Scene, state: &State, bins: &necks::Bins, series: &mut Series, recorder: &mut Recorder) -> std::io::Result<Option<Divergence>> {
        let (rest, diverged) = self.begin_row(cfg, scene, state);
        let done = rest.form(scene, state, bins, series, recorder, &mut self.failure_log)?;
        self.end_row(done);
        Ok(diverged)
    }

    /// Takes in a formed row ([`RowRest::form`]): its values and (rings) ep per bin, its fragment and
    /// failure counts, the hottest particle.
    fn end_row(&mut self, done: FormedRow) {
        self.rows.push(done.values);
        self.ep_rows.extend(done.ep);
        (self.fragments, self.failed_particles) = (done.fragments, done.failed_particles);
        self.max_temperature = self.max_temperature.max(done.max_temperature);
    }

    /// Whether the CFL step is to be re-evaluated at this stop (`time.dt_update_every` steps since the last).
    fn dt_update_due(&self, cfg: &Config) -> bool {
        cfg.dt_update_every > 0 && self.done - self.last_dt_update >= cfg.dt_update_every
    }

    /// Rings: the means at the last stop before 40 us, and at the first after it the interpolated measurement.
    fn measure_ring(&mut self, scene: &Scene, state: &State) {
        if self.measured.is_some() {
            return;
        }
        let m = ring_means(scene, state, 0);
        if state.time <= RING_MEASURE_TIME {
            self.at_measure = Some((state.time, m));
        } else if let Some((ta, ma)) = self.at_measure {
            let w = (RING_MEASURE_TIME - ta) / (state.time - ta);
            let lerp = |a: f64, b: f64| a + w * (b - a);
            self.measured = Some(BodyMeans {
                radius: lerp(ma.radius, m.radius),
                radial_velocity: lerp(ma.radial_velocity, m.radial_velocity),
                temperature: lerp(ma.temperature, m.temperature),
                mean_er: m.mean_er,
            });
        }
    }
}

/// A formed output row ([`RowRest::form`]).
struct FormedRow {
    values: Vec<f64>,
    /// Rings: `(t, ep per bin)` of the neck profile.
    ep: Option<(f64, Vec<f64>)>,
    fragments: usize,
    failed_particles: usize,
    /// The state's hottest particle [K].
    max_temperature: f64,
}

/// The part of an output row that needs only the state and the failure history ([`RunState::begin_row`]):
/// the series row (the fragments where particles failed, the ring's means, the zero-energy columns), the
/// failure history's record of the state, the row written to series.csv and the recording, the state
/// recorded (unless the run diverged there), and for rings the neck profile's ep per bin.
struct RowRest {
    energy: EnergyTerms,
    residual: f64,
    /// Fragments of the intact scene ([`RunState`]'s).
    intact: usize,
    /// Record the state (frames, run.mcap): not where the run diverged.
    record: bool,
}

impl RowRest {
    /// Forms and writes the rest of the row, for [`RunState::end_row`].
    fn form(self, scene: &Scene, state: &State, bins: &necks::Bins, series: &mut Series, recorder: &mut Recorder, log: &mut FailureLog) -> std::io::Result<FormedRow> {
        let mut row = series_row_of(scene, state, self.intact, self.energy);
        (row.zero_energy_mean, row.zero_energy_max) = zero_energy(scene, state);
        log.output_row(state)?;
        let values = row.values(scene, self.residual);
        series.row(&values)?;
        recorder.series(&values)?;
        if self.record {
            recorder.good(scene, state)?;
        }
        let ep = matches!(scene.kind, SceneKind::Ring { .. }).then(|| (state.time, necks::profile(scene, state, bins).ep_mean));
        let max_temperature = state.temp.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Ok(FormedRow { values, ep, fragments: row.fragments, failed_particles: row.failed_particles, max_temperature })
    }
}

/// Runs a validated case to its end time (or `opts.steps`), writing `config.toml`, `series.csv`,
/// `summary.json`, `failures.csv`, `first_failure.csv`, `profile.csv`, `run.mcap`, `run.pvd`, `frames/` (and for rings `ep_bins.csv`) into `opts.out`. I/O errors are returned as messages.
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<Summary, String> {
    run_with(cfg, opts, Restart::default())
}

/// [`run`] with checkpoints every `restart.every`, or continuing from `restart.from` (its directory is
/// `opts.out`; `opts.steps` then counts from the run's start).
pub fn run_with(cfg: &Config, opts: &RunOptions, restart: Restart) -> Result<Summary, String> {
    let io = |e: std::io::Error| format!("{}: {e}", opts.out.display());
    let forced_overlap = overlap_setting()?;
    let scene = Arc::new(cfg.build_scene());
    memtrace("scene built");
    // Before any output is written: select::make refuses a bad engine setting.
    let (mut engine, engine_choice) = crate::engine::select::make(opts.engine, scene.clone(), opts.quiet)?;
    memtrace("engine built");
    std::fs::create_dir_all(&opts.out).map_err(io)?;
    let config_toml = cfg.to_toml();
    write_atomic(&opts.out, "config.toml", config_toml.as_bytes()).map_err(io)?;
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
    let is_ring = matches!(scene.kind, SceneKind::Ring { .. });
    let bins = necks::bins(&scene);

    let (mut rs, mut state, mut series, mut recorder) = match restart.from {
        None => {
            let state = engine.observe();
            memtrace("first host copy");
            let (v_max, j_max) = speed_and_dilatation(&state);
            let dt = scene.stable_dt(v_max, j_max);
            engine.set_dt(dt);
            let mut rs = RunState::start(cfg, &scene, &state, dt, engine.check_every(), engine.failures(), &opts.out).map_err(io)?;
            let (series, recorder) = rs.first_row(cfg, &scene, &state, &bins, &opts.out).map_err(io)?;
            memtrace("first output row");
            (rs, state, series, recorder)
        }
        Some(ck) => {
            engine.load(&ck.state);
            engine.set_dt(ck.run.dt);
            if !opts.quiet {
                eprintln!("resuming at step {} (t = {:.3} us)", ck.state.step, ck.state.time * 1e6);
            }
            let header = SeriesRow::header(&scene);
            let series = Series::resume(&opts.out, &header, &ck.run.rows).map_err(io)?;
            // run.mcap, frames/ and run.pvd keep what was recorded up to the checkpoint.
            let recorder = Recorder::resume(&opts.out, &scene, cfg.frame_every, &header, ck.run.recorded, &ck.state).map_err(io)?;
            let mut rs = ck.run;
            rs.failure_log.attach(&opts.out).map_err(io)?;
            (rs, ck.state, series, recorder)
        }
    };
    let wall0 = rs.wall;
    // Steps left: a fixed count with --steps, else up to the end time at the current dt (which may change).
    let steps_left = |done: u64, time: f64, dt: f64| match opts.steps {
        Some(total) => total.saturating_sub(done),
        None => ((cfg.end_time - time) / dt - 1e-9).ceil().max(0.0) as u64,
    };
    let tick = |rs: &RunState, st: &State| progress::Tick { time: st.time, done: rs.done, failed: rs.failed_particles, fragments: rs.fragments };
    let mut progress = Progress::start(opts.quiet, scene.len(), opts.steps, cfg.end_time, &tick(&rs, &state));
    let next_checkpoint = |t: f64| restart.every.map(|every| ((t / every + 1e-9).floor() + 1.0) * every);
    let mut checkpoint_at = next_checkpoint(state.time);
    let engine_name = engine.name();
    let save = |rs: &mut RunState, state: &State| {
        rs.wall = wall0 + started.elapsed().as_secs_f64();
        checkpoint::write(&opts.out, &config_toml, engine_name, state, rs).map(|_| ())
    };

    // The steps of the next advance from `state`: to the next output row, at most what is left.
    let next_steps = |rs: &RunState, state: &State| {
        let mut n = (rs.next_row - rs.done).min(steps_left(rs.done, state.time, rs.dt));
        // Rings: stop at the last step before the measurement time and at the first after it.
        if is_ring && rs.measured.is_none() {
            n = ring_stop(n, state.time, rs.dt);
        }
        n
    };
    let overlap = forced_overlap.unwrap_or_else(|| engine.overlaps_rows());

    let mut status = "completed";
    let mut message = None;
    let mut diverged: Option<Divergence> = None;
    // Steps of the next advance already started (at the last output row, before the row was formed).
    let mut ahead = 0;
    loop {
        if steps_left(rs.done, state.time, rs.dt) == 0 {
            break;
        }
        let n = next_steps(&rs, &state);
        let at = (state.time, state.step, rs.dt);
        // No host copy while the engine steps (the cpu engine's neighbour-loop scratch), and one at a time
        // (the 366k bar's is ~0.16 GB).
        drop(std::mem::take(&mut state));
        rs.watch.advance(&mut *engine, &scene, n, at, &mut rs.failure_log, std::mem::take(&mut ahead))?;
        rs.done += n;
        memtrace("steps (no host copy)");
        let stop = flag.load(Ordering::SeqCst);
        // At an output row whose next advance does not hang on what the row finds, that advance's first
        // steps go to the device as soon as the state's copy is taken, before the host reads it: the device
        // then waits neither for the copy nor for the checks below. (Where the run ends here instead, by
        // a divergence, the engine is put back to this state after the loop.)
        let time = watch::time_after(at.0, at.2, n);
        let early = if overlap && !stop { next_advance_known(cfg, &rs, is_ring, steps_left(rs.done, time, rs.dt), time) } else { None };
        state = match early {
            Some(k) => {
                ahead = k;
                engine.observe_then_start(k)?
            }
            None => engine.observe(),
        };
        memtrace("host copy");
        if let Some(d) = check_state(&scene, &state, rs.dt) {
            diverged = Some(d);
            break;
        }
        if is_ring {
            rs.measure_ring(&scene, &state);
        }
        progress.update(&tick(&rs, &state));
        let end = steps_left(rs.done, state.time, rs.dt) == 0;
        let at_row = rs.done == rs.next_row;
        if !at_row {
            if !end {
                continue; // an extra stop for the measurement, not an output row
            }
            if opts.steps.is_some() {
                // Stopped between rows by --steps: the checkpoint is the state as a longer run has it here,
                // before this run's final row.
                recorder.flush().map_err(io)?;
                rs.recorded = recorder.mark();
                save(&mut rs, &state).map_err(io)?;
            }
        }
        let (rest, d) = rs.begin_row(cfg, &scene, &state);
        if d.is_some() {
            let done = rest.form(&scene, &state, &bins, &mut series, &mut recorder, &mut rs.failure_log).map_err(io)?;
            rs.end_row(done);
            diverged = d;
            break;
        }
        if rs.dt_update_due(cfg) {
            let (v_max, j_max) = speed_and_dilatation(&state);
            rs.dt = scene.stable_dt(v_max, j_max);
            engine.set_dt(rs.dt);
            rs.last_dt_update = rs.done;
        }
        if overlap && !end && !stop && ahead == 0 {
            // The next advance's first steps (up to its first failure check) go to the device now, and the
            // row is formed while it takes them; the advance then goes on from there.
            ahead = rs.watch.first_check(next_steps(&rs, &state));
            engine.start_advance(ahead)?;
        }
        let done = rest.form(&scene, &state, &bins, &mut series, &mut recorder, &mut rs.failure_log).map_err(io)?;
        rs.end_row(done);
        if at_row && (stop || (end && opts.steps.is_some()) || checkpoint_at.is_some_and(|t| state.time >= t)) {
            recorder.flush().map_err(io)?;
            rs.recorded = recorder.mark();
            save(&mut rs, &state).map_err(io)?;
            checkpoint_at = next_checkpoint(state.time);
        }
        if stop {
            status = "interrupted";
            message = Some(format!("interrupted at step {}", state.step));
            break;
        }
    }
    if ahead != 0 {
        // Steps started ahead of a row where the run then ended (a divergence): the engine back to the row's
        // state, of which the summary's engine fields tell.
        engine.load(&state);
    }
    progress.finish();
    let ending = finish::Ending {
        engine: engine.name(),
        engine_choice,
        plan: engine.passes(&scene),
        adapter: engine.adapter(),
        loading: engine.loading(),
        kernel_fallbacks: engine.kernel_fallbacks(),
        status,
        message,
        diverged,
        wall: wall0 + started.elapsed().as_secs_f64(),
    };
    drop(engine); // the end of the run needs only the final state
    finish::finish(cfg, &opts.out, &scene, state, rs, series, recorder, &bins, ending)
}

/// The steps the run's next advance starts with ([`FractureWatch::first_check`]) where they are known before
/// the state of this stop is seen: at an output row (`rs.done` at `rs.next_row`, time `time`, `left` steps
/// left) that is not the run's last, with no dt update due, and (rings before the 40 us measurement) the same
/// whether or not this stop makes the measurement. `None` elsewhere: the run then decides after the row's
/// checks, as the loop's `next_steps`.
fn next_advance_known(cfg: &Config, rs: &RunState, is_ring: bool, left: u64, time: f64) -> Option<u64> {
    if rs.done != rs.next_row || left == 0 || rs.dt_update_due(cfg) {
        return None;
    }
    // The next row is `chunk` steps on (RunState::begin_row).
    let n = rs.chunk.min(left);
    let first = rs.watch.first_check(n);
    if is_ring && rs.measured.is_none() && rs.watch.first_check(ring_stop(n, time, rs.dt)) != first {
        return None;
    }
    Some(first)
}

/// Whether the run starts the next steps before it forms an output row, where the environment's
/// `RINGSPH_OVERLAP_ROWS` says (`1`: on, `0`: off, on any engine; results are the same either way, to the
/// bit, only when the work is done changes); `None`: as the engine has it ([`Engine::overlaps_rows`]).
fn overlap_setting() -> Result<Option<bool>, String> {
    let expected = "1 (form output rows while the engine steps) or 0 (not)";
    crate::engine::env_setting("RINGSPH_OVERLAP_ROWS", expected, |v| match v {
        "1" => Some(true),
        "0" => Some(false),
        _ => None,
    })
}
