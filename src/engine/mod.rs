//! Engines run a scene's pass list. Both hold the whole state on their side (host memory for `cpu`, storage
//! buffers for `gpu`) and hand back a [`State`] only when asked.
//!
//! One step is `[loading] -> deformation -> stress -> [fracture] -> force -> position` (SPEC §2-§8), with `kernel` (the per-particle
//! normalisation, SPEC §1) run once at start and again only for particles whose pairs changed.
//! Time levels: a step starts from `u^n`, `v^{n-1/2}`, `sigma^{n-1}`; `loading` (ring scenes with currents)
//! reduces each body to its mean radius, radial velocity and temperature, takes the body force of the currents
//! at `t^n`, advances the currents to `t^{n+1}` and adds the step's Joule heating; `deformation` gives `F^n` and
//! `Fdot^{n-1/2}`; `stress` gives `sigma^n`; `force` gives `a^n` and `v^{n+1/2}` (prescribed velocities
//! applied after the update); `position` gives `u^{n+1} = u^n + dt v_hat^{n+1/2}` (XSPH).

pub mod cpu;
pub mod gpu;
pub mod plan;
pub mod select;

pub use plan::PassPlan;

use crate::loading::BodyLoading;
use crate::physics::kernel::KernelCorrection;
use crate::scene::Scene;

/// The passes, in step order (plus `Kernel`). Tests run them one at a time from a shared state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Per-particle kernel normalisation/correction (SPEC §1).
    Kernel,
    /// Per-body reduction, currents, body force and Joule heating (SPEC §8); only in scenes with currents.
    Loading,
    /// `F`, `Fdot` (SPEC §2).
    Deformation,
    /// Stress, plastic strain, damage, temperature, energy (SPEC §5, §6); also forms `Q = P L`, `q = P c`.
    Stress,
    /// Pair removal behind particles the stress pass failed, and renormalisation of the kernels they
    /// touch (SPEC §7). No work on steps where nothing failed.
    Fracture,
    /// Acceleration, velocity update, prescribed velocities, external work (SPEC §3, §4).
    Force,
    /// XSPH velocity and displacement update (SPEC §4).
    Position,
}

impl Pass {
    /// The pass's name in bench.json and the bench's table (`deformation`, ...).
    pub fn name(self) -> String {
        format!("{self:?}").to_lowercase()
    }
}

pub const STEP_PASSES: [Pass; 6] = [Pass::Loading, Pass::Deformation, Pass::Stress, Pass::Fracture, Pass::Force, Pass::Position];

/// The setting of environment variable `name`: `None` where it is not set, else its value as `parse` reads
/// it; a value `parse` refuses is an error naming the variable, the value and what was `expected`.
pub fn env_setting<T>(name: &str, expected: &str, parse: impl FnOnce(&str) -> Option<T>) -> Result<Option<T>, String> {
    match std::env::var(name) {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => match parse(&v) {
            Some(t) => Ok(Some(t)),
            None => Err(format!("{name} = {v:?}: expected {expected}")),
        },
        Err(e) => Err(format!("{name}: {e}")),
    }
}

/// A host copy of everything that evolves, in f64, SI units. Tensors are row-major `[xx, xy, xz, yx, ...]`;
/// symmetric tensors `[xx, yy, zz, xy, yz, xz]`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    /// Displacement `u = x - X` [m].
    pub u: Vec<[f64; 3]>,
    /// Velocity `v^{n-1/2}` before a step, `v^{n+1/2}` after it [m/s].
    pub v: Vec<[f64; 3]>,
    /// Acceleration of the last force pass (internal + body force, before prescribed velocities) [m/s2].
    pub acc: Vec<[f64; 3]>,
    /// Deformation gradient `F`.
    pub f: Vec<[f64; 9]>,
    /// Its rate `Fdot` [1/s]. Empty in an observation (`Engine::observe`), and in the gpu engine's snapshot
    /// after steps that fused the deformation and stress passes (which keep it in registers): the next
    /// deformation pass forms it.
    pub fdot: Vec<[f64; 9]>,
    /// The offset `F_off` in `F = I + H + F_off` (`numerics.renormalisation = "continuous"`, SPEC §12):
    /// the sum of the jumps `H_old - H_new` of the particle's renormalisations; zero otherwise. Empty where
    /// it is zero for every particle (the cpu engine before its first such renormalisation): loads read it
    /// as zero.
    pub f_offset: Vec<[f64; 9]>,
    /// Deviatoric Cauchy stress [Pa].
    pub s: Vec<[f64; 6]>,
    /// Pressure [Pa], compression positive.
    pub p: Vec<f64>,
    /// Effective plastic strain.
    pub ep: Vec<f64>,
    /// Damage.
    pub d: Vec<f64>,
    /// Temperature [K].
    pub temp: Vec<f64>,
    /// Specific internal energy [J/kg].
    pub e: Vec<f64>,
    /// Specific plastic work [J/kg].
    pub wp: Vec<f64>,
    /// Effective strain rate of the last stress pass [1/s].
    pub epdot: Vec<f64>,
    /// Work done on the particle by prescribed velocities [J].
    pub wext: Vec<f64>,
    /// Work done on the particle by the body force [J].
    pub wbody: Vec<f64>,
    /// Work done on the particle by the stabilisation pair forces (hourglass, artificial viscosity, SPEC §12) [J].
    pub wstab: Vec<f64>,
    pub failed: Vec<bool>,
    /// One bit per CSR pair (bit `k % 32` of word `k / 32`): 1 while the pair is active (SPEC §7).
    pub active: Vec<u32>,
    /// Per-particle kernel normalisation (SPEC §1), derived from `active` (so not serialised: a loaded state
    /// without it gets it from the engine's Kernel pass).
    #[serde(skip)]
    pub kernel: Vec<KernelCorrection>,
    /// The loading of each body (empty without currents), at the state's time.
    pub loading: Vec<BodyLoading>,
}

