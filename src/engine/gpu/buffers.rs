//! The storage buffers of the gpu engine (structure of arrays, f32, see ARCHITECTURE.md "GPU notes") and the
//! chunked host transfers that fill and read them without host copies of whole arrays.

use bytemuck::Pod;

use super::device::Gpu;
use super::layout::{
    table_rows, BodyForce, GpuBody, GpuBodyState, GpuMaterial, Params, COUNTERS, FLAG_MAX_BODIES, KERN_ROWS, MAT_ROWS, MAX_BODIES,
    STRESS_ROWS,
};
use super::neighbours::{packed_word, shared_word, NeighbourList};
use crate::loading::CurrentSource;
use crate::scene::Scene;

const VEC4: u64 = 16;
/// Bytes per host chunk of uploads and read-backs.
const CHUNK: u64 = 4 << 20;
/// Uploads queued before the queue is flushed (bounds the driver's staging memory).
const FLUSH: u64 = 8 << 20;

/// Every buffer, named after what it holds. Per particle unless noted:
/// `pos0` (X - origin, V) · `disp` (u, m) · `vel` (v, rho0/J: the density of `hdef`, copied there by the force pass for the position pass) · `acc` (a, 0) · `bcvel` (prescribed v, 0) ·
/// `hdef` 3 rows of H = F - I, the first with the current density rho0/J in `.w` · `fdot` 3 rows of Fdot (or a placeholder, `fdot_full`) ·
/// `f_off` 3 rows of `F_off` (State::f_offset; written by renormalise.wgsl, `numerics.renormalisation`) · `stress` (sxx, syy, szz, sxy), (syz, sxz, p, 0) ·
/// `scal` (ep, D, T - Tr, e) · `scal2` (wp, epdot, wext, wbody) · `kern` rows (L_r, c_r) x3, (1/S, fallback, count, 0) ·
/// `qmat` rows (Q_r, q_r) x3 · `flags` u32 (layout::FLAG_*: material, prescribed, failed, body index).
/// Pairs: `offsets` (N+1), `nbr` (as [`NeighbourList`] says), `active` (one bit per pair, exactly `State::active`; a plain u32 storage
/// buffer that the fracture pass binds as atomics).
/// Fracture (SPEC §7, `gpu::fracture`): `pos0_lo` (X - origin - pos0, 0) · `remove_bits` (one bit per pair,
/// zero between passes) · `fail_list`, `touch_list` (`[count, index...]`, N+1) · `touch_bits` (one bit per
/// particle) · `fail_args`, `touch_args` (indirect dispatch arguments `[x, 1, 1]`; `x` and both lists' counts
/// are set back to zero at the end of each fracture pass) · `counters` (layout::COUNTER_*: the cumulative failure
/// count). Loading (SPEC §8, `loading.wgsl`), per body: `bodies` (layout::GpuBody) · `current_rows` (the
/// current table, layout::table_rows; one zero row without a table) · `partials` (2 vec4 per reduction
/// workgroup: `(m, m (r - r0), m v_r, m (T - Tr))`, `(m cos, m sin, 0, 0)`) · `body_state`
/// (layout::GpuBodyState) · `body_forces` (layout::BodyForce, MAX_BODIES entries: written by the loading
/// pass as storage, read by the force pass as a uniform).
pub struct Buffers {
    pub params: wgpu::Buffer,
    pub materials: wgpu::Buffer,
    pub pos0: wgpu::Buffer,
    pub disp: wgpu::Buffer,
    pub vel: wgpu::Buffer,
    pub acc: wgpu::Buffer,
    pub bcvel: wgpu::Buffer,
    pub hdef: wgpu::Buffer,
    pub fdot: wgpu::Buffer,
    pub f_off: wgpu::Buffer,
    pub stress: wgpu::Buffer,
    pub scal: wgpu::Buffer,
    pub scal2: wgpu::Buffer,
    pub kern: wgpu::Buffer,
    pub qmat: wgpu::Buffer,
    pub flags: wgpu::Buffer,
    pub offsets: wgpu::Buffer,
    pub nbr: wgpu::Buffer,
    pub active: wgpu::Buffer,
    pub pos0_lo: wgpu::Buffer,
    pub remove_bits: wgpu::Buffer,
    pub fail_list: wgpu::Buffer,
    pub fail_args: wgpu::Buffer,
    pub touch_list: wgpu::Buffer,
    pub touch_args: wgpu::Buffer,
    pub touch_bits: wgpu::Buffer,
    pub counters: wgpu::Buffer,
    pub bodies: wgpu::Buffer,
    pub current_rows: wgpu::Buffer,
    pub partials: wgpu::Buffer,
    pub body_state: wgpu::Buffer,
    pub body_forces: wgpu::Buffer,
    /// How `nbr` stores the neighbours (the shaders' `NBR_LAYOUT`).
    pub neighbours: NeighbourList,
    /// Whether `f_off` holds every particle's `F_off` (the shaders' `HAS_F_OFF`): where the scene keeps `F`
    /// continuous (`numerics.renormalisation = "continuous"`, the only writer), or a loaded state brings a
    /// non-zero one ([`Buffers::store_f_off`]). Else it is one placeholder row (17 MB less at 366k).
    pub f_off_full: bool,
    /// Whether `fdot` holds every particle's `Fdot`: where a step records the deformation and stress passes
    /// apart (not `DeformationStressPass::used`), or once one of them has run alone or a load
    /// has brought an `Fdot` ([`Buffers::store_fdot`]). Else it is one placeholder row, which the fused pass
    /// does not bind (17.6 MB less at 366k).
    pub fdot_full: bool,
    /// Whether the scene has currents (the loading pass; `deformation_stress.wgsl`'s `HEAT`).
    pub loaded: bool,
    /// Whether the Monaghan viscosity is on (the force shader's `VISCOUS`): it reads the neighbours' velocities
    /// of the step's start, so the velocity update waits for a second dispatch (`integrate`); without it the
    /// force pass's `main` updates the velocities itself.
    pub viscous: bool,
    /// Whether every material has the same elastic constants and density (the force shader's
    /// `SHARED_ELASTICITY`; one material, or the bars' defect, which differs in its hardening only): the
    /// stabilisation terms then take a neighbour's from the particle's own, not from a read per pair.
    pub shared_elasticity: bool,
    /// Whether every particle has the same mass (the position shader's `UNIFORM_MASS`; the shipped layouts'
    /// masses are equal): XSPH then takes the neighbour's mass from the particle's own.
    pub uniform_mass: bool,
    /// Threads per particle in the pair loops (the shaders' `TPP`, [`super::THREADS_PER_PARTICLE`]): their
    /// passes dispatch this many threads a particle.
    pub threads_per_particle: u32,
    /// Subtracted from `X` before conversion to f32 (the bounding-box centre): only differences of `X` enter.
    pub origin: [f64; 3],
}

