//! The WGSL engine: the passes of `src/engine/mod.rs` as compute shaders on wgpu, in f32, with the whole
//! state resident in storage buffers (layout in `buffers.rs`). Steps are recorded many to a submission, all
//! in one compute pass (dispatches only: no copy or clear inside a step), each submission's while the one
//! before it runs, also across `advance` calls (`GpuEngine::prepared`); nothing is read back inside
//! `advance`. The fracture pass (`fracture.rs`) is recorded in every step and
//! sized on the GPU by the stress pass's failure count: indirect dispatches of zero workgroups while
//! nothing fails. Ring scenes with currents record the loading pass (`loading.wgsl`: reduction, circuit,
//! heating) first in every step, on the device too: only `loading()`, `failures()` and the state
//! transfers read anything back.

pub mod buffers;
pub mod device;
pub mod fracture;
pub mod layout;
mod neighbours;
pub mod passes;
mod record;
pub mod shaders;
mod timing;
pub use timing::MAX_TIMED_STEPS;
pub mod transfer;

use std::sync::Arc;
use std::time::Instant;

use super::{Engine, Pass, State};
use crate::bench::hardware::memtrace;
use crate::loading::BodyLoading;
use crate::scene::Scene;
use buffers::Buffers;
pub use neighbours::NeighbourList;
use device::Gpu;
use fracture::FracturePass;
use layout::Params;
use passes::{DeformationPass, DeformationStressPass, ForcePass, KernelPass, LoadingPass, PositionPass, StressPass};

/// The environment variable that sets the threads per particle of the gpu engine's pair loops
/// (deformation, force, position; the shaders' `TPP`): a power of two up to the workgroup's 64, default 1
/// (one thread sums a particle's whole row). More threads a particle split each row between them and add
/// their sums at the end, which gives a small scene more threads in flight on a large GPU; results move at
/// f32 round-off (the summation order). A tuning knob for `benches/gpu.sh`, measured there.
pub const THREADS_PER_PARTICLE: &str = "RINGSPH_GPU_THREADS_PER_PARTICLE";

/// The threads per particle that [`THREADS_PER_PARTICLE`] asks for (1 where it is not set); a value that
/// is not a power of two up to 64 is refused by name.
pub fn threads_per_particle_setting() -> Result<u32, String> {
    let expected = "the threads per particle of the gpu engine's pair loops, 1, 2, 4, 8, 16, 32 or 64";
    let threads = super::env_setting(THREADS_PER_PARTICLE, expected, |v| v.trim().parse::<u32>().ok().filter(|&t| check_threads_per_particle(t).is_ok()))?;
    Ok(threads.unwrap_or(1))
}

/// A power of two that divides the workgroup (its lanes then sit in one workgroup).
fn check_threads_per_particle(t: u32) -> Result<(), String> {
    if t.is_power_of_two() && t <= passes::WORKGROUP {
        Ok(())
    } else {
        Err(format!("not a power of two up to the workgroup's {}", passes::WORKGROUP))
    }
}

/// Steps recorded into one command encoder and submission.
pub const STEPS_PER_SUBMIT: u64 = 64;
/// Batch sizes kept recorded ahead (`GpuEngine::prepared`): a full one and the last short one.
const PREPARED_SIZES: usize = 2;

