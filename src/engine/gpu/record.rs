//! What a step of the gpu engine records: each pass of [`STEP_PASSES`] as a step records it (the fused
//! deformation and stress pass where there is one, the fracture pass without its reset), the dispatches
//! that makes, and whole batches of steps, recorded ahead while the device runs the last
//! (`GpuEngine::prepared`).

use std::time::Instant;

use super::passes::LoadingPass;
use super::fracture::FracturePass;
use super::{GpuEngine, PREPARED_SIZES};
use crate::engine::{Pass, STEP_PASSES};

impl GpuEngine {
    /// Records the deformation and stress passes of each step as their own two dispatches from now on, as on
    /// an adapter that cannot bind the pass that fuses them (tests compare the two).
    pub fn split_steps(&mut self) {
        self.deformation_stress = None;
        self.prepared.clear();
        self.ensure_fdot();
    }

    /// Records `pass` into `cp` as a step records it: the fracture pass without its reset (the position pass
    /// does it); and where the fused pass is there, the loading pass without its heating, the deformation
    /// pass as the fused pass (which heats), and the stress pass (which it holds) as nothing.
    pub(super) fn record_in_step(&self, cp: &mut wgpu::ComputePass<'_>, pass: Pass) {
        match (pass, &self.deformation_stress) {
            (Pass::Loading, Some(_)) => {
                if let Some(l) = &self.loading {
                    l.record_in_step(cp);
                }
            }
            (Pass::Deformation, Some(fused)) => fused.record(cp, self.n()),
            (Pass::Stress, Some(_)) => {}
            (Pass::Fracture, _) => {
                if let Some(f) = &self.fracture {
                    f.record_in_step(cp, &self.buffers);
                }
            }
            _ => self.record(cp, pass),
        }
    }

    /// Records the dispatches of `pass` into `cp`, the pass alone.
    pub(super) fn record(&self, cp: &mut wgpu::ComputePass<'_>, pass: Pass) {
        let n = self.n();
        match pass {
            Pass::Kernel => self.kernel.record(cp, n),
            Pass::Loading => {
                if let Some(l) = &self.loading {
                    l.record(cp, n);
                }
            }
            Pass::Deformation => self.deformation.record(cp, n),
            Pass::Stress => self.stress.record(cp, n),
            Pass::Fracture => {
                if let Some(f) = &self.fracture {
                    f.record(cp, &self.buffers);
                }
            }
            Pass::Force => self.force.record(cp, n),
            Pass::Position => self.position.record(cp, n),
        }
    }

    /// The dispatches that `record` puts into a step (all [`STEP_PASSES`]), and how many of them are
    /// indirect (the fracture pass's, sized on the device).
    pub(super) fn step_dispatches(&self) -> (u32, u32) {
        let fused = self.deformation_stress.is_some();
        // the loading pass's heating goes into the fused pass
        let loading = if self.loading.is_some() { LoadingPass::DISPATCHES - u32::from(fused) } else { 0 };
        let fracture = if self.fracture.is_some() { FracturePass::DISPATCHES } else { (0, 0) };
        // deformation and stress (1 dispatch fused, else 2), force (1 or 2), position
        let deformation_stress = if fused { 1 } else { 2 };
        (loading + deformation_stress + self.force.dispatches() + 1 + fracture.0, fracture.1)
    }

    /// The commands of `steps` whole steps, in one compute pass; the host time it took goes to `recording`.
    pub(super) fn record_batch(&mut self, steps: u64) -> wgpu::CommandBuffer {
        let t0 = Instant::now();
        let mut enc = self.encoder();
        {
            let mut cp = super::compute_pass(&mut enc);
            for _ in 0..steps {
                for pass in STEP_PASSES {
                    self.record_in_step(&mut cp, pass);
                }
            }
        }
        let commands = enc.finish();
        self.recording.0 += t0.elapsed().as_secs_f64();
        self.recording.1 += steps;
        commands
    }

    /// Records a batch of `steps` into `prepared` unless one is there (dropping the oldest of PREPARED_SIZES).
    pub(super) fn prepare(&mut self, steps: u64) {
        if self.prepared.iter().any(|p| p.0 == steps) {
            return;
        }
        if self.prepared.len() >= PREPARED_SIZES {
            self.prepared.remove(0);
        }
        let commands = self.record_batch(steps);
        self.prepared.push((steps, commands));
    }

    /// Counts steps handed to the device (`work`) and, where a step fuses the deformation and stress passes,
    /// forgets `Fdot` (`fdot_current`): `start_advance` and the timed steps of `pass_device_ms` call it.
    pub(super) fn stepping(&mut self, steps: u64) {
        self.work += 1;
        if steps > 0 && self.deformation_stress.is_some() {
            self.fdot_current = false;
        }
    }
}
