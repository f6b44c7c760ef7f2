//! What the hardware gives: the copy bandwidth of host memory (a memcpy) and of a GPU adapter (a
//! buffer-to-buffer copy), what a dispatch costs on the adapter, the process's peak resident memory, and
//! its CPU time.

use std::time::Instant;

/// Bytes of each buffer copied.
const COPY_BYTES: usize = 128 << 20;
/// Timed copies (after one warm-up); the best is kept.
const COPIES: usize = 5;

/// Host copy bandwidth [bytes/s, read + written]: the best of a few memcpys of a 128 MB buffer.
pub fn host_copy_bandwidth() -> f64 {
    let src = vec![1u8; COPY_BYTES];
    let mut dst = vec![0u8; COPY_BYTES];
    let mut best = f64::INFINITY;
    for k in 0..=COPIES {
        let t = Instant::now();
        dst.copy_from_slice(&src);
        std::hint::black_box(&mut dst);
        if k > 0 {
            best = best.min(t.elapsed().as_secs_f64());
        }
    }
    2.0 * COPY_BYTES as f64 / best
}

/// The adapter's copy bandwidth [bytes/s, read + written]: the best of a few timed buffer-to-buffer copies
/// of 128 MB (less where the adapter's largest buffer is smaller) on a device of its own.
pub fn gpu_copy_bandwidth() -> Result<f64, String> {
    let gpu = crate::engine::gpu::device::open()?;
    let bytes = (COPY_BYTES as u64).min(gpu.limits.max_buffer_size) & !255;
    let buffer = |label, usage| gpu.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size: bytes, usage, mapped_at_creation: false });
    let src = buffer("copy src", wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST);
    let dst = buffer("copy dst", wgpu::BufferUsages::COPY_DST);
    let mut enc = gpu.device.create_command_encoder(&Default::default());
    enc.clear_buffer(&src, 0, None);
    gpu.queue.submit([enc.finish()]);
    gpu.wait();
    let mut best = f64::INFINITY;
    for k in 0..=COPIES {
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&src, 0, &dst, 0, bytes);
        let t = Instant::now();
        gpu.queue.submit([enc.finish()]);
        gpu.wait();
        if k > 0 {
            best = best.min(t.elapsed().as_secs_f64());
        }
    }
    Ok(2.0 * bytes as f64 / best)
}

/// What a dispatch costs on a GPU adapter, by wall time over many in one compute pass ([`gpu_dispatch_cost`]).
#[derive(Clone, Copy, Debug)]
pub struct DispatchCost {
    /// A dispatch of the probe's threads right after one that wrote the buffer it reads and writes (so with
    /// the barrier between them that the engine's passes have) [us].
    pub dependent_us: f64,
    /// An indirect dispatch of zero workgroups between two such, binding the same buffer (the fracture
    /// pass's dispatches on a step where nothing fails) [us]; the difference of two timings, so near zero it
    /// may come out slightly negative.
    pub empty_indirect_us: f64,
}

/// Dispatches of each timing of [`gpu_dispatch_cost`]; the best of [`DISPATCH_ROUNDS`] is kept.
const DISPATCHES: u32 = 256;
const DISPATCH_ROUNDS: usize = 3;

/// The probe of [`gpu_dispatch_cost`]: each thread adds one to its `vec4f`.
const DISPATCH_PROBE: &str = "
@group(0) @binding(0) var<storage, read_write> data: array<vec4f>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    if (gid.x < arrayLength(&data)) {
        data[gid.x] += vec4f(1.0);
    }
}
";

/// A compute shader of the adapter measurements (entry `main`), with its bind group: `resources` are
/// bindings 0, 1, ... of group 0 in that order. Shared by [`gpu_dispatch_cost`] and `benches/loads.rs`.
pub struct Probe {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
}

