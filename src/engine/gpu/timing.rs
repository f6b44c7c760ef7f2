//! Per-pass device times from timestamp queries (issue 9: `ringsph-gpu bench`'s `pass_device_ms`), where the
//! adapter has them: a timestamp before and after each pass of each step, all in one submission, so the
//! times are those of the passes as a run records them (not of one pass submitted and waited for alone),
//! except that each pass here has a compute pass of its own, where a run records a whole submission in one.

use super::buffers::Readback;
use super::GpuEngine;
use crate::engine::{Pass, STEP_PASSES};

/// Steps timed at most (2 queries per pass and step, within wgpu's 4,096 per query set).
pub const MAX_TIMED_STEPS: u64 = 64;

impl GpuEngine {
    /// Advances `steps` steps (at most [`MAX_TIMED_STEPS`]) with a timestamp around every pass; the mean
    /// device time of each pass per step [ms], by name (`deformation+stress` where a step fuses the two).
    /// `None` without timestamp queries.
    pub(super) fn timed_steps(&mut self, steps: u64) -> Option<Vec<(String, f64)>> {
        if !self.gpu.timestamps || steps == 0 {
            return None;
        }
        self.stepping(steps);
        let steps = steps.min(MAX_TIMED_STEPS) as u32;
        let fused = self.deformation_stress.is_some();
        let passes: Vec<Pass> = STEP_PASSES.into_iter().filter(|&p| !(fused && p == Pass::Stress)).collect();
        let per = passes.len() as u32;
        let count = 2 * per * steps;
        let device = &self.gpu.device;
        let queries = device.create_query_set(&wgpu::QuerySetDescriptor { label: Some("pass times"), ty: wgpu::QueryType::Timestamp, count });
        let bytes = u64::from(count) * 8;
        let resolved = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pass times"),
            size: bytes,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut enc = self.encoder();
        for s in 0..steps {
            for (k, &pass) in passes.iter().enumerate() {
                let q = 2 * (s * per + k as u32);
                enc.write_timestamp(&queries, q);
                self.record_in_step(&mut super::compute_pass(&mut enc), pass);
                enc.write_timestamp(&queries, q + 1);
            }
        }
        enc.resolve_query_set(&queries, 0..count, &resolved, 0);
        self.gpu.queue.submit([enc.finish()]);
        self.gpu.wait();
        let mut ticks = vec![0u64; count as usize];
        Readback::new(&self.gpu, bytes).items(&self.gpu, &resolved, count as usize, |i, t: u64| ticks[i] = t);
        self.step += u64::from(steps);
        self.time += f64::from(steps) * self.dt;
        let ns_per_tick = f64::from(self.gpu.queue.get_timestamp_period());
        let times = passes
            .iter()
            .enumerate()
            .map(|(k, &pass)| {
                let total: u64 = (0..steps)
                    .map(|s| {
                        let q = 2 * (s * per + k as u32) as usize;
                        ticks[q + 1].saturating_sub(ticks[q])
                    })
                    .sum();
                let name = if fused && pass == Pass::Deformation { "deformation+stress".to_string() } else { pass.name() };
                (name, total as f64 * ns_per_tick * 1e-6 / f64::from(steps))
            })
            .collect();
        Some(times)
    }
}
