//! One small struct per pass: its pipeline(s) and bind group, built once, and a `record` that dispatches it
//! into a compute pass the caller holds (a run records all the steps of a submission in one compute pass:
//! wgpu makes every dispatch its own usage scope, with the barriers between dispatches that its bindings
//! need, so a dispatch sees what the ones before it wrote). Bindings are listed here in the order of the
//! `@binding` numbers of the pass's shader.

use super::buffers::Buffers;
use super::shaders;

/// Threads per workgroup of every pass (`@workgroup_size(64)` in the shaders).
pub const WORKGROUP: u32 = 64;
/// Storage buffers of the widest passes that every adapter runs (force, stress); checked against the
/// adapter's limit before any pipeline, and every pass but [`DeformationStressPass`] (built only where the
/// adapter binds its [`DeformationStressPass::STORAGE_BUFFERS`]) is checked against it when it is built.
pub const MAX_STORAGE_BUFFERS: u32 = 13;

#[derive(Clone, Copy)]
pub(super) enum Access {
    Uniform,
    Read,
    ReadWrite,
}

pub(super) use Access::*;

/// Compiled pipelines of one shader (one per entry point) with their bind group.
pub(super) struct Program {
    pipelines: Vec<wgpu::ComputePipeline>,
    bind_group: wgpu::BindGroup,
}

impl Program {
    /// The program of `file` with `bindings`; its override constants from `b` (`Buffers::overrides`).
    pub(super) fn new(device: &wgpu::Device, b: &Buffers, file: &'static str, bindings: &[(Access, &wgpu::Buffer)]) -> Program {
        let entries = shaders::PASSES.iter().find(|p| p.0 == file).expect("known shader").2;
        let constants = shaders::overrides(file, &b.overrides());
        let storage = bindings.iter().filter(|b| !matches!(b.0, Uniform)).count() as u32;
        let most = if file == DeformationStressPass::FILE { DeformationStressPass::STORAGE_BUFFERS } else { MAX_STORAGE_BUFFERS };
        assert!(storage <= most, "{file} binds {storage} storage buffers; raise its limit ({most})");
        let layout_entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .enumerate()
            .map(|(b, (access, _))| wgpu::BindGroupLayoutEntry {
                binding: b as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match access {
                        Uniform => wgpu::BufferBindingType::Uniform,
                        Read => wgpu::BufferBindingType::Storage { read_only: true },
                        ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(file), entries: &layout_entries });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(file),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(file),
            source: wgpu::ShaderSource::Wgsl(shaders::source(file).into()),
        });
        let pipelines = entries
            .iter()
            .map(|entry| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(file),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
                    cache: None,
                })
            })
            .collect();
        let bg_entries: Vec<wgpu::BindGroupEntry> = bindings
            .iter()
            .enumerate()
            .map(|(b, (_, buf))| wgpu::BindGroupEntry { binding: b as u32, resource: buf.as_entire_binding() })
            .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(file), layout: &bgl, entries: &bg_entries });
        Program { pipelines, bind_group }
    }

    /// Dispatches entry point `entry` over `n` particles.
    fn dispatch(&self, cp: &mut wgpu::ComputePass<'_>, entry: usize, n: u32) {
        self.dispatch_groups(cp, entry, n.div_ceil(WORKGROUP), 1);
    }

    /// Dispatches entry point `entry` on `x` by `y` workgroups.
    pub(super) fn dispatch_groups(&self, cp: &mut wgpu::ComputePass<'_>, entry: usize, x: u32, y: u32) {
        if x == 0 || y == 0 {
            return;
        }
        cp.set_pipeline(&self.pipelines[entry]);
        cp.set_bind_group(0, &self.bind_group, &[]);
        cp.dispatch_workgroups(x, y, 1);
    }

    /// Dispatches entry point `entry` with the workgroup count in `args` (`[x, y, z]`, written on the GPU).
    pub(super) fn dispatch_indirect(&self, cp: &mut wgpu::ComputePass<'_>, entry: usize, args: &wgpu::Buffer) {
        cp.set_pipeline(&self.pipelines[entry]);
        cp.set_bind_group(0, &self.bind_group, &[]);
        cp.dispatch_workgroups_indirect(args, 0);
    }
}

/// Kernel normalisation/correction (SPEC §1): `kernel.wgsl`.
pub struct KernelPass(Program);

