//! Many realisations of one case side by side in one scene on one engine (README "Ensembles and sweeps",
//! "Batched on the gpu engine"): [`run_batch`] steps the batched scene ([`Scene::batch`]) and, at every stop,
//! splits the batched state into each realisation's own and drives that realisation's bookkeeping as a single
//! run does ([`RunState`]: series rows, energy ledger, failure log, fracture watch, 40 us measurement), ending
//! each with the single run's end-of-run block. Each realisation writes a single run's outputs into its own
//! directory, and they equal that run's: bit for bit on the cpu engine, to f32 round-off on the gpu engine.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use super::finish::{finish, Ending};
use super::progress::{Progress, Tick};
use super::{interrupted, ring_stop, speed_and_dilatation, RunState};
use crate::analysis::divergence::{check_state, Divergence};
use crate::analysis::necks;
use crate::config::Config;
use crate::engine::{Engine, EngineKind, State};
use crate::output::frames::Recorder;
use crate::output::{write_atomic, Series, Summary};
use crate::scene::{Scene, SceneKind};

/// How to run a batch (the CLI's flags other than the configs and their directories).
#[derive(Clone, Debug)]
pub struct BatchOptions {
    pub engine: EngineKind,
    pub quiet: bool,
    /// Run exactly this many steps instead of up to the end time (as `RunOptions::steps`).
    pub steps: Option<u64>,
}

/// Where one realisation sits in the batched scene: its particles, pairs and bodies.
struct Part {
    particles: Range<usize>,
    pairs: Range<usize>,
    bodies: Range<usize>,
}

impl Part {
    /// Its part of a batched state: the per-particle arrays sliced to its particles, the active-pair bits
    /// re-packed from its pairs, the loading of its bodies.
    fn split(&self, st: &State) -> State {
        let r = self.particles.clone();
        let mut active = vec![0u32; self.pairs.len().div_ceil(32)];
        for (j, k) in self.pairs.clone().enumerate() {
            if st.pair_active(k) {
                active[j / 32] |= 1 << (j % 32);
            }
        }
        State {
            step: st.step,
            time: st.time,
            dt: st.dt,
            u: st.u[r.clone()].to_vec(),
            v: st.v[r.clone()].to_vec(),
            acc: st.acc[r.clone()].to_vec(),
            f: st.f[r.clone()].to_vec(),
            fdot: if st.fdot.is_empty() { Vec::new() } else { st.fdot[r.clone()].to_vec() },
            f_offset: if st.f_offset.is_empty() { Vec::new() } else { st.f_offset[r.clone()].to_vec() },
            s: st.s[r.clone()].to_vec(),
            p: st.p[r.clone()].to_vec(),
            ep: st.ep[r.clone()].to_vec(),
            d: st.d[r.clone()].to_vec(),
            temp: st.temp[r.clone()].to_vec(),
            e: st.e[r.clone()].to_vec(),
            wp: st.wp[r.clone()].to_vec(),
            epdot: st.epdot[r.clone()].to_vec(),
            wext: st.wext[r.clone()].to_vec(),
            wbody: st.wbody[r.clone()].to_vec(),
            wstab: st.wstab[r.clone()].to_vec(),
            failed: st.failed[r.clone()].to_vec(),
            active,
            kernel: if st.kernel.is_empty() { Vec::new() } else { st.kernel[r].to_vec() },
            loading: st.loading.get(self.bodies.clone()).map(<[_]>::to_vec).unwrap_or_default(),
        }
    }
}

/// One realisation of a batch: its part of the batched scene, and its own run's bookkeeping.
struct Member<'a> {
    cfg: &'a Config,
    out: &'a Path,
    scene: Scene,
    bins: necks::Bins,
    part: Part,
    rs: RunState,
    series: Series,
    recorder: Recorder,
    /// Set when its run ended before the batch's (diverged): its last state and why.
    ended: Option<(State, Divergence)>,
}

