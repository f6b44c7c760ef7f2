// deformation_stress.wgsl: the deformation and stress passes of a step in one dispatch (issue 9): each
// particle's `F = I + H` and `Fdot` from its row (SPEC §2), then its material update from them (SPEC §3,
// §5, §6), with `Fdot` kept in registers instead of stored for a second dispatch. It binds 18 storage
// buffers; on adapters with fewer, and with more than one thread a particle in the pair loops, a step
// records deformation.wgsl and stress.wgsl (gpu::passes::DeformationStressPass::used).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> disp: array<vec4f>;
@group(0) @binding(3) var<storage, read> vel: array<vec4f>;
@group(0) @binding(4) var<storage, read> kern: array<vec4f>;
@group(0) @binding(5) var<storage, read_write> flags: array<u32>;
@group(0) @binding(6) var<storage, read> offsets: array<u32>;
@group(0) @binding(7) var<storage, read> nbr: array<u32>;
@group(0) @binding(8) var<storage, read> active_bits: array<u32>;
@group(0) @binding(9) var<storage, read> materials: array<Material>;
@group(0) @binding(10) var<storage, read_write> hdef: array<vec4f>;
@group(0) @binding(11) var<storage, read> f_off: array<vec4f>;
@group(0) @binding(12) var<storage, read_write> stress: array<vec4f>;
@group(0) @binding(13) var<storage, read_write> scal: array<vec4f>;
@group(0) @binding(14) var<storage, read_write> scal2: array<vec4f>;
@group(0) @binding(15) var<storage, read_write> qmat: array<vec4f>;
@group(0) @binding(16) var<storage, read_write> fail_list: array<atomic<u32>>;
@group(0) @binding(17) var<storage, read_write> fail_args: array<atomic<u32>>;
@group(0) @binding(18) var<storage, read_write> counters: array<atomic<u32>>;
/// What the loading pass gave each body this step (common.wgsl's BodyForce): its Joule heating (`HEAT`).
@group(0) @binding(19) var<uniform> body_forces: BodyForces;

/// Set by the host (gpu::buffers::Buffers::loaded): the scene has currents, and this pass does the loading
/// pass's Joule heating of each particle (loading.wgsl's `heat`, the same addition) before its material
/// update, so that a step records one dispatch fewer.
override HEAT: bool = false;

/// The deformation pass then the stress pass of every particle (deformation.wgsl's `main`, then
/// stress.wgsl's, without the store and load of `Fdot` between them), with the loading pass's heating
/// (loading.wgsl's `heat`) first where `HEAT`: the same operations, so the same results. A failed particle
/// keeps its `H` (its row is not summed), is heated as every particle of a loaded body, and takes the stress
/// pass's zero stress.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(local_invocation_index) lid: u32) {
    let i = gid.x / TPP;
    let lane = gid.x % TPP;
    let live = i < params.n && (flags[i] & FLAG_FAILED) == 0u;
    let s = particle_sums(i, lane, lid, live);
    if (lane != 0u || i >= params.n) {
        return;
    }
    if (HEAT) {
        let b = flags[i] >> FLAG_BODY_SHIFT;
        if (b < params.n_bodies) {
            scal[i].z += body_forces.body[b].load.y;
        }
    }
    var d: Deformation;
    if (live) {
        d = finish_deformation(i, s);
    } else {
        d = Deformation(load_h(i), mat3x3f());
    }
    update_particle(i, d.h, d.fd);
}
