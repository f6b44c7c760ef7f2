// force.wgsl: internal and stabilisation (hourglass, viscosity) forces, body force, acceleration and the
// work terms (`main`), and the velocity update and prescribed velocities: in `main` itself without
// viscosity, else in `integrate`, a second dispatch, since the viscosity of `main` reads the neighbours'
// velocities of the step's start (SPEC §3, §4, §8, §12).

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

/// What the loading pass gave each body this step (common.wgsl's BodyForce). Written by loading.wgsl as storage; a uniform here (the storage buffers of this pass are at the limit).
@group(0) @binding(14) var<uniform> body_forces: BodyForces;

/// Set by the host (gpu::buffers::Buffers::viscous): the Monaghan viscosity is on, and `integrate` updates
/// the velocities after `main`; otherwise `main` writes them (no thread reads another particle's `vel`).
override VISCOUS: bool = true;

/// Set by the host (gpu::buffers::Buffers::shared_elasticity): every material has the same Young's modulus,
/// density and moduli, so the neighbour's that the stabilisation terms read are the particle's own (no read of
/// `flags[j]` and `materials` per pair; `0.5 (E + E) = E` exactly).
override SHARED_ELASTICITY: bool = false;

/// `H = F - I` of particle `i` from its three rows.
fn load_h(i: u32) -> mat3x3f {
    return mat_rows(hdef[3u * i].xyz, hdef[3u * i + 1u].xyz, hdef[3u * i + 2u].xyz);
}

/// Ganzenmuller (2015) hourglass force on `i` from pair `(i, j)` before the `V_i` factor (SPEC §12; mirrors
/// physics::stabilisation::hourglass_pair).
fn hourglass_pair(xij0: vec3f, du: vec3f, hsum: mat3x3f, vj: f32, w: f32, e: f32, alpha: f32) -> vec3f {
    let x = xij0 + du;
    let r = length(x);
    let delta = dot(hsum * xij0 - du * 2.0, x) / r;
    return -x * (0.5 * alpha * vj * w * e / dot(xij0, xij0) * delta / r);
}

/// Monaghan artificial viscosity on `i` from pair `(i, j)` before the `V_i` factor, `x = x_i - x_j`,
/// `v = v_i - v_j` current, `dwdr` the raw kernel's `dW/dr <= 0` at the reference distance (SPEC §12; mirrors
/// physics::stabilisation::viscosity_pair).
fn viscosity_pair(x: vec3f, v: vec3f, dwdr: f32, vj: f32, rho0: f32, c: f32) -> vec3f {
    let vr = dot(v, x);
    if (vr >= 0.0) {
        return vec3f(0.0);
    }
    let h = params.h;
    let r2 = dot(x, x);
    let mu = h * vr / (r2 + 0.01 * h * h);
    let pi_rho = -params.visc_a * c * mu + params.visc_b * mu * mu;
    return -x * (vj * rho0 * pi_rho * dwdr / sqrt(r2));
}

/// Longitudinal wave speed of a material at its reference density (physics::material::Material::
/// longitudinal_wave_speed).
fn wave_speed(m: Material) -> f32 {
    return sqrt((m.bulk + 4.0 / 3.0 * m.shear_modulus) / m.density);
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

/// Threads per particle in the pair loop (deformation.wgsl's `TPP`, set by the host the same).
override TPP: u32 = 1u;

/// The other lanes' sums (`TPP > 1`), by local invocation index: internal, stabilisation.
var<workgroup> lane_f: array<array<vec3f, 2>, 64>;

/// The internal and stabilisation force sums, before the `V_i` factor, of lane `lane` of particle `i`'s
/// row: its pairs `offsets[i] + lane + m TPP` (SPEC §3, §12).
fn row_forces(i: u32, lane: u32) -> array<vec3f, 2> {
    let xi = pos0[i];
    let ui = disp[i];
    let v_old = vel[i].xyz;
    let qi0 = qmat[3u * i];
    let qi1 = qmat[3u * i + 1u];
    let qi2 = qmat[3u * i + 2u];
    let alpha = params.hourglass;
    let viscous = VISCOUS;
    let mi = materials[flags[i] & FLAG_MATERIAL];
    var hi = mat3x3f();
    if (alpha > 0.0) {
        hi = load_h(i);
    }
    var f = vec3f(0.0);
    var fstab = vec3f(0.0);
    for (var k = offsets[i] + lane; k < offsets[i + 1u]; k += TPP) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let j = neighbour(i, k);
        let xj = pos0[j];
        let kw = kernel_pair(xi.xyz - xj.xyz, params.inv_h, params.w_norm);
        let g = kw.xyz;
        let qj0 = qmat[3u * j];
        let qj1 = qmat[3u * j + 1u];
        let qj2 = qmat[3u * j + 2u];
        f += vec3f(
            dot(qi0.xyz + qj0.xyz, g) + (qi0.w - qj0.w) * kw.w,
            dot(qi1.xyz + qj1.xyz, g) + (qi1.w - qj1.w) * kw.w,
            dot(qi2.xyz + qj2.xyz, g) + (qi2.w - qj2.w) * kw.w,
        ) * xj.w;
        if (alpha > 0.0 || viscous) {
            var mj = mi;
            if (!SHARED_ELASTICITY) {
                mj = materials[flags[j] & FLAG_MATERIAL];
            }
            let xij0 = xj.xyz - xi.xyz;
            let du = disp[j].xyz - ui.xyz;
            if (alpha > 0.0) {
                fstab += hourglass_pair(xij0, du, hi + load_h(j), xj.w, kw.w, 0.5 * (mi.youngs + mj.youngs), alpha);
            }
            if (viscous) {
                let rho0 = 0.5 * (mi.density + mj.density);
                let c = 0.5 * (wave_speed(mi) + wave_speed(mj));
                fstab += viscosity_pair(-(xij0 + du), v_old - vel[j].xyz, -length(g), xj.w, rho0, c);
            }
        }
    }
    return array<vec3f, 2>(f, fstab);
}

