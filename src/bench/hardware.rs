//! What the hardware gives: the copy bandwidth of host memory (a memcpy) and of a GPU adapter (a
//! buffer-to-buffer copy), the process's peak resident memory, and its CPU time.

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