pub struct GpuEngine {
    scene: Arc<Scene>,
    gpu: Gpu,
    buffers: Buffers,
    params: Params,
    kernel: KernelPass,
    /// Scenes with currents only.
    loading: Option<LoadingPass>,
    deformation: DeformationPass,
    stress: StressPass,
    /// The two passes above in one dispatch, which a step records in their place, where the adapter binds
    /// its storage buffers and the pair loops run a thread a particle (`DeformationStressPass::used`);
    /// `None` elsewhere, or after `split_steps`.
    deformation_stress: Option<DeformationStressPass>,
    force: ForcePass,
    position: PositionPass,
    /// Built where a particle may fail (damage on, or a load with failed particles); until then nothing can
    /// fail and the fracture pass records nothing.
    fracture: Option<FracturePass>,
    /// Whether `F_off` is zero everywhere: true until a particle fails (only a renormalisation writes it) or
    /// a load brings a non-zero one. While it holds, host copies leave `State::f_offset` empty (a load reads
    /// that as zero), as the cpu engine does: 72 B a particle less in every copy (26 MB at 366k).
    f_off_zero: bool,
    /// Whether the engine knows the current state's `Fdot`: in `fdot` where `Buffers::fdot_full`, else zero
    /// (a new engine, or a load of none). True after a load, a deformation pass run alone and a split step;
    /// false after a fused step, which keeps its `Fdot` in registers. A snapshot carries `Fdot` only then.
    fdot_current: bool,
    step: u64,
    time: f64,
    dt: f64,
    /// Host seconds spent recording `advance`'s steps, and those steps, since `host_record_s_per_step` last
    /// read them.
    recording: (f64, u64),
    /// Host seconds spent in `queue.submit` on `advance`'s batches, and their steps, since
    /// `host_submit_s_per_step` last read them.
    submitting: (f64, u64),
    /// Work handed to the device that may change the failure counter (steps, passes, loads), counted; and
    /// the counter as last read, with that count: `failures` reads it again only after more such work.
    work: u64,
    failures_read: Option<(u64, u64)>,
    /// Commands of whole batches (their steps, the buffer) recorded while the last batch ran, at most
    /// PREPARED_SIZES of them: the next `advance` submits one at once instead of recording it first while the
    /// device idles. Dropped where the passes change (a load, the fracture pass built).
    prepared: Vec<(u64, wgpu::CommandBuffer)>,
}

impl GpuEngine {
    /// Opens the adapter (`WGPU_BACKEND` etc. respected), uploads the scene and its initial state, and runs
    /// the kernel pass. `Err("no GPU adapter ...")` where there is none.
    pub fn new(scene: Arc<Scene>) -> Result<GpuEngine, String> {
        let neighbours = NeighbourList::of(&scene.pairs);
        Self::build(scene, neighbours, threads_per_particle_setting()?)
    }

    /// [`GpuEngine::new`] with `threads` threads per particle in the pair loops (the shaders' `TPP`), whatever
    /// the environment says: a power of two up to the workgroup's 64.
    pub fn with_threads_per_particle(scene: Arc<Scene>, threads: u32) -> Result<GpuEngine, String> {
        check_threads_per_particle(threads).map_err(|why| format!("{threads} threads a particle: {why}"))?;
        let neighbours = NeighbourList::of(&scene.pairs);
        Self::build(scene, neighbours, threads)
    }

    /// [`GpuEngine::new`] with the device's neighbour list laid out as `neighbours` says (`new` takes the
    /// shared list where the host shares rows, else the packed one where it fits); `Err` if the scene's
    /// pairs cannot be laid out so.
    pub fn with_neighbours(scene: Arc<Scene>, neighbours: NeighbourList) -> Result<GpuEngine, String> {
        if !neighbours.fits(&scene.pairs) {
            let why = match neighbours {
                NeighbourList::Shared => "its rows are not shared (Pairs::share_rows)",
                _ => "a neighbour offset j - i does not fit in 16 bits",
            };
            return Err(format!("scene {}: the {neighbours:?} neighbour list does not fit: {why}", scene.name));
        }
        Self::build(scene, neighbours, threads_per_particle_setting()?)
    }