/// Runs the validated `cfgs` (one case differing only in `damage.seed`: same geometry, dt, loading, end
/// time and output interval, `time.dt_update_every = 0`) side by side as one scene on one engine, each
/// writing a single run's outputs ([`super::run`]) into its `outs` entry, and returns their summaries in
/// order. Each summary's `wall_s` is the batch's wall time divided by the number of realisations (its share
/// of the batch). Configs that cannot share a scene are refused with a message naming what differs.
pub fn run_batch(cfgs: &[Config], outs: &[PathBuf], opts: &BatchOptions) -> Result<Vec<Summary>, String> {
    let first = cfgs.first().ok_or("batch: no configs")?;
    if outs.len() != cfgs.len() {
        return Err(format!("batch: {} configs but {} output directories", cfgs.len(), outs.len()));
    }
    for c in cfgs {
        if c.dt_update_every != 0 {
            return Err(format!("{}: time.dt_update_every = {}: a batch runs one fixed dt (set it to 0)", c.case, c.dt_update_every));
        }
        if c.output_interval != first.output_interval {
            return Err(format!("{}: output.interval = {:e} s differs from {:e} s of the batch's first", c.case, c.output_interval, first.output_interval));
        }
    }
    let scenes: Vec<Scene> = cfgs.iter().map(Config::build_scene).collect();
    let batched = Arc::new(Scene::batch(&scenes)?);
    let (mut engine, engine_choice) = crate::engine::select::make(opts.engine, batched.clone(), opts.quiet)?;
    if !opts.quiet {
        eprintln!(
            "batch of {} x {}: {} particles, {} pairs; engine {} on {}",
            cfgs.len(),
            first.case,
            batched.len(),
            batched.pairs.len(),
            engine.name(),
            engine.adapter()
        );
    }
    let started = Instant::now();
    let mut state = engine.observe();
    let (v_max, j_max) = speed_and_dilatation(&state);
    let dt = batched.stable_dt(v_max, j_max);
    engine.set_dt(dt);

    let mut members = Vec::with_capacity(cfgs.len());
    let (mut n0, mut b0) = (0, 0);
    for ((cfg, out), scene) in cfgs.iter().zip(outs).zip(scenes) {
        let io = |e: std::io::Error| format!("{}: {e}", out.display());
        std::fs::create_dir_all(out).map_err(io)?;
        write_atomic(out, "config.toml", cfg.to_toml().as_bytes()).map_err(io)?;
        let (particles, bodies) = (n0..n0 + scene.len(), b0..b0 + scene.bodies.len());
        let pairs = batched.pairs.offsets[particles.start] as usize..batched.pairs.offsets[particles.end] as usize;
        (n0, b0) = (particles.end, bodies.end);
        let part = Part { particles, pairs, bodies };
        let sub = part.split(&state);
        let mut rs = RunState::start(cfg, &scene, &sub, dt, engine.check_every(), 0, out).map_err(io)?;
        let bins = necks::bins(&scene);
        let (series, recorder) = rs.first_row(cfg, &scene, &sub, &bins, out).map_err(io)?;
        let m = Member { cfg, out, scene, bins, part, rs, series, recorder, ended: None };
        members.push(m);
    }

    let is_ring = matches!(batched.kind, SceneKind::Ring { .. });
    let (chunk, end_time) = (members[0].rs.chunk, first.end_time);
    let steps_left = |done: u64, time: f64| match opts.steps {
        Some(total) => total.saturating_sub(done),
        None => ((end_time - time) / dt - 1e-9).ceil().max(0.0) as u64,
    };
    let tick = |members: &[Member], done: u64, st: &State| Tick {
        time: st.time,
        done,
        failed: members.iter().map(|m| m.rs.failed_particles).sum(),
        fragments: members.iter().map(|m| m.rs.fragments).sum(),
    };
    let mut progress = Progress::start(opts.quiet, batched.len(), opts.steps, end_time, &tick(&members, 0, &state));
    let flag = interrupted();
    let (mut done, mut next_row) = (0u64, chunk);
    let mut status = "completed";
    let mut message = None;
    while members.iter().any(|m| m.ended.is_none()) {
        let left = steps_left(done, state.time);
        if left == 0 {
            break;
        }
        let mut n = (next_row - done).min(left);
        // Rings: stop at the last step before the measurement time and at the first after it (as `run`).
        if is_ring {
            n = ring_stop(n, state.time, dt);
        }
        advance(&mut *engine, &batched, &mut members, n, (state.time, state.step, dt))?;
        done += n;
        drop(std::mem::take(&mut state));
        state = engine.observe();
        let end = steps_left(done, state.time) == 0;
        let at_row = done == next_row;
        if at_row {
            next_row = done + chunk;
        }
        for m in members.iter_mut().filter(|m| m.ended.is_none()) {
            m.rs.done = done;
            let sub = m.part.split(&state);
            if let Some(d) = check_state(&m.scene, &sub, dt) {
                m.ended = Some((sub, d));
                continue;
            }
            if is_ring {
                m.rs.measure_ring(&m.scene, &sub);
            }
            if !at_row && !end {
                continue; // an extra stop for the measurement, not an output row
            }
            let io = |e: std::io::Error| format!("{}: {e}", m.out.display());
            if let Some(d) = m.rs.output_row(m.cfg, &m.scene, &sub, &m.bins, &mut m.series, &mut m.recorder).map_err(io)? {
                m.ended = Some((sub, d));
            }
        }
        progress.update(&tick(&members, done, &state));
        if flag.load(Ordering::SeqCst) && (at_row || end) {
            status = "interrupted";
            message = Some(format!("interrupted at step {}", state.step));
            break;
        }
    }
    progress.finish();
    let wall = started.elapsed().as_secs_f64() / members.len() as f64;
    let (name, adapter) = (engine.name(), engine.adapter());
    let snapshot = engine.snapshot();
    let mut summaries = Vec::with_capacity(members.len());
    for mut m in members {
        let kernel_fallbacks = snapshot.kernel[m.part.particles.clone()].iter().filter(|k| k.fallback).count();
        let (last, diverged) = match m.ended.take() {
            Some((st, d)) => (st, Some(d)),
            None => (m.part.split(&state), None),
        };
        let failures = last.failed.iter().filter(|&&f| f).count() as u64;
        let plan = crate::engine::plan::PassPlan::of(&m.scene, failures);
        let ending = Ending { engine: name, engine_choice: engine_choice.clone(), plan, adapter: adapter.clone(), loading: last.loading.clone(), kernel_fallbacks, status, message: message.clone(), diverged, wall };
        summaries.push(finish(m.cfg, m.out, &m.scene, last, m.rs, m.series, m.recorder, &m.bins, ending)?);
    }
    Ok(summaries)
}

