//! Throughput figures (measured, never asserted): `ringsph-gpu bench` runs each case on each engine and
//! writes `bench.json` (one [`Row`] per case x engine, see README "How fast it is") besides the printed
//! table: particle-steps/s, pair-interactions/s, the estimated memory traffic against the measured copy
//! bandwidth, time per pass, what each skippable pair term costs, peak memory.

pub mod hardware;
pub mod traffic;

use std::fmt::Write;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::engine::cpu::CpuEngine;
use crate::engine::gpu::GpuEngine;
use crate::engine::plan::Skipped;
use crate::engine::{Engine, EngineKind, Pass, State, STEP_PASSES};
use crate::output::write_atomic;
use crate::engine::select;
use crate::run::speed_and_dilatation;
use crate::scene::Scene;

pub use hardware::peak_rss;

/// The cases `bench` runs by default.
pub const DEFAULT_CASES: [&str; 4] = ["bar-5k", "bar-45k", "bar-366k", "7kv"];

/// The mean time of one pass [ms].
#[derive(Clone, Debug, Serialize)]
pub struct PassTime {
    pub pass: String,
    pub ms: f64,
}

/// A pass or term the case skips, with the time of its pass as run (the cost of skipping).
#[derive(Clone, Debug, Serialize)]
pub struct SkipTime {
    pub pass: String,
    pub why: String,
    /// Time of the pass that holds it (`xsph`: position; `hourglass`, `viscosity`: force) as run [ms].
    pub pass_ms: f64,
}

/// What a pair term costs: its pass timed with the term on and off (one of them on an engine built with the
/// term toggled: `xsph_eps` 0 / 0.5, `hourglass` 0 / 0.3, `viscosity` (0, 0) / (1, 2)).
#[derive(Clone, Debug, Serialize)]
pub struct TermCost {
    /// `xsph`, `hourglass` or `viscosity`.
    pub term: String,
    pub pass: String,
    /// Whether the case has it on.
    pub on_in_case: bool,
    pub pass_ms_on: f64,
    pub pass_ms_off: f64,
    /// `pass_ms_on - pass_ms_off`: what skipping the term saves per step [ms].
    pub saves_ms_per_step: f64,
}

/// How the timed steps' speed varied: the ms per step of each of `chunks` equal runs of consecutive steps
/// (each ends with `Engine::finish`, so on the gpu engine with a wait for the device).
#[derive(Clone, Debug, Serialize)]
pub struct StepSpread {
    pub chunks: usize,
    pub min_ms: f64,
    pub median_ms: f64,
    pub max_ms: f64,
}

/// Runs of consecutive steps the timed steps are cut into for [`StepSpread`] (fewer where there are fewer
/// steps).
const SPREAD_CHUNKS: u64 = 10;

impl StepSpread {
    fn of(mut ms: Vec<f64>) -> StepSpread {
        ms.sort_by(f64::total_cmp);
        let n = ms.len();
        let median = if n % 2 == 1 { ms[n / 2] } else { 0.5 * (ms[n / 2 - 1] + ms[n / 2]) };
        StepSpread { chunks: n, min_ms: ms[0], median_ms: median, max_ms: ms[n - 1] }
    }
}

