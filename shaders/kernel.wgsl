// kernel.wgsl: per-particle kernel normalisation/correction from the active pairs (SPEC §1, §7).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> nbr: array<u32>;
@group(0) @binding(4) var<storage, read> active_bits: array<u32>;
@group(0) @binding(5) var<storage, read_write> kern: array<vec4f>;

/// Kernel pass: `S`, `grad S`, `G` over active pairs, then shepard or corrected (SPEC §1; mirrors
/// CpuEngine::kernel_pass with physics::kernel::{KernelSums::add, correction}).
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let xi = pos0[i];
    var s = xi.w * params.w_norm;
    var grad_s = vec3f(0.0);
    var g = mat3x3f();
    var count = 0u;
    for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let xj = pos0[nbr[k]];
        let xij = xi.xyz - xj.xyz;
        let kw = kernel_pair(xij, params.inv_h, params.w_norm);
        s += xj.w * kw.w;
        grad_s += xj.w * kw.xyz;
        g += outer(-xij * xj.w, kw.xyz);
        count++;
    }
    let inv_s = 1.0 / s;
    // shepard: L = I / S, c = -grad S / S^2 (physics::kernel::shepard)
    var l = identity3() * inv_s;
    var c = -grad_s * (inv_s * inv_s);
    var fallback = 0.0;
    if (params.kernel_mode == KERNEL_CORRECTED) {
        let det = determinant(g);
        if (count >= MIN_CORRECTED_NEIGHBOURS && det > MIN_CORRECTION_DET) {
            // L = G^-T = cofactor(G) / det G, c = 0
            l = cofactor(g) * (1.0 / det);
            c = vec3f(0.0);
        } else {
            fallback = 1.0;
        }
    }
    let b = 4u * i;
    kern[b] = vec4f(row(l, 0u), c.x);
    kern[b + 1u] = vec4f(row(l, 1u), c.y);
    kern[b + 2u] = vec4f(row(l, 2u), c.z);
    kern[b + 3u] = vec4f(inv_s, fallback, f32(count), 0.0);
}
