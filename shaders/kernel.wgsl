// kernel.wgsl: per-particle kernel normalisation/correction from the active pairs (SPEC §1, §7).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> nbr: array<u32>;
@group(0) @binding(4) var<storage, read> active_bits: array<u32>;
@group(0) @binding(5) var<storage, read_write> kern: array<vec4f>;

/// Kernel pass: `S`, `grad S`, `G` over active pairs, then shepard or corrected (SPEC §1; mirrors
/// CpuEngine::kernel_pass with physics::kernel::{KernelSums::add, correction}). The fracture pass's
/// renormalise.wgsl repeats this loop for the particles it touches.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let xi = pos0[i];
    var acc = kernel_sums_self(xi.w, params.w_norm);
    for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let xj = pos0[nbr[k]];
        acc = kernel_sums_add(acc, xi.xyz - xj.xyz, xj.w, params.inv_h, params.w_norm);
    }
    let rows = kernel_rows(acc, params.kernel_mode);
    kern[4u * i] = rows[0];
    kern[4u * i + 1u] = rows[1];
    kern[4u * i + 2u] = rows[2];
    kern[4u * i + 3u] = rows[3];
}