/// One case on one engine.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub case: String,
    pub engine: String,
    /// Simulated time at which the timed steps started (`--from`, then 2 warm-up steps) [s].
    pub from_time_s: f64,
    /// Why this engine ran (`--engine auto|gpu|cpu`).
    pub engine_choice: String,
    pub adapter: String,
    /// cpu: rayon threads; gpu: 1 (one host thread records the steps).
    pub threads: usize,
    pub particles: usize,
    pub pairs: usize,
    pub steps: u64,
    /// Scene build and engine start [s].
    pub setup_s: f64,
    pub wall_s: f64,
    /// The spread of the ms per step over runs of the timed steps (this machine's noise within the bench).
    pub step_ms_spread: StepSpread,
    /// gpu engine: the host time to record one of the timed steps (its commands, from the encoder to the
    /// finished command buffer) [us]; null on the cpu engine. The engine records the next submission while the
    /// device runs the last, so on a device faster than that a step takes this long: the host's bound.
    pub host_record_us_per_step: Option<f64>,
    /// gpu engine: the host time to submit one of the timed steps (`queue.submit` of the recorded batches, per
    /// step) [us]; null on the cpu engine. Like the recording, it is host work that a device faster than it
    /// waits for.
    pub host_submit_us_per_step: Option<f64>,
    /// gpu engine: the dispatches one step records on the device (`Engine::dispatches_per_step`); null on the
    /// cpu engine.
    pub dispatches_per_step: Option<u32>,
    /// gpu engine: how many of those are indirect (the fracture pass's: zero workgroups while nothing fails).
    pub indirect_dispatches_per_step: Option<u32>,
    /// Whether a step forms `F`, `Fdot` and the stress update in one dispatch (`Engine::fuses_deformation_and_stress`:
    /// the gpu engine where the adapter binds the fused pass's 18 storage buffers and the pair loops run one
    /// thread a particle; false on the cpu engine).
    pub fuses_deformation_and_stress: bool,
    /// gpu engine: what a dispatch of the case's particle count in threads costs on the adapter right after
    /// one that wrote its buffer (`hardware::gpu_dispatch_cost`, a trivial probe on a device of its own)
    /// [us]; null on the cpu engine.
    pub dispatch_us: Option<f64>,
    /// gpu engine: what an indirect dispatch of zero workgroups costs between two such (the same probe) [us].
    pub empty_indirect_dispatch_us: Option<f64>,
    /// The host copy of the state that each output row of a run takes (`Engine::observe`), median of
    /// [`HOST_READS`] after the timed steps [ms]. On the gpu engine it is the device-to-host read-back; a run
    /// of `R` rows spends `R` times this on it (see `run::run_with`).
    pub observe_ms: f64,
    /// The read of the failure counter that a run makes every `check_every` steps where particles can fail
    /// (`Engine::failures`, the fracture watch's check), median of [`HOST_READS`] [ms].
    pub failure_check_ms: f64,
    pub particle_steps_per_s: f64,
    pub pair_interactions_per_s: f64,
    /// Estimated bytes moved per particle-step (bench::traffic's model).
    pub bytes_per_particle_step: f64,
    /// `bytes_per_particle_step * particle_steps_per_s`.
    pub bytes_per_s: f64,
    /// The measured copy bandwidth of the engine's memory (cpu: host memcpy; gpu: buffer-to-buffer copy on
    /// the adapter) [bytes/s, read + written].
    pub copy_bandwidth_bytes_per_s: f64,
    /// `bytes_per_s / copy_bandwidth_bytes_per_s`.
    pub bandwidth_fraction: f64,
    pub pass_ms: Vec<PassTime>,
    /// Device time of each pass within whole steps, from timestamp queries (gpu engine where the adapter has
    /// them; null otherwise) [ms per step].
    pub pass_device_ms: Option<Vec<PassTime>>,
    pub passes_run: Vec<String>,
    pub passes_skipped: Vec<SkipTime>,
    pub term_costs: Vec<TermCost>,
    /// Peak resident host memory during the case's timed steps (VmHWM, reset before each case) [bytes].
    pub peak_host_bytes: u64,
    /// Device memory the engine allocated (gpu, wgpu's allocator report; 0 on the cpu engine) [bytes].
    pub device_bytes: u64,
    /// `device_bytes / particles`.
    pub device_bytes_per_particle: f64,
}

/// bench.json.
#[derive(Clone, Debug, Serialize)]
pub struct BenchFile {
    pub command: String,
    /// Logical CPUs of the machine.
    pub cpus: usize,
    /// Whether the peak memory was reset between cases (else each peak includes the earlier cases').
    pub peak_reset_per_case: bool,
    /// The bytes-per-particle-step model (bench::traffic).
    pub traffic_model: String,
    pub rows: Vec<Row>,
}

const TRAFFIC_MODEL: &str = "per pass run: the per-particle arrays read and written once each (gpu: f32 vec4 buffers; cpu: f64 arrays), plus per pair of each neighbour loop the neighbour index and active bit (cpu: and the cached kernel value and gradient where cached); neighbours' data counted as cache hits (compulsory traffic, a lower bound)";

fn engine_of(name: &str, scene: Arc<Scene>) -> Result<Box<dyn Engine>, String> {
    Ok(if name == "gpu" { Box::new(GpuEngine::new(scene)?) } else { Box::new(CpuEngine::new(scene)) })
}

/// Sets the stable dt, advances untimed to `from` (at that dt), then 2 warm-up steps (pipelines, caches);
/// returns the simulated time reached.
fn start(engine: &mut dyn Engine, scene: &Scene, from: f64) -> Result<f64, String> {
    let st = engine.observe();
    let (v_max, j_max) = speed_and_dilatation(&st);
    let t0 = st.time;
    drop(st);
    let dt = scene.stable_dt(v_max, j_max);
    engine.set_dt(dt);
    let steps = (from / dt).ceil() as u64 + 2;
    engine.advance(steps)?;
    engine.finish();
    Ok(t0 + steps as f64 * dt)
}

