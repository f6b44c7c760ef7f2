// kernel.wgsl: per-particle kernel normalisation/correction from the active pairs (SPEC §1, §7).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> nbr: array<u32>;
@group(0) @binding(4) var<storage, read> active_bits: array<u32>;
@group(0) @binding(5) var<storage, read_write> kern: array<vec4f>;

/// Kernel pass: `S`, `grad S`, `G` over active pairs, then shepard or corrected (SPEC §1; mirrors
/// CpuEngine::kernel_pass with physics::kernel::{KernelSums::add, correction}). The loop is
/// kernel_of.wgsl's, shared with the fracture pass's renormalise.wgsl.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    kernel_of(i);
}
