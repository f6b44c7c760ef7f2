// deformation.wgsl: F = I + H and Fdot from displacements and velocities (SPEC §2).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
@group(0) @binding(2) var<storage, read> disp: array<vec4f>;
@group(0) @binding(3) var<storage, read> vel: array<vec4f>;
@group(0) @binding(4) var<storage, read> kern: array<vec4f>;
@group(0) @binding(5) var<storage, read> flags: array<u32>;
@group(0) @binding(6) var<storage, read> offsets: array<u32>;
@group(0) @binding(7) var<storage, read> nbr: array<u32>;
@group(0) @binding(8) var<storage, read> active_bits: array<u32>;
@group(0) @binding(9) var<storage, read> materials: array<Material>;
@group(0) @binding(10) var<storage, read_write> hdef: array<vec4f>;
@group(0) @binding(11) var<storage, read_write> fdot: array<vec4f>;
/// `F_off` (3 rows per particle): `F = I + H + F_off` (SPEC §12; zero unless renormalisation is continuous).
@group(0) @binding(12) var<storage, read> f_off: array<vec4f>;

/// Deformation pass: `H = F - I = sum V_j (u_j - u_i) (x) gW_ij`, `Fdot` likewise from `v`; failed
/// particles keep theirs (SPEC §2; mirrors CpuEngine::deformation_pass). A step records
/// deformation_stress.wgsl instead where it can (gpu::passes::DeformationStressPass::used); this pass runs
/// alone (`Engine::run_pass`) and in the other steps.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u, @builtin(local_invocation_index) lid: u32) {
    let i = gid.x / TPP;
    let lane = gid.x % TPP;
    let live = i < params.n && (flags[i] & FLAG_FAILED) == 0u;
    let s = particle_sums(i, lane, lid, live);
    if (lane != 0u || !live) {
        return;
    }
    let d = finish_deformation(i, s);
    for (var a = 0u; a < 3u; a++) {
        fdot[3u * i + a] = vec4f(row(d.fd, a), 0.0);
    }
}