impl State {
    /// The state at `t = 0` of a scene: at rest in the reference configuration, moving at `v0`, all pairs
    /// active. `kernel` is left empty: engines fill it with their `Kernel` pass.
    pub fn initial(scene: &Scene) -> Self {
        let n = scene.len();
        let eye = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let npairs = scene.pairs.len();
        let mut active = vec![u32::MAX; npairs.div_ceil(32)];
        if !npairs.is_multiple_of(32) {
            *active.last_mut().unwrap() = (1u32 << (npairs % 32)) - 1;
        }
        State {
            step: 0,
            time: 0.0,
            dt: 0.0,
            u: vec![[0.0; 3]; n],
            v: scene.v0.clone(),
            acc: vec![[0.0; 3]; n],
            f: vec![eye; n],
            fdot: vec![[0.0; 9]; n],
            f_offset: vec![[0.0; 9]; n],
            s: vec![[0.0; 6]; n],
            p: vec![0.0; n],
            ep: vec![0.0; n],
            d: scene.d0.clone(),
            temp: (0..n).map(|i| scene.mat(i).t_room).collect(),
            e: vec![0.0; n],
            wp: vec![0.0; n],
            epdot: vec![0.0; n],
            wext: vec![0.0; n],
            wbody: vec![0.0; n],
            wstab: vec![0.0; n],
            failed: vec![false; n],
            active,
            kernel: Vec::new(),
            loading: State::initial_loading(scene),
        }
    }

    /// The loading of each body at `t = 0` (empty without currents).
    pub fn initial_loading(scene: &Scene) -> Vec<BodyLoading> {
        match &scene.loading {
            Some(spec) => scene.bodies.iter().map(|b| BodyLoading::initial(spec, &b.ring, scene.mat(b.range.start).t_room)).collect(),
            None => Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.u.len()
    }

    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    pub fn pair_active(&self, k: usize) -> bool {
        self.active[k / 32] >> (k % 32) & 1 == 1
    }
}

/// Which engine runs a scene (`--engine`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineKind {
    Cpu,
    Gpu,
    /// A hardware GPU where there is one, else the cpu engine ([`select::make`]).
    Auto,
}

