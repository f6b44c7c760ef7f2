// position.wgsl: XSPH velocity and the displacement update (SPEC §4).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> vel: array<vec4f>;
@group(0) @binding(3) var<storage, read> kern: array<vec4f>;
@group(0) @binding(4) var<storage, read> flags: array<u32>;
@group(0) @binding(5) var<storage, read> offsets: array<u32>;
@group(0) @binding(6) var<storage, read> nbr: array<u32>;
@group(0) @binding(7) var<storage, read> active_bits: array<u32>;
@group(0) @binding(8) var<storage, read_write> disp: array<vec4f>;
/// The fracture pass's lists and indirect arguments (fracture_reset.wgsl's), which the first thread empties
/// for the next step's stress pass: in a step the fracture pass ends without its reset dispatch.
@group(0) @binding(9) var<storage, read_write> fail_list: array<u32>;
@group(0) @binding(10) var<storage, read_write> fail_args: array<u32>;
@group(0) @binding(11) var<storage, read_write> touch_list: array<u32>;
@group(0) @binding(12) var<storage, read_write> touch_args: array<u32>;

/// Set by the host (gpu::buffers::Buffers::uniform_mass): every particle has the same mass, so a neighbour's
/// is the particle's own (no read of `disp[j].w` per pair).
override UNIFORM_MASS: bool = false;

/// Current density `rho0 / J` of particle `i` (SPEC §2; mirrors the `rho` closure of
/// CpuEngine::position_pass): formed by the deformation pass into `hdef[3i].w` and copied by the force pass
/// beside the velocity it writes, so that a pair reads the neighbour's velocity and density in one `vec4`.
fn density(i: u32) -> f32 {
    return vel[i].w;
}

/// Threads per particle in the pair loop (deformation.wgsl's `TPP`, set by the host the same).
override TPP: u32 = 1u;

/// The other lanes' sums (`TPP > 1`), by local invocation index.
var<workgroup> lane_sum: array<vec3f, 64>;

/// The XSPH sum `sum_j (m_j/rho_ij)(v_j - v_i) Wt_ij` of lane `lane` of particle `i`'s row: its pairs
/// `offsets[i] + lane + m TPP`.
fn row_sum(i: u32, lane: u32) -> vec3f {
    let vi = vel[i].xyz;
    let xi = pos0[i].xyz;
    let rho_i = density(i);
    let m_i = disp[i].w;
    var sum = vec3f(0.0);
    for (var k = offsets[i] + lane; k < offsets[i + 1u]; k += TPP) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let j = neighbour(i, k);
        let w = kernel_value(xi - pos0[j].xyz, params.inv_h, params.w_norm);
        // m_j = disp[j].w: only the xyz components of disp are written below, so this read is race free.
        var m_j = m_i;
        if (!UNIFORM_MASS) {
            m_j = disp[j].w;
        }
        sum += (vel[j].xyz - vi) * (m_j / (0.5 * (rho_i + density(j))) * w);
    }
    return sum;
}

/// Position pass: `u += dt v_hat`, `v_hat = v + eps sum_j (m_j/rho_ij)(v_j - v_i) Wt_ij / S_i`; prescribed and
/// failed particles move with `v` (SPEC §4; mirrors CpuEngine::position_pass).
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(local_invocation_index) lid: u32) {
    if (gid.x == 0u) {
        // fracture_reset.wgsl's work (the fracture pass's indirect dispatches of this step are done).
        fail_list[0] = 0u;
        fail_args[0] = 0u;
        touch_list[0] = 0u;
        touch_args[0] = 0u;
    }
    let i = gid.x / TPP;
    let lane = gid.x % TPP;
    let live = i < params.n;
    let eps = params.xsph_eps;
    let xsph = live && eps > 0.0 && (flags[i] & (FLAG_PRESCRIBED | FLAG_FAILED)) == 0u;
    var sum = vec3f(0.0);
    if (xsph) {
        sum = row_sum(i, lane);
    }
    if (TPP > 1u) {
        lane_sum[lid] = sum;
        workgroupBarrier();
        if (lane != 0u) {
            return;
        }
        for (var l = 1u; l < TPP; l++) {
            sum += lane_sum[lid + l];
        }
    }
    if (!live) {
        return;
    }
    var vhat = vel[i].xyz;
    if (xsph) {
        vhat += sum * (eps * kern[4u * i + 3u].x);
    }
    let u = disp[i].xyz + vhat * params.dt;
    disp[i].x = u.x;
    disp[i].y = u.y;
    disp[i].z = u.z;
}