    fn build(scene: Arc<Scene>, neighbours: NeighbourList, threads_per_particle: u32) -> Result<GpuEngine, String> {
        let gpu = device::open()?;
        memtrace("gpu engine: adapter open");
        let params = Params::new(&scene, 0.0);
        let buffers = Buffers::new(&gpu, &scene, &params, neighbours, threads_per_particle)?;
        memtrace("gpu engine: buffers, static uploads");
        let d = &gpu.device;
        let fused = DeformationStressPass::used(&gpu.limits, threads_per_particle);
        let mut engine = GpuEngine {
            kernel: KernelPass::new(d, &buffers),
            loading: scene.loading.as_ref().map(|_| LoadingPass::new(d, &buffers, params.n_bodies, params.body_groups)),
            deformation: DeformationPass::new(d, &buffers),
            stress: StressPass::new(d, &buffers),
            deformation_stress: fused.then(|| DeformationStressPass::new(d, &buffers)),
            force: ForcePass::new(d, &buffers),
            position: PositionPass::new(d, &buffers),
            fracture: None,
            f_off_zero: true,
            fdot_current: true,
            scene: scene.clone(),
            gpu,
            buffers,
            params,
            step: 0,
            time: 0.0,
            dt: 0.0,
            recording: (0.0, 0),
            submitting: (0.0, 0),
            work: 0,
            failures_read: None,
            prepared: Vec::new(),
        };
        memtrace("gpu engine: pipelines");
        transfer::upload_initial(&engine.gpu, &engine.buffers, &scene);
        memtrace("gpu engine: initial state");
        if scene.model.damage {
            engine.ensure_fracture()?;
        }
        let mut enc = engine.encoder();
        {
            let mut cp = compute_pass(&mut enc);
            engine.kernel.record(&mut cp, engine.n());
            engine.stress.record_form_q(&mut cp, engine.n());
        }
        engine.gpu.queue.submit([enc.finish()]);
        engine.gpu.wait();
        memtrace("gpu engine: first dispatch");
        Ok(engine)
    }

    fn n(&self) -> u32 {
        self.scene.len() as u32
    }

    /// Gives `fdot` room for every particle's `Fdot` where it was the placeholder (the deformation and stress
    /// passes alone need it), and builds the passes that bind it again.
    fn ensure_fdot(&mut self) {
        if !self.buffers.fdot_full {
            self.prepared.clear();
            self.buffers.store_fdot(&self.gpu, self.scene.len());
            self.deformation = DeformationPass::new(&self.gpu.device, &self.buffers);
            self.stress = StressPass::new(&self.gpu.device, &self.buffers);
        }
    }

    /// Builds the fracture pass (its cone table) unless it is there.
    fn ensure_fracture(&mut self) -> Result<(), String> {
        if self.fracture.is_none() {
            self.prepared.clear();
            self.fracture = Some(FracturePass::new(&self.gpu, &self.buffers, &self.scene)?);
        }
        Ok(())
    }

    /// Whether `F_off` may be non-zero (else a host copy leaves it out): once a particle has failed, for good,
    /// where `F_off` is stored at all (`Buffers::f_off_full`; else it is zero).
    fn f_off_may_be_set(&mut self) -> bool {
        if self.f_off_zero && self.buffers.f_off_full && self.fracture.is_some() && self.failures() > 0 {
            self.f_off_zero = false;
        }
        !self.f_off_zero && self.buffers.f_off_full
    }

    /// Triples in the fracture pass's cone table (`None` before the pass is built).
    pub fn cone_table_entries(&self) -> Option<usize> {
        self.fracture.as_ref().map(|f| f.table_entries)
    }

    fn write_params(&self) {
        self.gpu.queue.write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.params));
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ringsph") })
    }
}

/// Seconds per step of host time accumulated as `(seconds, steps)` (`GpuEngine::recording`, `submitting`),
/// taken out: the next call counts from zero. `None` where no step was counted.
fn per_step(acc: &mut (f64, u64)) -> Option<f64> {
    let (s, steps) = std::mem::take(acc);
    (steps > 0).then(|| s / steps as f64)
}

/// A compute pass of `enc` for the engine's dispatches.
fn compute_pass(enc: &mut wgpu::CommandEncoder) -> wgpu::ComputePass<'_> {
    enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("ringsph"), timestamp_writes: None })
}