/// Host reads timed for [`Row::observe_ms`] and [`Row::failure_check_ms`].
const HOST_READS: usize = 5;

/// The median time of [`HOST_READS`] calls of `f` [ms].
fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut ms: Vec<f64> = (0..HOST_READS)
        .map(|_| {
            let t = Instant::now();
            f();
            1e3 * t.elapsed().as_secs_f64()
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    ms[HOST_READS / 2]
}

/// Mean time of `reps` runs of `pass` [ms].
fn time_pass(engine: &mut dyn Engine, pass: Pass, reps: u64) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        engine.run_pass(pass);
    }
    engine.finish();
    1e3 * t.elapsed().as_secs_f64() / reps as f64
}

/// The case's scene with one pair term toggled, and the pass that holds it.
fn toggled(scene: &Scene, term: &str) -> (Scene, Pass, bool) {
    let mut s = scene.clone();
    let n = &mut s.numerics;
    match term {
        "xsph" => {
            let on = n.xsph_eps > 0.0;
            n.xsph_eps = if on { 0.0 } else { 0.5 };
            (s, Pass::Position, on)
        }
        "hourglass" => {
            let on = n.hourglass > 0.0;
            n.hourglass = if on { 0.0 } else { 0.3 };
            (s, Pass::Force, on)
        }
        _ => {
            let on = n.viscosity_on();
            n.viscosity = if on { [0.0, 0.0] } else { [1.0, 2.0] };
            (s, Pass::Force, on)
        }
    }
}

