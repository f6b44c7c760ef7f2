// loading.wgsl: the ring's electromagnetic loading (SPEC §8) on the device, every step, nothing read back
// (mirrors CpuEngine::loading_pass and loading::BodyLoading::step; em.wgsl is appended). Three entries:
//   reduce:  (body_groups, n_bodies) workgroups; each sums LOADING_BLOCK particles of one body into
//            `partials`: (m, m (r - r0), m v_r, m (T - Tr)), (m cos, m sin) (loading::body_means; r - r0
//            and T - Tr so that f32 sums over 1e5 particles keep their digits; pairwise in the workgroup);
//   circuit: one workgroup per body: sums its partials, evaluates the coil at the step's three radii
//            (one thread per radius and turn), then one thread takes the RK4 step of the currents and writes
//            `body_state` and `body_forces` (BodyLoading::step), which the force pass then binds as a uniform;
//   heat:    per particle: the Joule rise of its body (the `mp.temp += joule_dtemp` of loading_pass).
// The integrated state (t, q, I1, I2, energies) is kept as compensated f32 pairs (value, error).

/// One body and the loading constants (host mirror: engine::gpu::layout::GpuBody, 208 bytes).
struct Body {
    start: u32,
    end: u32,
    /// SOURCE_CIRCUIT or SOURCE_TABLE.
    source: u32,
    n_turns: u32,
    /// Axis minus the buffers' origin [m].
    axis: vec2f,
    r0: f32,
    area0: f32,
    mass: f32,
    cp: f32,
    l11: f32,
    capacitance: f32,
    r1: f32,
    eta0: f32,
    alpha: f32,
    /// `t_room - t_ref` [K].
    room_minus_ref: f32,
    t_room: f32,
    row0: u32,
    rows: u32,
    _pad: u32,
    /// Coil turns `(radius, z)` [m].
    turns: array<vec2f, 16>,
}

/// loading::BodyLoading with compensated pairs (host mirror: engine::gpu::layout::GpuBodyState, 96 bytes).
struct BodyState {
    t: vec2f,
    q: vec2f,
    i1: vec2f,
    i2: vec2f,
    primary_joule: vec2f,
    ring_joule: vec2f,
    magnetic_work: vec2f,
    peak_i1: f32,
    peak_i2: f32,
    radius: f32,
    radial_velocity: f32,
    /// Mean `T - t_room` [K].
    temperature: f32,
    force: f32,
    mean_er: vec2f,
    _pad: vec2f,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> materials: array<Material>;
@group(0) @binding(2) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(3) var<storage, read> disp: array<vec4f>;
@group(0) @binding(4) var<storage, read> vel: array<vec4f>;
@group(0) @binding(5) var<storage, read> flags: array<u32>;
@group(0) @binding(6) var<storage, read> bodies: array<Body>;
/// The current table, `(t hi, t lo, I1, I2)` per row (layout::table_rows).
@group(0) @binding(7) var<storage, read> current_rows: array<vec4f>;
/// Two vec4 per reduction workgroup, `2 (b body_groups + g)`.
@group(0) @binding(8) var<storage, read_write> partials: array<vec4f>;
@group(0) @binding(9) var<storage, read_write> body_state: array<BodyState>;
@group(0) @binding(10) var<storage, read_write> body_forces: array<BodyForce>;
@group(0) @binding(11) var<storage, read_write> scal: array<vec4f>;

/// Particles per reduction workgroup (layout::LOADING_BLOCK).
const LOADING_BLOCK: u32 = 1024u;
const SOURCE_TABLE: u32 = 1u;
/// Smallest positive normal f32 (the `f64::MIN_POSITIVE` guard of loading::body_means).
const MIN_POSITIVE: f32 = 1.17549435e-38;

var<workgroup> red_a: array<vec4f, 64>;
var<workgroup> red_b: array<vec2f, 64>;
/// `(M, dM/dr)` of each turn at the stage radii `r + vr s`, `s = 0, dt/2, dt`: index `k n_turns + turn`.
var<workgroup> coil_terms: array<vec2f, 48>;

/// Sums `red_a`, `red_b` of the 64 threads pairwise into element 0 (every thread must call it).
fn workgroup_sum(lid: u32) {
    for (var stride = 32u; stride > 0u; stride >>= 1u) {
        workgroupBarrier();
        if (lid < stride) {
            red_a[lid] += red_a[lid + stride];
            red_b[lid] += red_b[lid + stride];
        }
    }
    workgroupBarrier();
}

/// `x`, its bits XORed with `params.opaque_zero` (0 at run time): a value the compiler cannot reason about.
/// Without it, drivers free to reassociate float arithmetic (SPIR-V without NoContraction; lavapipe does,
/// and sees through a multiplication by a uniform 1.0) turn the error terms of `add_compensated` into zero.
fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ params.opaque_zero);
}