impl Engine for GpuEngine {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn adapter(&self) -> String {
        match self.buffers.threads_per_particle {
            1 => self.gpu.describe(),
            t => format!("{}; {t} threads a particle in the pair loops ({THREADS_PER_PARTICLE})", self.gpu.describe()),
        }
    }

    fn load(&mut self, state: &State) {
        self.work += 1;
        self.prepared.clear();
        self.f_off_zero = state.f_offset.iter().flatten().all(|&x| x == 0.0);
        if !self.f_off_zero && !self.buffers.f_off_full {
            // A state with F_off in an engine that had no room for it (a recompute scene: only a continuous
            // one writes F_off): store it, and rebuild the passes that bind it.
            self.buffers.store_f_off(&self.gpu, self.scene.len());
            self.deformation = DeformationPass::new(&self.gpu.device, &self.buffers);
            if self.deformation_stress.is_some() {
                self.deformation_stress = Some(DeformationStressPass::new(&self.gpu.device, &self.buffers));
            }
            if self.fracture.take().is_some() {
                if let Err(e) = self.ensure_fracture() {
                    panic!("gpu engine: {e}");
                }
            }
        }
        if state.fdot.iter().flatten().any(|&x| x != 0.0) {
            // Kept for a stress pass run alone next (a step forms its own).
            self.ensure_fdot();
        }
        self.fdot_current = true;
        self.step = state.step;
        self.time = state.time;
        self.dt = state.dt;
        self.params.set_dt(state.dt);
        self.write_params();
        let with_kernel = transfer::upload_state(&self.gpu, &self.buffers, &self.scene, state);
        // Failed particles with pairs still active are pruned by the next fracture pass (as CpuEngine::load).
        let failed = fracture::loaded_failures(&self.scene, state);
        if !failed.is_empty() {
            // The next fracture pass prunes their pairs and renormalises: F_off may be written.
            self.f_off_zero = false;
            if let Err(e) = self.ensure_fracture() {
                panic!("gpu engine: {e}");
            }
        }
        fracture::upload_failures(&self.gpu, &self.buffers, &failed);
        let mut enc = self.encoder();
        fracture::clear_marks(&mut enc, &self.buffers);
        {
            let mut cp = compute_pass(&mut enc);
            if !with_kernel {
                self.kernel.record(&mut cp, self.n());
            }
            // Q and q of the loaded stress, so that a force pass may follow a load directly.
            self.stress.record_form_q(&mut cp, self.n());
        }
        self.gpu.queue.submit([enc.finish()]);
        self.gpu.wait();
    }

    fn snapshot(&mut self) -> State {
        let f_off = self.f_off_may_be_set();
        let mut st = transfer::download_state(&self.gpu, &self.buffers, &self.scene, self.step, self.time, self.dt, true, self.fdot_current, f_off);
        if self.fdot_current && !self.buffers.fdot_full {
            // Known to be zero (`fdot_current`).
            st.fdot = vec![[0.0; 9]; self.scene.len()];
        }
        st
    }

    fn observe(&mut self) -> State {
        let f_off = self.f_off_may_be_set();
        transfer::download_state(&self.gpu, &self.buffers, &self.scene, self.step, self.time, self.dt, false, false, f_off)
    }

    fn observe_then_start(&mut self, steps: u64) -> Result<State, String> {
        let f_off = self.f_off_may_be_set();
        let copy = transfer::StagedState::copy(&self.gpu, &self.buffers, &self.scene, self.step, self.time, self.dt, f_off);
        self.start_advance(steps)?;
        Ok(copy.read(&self.gpu, &self.buffers, &self.scene))
    }

    fn kernel_fallbacks(&mut self) -> usize {
        transfer::count_fallbacks(&self.gpu, &self.buffers, self.scene.len())
    }

    fn loading(&mut self) -> Vec<BodyLoading> {
        transfer::download_loading(&self.gpu, &self.buffers, &self.scene)
    }