fn storage(device: &wgpu::Device, label: &str, bytes: u64) -> wgpu::Buffer {
    with_usage(device, label, bytes, wgpu::BufferUsages::STORAGE)
}

fn with_usage(device: &wgpu::Device, label: &str, bytes: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(VEC4).next_multiple_of(4),
        usage: usage | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// Indirect dispatch arguments with no workgroups.
pub const NO_WORKGROUPS: [u32; 4] = [0, 1, 1, 0];

impl Buffers {
    /// What the shaders' override constants are set from.
    pub fn overrides(&self) -> super::shaders::Overrides {
        super::shaders::Overrides {
            neighbours: self.neighbours,
            f_off_full: self.f_off_full,
            viscous: self.viscous,
            loaded: self.loaded,
            shared_elasticity: self.shared_elasticity,
            uniform_mass: self.uniform_mass,
            threads_per_particle: self.threads_per_particle,
        }
    }

    /// Creates all buffers and uploads what never changes (reference positions, pairs with `nbr` laid out as
    /// `neighbours` says, which must fit the scene: `NeighbourList::fits`; materials, prescribed
    /// velocities). The evolving state is uploaded by `transfer::upload_state`.
    pub fn new(gpu: &Gpu, scene: &Scene, params: &Params, neighbours: NeighbourList, threads_per_particle: u32) -> Result<Buffers, String> {
        let n = scene.len() as u64;
        let groups = (n * threads_per_particle as u64).div_ceil(super::passes::WORKGROUP as u64);
        if groups > gpu.limits.max_compute_workgroups_per_dimension as u64 {
            return Err(format!(
                "scene {}: {n} particles at {threads_per_particle} threads a particle need {groups} workgroups a pair loop, above the adapter's {} ({})",
                scene.name,
                gpu.limits.max_compute_workgroups_per_dimension,
                super::THREADS_PER_PARTICLE
            ));
        }
        let npairs = scene.pairs.len() as u64;
        let max_binding = gpu.limits.max_storage_buffer_binding_size;
        let largest = [("nbr", neighbours.bytes(&scene.pairs)), ("kern", n * KERN_ROWS as u64 * VEC4), ("hdef", n * MAT_ROWS as u64 * VEC4)];
        for (name, bytes) in largest {
            if bytes > max_binding {
                return Err(format!(
                    "scene {}: buffer {name} needs {bytes} bytes, above the adapter's storage binding limit of {max_binding}",
                    scene.name
                ));
            }
        }
        let needed = super::passes::MAX_STORAGE_BUFFERS;
        if gpu.limits.max_storage_buffers_per_shader_stage < needed {
            return Err(format!(
                "the adapter offers {} storage buffers per shader stage; the gpu engine needs {needed}",
                gpu.limits.max_storage_buffers_per_shader_stage
            ));
        }
        let groups = (n as u32).div_ceil(super::passes::WORKGROUP);
        if groups > gpu.limits.max_compute_workgroups_per_dimension {
            return Err(format!("scene {}: {n} particles need {groups} workgroups, above the adapter's limit", scene.name));
        }
        if scene.bodies.len() > FLAG_MAX_BODIES {
            return Err(format!("scene {}: {} bodies, above the {FLAG_MAX_BODIES} the particle flags can name", scene.name, scene.bodies.len()));
        }
        let origin = bbox_centre(&scene.x0);
        let mut body_table = Vec::new();
        let mut rows: Vec<glam::Vec4> = Vec::new();
        if let Some(spec) = &scene.loading {
            if scene.bodies.len() > MAX_BODIES {
                return Err(format!("scene {}: the gpu loading pass takes at most {MAX_BODIES} bodies, not {}", scene.name, scene.bodies.len()));
            }
            if let CurrentSource::Table(tab) = &spec.currents {
                rows = table_rows(tab);
            }
            for body in &scene.bodies {
                body_table.push(GpuBody::new(scene, body, spec, origin, 0, rows.len() as u32)?);
            }
            let limit = gpu.limits.max_compute_workgroups_per_dimension;
            if params.body_groups > limit || params.n_bodies > limit {
                return Err(format!("scene {}: the loading pass needs {} x {} workgroups, above the adapter's limit", scene.name, params.body_groups, params.n_bodies));
            }
        }
        let nb = body_table.len() as u64;
        let d = &gpu.device;
        let vec4s = |label: &str, rows: u64| storage(d, label, n * rows * VEC4);
        let f_off_full = scene.numerics.renormalisation == crate::scene::Renormalisation::Continuous;
        let fdot_full = !super::passes::DeformationStressPass::used(&gpu.limits, threads_per_particle);
        let mats: Vec<GpuMaterial> = scene.materials.iter().map(GpuMaterial::from).collect();
        let b = Buffers {
            params: d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("params"),
                size: std::mem::size_of::<Params>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            materials: storage(d, "materials", (scene.materials.len() * std::mem::size_of::<GpuMaterial>()) as u64),
            pos0: vec4s("pos0", 1),
            disp: vec4s("disp", 1),
            vel: vec4s("vel", 1),
            acc: vec4s("acc", 1),
            bcvel: vec4s("bcvel", 1),
            hdef: vec4s("hdef", MAT_ROWS as u64),
            fdot: storage(d, "fdot", if fdot_full { n } else { 1 } * MAT_ROWS as u64 * VEC4),
            // As large as hdef (checked against the binding limit above).
            f_off: storage(d, "f_off", if f_off_full { n } else { 1 } * MAT_ROWS as u64 * VEC4),
            stress: vec4s("stress", STRESS_ROWS as u64),
            scal: vec4s("scal", 1),
            scal2: vec4s("scal2", 1),
            kern: vec4s("kern", KERN_ROWS as u64),
            qmat: vec4s("qmat", MAT_ROWS as u64),
            flags: storage(d, "flags", n * 4),
            offsets: storage(d, "offsets", (n + 1) * 4),
            nbr: storage(d, "nbr", neighbours.bytes(&scene.pairs)),
            active: storage(d, "active", npairs.div_ceil(32) * 4),
            pos0_lo: vec4s("pos0_lo", 1),
            remove_bits: storage(d, "remove_bits", npairs.div_ceil(32) * 4),
            fail_list: storage(d, "fail_list", (n + 1) * 4),
            fail_args: with_usage(d, "fail_args", 16, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT),
            touch_list: storage(d, "touch_list", (n + 1) * 4),
            touch_args: with_usage(d, "touch_args", 16, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT),
            touch_bits: storage(d, "touch_bits", n.div_ceil(32) * 4),
            counters: storage(d, "counters", (COUNTERS * 4) as u64),
            bodies: storage(d, "bodies", nb * std::mem::size_of::<GpuBody>() as u64),
            current_rows: storage(d, "current_rows", rows.len().max(1) as u64 * VEC4),
            partials: storage(d, "partials", nb * params.body_groups as u64 * 2 * VEC4),
            body_state: storage(d, "body_state", nb * std::mem::size_of::<GpuBodyState>() as u64),
            body_forces: with_usage(d, "body_forces", (MAX_BODIES * std::mem::size_of::<BodyForce>()) as u64, wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::STORAGE),
            neighbours,
            f_off_full,
            fdot_full,
            loaded: scene.loading.is_some(),
            viscous: scene.numerics.viscosity_on(),
            shared_elasticity: mats.iter().all(|m| {
                let elastic = |m: &GpuMaterial| [m.youngs, m.density, m.bulk, m.shear_modulus];
                elastic(m) == elastic(&mats[0])
            }),
            uniform_mass: scene.mass.iter().all(|&m| m as f32 == scene.mass[0] as f32),
            threads_per_particle,
            origin,
        };
        let mut up = Uploader::new(gpu);
        up.bytes(&b.params, 0, bytemuck::bytes_of(params));
        up.bytes(&b.materials, 0, bytemuck::cast_slice(&mats));
        let o = b.origin;
        up.items(&b.pos0, scene.len(), |i| {
            let x = scene.x0[i];
            [(x[0] - o[0]) as f32, (x[1] - o[1]) as f32, (x[2] - o[2]) as f32, scene.volume[i] as f32]
        });
        up.items(&b.bcvel, scene.len(), |i| {
            let v = scene.prescribed[i].unwrap_or([0.0; 3]);
            [v[0] as f32, v[1] as f32, v[2] as f32, 0.0]
        });
        up.items(&b.pos0_lo, scene.len(), |i| {
            let x = scene.x0[i];
            // What the f32 `pos0` above leaves out.
            let lo = |a: usize| ((x[a] - o[a]) - ((x[a] - o[a]) as f32) as f64) as f32;
            [lo(0), lo(1), lo(2), 0.0]
        });
        for args in [&b.fail_args, &b.touch_args] {
            up.bytes(args, 0, bytemuck::cast_slice(&NO_WORKGROUPS));
        }
        up.bytes(&b.offsets, 0, bytemuck::cast_slice(&scene.pairs.offsets));
        match neighbours {
            NeighbourList::Plain => up.bytes(&b.nbr, 0, bytemuck::cast_slice(&scene.pairs.plain())),
            NeighbourList::Packed => {
                let o = scene.pairs.offsets16().expect("a packed list is built from 16-bit offsets");
                up.items(&b.nbr, npairs.div_ceil(2) as usize, |w| packed_word(&o, w));
            }
            NeighbourList::Shared => {
                let (table, at) = scene.pairs.shared().expect("a shared list is built from shared rows");
                let words = NeighbourList::shared_words(&scene.pairs);
                up.items(&b.nbr, words, |w| shared_word(table, at, &scene.pairs.offsets, w));
            }
        }
        up.bytes(&b.bodies, 0, bytemuck::cast_slice(&body_table));
        up.bytes(&b.current_rows, 0, bytemuck::cast_slice(&rows));
        up.flush();
        Ok(b)
    }

    /// Makes `fdot` hold every particle's `Fdot` (zero until written) where it was the placeholder. The
    /// passes that bind it must be built again.
    pub fn store_fdot(&mut self, gpu: &Gpu, n: usize) {
        if !self.fdot_full {
            self.fdot = storage(&gpu.device, "fdot", (n * MAT_ROWS) as u64 * VEC4);
            self.fdot_full = true;
        }
    }

    /// Makes `f_off` hold every particle's `F_off` (zero until uploaded) where it was the placeholder. The
    /// passes that bind it must be built again.
    pub fn store_f_off(&mut self, gpu: &Gpu, n: usize) {
        if !self.f_off_full {
            self.f_off = storage(&gpu.device, "f_off", (n * MAT_ROWS) as u64 * VEC4);
            self.f_off_full = true;
        }
    }
}

fn bbox_centre(x: &[[f64; 3]]) -> [f64; 3] {
    match crate::scene::bounds(x) {
        Some((lo, hi)) => std::array::from_fn(|a| 0.5 * (lo[a] + hi[a])),
        None => [0.0; 3],
    }
}

/// Chunked uploads through `Queue::write_buffer`, flushing the queue every `FLUSH` bytes.
pub struct Uploader<'a> {
    gpu: &'a Gpu,
    pending: u64,
}