/// `a + d` for a compensated pair `a = (value, error)`: TwoSum of the value and the increment, its error
/// folded into the error term, renormalised (host: layout::split / join).
fn add_compensated(a: vec2f, d: f32) -> vec2f {
    let s = opaque(a.x + d);
    let bp = opaque(s - a.x);
    let err = (a.x - opaque(s - bp)) + (d - bp);
    let lo = opaque(a.y + err);
    let hi = opaque(s + lo);
    return vec2f(hi, lo - opaque(hi - s));
}

/// `t - t_k` of the compensated time `(t_hi, t_lo)` and table row `row = (t_k hi, t_k lo, ..)`, the parts
/// subtracted first (near the row the first difference is exact).
fn time_since(t_hi: f32, t_lo: f32, row: vec4f) -> f32 {
    return opaque(t_hi - row.x) + (t_lo - row.y);
}

/// Reduction over the particles of one body: `(body_groups, n_bodies)` workgroups (loading::body_means's
/// sums; velocity along the particle's radial direction, zero direction on the axis).
@compute @workgroup_size(64)
fn reduce(@builtin(workgroup_id) wg: vec3u, @builtin(local_invocation_index) lid: u32) {
    let b = wg.y;
    let start = bodies[b].start;
    let end = bodies[b].end;
    let axis = bodies[b].axis;
    let r0 = bodies[b].r0;
    let t_room = bodies[b].t_room;
    var sa = vec4f(0.0);
    var sb = vec2f(0.0);
    let first = start + wg.x * LOADING_BLOCK;
    for (var k = 0u; k < LOADING_BLOCK / 64u; k++) {
        let i = first + k * 64u + lid;
        if (i < end) {
            let d = disp[i];
            let x = pos0[i].xy + d.xy - axis;
            let r = length(x);
            var e = vec2f(0.0);
            if (r > 0.0) {
                e = x / r;
            }
            let m = d.w;
            let dtemp = scal[i].z + (materials[flags[i] & FLAG_MATERIAL].t_room - t_room);
            sa += vec4f(m, m * (r - r0), m * dot(vel[i].xy, e), m * dtemp);
            sb += m * e;
        }
    }
    red_a[lid] = sa;
    red_b[lid] = sb;
    workgroup_sum(lid);
    if (lid == 0u) {
        let slot = 2u * (b * params.body_groups + wg.x);
        partials[slot] = red_a[0];
        partials[slot + 1u] = vec4f(red_b[0], 0.0, 0.0);
    }
}

/// What the RK4 step of a body needs besides its state.
struct Ring {
    r0: f32,
    area0: f32,
    mass: f32,
    cp: f32,
    l11: f32,
    capacitance: f32,
    r1: f32,
    eta0: f32,
    alpha: f32,
    /// `T0 - t_ref` of the step (the mean temperature at its start) [K].
    base_temp: f32,
    /// The mean radial velocity of the step [m/s].
    vr: f32,
}

/// `R2 = eta(T) 2 pi r / A(r)` at stage radius `rs` and Joule rise `dtemp` over the step (the `resistance`
/// closure of BodyLoading::step).
fn ring_resistance_at(g: Ring, rs: f32, dtemp: f32) -> f32 {
    return ring_resistance(resistivity(g.eta0, g.alpha, 0.0, g.base_temp + dtemp), rs, current_section(g.area0, g.r0, rs));
}

/// The circuit's state for the RK4: `a = (q, I1, I2, T - T0)`, `b = (primary Joule, ring Joule, magnetic
/// work)` increments over the step.
struct Y {
    a: vec4f,
    b: vec3f,
}

fn y_axpy(y: Y, c: f32, k: Y) -> Y {
    return Y(y.a + c * k.a, y.b + c * k.b);
}