impl KernelPass {
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        KernelPass(Program::new(
            device,
            b,
            "kernel.wgsl",
            &[(Uniform, &b.params), (Read, &b.pos0), (Read, &b.offsets), (Read, &b.nbr), (Read, &b.active), (ReadWrite, &b.kern)],
        ))
    }

    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 0, n);
    }
}

/// The ring's loading (SPEC §8): `loading.wgsl`, scenes with currents only. Per step: the per-body
/// reduction, the circuit step (one workgroup per body; it writes the bodies' loads into `body_forces`, which
/// the force pass binds as a uniform), the Joule heating of every particle.
pub struct LoadingPass {
    program: Program,
    n_bodies: u32,
    body_groups: u32,
}

impl LoadingPass {
    pub fn new(device: &wgpu::Device, b: &Buffers, n_bodies: u32, body_groups: u32) -> Self {
        let program = Program::new(
            device,
            b,
            "loading.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.materials),
                (Read, &b.pos0),
                (Read, &b.disp),
                (Read, &b.vel),
                (Read, &b.flags),
                (Read, &b.bodies),
                (Read, &b.current_rows),
                (ReadWrite, &b.partials),
                (ReadWrite, &b.body_state),
                (ReadWrite, &b.body_forces),
                (ReadWrite, &b.scal),
            ],
        );
        LoadingPass { program, n_bodies, body_groups }
    }

    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.record_in_step(cp);
        self.program.dispatch(cp, 2, n);
    }

    /// The reduction and the circuit step without the heating, which the fused deformation and stress pass
    /// does in a step where there is that pass ([`DeformationStressPass`]).
    pub fn record_in_step(&self, cp: &mut wgpu::ComputePass<'_>) {
        self.program.dispatch_groups(cp, 0, self.body_groups, self.n_bodies);
        self.program.dispatch_groups(cp, 1, self.n_bodies, 1);
    }

    /// The dispatches `record` makes (a scene with currents has a body and a particle); `record_in_step`
    /// makes one less.
    pub const DISPATCHES: u32 = 3;
}

/// `H = F - I` and `Fdot` (SPEC §2): `deformation.wgsl`, `Buffers::threads_per_particle` threads a particle.
pub struct DeformationPass(Program, u32);

impl DeformationPass {
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        DeformationPass(Program::new(
            device,
            b,
            "deformation.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.pos0),
                (Read, &b.disp),
                (Read, &b.vel),
                (Read, &b.kern),
                (Read, &b.flags),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (Read, &b.active),
                (Read, &b.materials),
                (ReadWrite, &b.hdef),
                (ReadWrite, &b.fdot),
                (Read, &b.f_off),
            ],
        ), b.threads_per_particle)
    }

    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 0, n * self.1);
    }
}

/// Material update and `Q = P L`, `q = P c` (SPEC §3, §5, §6): `stress.wgsl`.
pub struct StressPass(Program);

impl StressPass {
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        StressPass(Program::new(
            device,
            b,
            "stress.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.materials),
                (Read, &b.kern),
                (Read, &b.hdef),
                (Read, &b.fdot),
                (ReadWrite, &b.flags),
                (ReadWrite, &b.stress),
                (ReadWrite, &b.scal),
                (ReadWrite, &b.scal2),
                (ReadWrite, &b.qmat),
                (ReadWrite, &b.fail_list),
                (ReadWrite, &b.fail_args),
                (ReadWrite, &b.counters),
            ],
        ))
    }

    /// The stress update (entry `main`); appends the new failures to `fail_list` for the fracture pass.
    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 0, n);
    }

    /// Only `Q`, `q` of the current stress (entry `form_q`), after a load.
    pub fn record_form_q(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 1, n);
    }
}

/// The deformation and stress passes of a step in one dispatch (issue 9): `deformation_stress.wgsl`, one
/// thread a particle. `Fdot` stays in the thread that forms it, so a step
/// neither writes nor reads it back (nor reads `H` and the kernel rows again), and has a dispatch less; in
/// a scene with currents it also does the loading pass's Joule heating ([`LoadingPass::record_in_step`]),
/// one more dispatch less.
/// Used only where the adapter binds [`Self::STORAGE_BUFFERS`] storage buffers a stage (Vulkan adapters
/// bind 32 or more; wgpu's GL backend 16) and the pair loops run one thread a particle ([`Self::used`]):
/// elsewhere a step records the two passes, which also run alone (`Engine::run_pass`).
pub struct DeformationStressPass(Program);