impl<'a> Uploader<'a> {
    pub fn new(gpu: &'a Gpu) -> Self {
        Uploader { gpu, pending: 0 }
    }

    /// Writes raw bytes in chunks at byte `offset`.
    pub fn bytes(&mut self, buf: &wgpu::Buffer, offset: u64, data: &[u8]) {
        for (k, chunk) in data.chunks(CHUNK as usize).enumerate() {
            self.gpu.queue.write_buffer(buf, offset + k as u64 * CHUNK, chunk);
            self.pending += chunk.len() as u64;
            if self.pending >= FLUSH {
                self.flush();
            }
        }
    }

    /// Writes `count` items produced by `f(index)` from the start of `buf`.
    pub fn items<T: Pod>(&mut self, buf: &wgpu::Buffer, count: usize, mut f: impl FnMut(usize) -> T) {
        let per = (CHUNK as usize / std::mem::size_of::<T>()).max(1);
        let mut tmp: Vec<T> = Vec::with_capacity(per.min(count));
        let mut start = 0;
        while start < count {
            let end = (start + per).min(count);
            tmp.clear();
            tmp.extend((start..end).map(&mut f));
            self.bytes(buf, (start * std::mem::size_of::<T>()) as u64, bytemuck::cast_slice(&tmp));
            start = end;
        }
    }