    fn failures(&mut self) -> u64 {
        match self.failures_read {
            Some((work, count)) if work == self.work => count,
            _ => {
                let count = transfer::download_failures(&self.gpu, &self.buffers);
                self.failures_read = Some((self.work, count));
                count
            }
        }
    }

    fn active_pairs(&mut self) -> Vec<u32> {
        transfer::download_active(&self.gpu, &self.buffers, &self.scene)
    }

    fn check_every(&self) -> u64 {
        STEPS_PER_SUBMIT
    }

    fn pass_device_ms(&mut self, steps: u64) -> Option<Vec<(String, f64)>> {
        self.timed_steps(steps)
    }

    fn host_record_s_per_step(&mut self) -> Option<f64> {
        per_step(&mut self.recording)
    }

    fn host_submit_s_per_step(&mut self) -> Option<f64> {
        per_step(&mut self.submitting)
    }

    fn dispatches_per_step(&self) -> Option<(u32, u32)> {
        Some(self.step_dispatches())
    }

    fn fuses_deformation_and_stress(&self) -> bool {
        self.deformation_stress.is_some()
    }

    fn device_bytes(&self) -> Option<u64> {
        self.gpu.device.generate_allocator_report().map(|r| r.total_allocated_bytes)
    }

    fn set_dt(&mut self, dt: f64) {
        self.dt = dt;
        self.params.set_dt(dt);
        self.write_params();
    }

    fn advance(&mut self, steps: u64) -> Result<(), String> {
        self.start_advance(steps)?;
        self.gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| format!("gpu engine: {e}"))?;
        Ok(())
    }

    fn overlaps_rows(&self) -> bool {
        self.gpu.info.device_type != wgpu::DeviceType::Cpu
    }

    fn start_advance(&mut self, steps: u64) -> Result<(), String> {
        self.stepping(steps);
        let mut done = 0;
        let mut previous: Option<wgpu::SubmissionIndex> = None;
        while done < steps {
            let batch = STEPS_PER_SUBMIT.min(steps - done);
            let commands = match self.prepared.iter().position(|p| p.0 == batch) {
                Some(k) => self.prepared.remove(k).1,
                None => self.record_batch(batch),
            };
            let t0 = Instant::now();
            let index = self.gpu.queue.submit([commands]);
            self.submitting.0 += t0.elapsed().as_secs_f64();
            self.submitting.1 += batch;
            for _ in 0..batch {
                self.step += 1;
                self.time += self.dt;
            }
            done += batch;
            // Record the next batch while this one runs: the next of this call, or, after its last, a full
            // batch and one of this size for the next call (a run advances by its checks' 64 steps and the
            // rest to its next output row, in turn).
            match STEPS_PER_SUBMIT.min(steps - done) {
                0 => {
                    self.prepare(batch);
                    self.prepare(STEPS_PER_SUBMIT);
                }
                next => self.prepare(next),
            }
            // At most two submissions in flight.
            if let Some(prev) = previous.replace(index) {
                self.gpu
                    .device
                    .poll(wgpu::PollType::Wait { submission_index: Some(prev), timeout: None })
                    .map_err(|e| format!("gpu engine: {e}"))?;
            }
        }
        Ok(())
    }

    /// Runs `pass` alone. The stress pass reads the `Fdot` of the last load or deformation pass run alone
    /// (the fused step's stays in its registers); after steps, run the deformation pass first.
    fn run_pass(&mut self, pass: Pass) {
        self.work += 1;
        if matches!(pass, Pass::Deformation | Pass::Stress) {
            self.ensure_fdot();
        }
        if pass == Pass::Deformation {
            self.fdot_current = true;
        }
        let mut enc = self.encoder();
        self.record(&mut compute_pass(&mut enc), pass);
        self.gpu.queue.submit([enc.finish()]);
        self.gpu.wait();
    }
}