/// Force pass: `f_i = V_i sum_j V_j [(Q_i + Q_j) gradWt_ij + Wt_ij (q_i - q_j)]` plus the stabilisation
/// forces, `a = f/m` (with the body force) into `acc.xyz`; the work of the stabilisation forces (`acc.w`),
/// the body force and the prescribed velocities over the step (SPEC §3, §4, §12; mirrors
/// CpuEngine::force_pass). Velocities: here without viscosity, else left to `integrate`.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(local_invocation_index) lid: u32) {
    let i = gid.x / TPP;
    let lane = gid.x % TPP;
    let live = i < params.n;
    var sums = array<vec3f, 2>(vec3f(0.0), vec3f(0.0));
    if (live) {
        sums = row_forces(i, lane);
    }
    if (TPP > 1u) {
        lane_f[lid] = sums;
        workgroupBarrier();
        if (lane != 0u) {
            return;
        }
        for (var l = 1u; l < TPP; l++) {
            sums[0] += lane_f[lid + l][0];
            sums[1] += lane_f[lid + l][1];
        }
    }
    if (!live) {
        return;
    }
    let xi = pos0[i];
    let ui = disp[i];
    let v_old = vel[i].xyz;
    let alpha = params.hourglass;
    let viscous = VISCOUS;
    let f = (sums[0] + sums[1]) * xi.w;
    let fstab = sums[1] * xi.w;
    let m = ui.w;
    var a = f / m;
    let loaded = params.n_bodies > 0u;
    var body = vec3f(0.0);
    if (loaded) {
        body = body_force(i, ui.xy);
        a += body;
    }
    let v_pred = v_old + a * params.dt;
    let prescribed = (flags[i] & FLAG_PRESCRIBED) != 0u;
    var v_new = v_pred;
    if (prescribed) {
        v_new = bcvel[i].xyz;
    }
    var wstab = acc[i].w;
    if (alpha > 0.0 || viscous) {
        wstab += params.dt * dot(fstab, (v_old + v_new) * 0.5);
    }
    acc[i] = vec4f(a, wstab);
    if (!viscous) {
        // `integrate`'s update, v_old + a dt or the prescribed velocity, with the density for the position
        // pass (position.wgsl's `density`).
        vel[i] = vec4f(v_new, hdef[3u * i].w);
    }
    if (loaded || prescribed) {
        var s2 = scal2[i];
        if (loaded) {
            s2.w += m * params.dt * dot(body, (v_old + v_pred) * 0.5);
        }
        if (prescribed) {
            s2.z += m * dot(v_new - v_pred, (v_old + v_new) * 0.5);
        }
        scal2[i] = s2;
    }
}

/// The velocity update after `main` where the viscosity is on (`VISCOUS`): `v^{n+1/2} = v^{n-1/2} + dt a^n`,
/// or the prescribed velocity, with the density for the position pass (as `main` writes them).
@compute @workgroup_size(64)
fn integrate(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let rho = hdef[3u * i].w;
    if ((flags[i] & FLAG_PRESCRIBED) != 0u) {
        vel[i] = vec4f(bcvel[i].xyz, rho);
    } else {
        vel[i] = vec4f(vel[i].xyz + acc[i].xyz * params.dt, rho);
    }
}