    /// Submits the queued writes and waits for them.
    pub fn flush(&mut self) {
        self.gpu.queue.submit([]);
        self.gpu.wait();
        self.pending = 0;
    }
}

/// A mappable buffer for read-backs in chunks of at most `CHUNK` bytes.
pub struct Readback {
    staging: wgpu::Buffer,
}

impl Readback {
    /// A staging buffer for read-backs of buffers up to `largest` bytes (at most `CHUNK` at a time).
    pub fn new(gpu: &Gpu, largest: u64) -> Self {
        Readback {
            staging: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("staging"),
                size: largest.clamp(VEC4, CHUNK).next_multiple_of(VEC4),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }

    /// Reads the first `count` items of `src`, handing each to `sink(index, item)`.
    pub fn items<T: Pod>(&self, gpu: &Gpu, src: &wgpu::Buffer, count: usize, sink: impl FnMut(usize, T)) {
        self.read(gpu, &mut Part::new(src, count, sink));
    }

    /// Reads `part` through the staging buffer, a staging buffer's worth per round trip.
    pub fn read(&self, gpu: &Gpu, part: &mut Part) {
        let per = self.staging.size() as usize / part.size;
        let mut start = 0;
        while start < part.count {
            let end = (start + per).min(part.count);
            let bytes = ((end - start) * part.size) as u64;
            let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
            enc.copy_buffer_to_buffer(part.src, (start * part.size) as u64, &self.staging, 0, bytes);
            gpu.queue.submit([enc.finish()]);
            let slice = self.staging.slice(..bytes);
            map_and_wait(gpu, &slice, None);
            (part.sink)(start, &slice.get_mapped_range().expect("mapped range"));
            self.staging.unmap();
            start = end;
        }
    }
}

/// Maps `slice` for reading and waits for it: for `submission` where given (the one that wrote it; later
/// ones may go on running), else for all the device's work.
fn map_and_wait(gpu: &Gpu, slice: &wgpu::BufferSlice, submission: Option<wgpu::SubmissionIndex>) {
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    if let Some(index) = submission {
        let _ = gpu.device.poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None });
    }
    // The mapping of a buffer is resolved when the work that wrote it is done; without a callback yet, all
    // the device's work is waited for.
    let mapped = match rx.try_recv() {
        Ok(r) => r,
        Err(_) => {
            gpu.wait();
            rx.recv().expect("map callback ran")
        }
    };
    mapped.expect("staging buffer maps");
}