/// One case on one engine: `steps` timed steps, then each pass `steps / 4` times, then the pair terms.
/// Returns the row and its printed table.
pub fn throughput(cfg: &Config, kind: EngineKind, steps: u64, from: f64, bandwidth: &mut Bandwidth) -> Result<(Row, String), String> {
    hardware::reset_peak_rss();
    let t0 = Instant::now();
    let scene = Arc::new(cfg.build_scene());
    let (mut engine, engine_choice) = select::make(kind, scene.clone(), true)?;
    let from_time_s = start(&mut *engine, &scene, from)?;
    let setup_s = t0.elapsed().as_secs_f64();
    engine.host_record_s_per_step(); // from here on
    engine.host_submit_s_per_step();
    let t = Instant::now();
    let chunks = SPREAD_CHUNKS.min(steps).max(1);
    let (mut chunk_ms, mut done) = (Vec::new(), 0);
    for c in 1..=chunks {
        let k = steps * c / chunks - done;
        let tc = Instant::now();
        engine.advance(k)?;
        engine.finish();
        chunk_ms.push(1e3 * tc.elapsed().as_secs_f64() / k as f64); // k >= 1: chunks <= steps
        done += k;
    }
    let wall = t.elapsed().as_secs_f64();
    let host_record_us_per_step = engine.host_record_s_per_step().map(|s| 1e6 * s);
    let host_submit_us_per_step = engine.host_submit_s_per_step().map(|s| 1e6 * s);
    let step_ms_spread = StepSpread::of(chunk_ms);
    let observe_ms = median_ms(|| drop(engine.observe()));
    let failure_check_ms = median_ms(|| {
        engine.failures();
    });
    let (n, pairs) = (scene.len() as f64, scene.pairs.len() as f64);
    let reps = (steps / 4).max(1);
    // The device memory of the steps (the passes timed alone below may add the gpu engine's `Fdot`).
    let device_bytes = engine.device_bytes().unwrap_or(0);
    let pass_ms: Vec<PassTime> =
        [Pass::Kernel].into_iter().chain(STEP_PASSES).map(|p| PassTime { pass: p.name(), ms: time_pass(&mut *engine, p, reps) }).collect();
    let pass_device_ms = engine.pass_device_ms(reps).map(|t| t.into_iter().map(|(pass, ms)| PassTime { pass, ms }).collect());
    let peak_host_bytes = peak_rss().unwrap_or(0);
    // With --from, the toggled engines below time their pass at this case's state (after the timed steps;
    // taken after the peak memory so as not to count in it).
    let at_case = if from > 0.0 { engine.snapshot() } else { State::default() };
    let plan = engine.passes(&scene);
    let name = engine.name();
    let adapter = engine.adapter();
    let dispatches = engine.dispatches_per_step();
    let fused = engine.fuses_deformation_and_stress();
    drop(engine);
    let dispatch_cost = if dispatches.is_some() { Some(hardware::gpu_dispatch_cost(scene.len() as u32)?) } else { None };
    let ms_of = |p: Pass| pass_ms.iter().find(|t| t.pass == p.name()).map_or(0.0, |t| t.ms);
    let holder = |pass: &str| match pass {
        "xsph" => Pass::Position,
        "hourglass" | "viscosity" => Pass::Force,
        "loading" => Pass::Loading,
        _ => Pass::Fracture,
    };
    let passes_skipped = plan.skipped.iter().map(|Skipped { pass, why }| SkipTime { pass: pass.clone(), why: why.clone(), pass_ms: ms_of(holder(pass)) }).collect();
    let mut term_costs = Vec::new();
    for term in ["xsph", "hourglass", "viscosity"] {
        let (other, pass, on) = toggled(&scene, term);
        let other = Arc::new(other);
        let mut e = engine_of(name, other.clone())?;
        start(&mut *e, &other, 0.0)?;
        if from > 0.0 {
            e.load(&at_case); // the same particles and pairs
        }
        let (case_ms, other_ms) = (ms_of(pass), time_pass(&mut *e, pass, reps));
        let (pass_ms_on, pass_ms_off) = if on { (case_ms, other_ms) } else { (other_ms, case_ms) };
        term_costs.push(TermCost { term: term.into(), pass: pass.name(), on_in_case: on, pass_ms_on, pass_ms_off, saves_ms_per_step: pass_ms_on - pass_ms_off });
    }
    let bytes = traffic::bytes_per_particle_step(&scene, name, &plan, fused);
    let copy = bandwidth.of(name)?;
    let pss = n * steps as f64 / wall;
    let row = Row {
        case: cfg.case.clone(),
        engine: name.to_string(),
        from_time_s,
        engine_choice,
        adapter,
        threads: if name == "cpu" { rayon::current_num_threads() } else { 1 },
        particles: scene.len(),
        pairs: scene.pairs.len(),
        steps,
        setup_s,
        wall_s: wall,
        step_ms_spread,
        host_record_us_per_step,
        host_submit_us_per_step,
        dispatches_per_step: dispatches.map(|d| d.0),
        indirect_dispatches_per_step: dispatches.map(|d| d.1),
        fuses_deformation_and_stress: fused,
        dispatch_us: dispatch_cost.map(|c| c.dependent_us),
        empty_indirect_dispatch_us: dispatch_cost.map(|c| c.empty_indirect_us),
        observe_ms,
        failure_check_ms,
        particle_steps_per_s: pss,
        pair_interactions_per_s: pairs * steps as f64 / wall,
        bytes_per_particle_step: bytes,
        bytes_per_s: bytes * pss,
        copy_bandwidth_bytes_per_s: copy,
        bandwidth_fraction: bytes * pss / copy,
        pass_ms,
        pass_device_ms,
        passes_run: plan.run,
        passes_skipped,
        term_costs,
        peak_host_bytes,
        device_bytes,
        device_bytes_per_particle: device_bytes as f64 / n,
    };
    let text = table(&row);
    Ok((row, text))
}

/// Steps of the timestamp-query timing (`GpuEngine::pass_device_ms` of `steps / 4`, at most
/// [`MAX_TIMED_STEPS`](crate::engine::gpu::MAX_TIMED_STEPS)).
fn reps_timed(steps: u64) -> u64 {
    (steps / 4).clamp(1, crate::engine::gpu::MAX_TIMED_STEPS)
}