impl Probe {
    pub fn new(gpu: &crate::engine::gpu::device::Gpu, label: &str, wgsl: &str, resources: Vec<wgpu::BindingResource<'_>>) -> Probe {
        let d = &gpu.device;
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(label), source: wgpu::ShaderSource::Wgsl(wgsl.into()) });
        let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor { label: Some(label), layout: None, module: &module, entry_point: Some("main"), compilation_options: Default::default(), cache: None });
        let entries: Vec<wgpu::BindGroupEntry> = resources.into_iter().enumerate().map(|(b, resource)| wgpu::BindGroupEntry { binding: b as u32, resource }).collect();
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout: &pipeline.get_bind_group_layout(0), entries: &entries });
        Probe { pipeline, bind_group }
    }

    /// Wall seconds from submission to completion of `dispatches` dispatches of `groups` workgroups,
    /// recorded in one compute pass, each followed by an indirect dispatch with the arguments in `between`
    /// where that is given.
    pub fn time(&self, gpu: &crate::engine::gpu::device::Gpu, groups: u32, dispatches: u32, between: Option<&wgpu::Buffer>) -> f64 {
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        {
            let mut cp = enc.begin_compute_pass(&Default::default());
            cp.set_pipeline(&self.pipeline);
            cp.set_bind_group(0, &self.bind_group, &[]);
            for _ in 0..dispatches {
                cp.dispatch_workgroups(groups, 1, 1);
                if let Some(args) = between {
                    cp.dispatch_workgroups_indirect(args, 0);
                }
            }
        }
        let commands = enc.finish();
        let t = Instant::now();
        gpu.queue.submit([commands]);
        gpu.wait();
        t.elapsed().as_secs_f64()
    }
}

/// What a dispatch costs on the adapter (a device of its own), with `threads` threads in workgroups of 64
/// (as the engine's per-particle passes): [`DISPATCHES`] dependent dispatches of a probe that adds one to a
/// `vec4f` a thread, recorded in one compute pass and timed from submission to completion, against the
/// same with an indirect dispatch of zero workgroups between each two; the best of [`DISPATCH_ROUNDS`]
/// rounds of each. It tells how much of a step's time on a device is the step's dispatches themselves.
pub fn gpu_dispatch_cost(threads: u32) -> Result<DispatchCost, String> {
    use wgpu::util::DeviceExt;
    let gpu = crate::engine::gpu::device::open()?;
    let d = &gpu.device;
    let data = d.create_buffer(&wgpu::BufferDescriptor { label: Some("probe data"), size: threads.max(1) as u64 * 16, usage: wgpu::BufferUsages::STORAGE, mapped_at_creation: false });
    let args = d.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("probe args"), contents: bytemuck::cast_slice(&[0u32, 1, 1]), usage: wgpu::BufferUsages::INDIRECT });
    let probe = Probe::new(&gpu, "dispatch probe", DISPATCH_PROBE, vec![data.as_entire_binding()]);
    let groups = threads.max(1).div_ceil(64);
    probe.time(&gpu, groups, 4, Some(&args)); // the pipeline's first use
    let (mut plain, mut with_empty) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..DISPATCH_ROUNDS {
        plain = plain.min(probe.time(&gpu, groups, DISPATCHES, None));
        with_empty = with_empty.min(probe.time(&gpu, groups, DISPATCHES, Some(&args)));
    }
    let per = |s: f64| 1e6 * s / DISPATCHES as f64;
    Ok(DispatchCost { dependent_us: per(plain), empty_indirect_us: per(with_empty - plain) })
}

/// Peak resident set size of this process [bytes] (Linux `VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// With `RINGSPH_MEMTRACE` set, prints the resident and peak resident set sizes (`VmRSS`, `VmHWM`) at a
/// stage of a run to stderr: where a run's memory goes (README "Speed and memory").
pub fn memtrace(stage: &str) {
    if std::env::var_os("RINGSPH_MEMTRACE").is_some() {
        let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        let kb = |key: &str| s.lines().find(|l| l.starts_with(key)).and_then(|l| l.split_whitespace().nth(1)).unwrap_or("?").to_string();
        eprintln!("memtrace {stage}: VmRSS {} kB, VmHWM {} kB", kb("VmRSS:"), kb("VmHWM:"));
    }
}

/// Resets the peak resident set size to the current one (Linux `clear_refs` 5), so that each bench case
/// reports its own peak. Where the kernel refuses, later peaks include earlier cases' (said in bench.json).
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// CPU time of this process so far [s] (user + system, all threads; `clock_gettime`'s process clock, to the
/// nanosecond), `None` off Linux. On a shared machine it is steadier than wall time, and lavapipe runs on
/// the CPU too.
#[cfg(target_os = "linux")]
pub fn process_cpu_seconds() -> Option<f64> {
    extern "C" {
        fn clock_gettime(clock: i32, ts: *mut [i64; 2]) -> i32;
    }
    const CLOCK_PROCESS_CPUTIME_ID: i32 = 2;
    let mut ts = [0i64; 2];
    // SAFETY: clock_gettime writes one `struct timespec` (two 64-bit fields on 64-bit Linux) into `ts`.
    (unsafe { clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &mut ts) } == 0).then(|| ts[0] as f64 + ts[1] as f64 * 1e-9)
}

/// CPU time of this process: not read off Linux.
#[cfg(not(target_os = "linux"))]
pub fn process_cpu_seconds() -> Option<f64> {
    None
}
