//! The fracture pass (SPEC §7) on the GPU, with nothing read back: the stress pass lists its new failures in
//! `fail_list` and counts one workgroup per failure in `fail_args`; then three indirect dispatches, free
//! (zero workgroups) on steps where nothing failed:
//!
//! 1. `fracture.wgsl:decide` marks the pairs to remove in `remove_bits`, from the activity before the pass;
//! 2. `fracture.wgsl:apply` clears the marked pairs from `active` and lists the touched particles;
//! 3. `renormalise.wgsl` recomputes their kernels and `Q`, `q`;
//!
//! 4. `fracture_reset.wgsl` (one thread) empties the lists and zeroes the arguments for the next step; in a
//!    step the position pass's first thread does it instead (`position.wgsl`), a dispatch less.
//!
//! The cone test is made in f32 from positions split into hi + lo parts; where one of its margins is within
//! `layout::CONE_BAND * dx` of zero, the decision is taken from a table of f64 decisions built here, once, by
//! the reference's own `hidden_behind`, for every triple near the cone's surface. On a lattice many triples
//! lie exactly on it (bar-5k: ~87k of 16M), where f32 and f64 roundings would disagree.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::buffers::{Buffers, Uploader, NO_WORKGROUPS};
use super::device::Gpu;
use super::layout::{CONE_BAND, FRACTURE_MAX_GROUPS};
use super::passes::{Program, Read, ReadWrite, Uniform};
use crate::engine::State;
use crate::physics::fracture::hidden_behind;
use crate::scene::Scene;

pub struct FracturePass {
    /// `fracture.wgsl`: entries `decide`, `apply`.
    prune: Program,
    renormalise: Program,
    reset: Program,
    /// Held for the bind group.
    _table: wgpu::Buffer,
    /// Triples in the cone table.
    pub table_entries: usize,
}

impl FracturePass {
    /// Builds the cone table of `scene` (a parallel sweep over every pair of pairs of each particle) and the
    /// pipelines.
    pub fn new(gpu: &Gpu, b: &Buffers, scene: &Scene) -> Result<FracturePass, String> {
        let table = cone_table(scene)?;
        let bytes = (table.len() * 4) as u64;
        if bytes > gpu.limits.max_storage_buffer_binding_size {
            return Err(format!("scene {}: the fracture cone table needs {bytes} bytes, above the adapter's storage binding limit", scene.name));
        }
        let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cone_table"),
            size: bytes.max(16).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut up = Uploader::new(gpu);
        up.bytes(&buf, 0, bytemuck::cast_slice(&table));
        up.flush();
        let d = &gpu.device;
        let prune = Program::new(
            d,
            b,
            "fracture.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.pos0),
                (Read, &b.pos0_lo),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (ReadWrite, &b.active),
                (ReadWrite, &b.remove_bits),
                (Read, &b.fail_list),
                (ReadWrite, &b.touch_list),
                (ReadWrite, &b.touch_args),
                (ReadWrite, &b.touch_bits),
                (Read, &buf),
            ],
        );
        let renormalise = Program::new(
            d,
            b,
            "renormalise.wgsl",
            &[
                (Uniform, &b.params),
                (Read, &b.pos0),
                (Read, &b.offsets),
                (Read, &b.nbr),
                (Read, &b.active),
                (Read, &b.hdef),
                (Read, &b.stress),
                (Read, &b.flags),
                (Read, &b.touch_list),
                (ReadWrite, &b.touch_bits),
                (ReadWrite, &b.kern),
                (ReadWrite, &b.qmat),
                (Read, &b.disp),
                (ReadWrite, &b.f_off),
            ],
        );
        let reset = Program::new(
            d,
            b,
            "fracture_reset.wgsl",
            &[(ReadWrite, &b.fail_list), (ReadWrite, &b.fail_args), (ReadWrite, &b.touch_list), (ReadWrite, &b.touch_args)],
        );
        let table_entries = table.len() - (scene.len() + 1);
        Ok(FracturePass { prune, renormalise, reset, _table: buf, table_entries })
    }

    /// Records the whole pass alone: decide, apply, renormalise (all indirect), then the reset.
    pub fn record(&self, cp: &mut wgpu::ComputePass<'_>, b: &Buffers) {
        self.record_in_step(cp, b);
        self.reset.dispatch_groups(cp, 0, 1, 1);
    }

    /// Records the pass as a step does: without the reset, which the step's position pass does (its first
    /// thread, `position.wgsl`).
    pub fn record_in_step(&self, cp: &mut wgpu::ComputePass<'_>, b: &Buffers) {
        self.prune.dispatch_indirect(cp, 0, &b.fail_args);
        self.prune.dispatch_indirect(cp, 1, &b.fail_args);
        self.renormalise.dispatch_indirect(cp, 0, &b.touch_args);
    }

    /// The dispatches `record_in_step` makes, and how many of them are indirect (`record`: one more).
    pub const DISPATCHES: (u32, u32) = (3, 3);
}

/// The particles a load hands to the next fracture pass: failed, with a pair still active (as
/// `CpuEngine::load`).
pub fn loaded_failures(scene: &Scene, st: &State) -> Vec<u32> {
    (0..scene.len()).filter(|&i| st.failed[i] && scene.pairs.range(i).any(|k| st.pair_active(k))).map(|i| i as u32).collect()
}