/// Advances the batch `steps` from `(t0, step0)` at `dt` with each running realisation's fracture watch
/// (`FractureWatch::advance` of a single run): after every `check` steps in which the engine's failure
/// count rose, the state is observed and each realisation whose own count rose logs its failures and, until
/// its first cut, searches its active pairs for one.
fn advance(engine: &mut dyn Engine, batched: &Scene, members: &mut [Member], steps: u64, (t0, step0, dt): (f64, u64, f64)) -> Result<(), String> {
    if !batched.model.damage {
        return engine.advance(steps);
    }
    let check = members[0].rs.watch.check;
    let mut total: u64 = members.iter().map(|m| m.rs.watch.failures).sum();
    let (mut done, mut t) = (0, t0);
    while done < steps {
        let k = check.min(steps - done);
        engine.advance(k)?;
        done += k;
        (0..k).for_each(|_| t += dt);
        let f = engine.failures();
        if f == total {
            continue;
        }
        total = f;
        let st = engine.observe();
        for m in members.iter_mut().filter(|m| m.ended.is_none()) {
            let own = st.failed[m.part.particles.clone()].iter().filter(|&&x| x).count() as u64;
            let w = &mut m.rs.watch;
            if own == w.failures {
                continue;
            }
            let sub = m.part.split(&st);
            m.rs.failure_log.failed(&m.scene, t, step0 + done, w.failures, own, || sub.clone()).map_err(|e| format!("{}: {e}", m.out.display()))?;
            w.failures = own;
            if w.first.is_none() {
                if let Some(at) = crate::analysis::fracture::first_cut(&m.scene, &sub.active) {
                    w.first = Some((t, at));
                }
            }
        }
    }
    Ok(())
}