/// The printed table of a row.
fn table(r: &Row) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "case {}  engine {}  adapter {}", r.case, r.engine, r.adapter);
    let _ = writeln!(out, "engine choice: {}", r.engine_choice);
    let _ = writeln!(out, "particles {}  pairs {}  (setup {:.2} s)", r.particles, r.pairs, r.setup_s);
    let _ = writeln!(out, "from t = {:.3} us:", r.from_time_s * 1e6);
    let _ = writeln!(out, "{} steps in {:.3} s: {:.3e} particle-steps/s, {:.3e} pair-interactions/s", r.steps, r.wall_s, r.particle_steps_per_s, r.pair_interactions_per_s);
    let sp = &r.step_ms_spread;
    let _ = writeln!(out, "ms per step in {} runs of the timed steps: median {:.3}, min {:.3}, max {:.3}", sp.chunks, sp.median_ms, sp.min_ms, sp.max_ms);
    if let (Some(rec), Some(sub)) = (r.host_record_us_per_step, r.host_submit_us_per_step) {
        let _ = writeln!(
            out,
            "host time to record a step: {rec:.1} us, to submit it: {sub:.1} us; {:.1} us in all (the least a step can take on this host, whatever the device)",
            rec + sub
        );
    }
    let _ = writeln!(out, "host reads: the state for an output row {:.3} ms, the failure counter {:.3} ms", r.observe_ms, r.failure_check_ms);
    if let (Some(k), Some(ind), Some(x), Some(y)) = (r.dispatches_per_step, r.indirect_dispatches_per_step, r.dispatch_us, r.empty_indirect_dispatch_us) {
        let _ = writeln!(
            out,
            "device dispatches: {k} a step ({ind} of them indirect); on this adapter one of {} threads after one that wrote its buffer takes {x:.1} us, an indirect one of zero workgroups {y:.1} us: ~{:.0} us a step of dispatches alone while nothing fails",
            r.particles,
            (k - ind) as f64 * x + ind as f64 * y
        );
    }
    let _ = writeln!(
        out,
        "~{:.0} bytes per particle-step: {:.2} GB/s of {:.2} GB/s copy bandwidth ({:.1}%)",
        r.bytes_per_particle_step,
        r.bytes_per_s / 1e9,
        r.copy_bandwidth_bytes_per_s / 1e9,
        100.0 * r.bandwidth_fraction
    );
    let _ = writeln!(out, "time per pass ({} repetitions each):", (r.steps / 4).max(1));
    for p in &r.pass_ms {
        let _ = writeln!(out, "  {:<12} {:9.3} ms", p.pass, p.ms);
    }
    match &r.pass_device_ms {
        Some(times) => {
            let _ = writeln!(out, "device time per pass within whole steps (timestamp queries, {} steps):", reps_timed(r.steps));
            for p in times {
                let _ = writeln!(out, "  {:<12} {:9.3} ms", p.pass, p.ms);
            }
        }
        None if r.engine == "gpu" => {
            let _ = writeln!(out, "device time per pass: the adapter has no timestamp queries");
        }
        None => {}
    }
    for s in &r.passes_skipped {
        let _ = writeln!(out, "  skipped {:<10} ({})", s.pass, s.why);
    }
    for c in &r.term_costs {
        let _ = writeln!(out, "  {:<10} {} pass {:.3} ms on, {:.3} ms off: skipping saves {:.3} ms per step", c.term, c.pass, c.pass_ms_on, c.pass_ms_off, c.saves_ms_per_step);
    }
    let _ = writeln!(out, "peak resident memory {:.0} MB", r.peak_host_bytes as f64 / 1e6);
    if r.device_bytes > 0 {
        let _ = writeln!(out, "device memory {:.0} MB ({:.0} bytes per particle)", r.device_bytes as f64 / 1e6, r.device_bytes_per_particle);
    }
    out
}

/// The copy bandwidths, measured once per engine kind on first use.
#[derive(Default)]
pub struct Bandwidth {
    cpu: Option<f64>,
    gpu: Option<f64>,
}

impl Bandwidth {
    fn of(&mut self, engine: &str) -> Result<f64, String> {
        let slot = if engine == "gpu" { &mut self.gpu } else { &mut self.cpu };
        if slot.is_none() {
            *slot = Some(if engine == "gpu" { hardware::gpu_copy_bandwidth()? } else { hardware::host_copy_bandwidth() });
        }
        Ok(slot.unwrap())
    }
}

/// Every case on every engine; prints each table as it is done and writes `out/bench.json` at the end.
pub fn bench(cases: &[Config], engines: &[EngineKind], steps: u64, from: f64, out: &Path, command: &str) -> Result<BenchFile, String> {
    let io = |e: std::io::Error| format!("{}: {e}", out.display());
    // Before the output directory (select::make checks it again for each case).
    for &kind in engines {
        select::check_setting(kind)?;
    }
    std::fs::create_dir_all(out).map_err(io)?;
    let mut bandwidth = Bandwidth::default();
    let mut rows = Vec::new();
    for cfg in cases {
        for &kind in engines {
            let (row, text) = throughput(cfg, kind, steps, from, &mut bandwidth)?;
            println!("{text}");
            rows.push(row);
        }
    }
    let file = BenchFile {
        command: command.to_string(),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        peak_reset_per_case: hardware::reset_peak_rss(),
        traffic_model: TRAFFIC_MODEL.to_string(),
        rows,
    };
    let json = serde_json::to_string_pretty(&file).expect("serialisable bench");
    write_atomic(out, "bench.json", json.as_bytes()).map_err(io)?;
    Ok(file)
}
