// fracture.wgsl: pair removal behind the step's new failures (SPEC §7), in two indirect dispatches of one
// workgroup per failure (args written by the stress pass; zero workgroups on steps where nothing failed):
//   decide: marks in `remove_bits` every pair to remove, reading `active_bits` as it was before the pass, so
//           the result does not depend on the order of the failures (physics::fracture::pairs_to_remove);
//   apply:  walks the same candidates, takes each marked pair (and its reverse) out of `remove_bits` and
//           `active_bits`, and lists both ends once in `touch_list` for renormalise.wgsl
//           (physics::fracture::touched_particles).
// `remove_bits` is all zero between passes: apply clears every bit decide set.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> pos0: array<vec4f>;
/// `X - origin - pos0.xyz` in f32: positions as hi + lo parts, for differences accurate to ~1e-7 dx.
@group(0) @binding(2) var<storage, read> pos0_lo: array<vec4f>;
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
@group(0) @binding(4) var<storage, read> nbr: array<u32>;
@group(0) @binding(5) var<storage, read_write> active_bits: array<atomic<u32>>;
@group(0) @binding(6) var<storage, read_write> remove_bits: array<atomic<u32>>;
/// `[count, f...]`: the new failures (stress.wgsl's record_failure, or the host after a load).
@group(0) @binding(7) var<storage, read> fail_list: array<u32>;
/// `[count, i...]`: the particles whose pairs changed, each once.
@group(0) @binding(8) var<storage, read_write> touch_list: array<atomic<u32>>;
/// Indirect arguments of renormalise.wgsl: ceil(count / 64) workgroups.
@group(0) @binding(9) var<storage, read_write> touch_args: array<atomic<u32>>;
/// One bit per particle: listed in `touch_list` this pass (cleared by renormalise.wgsl).
@group(0) @binding(10) var<storage, read_write> touch_bits: array<atomic<u32>>;
/// The host's f64 decisions near the cone's surface (gpu::fracture::cone_table): `n + 1` offsets, then per
/// particle `i` sorted entries `(slot of f in i's row) << 16 | (slot of j) << 1 | hidden`.
@group(0) @binding(11) var<storage, read> cone_table: array<u32>;

const NONE: u32 = 0xffffffffu;

fn is_active(k: u32) -> bool {
    return bit_set(atomicLoad(&active_bits[k >> 5u]), k);
}