/// `dy/ds` of the circuit at stage radius `rs`, the coil's `(M, dM/dr)` there given (the circuit closure of
/// BodyLoading::step with loading::Circuit::derivatives).
fn circuit_rates(g: Ring, rs: f32, coil: vec2f, y: Y) -> Y {
    let r2 = ring_resistance_at(g, rs, y.a.w);
    let q = y.a.x;
    let i1 = y.a.y;
    let i2 = y.a.z;
    let m = coil.x;
    let dm = coil.y;
    let vr = g.vr;
    let l22 = ring_self_inductance(rs, current_section(g.area0, g.r0, rs));
    let dl22 = ring_self_inductance_dr(rs, g.area0, g.r0);
    let b1 = q / g.capacitance - g.r1 * i1 - dm * vr * i2;
    let b2 = -r2 * i2 - dl22 * vr * i2 - dm * vr * i1;
    let det = g.l11 * l22 - m * m;
    let qf = radial_force(i1, i2, dm, dl22);
    return Y(
        vec4f(-i1, (l22 * b1 - m * b2) / det, (g.l11 * b2 - m * b1) / det, joule_heating_rate(r2, i2, g.mass, g.cp)),
        vec3f(g.r1 * i1 * i1, r2 * i2 * i2, qf * vr),
    );
}

/// `(I1, I2)` of body `b`'s table at the compensated time `(t_hi, t_lo)`, linearly interpolated, zero
/// outside the table (mirrors loading::CurrentTable::at); `t - t_k` formed from the compensated parts.
fn table_at(b: u32, t_hi: f32, t_lo: f32) -> vec2f {
    let row0 = bodies[b].row0;
    let n = bodies[b].rows;
    if (n == 0u) {
        return vec2f(0.0);
    }
    let first = current_rows[row0];
    let last = current_rows[row0 + n - 1u];
    if (time_since(t_hi, t_lo, first) < 0.0 || time_since(t_hi, t_lo, last) > 0.0) {
        return vec2f(0.0);
    }
    // partition_point(t_k <= t)
    var lo = 0u;
    var hi = n;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        let row = current_rows[row0 + mid];
        if (time_since(t_hi, t_lo, row) >= 0.0) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    let k = clamp(lo, 1u, max(n - 1u, 1u));
    let p = current_rows[row0 + k - 1u];
    let q = current_rows[row0 + k];
    let w = time_since(t_hi, t_lo, p) / time_since(q.x, q.y, p);
    return p.zw + w * (q.zw - p.zw);
}

/// `dy/ds` of the table source at stage `s` (radius `rs`), `y = (T - T0, ring Joule, magnetic work)`
/// increments (the table closure of BodyLoading::step).
fn table_rates(b: u32, g: Ring, t0: vec2f, s: f32, rs: f32, dm: f32, y: vec3f) -> vec3f {
    let cur = table_at(b, t0.x, t0.y + s);
    let r2 = ring_resistance_at(g, rs, y.x);
    let qf = radial_force(cur.x, cur.y, dm, ring_self_inductance_dr(rs, g.area0, g.r0));
    return vec3f(joule_heating_rate(r2, cur.y, g.mass, g.cp), r2 * cur.y * cur.y, qf * g.vr);
}

/// `(M, dM/dr)` of the coil at stage radius `k` (0: r, 1: r + vr dt/2, 2: r + vr dt), summed over the turns
/// in order (loading's Coil::mutual, Coil::mutual_dr).
fn coil_at(k: u32, n_turns: u32) -> vec2f {
    var s = vec2f(0.0);
    for (var t = 0u; t < n_turns; t++) {
        s += coil_terms[k * n_turns + t];
    }
    return s;
}

