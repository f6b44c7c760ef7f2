// renormalise.wgsl: the last dispatch of the fracture pass (SPEC §7): kernel normalisation and `Q`, `q` of
// each particle fracture.wgsl touched, one thread per particle of `touch_list` (indirect, zero workgroups
// when nothing was removed). Mirrors the loop over touched_particles in CpuEngine::fracture_pass.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> nbr: array<u32>;
@group(0) @binding(4) var<storage, read> active_bits: array<u32>;
@group(0) @binding(5) var<storage, read> hdef: array<vec4f>;
@group(0) @binding(6) var<storage, read> stress: array<vec4f>;
@group(0) @binding(7) var<storage, read> flags: array<u32>;
@group(0) @binding(8) var<storage, read> touch_list: array<u32>;
@group(0) @binding(9) var<storage, read_write> touch_bits: array<atomic<u32>>;
@group(0) @binding(10) var<storage, read_write> kern: array<vec4f>;
@group(0) @binding(11) var<storage, read_write> qmat: array<vec4f>;
@group(0) @binding(12) var<storage, read> disp: array<vec4f>;
/// `F_off` (3 rows per particle, deformation.wgsl), written here when renormalisation is continuous.
@group(0) @binding(13) var<storage, read_write> f_off: array<vec4f>;

/// What the renormalisation of one particle gives: its new `kern` rows and `H_i` with them.
struct Renormalised {
    rows: array<vec4f, 4>,
    h: mat3x3f,
}

/// What `kernel_of(i)` does (kernel_of.wgsl: the new `kern` rows from the active pairs, stored by
/// `store_kernel`) and, where `with_h`, `H_i = sum_j V_j (u_j - u_i) (x) gW_ij` with those rows
/// (deformation.wgsl's sum for `u`; CpuEngine::displacement_gradient), in one loop over the pairs. One loop,
/// not kernel_of's and a second: besides reading the pairs once, it is what gives the right `H` on Mesa
/// 22.3.6's llvmpipe GL driver, where a second loop over the same pairs in one invocation added nothing for
/// the particles whose pairs the prune had just removed (README "Known limits").
fn renormalised(i: u32, with_h: bool) -> Renormalised {
    let xi = pos0[i];
    let ui = disp[i].xyz;
    var acc = kernel_sums_self(xi.w, params.w_norm);
    var a = mat3x3f();
    var b = vec3f(0.0);
    for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let j = neighbour(i, k);
        let xj = pos0[j];
        let xij = xi.xyz - xj.xyz;
        let kw = kernel_pair(xij, params.inv_h, params.w_norm);
        acc = kernel_sums_add(acc, xij, xj.w, kw);
        if (with_h) {
            let du = (disp[j].xyz - ui) * xj.w;
            a += outer(du, kw.xyz);
            b += du * kw.w;
        }
    }
    let kr = store_kernel(i, acc);
    let l = mat_rows(kr[0].xyz, kr[1].xyz, kr[2].xyz);
    return Renormalised(kr, a * transpose(l) + outer(b, vec3f(kr[0].w, kr[1].w, kr[2].w)));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let t = gid.x;
    if (t >= touch_list[0]) {
        return;
    }
    let i = touch_list[1u + t];
    // F stays continuous (SPEC §12; CpuEngine::fracture_pass) for the particles that have not failed.
    let continuous = (params.model & MODEL_CONTINUOUS_F) != 0u && (flags[i] & FLAG_FAILED) == 0u;
    // The kernel pass for particle i (CpuEngine::kernel_of), with H_new where F stays continuous.
    let r = renormalised(i, continuous);
    let kr = r.rows;
    // Q = P L, q = P c with the new kernel (stress.wgsl's store_q; CpuEngine::stress_products).
    var q = array<vec4f, 3>(vec4f(0.0), vec4f(0.0), vec4f(0.0));
    let h = mat_rows(hdef[3u * i].xyz, hdef[3u * i + 1u].xyz, hdef[3u * i + 2u].xyz);
    if (continuous) {
        // `hdef - F_off` is H_old (this step's deformation pass, old kernel, current u), so F_off becomes
        // `hdef - H_new`.
        let dh = h - r.h;
        f_off[3u * i] = vec4f(row(dh, 0u), 0.0);
        f_off[3u * i + 1u] = vec4f(row(dh, 1u), 0.0);
        f_off[3u * i + 2u] = vec4f(row(dh, 2u), 0.0);
    }
    if ((flags[i] & FLAG_FAILED) == 0u && 1.0 + det_minus_one(h) != 0.0) {
        let s0 = stress[2u * i];
        let s1 = stress[2u * i + 1u];
        let sigma = sym3(s0.xyz, vec3f(s0.w, s1.x, s1.y)) - identity3() * s1.z;
        q = stress_products(sigma, h, kr[0], kr[1], kr[2]);
    }
    qmat[3u * i] = q[0];
    qmat[3u * i + 1u] = q[1];
    qmat[3u * i + 2u] = q[2];
    atomicAnd(&touch_bits[i >> 5u], ~(1u << (i & 31u)));
}
