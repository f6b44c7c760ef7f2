// deformation_sums.wgsl: appended to the passes that form `F` and `Fdot` from a particle's row (deformation.wgsl,
// and deformation_stress.wgsl, which updates the material point from them in the same dispatch). They bind
// `params`, `pos0`, `disp`, `vel`, `kern`, `active_bits`, `offsets`, `nbr`, `materials`, `f_off` and `hdef`.

/// Set by the host (gpu::buffers::Buffers::f_off_full): `f_off` holds every particle's `F_off`; otherwise it
/// is a placeholder and `F_off` is zero (`numerics.renormalisation = "recompute"` never writes it).
override HAS_F_OFF: bool = true;

/// `A L^T + b (x) c`, the normalised gradient of raw sums (SPEC §1, §2; mirrors
/// physics::kinematics::GradientSums::gradient).
fn normalised_gradient(a: mat3x3f, b: vec3f, l: mat3x3f, c: vec3f) -> mat3x3f {
    return a * transpose(l) + outer(b, c);
}

/// Set by the host (gpu::buffers::Buffers::threads_per_particle): threads per particle in the pair loops
/// (deformation, force, position), a power of two that divides the workgroup. Thread `lane` of particle `i`
/// sums the pairs `offsets[i] + lane`, `+ TPP`, ...; the first lane then adds the other lanes' sums in lane
/// order (through workgroup memory) and finishes the particle. With 1, each thread sums a whole row.
override TPP: u32 = 1u;

/// The other lanes' sums (`TPP > 1`), by local invocation index.
var<workgroup> lane_au: array<mat3x3f, 64>;
var<workgroup> lane_av: array<mat3x3f, 64>;
var<workgroup> lane_b: array<array<vec3f, 2>, 64>;

/// The raw sums of `H` and `Fdot` over a row's pairs (SPEC §2).
struct DeformationSums {
    au: mat3x3f,
    bu: vec3f,
    av: mat3x3f,
    bv: vec3f,
}

/// The sums of lane `lane` of particle `i`'s row: its pairs `offsets[i] + lane + m TPP`.
fn row_sums(i: u32, lane: u32) -> DeformationSums {
    let xi = pos0[i].xyz;
    let ui = disp[i].xyz;
    let vi = vel[i].xyz;
    var s = DeformationSums(mat3x3f(), vec3f(0.0), mat3x3f(), vec3f(0.0));
    for (var k = offsets[i] + lane; k < offsets[i + 1u]; k += TPP) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let j = neighbour(i, k);
        let xj = pos0[j];
        let kw = kernel_pair(xi - xj.xyz, params.inv_h, params.w_norm);
        let du = (disp[j].xyz - ui) * xj.w;
        let dv = (vel[j].xyz - vi) * xj.w;
        s.au += outer(du, kw.xyz);
        s.bu += du * kw.w;
        s.av += outer(dv, kw.xyz);
        s.bv += dv * kw.w;
    }
    return s;
}

/// The sums of particle `i`'s row (zero where `!live`) split between its `TPP` lanes: lane 0's return holds
/// the whole row's, added in lane order; the other lanes' hold their own part. Call from uniform control flow
/// (the lanes meet at a workgroup barrier where `TPP > 1`).
fn particle_sums(i: u32, lane: u32, lid: u32, live: bool) -> DeformationSums {
    var s = DeformationSums(mat3x3f(), vec3f(0.0), mat3x3f(), vec3f(0.0));
    if (live) {
        s = row_sums(i, lane);
    }
    if (TPP > 1u) {
        lane_au[lid] = s.au;
        lane_av[lid] = s.av;
        lane_b[lid] = array<vec3f, 2>(s.bu, s.bv);
        workgroupBarrier();
        if (lane == 0u) {
            for (var l = 1u; l < TPP; l++) {
                s.au += lane_au[lid + l];
                s.bu += lane_b[lid + l][0];
                s.av += lane_av[lid + l];
                s.bv += lane_b[lid + l][1];
            }
        }
    }
    return s;
}

/// `H = F - I` (with `F_off`) and `Fdot` of a particle.
struct Deformation {
    h: mat3x3f,
    fd: mat3x3f,
}

/// `H` and `Fdot` of live particle `i` from its row's sums `s` (SPEC §2; mirrors the end of
/// CpuEngine::deformation_pass); stores `H` in `hdef`, with the current density `rho0 / J` in `hdef[3i].w`
/// for the position pass (which would otherwise recompute `J_j` per pair).
fn finish_deformation(i: u32, s: DeformationSums) -> Deformation {
    let k0 = kern[4u * i];
    let k1 = kern[4u * i + 1u];
    let k2 = kern[4u * i + 2u];
    let l = mat_rows(k0.xyz, k1.xyz, k2.xyz);
    let c = vec3f(k0.w, k1.w, k2.w);
    let b = 3u * i;
    var h = normalised_gradient(s.au, s.bu, l, c);
    if (HAS_F_OFF) {
        h += mat_rows(f_off[b].xyz, f_off[b + 1u].xyz, f_off[b + 2u].xyz);
    }
    let fd = normalised_gradient(s.av, s.bv, l, c);
    let rho = materials[flags[i] & FLAG_MATERIAL].density / (1.0 + det_minus_one(h));
    hdef[b] = vec4f(row(h, 0u), rho);
    hdef[b + 1u] = vec4f(row(h, 1u), 0.0);
    hdef[b + 2u] = vec4f(row(h, 2u), 0.0);
    return Deformation(h, fd);
}