/// One step of body `b` from its means (BodyLoading::step): the force of the currents at the step's start,
/// then the currents and Joule heating advanced over `dt` by RK4 with the radius moving at `vr`.
fn step_body(b: u32, r: f32, vr: f32, dtemp0: f32, er: vec2f) {
    let h = params.dt;
    var st = body_state[b];
    let g = Ring(bodies[b].r0, bodies[b].area0, bodies[b].mass, bodies[b].cp, bodies[b].l11, bodies[b].capacitance,
        bodies[b].r1, bodies[b].eta0, bodies[b].alpha, bodies[b].room_minus_ref + dtemp0, vr);
    let n_turns = bodies[b].n_turns;
    let c0 = coil_at(0u, n_turns);
    let c1 = coil_at(1u, n_turns);
    let c2 = coil_at(2u, n_turns);
    let r_half = r + vr * (0.5 * h);
    let r_full = r + vr * h;
    let i1_0 = st.i1.x + st.i1.y;
    let i2_0 = st.i2.x + st.i2.y;
    let q_r = radial_force(i1_0, i2_0, c0.y, ring_self_inductance_dr(r, g.area0, g.r0));
    var joule_dtemp = 0.0;
    let t1 = add_compensated(add_compensated(st.t, h), params.dt_lo);
    if (bodies[b].source == SOURCE_TABLE) {
        let k1 = table_rates(b, g, st.t, 0.0, r, c0.y, vec3f(0.0));
        let k2 = table_rates(b, g, st.t, 0.5 * h, r_half, c1.y, 0.5 * h * k1);
        let k3 = table_rates(b, g, st.t, 0.5 * h, r_half, c1.y, 0.5 * h * k2);
        let k4 = table_rates(b, g, st.t, h, r_full, c2.y, h * k3);
        let dy = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        joule_dtemp = dy.x;
        st.ring_joule = add_compensated(st.ring_joule, dy.y);
        st.magnetic_work = add_compensated(st.magnetic_work, dy.z);
        let cur = table_at(b, t1.x, t1.y);
        st.i1 = vec2f(cur.x, 0.0);
        st.i2 = vec2f(cur.y, 0.0);
    } else {
        let y = Y(vec4f(st.q.x + st.q.y, i1_0, i2_0, 0.0), vec3f(0.0));
        let k1 = circuit_rates(g, r, c0, y);
        let k2 = circuit_rates(g, r_half, c1, y_axpy(y, 0.5 * h, k1));
        let k3 = circuit_rates(g, r_half, c1, y_axpy(y, 0.5 * h, k2));
        let k4 = circuit_rates(g, r_full, c2, y_axpy(y, h, k3));
        let da = h / 6.0 * (k1.a + 2.0 * k2.a + 2.0 * k3.a + k4.a);
        let db = h / 6.0 * (k1.b + 2.0 * k2.b + 2.0 * k3.b + k4.b);
        st.q = add_compensated(st.q, da.x);
        st.i1 = add_compensated(st.i1, da.y);
        st.i2 = add_compensated(st.i2, da.z);
        joule_dtemp = da.w;
        st.primary_joule = add_compensated(st.primary_joule, db.x);
        st.ring_joule = add_compensated(st.ring_joule, db.y);
        st.magnetic_work = add_compensated(st.magnetic_work, db.z);
    }
    st.t = t1;
    st.peak_i1 = max(st.peak_i1, abs(st.i1.x + st.i1.y));
    st.peak_i2 = max(st.peak_i2, abs(st.i2.x + st.i2.y));
    st.radius = r;
    st.radial_velocity = vr;
    st.temperature = dtemp0;
    st.force = q_r;
    st.mean_er = er;
    body_state[b] = st;
    body_forces[b] = BodyForce(vec4f(q_r / g.mass, joule_dtemp, er), vec4f(bodies[b].axis, 0.0, 0.0));
}

/// The circuit step of each body: `n_bodies` workgroups (BodyLoading::step from loading::body_means's
/// means). The coil's `3 n_turns` loop inductances are evaluated one per thread.
@compute @workgroup_size(64)
fn circuit(@builtin(workgroup_id) wg: vec3u, @builtin(local_invocation_index) lid: u32) {
    let b = wg.x;
    var sa = vec4f(0.0);
    var sb = vec2f(0.0);
    for (var k = lid; k < params.body_groups; k += 64u) {
        let slot = 2u * (b * params.body_groups + k);
        sa += partials[slot];
        sb += partials[slot + 1u].xy;
    }
    red_a[lid] = sa;
    red_b[lid] = sb;
    workgroup_sum(lid);
    let m = max(red_a[0].x, MIN_POSITIVE);
    let r = bodies[b].r0 + red_a[0].y / m;
    let vr = red_a[0].z / m;
    let n_turns = bodies[b].n_turns;
    if (lid < 3u * n_turns) {
        let k = lid / n_turns;
        let a = bodies[b].turns[lid % n_turns];
        let rs = r + vr * (0.5 * params.dt * f32(k));
        coil_terms[lid] = vec2f(loop_mutual_inductance(rs, a.x, a.y), loop_mutual_inductance_dr(rs, a.x, a.y));
    }
    workgroupBarrier();
    if (lid == 0u) {
        step_body(b, r, vr, red_a[0].w / m, red_b[0] / m);
    }
}

/// Joule heating of every particle of a loaded body (the heating loop of CpuEngine::loading_pass).
@compute @workgroup_size(64)
fn heat(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    let b = flags[i] >> FLAG_BODY_SHIFT;
    if (b < params.n_bodies) {
        scal[i].z += body_forces[b].load.y;
    }
}