impl DeformationStressPass {
    pub const FILE: &'static str = "deformation_stress.wgsl";
    pub const STORAGE_BUFFERS: u32 = 18;

    /// Whether an adapter with `limits` binds the pass.
    pub fn fits(limits: &wgpu::Limits) -> bool {
        limits.max_storage_buffers_per_shader_stage >= Self::STORAGE_BUFFERS
    }

    /// Whether the engine's steps use the pass: where it fits, and with one thread a particle. With more
    /// (`Buffers::threads_per_particle`) only the first of a particle's threads would run its stress update,
    /// which the stress pass alone runs on every thread: on lavapipe, 7kv at 4 threads a particle, the
    /// loading, deformation and stress passes took 0.84-0.97 (median ~0.86) of the force pass's device time
    /// fused against 0.66-0.75 (~0.74) apart (four interleaved benches each, 2026-12-21).
    pub fn used(limits: &wgpu::Limits, threads_per_particle: u32) -> bool {
        Self::fits(limits) && threads_per_particle == 1
    }

    /// Built only where [`Self::used`]: with one thread a particle.
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        assert_eq!(b.threads_per_particle, 1, "the fused deformation and stress pass runs one thread a particle");
        DeformationStressPass(Program::new(
            device,
            b,
            Self::FILE,
            &[
                (Uniform, &b.params),
                (Read, &b.pos0),
                (Read, &b.disp),
                (Read, &b.vel),
                (Read, &b.kern),
                (ReadWrite, &b.flags),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (Read, &b.active),
                (Read, &b.materials),
                (ReadWrite, &b.hdef),
                (Read, &b.f_off),
                (ReadWrite, &b.stress),
                (ReadWrite, &b.scal),
                (ReadWrite, &b.scal2),
                (ReadWrite, &b.qmat),
                (ReadWrite, &b.fail_list),
                (ReadWrite, &b.fail_args),
                (ReadWrite, &b.counters),
                (Uniform, &b.body_forces),
            ],
        ))
    }

    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 0, n);
    }
}

/// Forces, acceleration, body force, velocity and prescribed velocities (SPEC §3, §4, §8, §12): `force.wgsl`.
/// The body force comes from the uniform `body_forces` (not a storage buffer: this pass is at
/// MAX_STORAGE_BUFFERS).
pub struct ForcePass {
    program: Program,
    /// `Buffers::viscous`: `integrate` runs after `main` (else `main` updates the velocities).
    viscous: bool,
    /// `Buffers::threads_per_particle`: threads a particle of `main`.
    threads_per_particle: u32,
}

impl ForcePass {
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        let program = Program::new(
            device,
            b,
            "force.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.materials),
                (Read, &b.pos0),
                (Read, &b.disp),
                (Read, &b.hdef),
                (Read, &b.qmat),
                (Read, &b.flags),
                (Read, &b.bcvel),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (Read, &b.active),
                (ReadWrite, &b.vel),
                (ReadWrite, &b.acc),
                (ReadWrite, &b.scal2),
                (Uniform, &b.body_forces),
            ],
        );
        ForcePass { program, viscous: b.viscous, threads_per_particle: b.threads_per_particle }
    }

    /// `main` (forces, acceleration, work; and the velocities, without viscosity; `threads_per_particle`
    /// threads a particle), then, with viscosity, `integrate` (the velocities, a thread a particle).
    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.program.dispatch(cp, 0, n * self.threads_per_particle);
        if self.viscous {
            self.program.dispatch(cp, 1, n);
        }
    }

    /// The dispatches `record` makes.
    pub fn dispatches(&self) -> u32 {
        1 + u32::from(self.viscous)
    }
}

/// XSPH and the displacement update (SPEC §4): `position.wgsl`, `Buffers::threads_per_particle` threads a
/// particle.
pub struct PositionPass(Program, u32);

impl PositionPass {
    pub fn new(device: &wgpu::Device, b: &Buffers) -> Self {
        PositionPass(Program::new(
            device,
            b,
            "position.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.pos0),
                (Read, &b.vel),
                (Read, &b.kern),
                (Read, &b.flags),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (Read, &b.active),
                (ReadWrite, &b.disp),
                (ReadWrite, &b.fail_list),
                (ReadWrite, &b.fail_args),
                (ReadWrite, &b.touch_list),
                (ReadWrite, &b.touch_args),
            ],
        ), b.threads_per_particle)
    }

    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, n: u32) {
        self.0.dispatch(cp, 0, n * self.1);
    }
}
