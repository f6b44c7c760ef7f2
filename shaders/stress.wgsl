// stress.wgsl: the material update of every particle, then Q = P L and q = P c for the force pass
// (SPEC §3, §5, §6).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> materials: array<Material>;
@group(0) @binding(2) var<storage, read> kern: array<vec4f>;
@group(0) @binding(3) var<storage, read> hdef: array<vec4f>;
@group(0) @binding(4) var<storage, read> fdot: array<vec4f>;
@group(0) @binding(5) var<storage, read_write> flags: array<u32>;
@group(0) @binding(6) var<storage, read_write> stress: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> scal: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> scal2: array<vec4f>;
@group(0) @binding(9) var<storage, read_write> qmat: array<vec4f>;
/// The step's new failures for the fracture pass: `[count, i...]` (fracture.wgsl, gpu::fracture).
@group(0) @binding(10) var<storage, read_write> fail_list: array<atomic<u32>>;
/// Indirect dispatch arguments of the fracture pass: one workgroup per failure (at most FRACTURE_MAX_GROUPS).
@group(0) @binding(11) var<storage, read_write> fail_args: array<atomic<u32>>;
/// `[failures since the start, ...]` (layout::COUNTER_*; set by a load, read by GpuEngine::failures).
@group(0) @binding(12) var<storage, read_write> counters: array<atomic<u32>>;

/// Stress pass (SPEC §5, §6; mirrors CpuEngine::stress_pass). A step records deformation_stress.wgsl instead
/// where it can (gpu::passes::DeformationStressPass::used); this pass runs alone (`Engine::run_pass`) and in
/// the other steps.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    update_particle(i, load_h(i), mat_rows(fdot[3u * i].xyz, fdot[3u * i + 1u].xyz, fdot[3u * i + 2u].xyz));
}

/// `Q`, `q` of the current stress without updating it, after a load (mirrors the end of CpuEngine::load).
@compute @workgroup_size(64)
fn form_q(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.x;
    if (i >= params.n) {
        return;
    }
    store_q(i, load_point(i), load_h(i));
}