/// Sets the failure list to `failed` (its arguments too) and empties the touched list; `remove_bits` and
/// `touch_bits` are cleared by `clear_marks` in the same submission.
pub fn upload_failures(gpu: &Gpu, b: &Buffers, failed: &[u32]) {
    let mut up = Uploader::new(gpu);
    let mut list = Vec::with_capacity(failed.len() + 1);
    list.push(failed.len() as u32);
    list.extend_from_slice(failed);
    up.bytes(&b.fail_list, 0, bytemuck::cast_slice(&list));
    let groups = (failed.len() as u32).min(FRACTURE_MAX_GROUPS);
    up.bytes(&b.fail_args, 0, bytemuck::cast_slice(&[groups, 1, 1, 0]));
    up.bytes(&b.touch_list, 0, bytemuck::cast_slice(&[0u32]));
    up.bytes(&b.touch_args, 0, bytemuck::cast_slice(&NO_WORKGROUPS));
    up.flush();
}

/// Zeroes the per-pass marks (they are zero after every complete fracture pass; a load makes sure).
pub fn clear_marks(enc: &mut wgpu::CommandEncoder, b: &Buffers) {
    enc.clear_buffer(&b.remove_bits, 0, None);
    enc.clear_buffer(&b.touch_bits, 0, None);
}

/// The cone test's margins as fracture.wgsl computes them, in f64: `(s - d, rho - (c/2) s / d)` with
/// `d = |X_f - X_i|`, `c` the cone's diameter; hidden when the first is > 0 and the second <= 0
/// (physics::fracture::hidden_behind).
pub fn cone_margins(xi: Vector3<f64>, xf: Vector3<f64>, xj: Vector3<f64>, c: f64) -> (f64, f64) {
    let axis = xf - xi;
    let d = axis.norm();
    if d <= 0.0 {
        return (-1.0, 1.0);
    }
    let a = axis / d;
    let rel = xj - xi;
    let s = rel.dot(&a);
    let rho = (rel - a * s).norm();
    (s - d, rho - 0.5 * c * s / d)
}

/// The table of f64 decisions near the cone's surface: `n + 1` offsets, then for each particle `i`, sorted,
/// one entry `fs << 16 | js << 1 | hidden_behind(X_i, X_f, X_j, c)` (`c` the cone's diameter) for every `f = nbr[off_i + fs]`,
/// `j = nbr[off_i + js] != f` whose margins `(ms, mr)` (cone_margins) satisfy `ms > -E`, `mr < E` and
/// (`ms < E` or `mr > -E`), `E = 2 CONE_BAND dx`: every triple that fracture.wgsl, its f32 margins within
/// `CONE_BAND dx` of these, cannot decide by their signs alone.
pub fn cone_table(scene: &Scene) -> Result<Vec<u32>, String> {
    let pairs = &scene.pairs;
    let n = scene.len();
    let (dx, c) = (scene.numerics.dx, scene.numerics.cone_diameter);
    let band = 2.0 * CONE_BAND * dx;
    if let Some(i) = (0..n).find(|&i| pairs.range(i).len() >= 1 << 15) {
        return Err(format!("scene {}: particle {i} has {} pairs; the fracture cone table takes at most 32767", scene.name, pairs.range(i).len()));
    }
    let v = |i: usize| Vector3::from(scene.x0[i]);
    let rows: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            let xi = v(i);
            let row: Vec<u32> = pairs.js(i, pairs.range(i)).map(|j| j as u32).collect();
            // X_j - X_i of the row, by component, and squared lengths (for a vectorised prefilter).
            let rel: Vec<Vector3<f64>> = row.iter().map(|&j| v(j as usize) - xi).collect();
            let (rx, ry, rz): (Vec<f64>, Vec<f64>, Vec<f64>) = (rel.iter().map(|r| r.x).collect(), rel.iter().map(|r| r.y).collect(), rel.iter().map(|r| r.z).collect());
            let r2: Vec<f64> = rel.iter().map(|r| r.norm_squared()).collect();
            let mut near = vec![false; row.len()];
            let mut out = Vec::new();
            for (fs, &f) in row.iter().enumerate() {
                let d = rel[fs].norm();
                if d <= 0.0 {
                    continue;
                }
                let a = rel[fs] / d;
                // Prefilter, wider than the criterion: ms > -E and mr < E need s > d - E and
                // rho^2 = |rel|^2 - s^2 < ((c/2) s/d + E)^2; a further E covers its rounding.
                let k = 0.5 * c / d;
                for (js, c) in near.iter_mut().enumerate() {
                    let s = rx[js] * a.x + ry[js] * a.y + rz[js] * a.z;
                    let reach = k * s + 3.0 * band;
                    *c = (s > d - 2.0 * band) & (r2[js] - s * s < reach * reach);
                }
                let xf = v(f as usize);
                for (js, &j) in row.iter().enumerate() {
                    if !near[js] || j == f {
                        continue;
                    }
                    let xj = v(j as usize);
                    let (ms, mr) = cone_margins(xi, xf, xj, c);
                    if ms > -band && mr < band && (ms < band || mr > -band) {
                        let hidden = hidden_behind(xi, xf, xj, c) as u32;
                        out.push(((fs as u32) << 16) | ((js as u32) << 1) | hidden);
                    }
                }
            }
            out
        })
        .collect();
    let total: usize = rows.iter().map(Vec::len).sum();
    if total > (u32::MAX as usize) - n - 1 {
        return Err(format!("scene {}: {total} cone table entries are too many", scene.name));
    }
    let mut table = Vec::with_capacity(n + 1 + total);
    let mut at = 0u32;
    table.push(0);
    for r in &rows {
        at += r.len() as u32;
        table.push(at);
    }
    for r in rows {
        table.extend(r);
    }
    Ok(table)
}
