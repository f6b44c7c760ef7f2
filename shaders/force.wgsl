// force.wgsl: internal (and hourglass) force, body force, acceleration, velocity update and prescribed
// velocities (SPEC §3, §4, §8, §12).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> materials: array<Material>;
@group(0) @binding(2) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(3) var<storage, read> disp: array<vec4f>;
@group(0) @binding(4) var<storage, read> hdef: array<vec4f>;
@group(0) @binding(5) var<storage, read> qmat: array<vec4f>;
@group(0) @binding(6) var<storage, read> flags: array<u32>;
@group(0) @binding(7) var<storage, read> bcvel: array<vec4f>;
@group(0) @binding(8) var<storage, read> offsets: array<u32>;
@group(0) @binding(9) var<storage, read> nbr: array<u32>;
@group(0) @binding(10) var<storage, read> active_bits: array<u32>;
@group(0) @binding(11) var<storage, read_write> vel: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> acc: array<vec4f>;
@group(0) @binding(13) var<storage, read_write> scal2: array<vec4f>;

/// What the loading pass gave each body this step (loading.wgsl's BodyForce; host mirror
/// engine::gpu::layout::BodyForce): `load = (b_r, joule_dtemp, mean_er)`, `axis = (axis - origin, 0, 0)`.
struct BodyForce {
    load: vec4f,
    axis: vec4f,
}

struct BodyForces {
    body: array<BodyForce, MAX_BODIES>,
}

/// A uniform copy of loading.wgsl's `body_load` (the storage buffers of this pass are at the limit).
@group(0) @binding(14) var<uniform> body_forces: BodyForces;

/// `H = F - I` of particle `i` from its three rows.
fn load_h(i: u32) -> mat3x3f {
    return mat_rows(hdef[3u * i].xyz, hdef[3u * i + 1u].xyz, hdef[3u * i + 2u].xyz);
}

/// Ganzenmuller (2015) hourglass force on `i` from pair `(i, j)` before the `V_i` factor (SPEC §12; mirrors
/// the `alpha > 0` branch of CpuEngine::force_on).
fn hourglass_pair(xij0: vec3f, du: vec3f, hsum: mat3x3f, vj: f32, w: f32, e: f32, alpha: f32) -> vec3f {
    let x = xij0 + du;
    let r = length(x);
    let delta = dot(hsum * xij0 - du * 2.0, x) / r;
    return -x * (0.5 * alpha * vj * w * e / dot(xij0, xij0) * delta / r);
}

/// The body force per unit mass on particle `i` at displacement `u` (SPEC §8): `b_r` of its body along its
/// current radial direction less the body's mean radial direction (mirrors cpu.rs `body_force`).
fn body_force(i: u32, u: vec2f) -> vec3f {
    let bf = body_forces.body[min(flags[i] >> FLAG_BODY_SHIFT, MAX_BODIES - 1u)];
    let x = pos0[i].xy + u - bf.axis.xy;
    let r = length(x);
    if (r == 0.0) {
        return vec3f(0.0);
    }
    return vec3f((x / r - bf.load.zw) * bf.load.x, 0.0);
}

/// Force pass: `f_i = V_i sum_j V_j [(Q_i + Q_j) gradWt_ij + Wt_ij (q_i - q_j)]`, `a = f/m`,
/// `v += dt a`, then prescribed velocities and their work (SPEC §3, §4; mirrors CpuEngine::force_pass).
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let xi = pos0[i];
    let ui = disp[i];
    let qi0 = qmat[3u * i];
    let qi1 = qmat[3u * i + 1u];
    let qi2 = qmat[3u * i + 2u];
    let alpha = params.hourglass;
    var hi = mat3x3f();
    var ei = 0.0;
    if (alpha > 0.0) {
        hi = load_h(i);
        ei = materials[flags[i] & FLAG_MATERIAL].youngs;
    }
    var f = vec3f(0.0);
    for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let j = nbr[k];
        let xj = pos0[j];
        let kw = kernel_pair(xi.xyz - xj.xyz, params.inv_h, params.w_norm);
        let g = kw.xyz;
        let qj0 = qmat[3u * j];
        let qj1 = qmat[3u * j + 1u];
        let qj2 = qmat[3u * j + 2u];
        var fij = vec3f(
            dot(qi0.xyz + qj0.xyz, g) + (qi0.w - qj0.w) * kw.w,
            dot(qi1.xyz + qj1.xyz, g) + (qi1.w - qj1.w) * kw.w,
            dot(qi2.xyz + qj2.xyz, g) + (qi2.w - qj2.w) * kw.w,
        ) * xj.w;
        if (alpha > 0.0) {
            let e = 0.5 * (ei + materials[flags[j] & FLAG_MATERIAL].youngs);
            fij += hourglass_pair(xj.xyz - xi.xyz, disp[j].xyz - ui.xyz, hi + load_h(j), xj.w, kw.w, e, alpha);
        }
        f += fij;
    }
    f *= xi.w;
    let m = ui.w;
    var a = f / m;
    let loaded = params.n_bodies > 0u;
    var body = vec3f(0.0);
    if (loaded) {
        body = body_force(i, ui.xy);
        a += body;
    }
    let v_old = vel[i].xyz;
    let v_pred = v_old + a * params.dt;
    acc[i] = vec4f(a, 0.0);
    let prescribed = (flags[i] & FLAG_PRESCRIBED) != 0u;
    if (loaded || prescribed) {
        var s2 = scal2[i];
        if (loaded) {
            s2.w += m * params.dt * dot(body, (v_old + v_pred) * 0.5);
        }
        if (prescribed) {
            let vb = bcvel[i].xyz;
            s2.z += m * dot(vb - v_pred, (v_old + vb) * 0.5);
        }
        scal2[i] = s2;
    }
    if (prescribed) {
        vel[i] = vec4f(bcvel[i].xyz, 0.0);
    } else {
        vel[i] = vec4f(v_pred, 0.0);
    }
}