/// One buffer's items in a read-back ([`Readback::read`], [`Staged`]).
pub struct Part<'a> {
    src: &'a wgpu::Buffer,
    /// Bytes an item (a multiple of 4, as buffer copies need).
    size: usize,
    count: usize,
    sink: Sink<'a>,
}

/// Takes a run of consecutive items of a [`Part`]: the index of its first, their bytes.
type Sink<'a> = Box<dyn FnMut(usize, &[u8]) + 'a>;

impl<'a> Part<'a> {
    /// The first `count` items of `src`, each handed to `sink(index, item)`.
    pub fn new<T: Pod>(src: &'a wgpu::Buffer, count: usize, mut sink: impl FnMut(usize, T) + 'a) -> Self {
        let size = std::mem::size_of::<T>();
        assert!(size.is_multiple_of(4) && size as u64 <= CHUNK, "read-back items of {size} bytes");
        let sink = move |first: usize, bytes: &[u8]| {
            for (k, item) in bytes.chunks_exact(size).enumerate() {
                sink(first + k, bytemuck::pod_read_unaligned(item));
            }
        };
        Part { src, size, count, sink: Box::new(sink) }
    }

    fn bytes(&self) -> u64 {
        (self.size * self.count) as u64
    }
}

/// Buffers copied whole into one staging buffer by one submission, read later ([`Staged::read`]): the device
/// may take further work between the two, which the copy does not see.
pub struct Staged {
    staging: wgpu::Buffer,
    submission: wgpu::SubmissionIndex,
}

impl Staged {
    /// Copies `parts`, one after the other, into a staging buffer of their size (no map yet).
    pub fn copy(gpu: &Gpu, parts: &[Part]) -> Staged {
        let total = parts.iter().map(Part::bytes).sum::<u64>().max(VEC4);
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staged"),
            size: total,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("staged copy") });
        let mut at = 0;
        for p in parts {
            enc.copy_buffer_to_buffer(p.src, 0, &staging, at, p.bytes());
            at += p.bytes();
        }
        let submission = gpu.queue.submit([enc.finish()]);
        Staged { staging, submission }
    }

    /// Hands the copied items to `parts`' sinks: the parts of [`Staged::copy`], the same buffers and counts in
    /// the same order. Waits for the copy only.
    pub fn read(self, gpu: &Gpu, parts: &mut [Part]) {
        let slice = self.staging.slice(..);
        map_and_wait(gpu, &slice, Some(self.submission));
        let view = slice.get_mapped_range().expect("mapped range");
        let mut at = 0;
        for p in parts {
            let bytes = p.bytes() as usize;
            (p.sink)(0, &view[at..at + bytes]);
            at += bytes;
        }
    }
}