/// CSR index of pair `(i, j)`, or NONE: binary search in `i`'s sorted row (mirrors Pairs::find).
fn find_pair(i: u32, j: u32) -> u32 {
    var lo = offsets[i];
    var hi = offsets[i + 1u];
    while (lo < hi) {
        let mid = lo + (hi - lo) / 2u;
        let v = neighbour(i, mid);
        if (v == j) {
            return mid;
        }
        if (v < j) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return NONE;
}

/// `X_b - X_a` from the hi and lo parts.
fn rel_pos(a: u32, b: u32) -> vec3f {
    return (pos0[b].xyz - pos0[a].xyz) + (pos0_lo[b].xyz - pos0_lo[a].xyz);
}

/// Margins of the cone test for `j` seen from `i` behind `f`, `axis = X_f - X_i`, `rel = X_j - X_i`:
/// `(s - |axis|, rho - (c/2) s / |axis|)`, `c` the cone's diameter at `f`; `j` is hidden when the first is
/// > 0 and the second <= 0 (SPEC §7; mirrors physics::fracture::hidden_behind, and gpu::fracture::cone_margins
/// on the host).
fn cone_margins(axis: vec3f, rel: vec3f, c: f32) -> vec2f {
    let d = length(axis);
    if (d <= 0.0) {
        return vec2f(-1.0, 1.0);
    }
    let a = axis / d;
    let s = dot(rel, a);
    let rho = length(rel - a * s);
    return vec2f(s - d, rho - 0.5 * c * s / d);
}

/// The host's decision for `j` (slot `js` of `i`'s row) behind `f` (slot `fs`): 0 visible, 1 hidden, NONE if
/// the triple is not in the table.
fn cone_lookup(i: u32, fs: u32, js: u32) -> u32 {
    let base = params.n + 1u;
    var lo = cone_table[i];
    var hi = cone_table[i + 1u];
    let key = (fs << 15u) | js;
    while (lo < hi) {
        let mid = lo + (hi - lo) / 2u;
        let e = cone_table[base + mid];
        let k = e >> 1u;
        if (k == key) {
            return e & 1u;
        }
        if (k < key) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return NONE;
}

/// Is `j = neighbour(i, kj)` hidden from `i` behind `f`, `kif` being pair `(i, f)`? The f32 margins decide where they
/// are clear: visible if `s - d <= -band` or `rho - bound >= band`, hidden if `s - d >= band` and
/// `rho - bound <= -band`; otherwise the host's f64 decision does.
fn hidden(i: u32, f: u32, kif: u32, kj: u32, axis: vec3f) -> bool {
    let m = cone_margins(axis, rel_pos(i, neighbour(i, kj)), params.cone);
    let band = params.cone_band;
    let visible = m.x <= -band || m.y >= band;
    let behind = m.x >= band && m.y <= -band;
    if (!visible && !behind && kif != NONE) {
        let r = cone_lookup(i, kif - offsets[i], kj - offsets[i]);
        if (r != NONE) {
            return r == 1u;
        }
    }
    return m.x > 0.0 && m.y <= 0.0;
}

fn mark(k: u32) {
    atomicOr(&remove_bits[k >> 5u], 1u << (k & 31u));
}

/// Decide (one workgroup per failure `f`, one thread per pair of `f`'s row): for each active `(f, i)` mark
/// it and its reverse, and every active `(i, j)`, `j != f`, hidden behind `f`, with its reverse (mirrors
/// physics::fracture::pairs_to_remove).
@compute @workgroup_size(64)
fn decide(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u) {
    let count = fail_list[0];
    for (var t = wid.x; t < count; t += FRACTURE_MAX_GROUPS) {
        let f = fail_list[1u + t];
        for (var kf = offsets[f] + lid.x; kf < offsets[f + 1u]; kf += 64u) {
            if (!is_active(kf)) {
                continue;
            }
            let i = neighbour(f, kf);
            mark(kf);
            let kif = find_pair(i, f);
            if (kif != NONE) {
                mark(kif);
            }
            let axis = rel_pos(i, f);
            for (var ki = offsets[i]; ki < offsets[i + 1u]; ki++) {
                let j = neighbour(i, ki);
                if (j == f || !is_active(ki)) {
                    continue;
                }
                if (hidden(i, f, kif, ki, axis)) {
                    mark(ki);
                    let kji = find_pair(j, i);
                    if (kji != NONE) {
                        mark(kji);
                    }
                }
            }
        }
    }
}

/// Lists particle `p` in `touch_list` unless it is already there.
fn touch(p: u32) {
    let b = 1u << (p & 31u);
    let old = atomicOr(&touch_bits[p >> 5u], b);
    if ((old & b) == 0u) {
        let slot = atomicAdd(&touch_list[0], 1u);
        atomicStore(&touch_list[1u + slot], p);
        if ((slot & 63u) == 0u) {
            atomicAdd(&touch_args[0], 1u);
        }
    }
}

/// Takes pair `k` of `owner`'s row out of `remove_bits`; if it was marked, deactivates it and its reverse
/// and touches both ends. Marks are symmetric, so whoever takes a pair also takes its reverse.
fn take(k: u32, owner: u32) {
    let w = k >> 5u;
    let b = 1u << (k & 31u);
    if ((atomicLoad(&remove_bits[w]) & b) == 0u) {
        return;
    }
    if ((atomicAnd(&remove_bits[w], ~b) & b) == 0u) {
        return;
    }
    atomicAnd(&active_bits[w], ~b);
    let other = neighbour(owner, k);
    touch(owner);
    touch(other);
    let r = find_pair(other, owner);
    if (r != NONE) {
        let rw = r >> 5u;
        let rb = 1u << (r & 31u);
        if ((atomicAnd(&remove_bits[rw], ~rb) & rb) != 0u) {
            atomicAnd(&active_bits[rw], ~rb);
        }
    }
}

/// Apply (after decide; same shape): visits every pair decide may have marked (each of `f`'s row and each
/// row of its neighbours) and takes the marked ones.
@compute @workgroup_size(64)
fn apply(@builtin(workgroup_id) wid: vec3u, @builtin(local_invocation_id) lid: vec3u) {
    let count = fail_list[0];
    for (var t = wid.x; t < count; t += FRACTURE_MAX_GROUPS) {
        let f = fail_list[1u + t];
        for (var kf = offsets[f] + lid.x; kf < offsets[f + 1u]; kf += 64u) {
            take(kf, f);
            let i = neighbour(f, kf);
            for (var ki = offsets[i]; ki < offsets[i + 1u]; ki++) {
                take(ki, i);
            }
        }
    }
}