pub trait Engine {
    /// `cpu` or `gpu`.
    fn name(&self) -> &'static str;
    /// The adapter in words (for the gpu engine: name, backend, driver; for cpu: threads).
    fn adapter(&self) -> String;
    /// Replaces the whole evolving state (kernels included when `state.kernel` is non-empty, else the
    /// Kernel pass runs), and forms `Q = P L`, `q = P c` from the loaded stress so that a Force pass may
    /// follow a load directly.
    fn load(&mut self, state: &State);
    /// A host copy of the whole state.
    fn snapshot(&mut self) -> State;
    /// A host copy for measurements and checkpoints: the whole state but `kernel`, which is derived from
    /// `active`, and `fdot`, which the next step forms; both are left empty where the engine can skip them
    /// (at 366k, 40 MB and 26 MB of host memory). Loading an observation continues the run exactly.
    fn observe(&mut self) -> State {
        self.snapshot()
    }
    /// The loading of each body at the current time (empty without currents).
    fn loading(&mut self) -> Vec<BodyLoading> {
        self.observe().loading
    }
    /// How many particles have failed since the start (cheap: for detecting new cuts when they happen).
    fn failures(&mut self) -> u64 {
        self.observe().failed.iter().filter(|&&f| f).count() as u64
    }
    /// The active-pair bits (as `State::active`).
    fn active_pairs(&mut self) -> Vec<u32> {
        self.observe().active
    }
    /// Steps the run loop should advance between checks for new failures (the engine's natural batch).
    fn check_every(&self) -> u64 {
        1
    }
    /// The device time of each pass of a step by name, mean over `steps` steps that this advances the state
    /// by [ms] (gpu engine where the adapter has timestamp queries, with `deformation+stress` where a step
    /// records the two as one dispatch; `None` otherwise).
    fn pass_device_ms(&mut self, _steps: u64) -> Option<Vec<(String, f64)>> {
        None
    }
    /// The host time spent recording the commands of the steps advanced since the last call, per step [s]
    /// (gpu engine: from the command encoder to its finished command buffer; `None` on an engine that
    /// records nothing, or where no step was recorded since).
    fn host_record_s_per_step(&mut self) -> Option<f64> {
        None
    }
    /// The host time spent handing the steps advanced since the last call to the device, per step [s] (gpu
    /// engine: in `queue.submit`, wgpu's work on a finished command buffer; `None` on an engine that submits
    /// nothing, or where no step was submitted since).
    fn host_submit_s_per_step(&mut self) -> Option<f64> {
        None
    }
    /// How many particles' `corrected` kernel fell back to `shepard` (SPEC §7).
    fn kernel_fallbacks(&mut self) -> usize {
        self.snapshot().kernel.iter().filter(|k| k.fallback).count()
    }
    /// Sets the time step used by the following steps.
    fn set_dt(&mut self, dt: f64);
    /// Advances `steps` full steps.
    fn advance(&mut self, steps: u64) -> Result<(), String>;
    /// [`Engine::advance`], returning as soon as the steps are under way where they run on a device of their
    /// own (the gpu engine: submitted, not waited for; any later call waits for them as it needs); the
    /// engine's state is then that after the steps, as after `advance`. The run starts the steps after an
    /// output row this way and forms the row while the device takes them ([`Engine::overlaps_rows`]). The
    /// default is `advance` itself.
    fn start_advance(&mut self, steps: u64) -> Result<(), String> {
        self.advance(steps)
    }
    /// The state as [`Engine::observe`] has it now, with `steps` more started after it
    /// ([`Engine::start_advance`]). Where the steps run on a device of their own (the gpu engine) the copy is
    /// taken first and the steps go to the device before the host waits for the copy, so that the device
    /// does not wait for the host's copy of the state nor for what the host then does with it (an output
    /// row whose next steps are known before it is seen, `run::run_with`). The default: `observe`, then
    /// `start_advance`.
    fn observe_then_start(&mut self, steps: u64) -> Result<State, String> {
        let st = self.observe();
        self.start_advance(steps)?;
        Ok(st)
    }
    /// Whether a run should start the next steps before it forms an output row ([`Engine::start_advance`]):
    /// where the steps run on a device of their own, a hardware GPU, so that the host's work on the row does
    /// not leave the device idle. Not on the cpu engine, nor on software adapters (lavapipe, llvmpipe),
    /// whose "device" is the host's own cores (and where the host copy of the state would then be held while
    /// the steps run).
    fn overlaps_rows(&self) -> bool {
        false
    }
    /// Runs a single pass on the current state (tests, benchmarks).
    fn run_pass(&mut self, pass: Pass);
    /// Blocks until all work handed to the engine has completed (for timing).
    fn finish(&mut self) {}
    /// The passes and pair terms this engine runs on `scene` and those it skips, with why (summary.json).
    /// Both engines decide on the same conditions ([`PassPlan::of`]); fracture work counts as run once a
    /// particle has failed.
    fn passes(&mut self, scene: &Scene) -> PassPlan {
        PassPlan::of(scene, self.failures())
    }
    /// Device memory allocated by the engine [bytes] (gpu); `None` where the state is in host memory.
    fn device_bytes(&self) -> Option<u64> {
        None
    }
    /// The dispatches a step records on the device, and how many of them are indirect (gpu); `None` where
    /// nothing is dispatched.
    fn dispatches_per_step(&self) -> Option<(u32, u32)> {
        None
    }
    /// Whether a step forms `F`, `Fdot` and the stress update in one pass over the particles, `Fdot` never
    /// stored (the gpu engine where the adapter binds `deformation_stress.wgsl` and the pair loops run one
    /// thread a particle: `DeformationStressPass::used`); the passes are still
    /// `Deformation` and `Stress` alone (`run_pass`).
    fn fuses_deformation_and_stress(&self) -> bool {
        false
    }
}
