// kernel_of.wgsl: appended to kernel.wgsl and renormalise.wgsl, which both declare `params`, `pos0`,
// `offsets`, `nbr`, `active_bits` and a writable `kern`.

/// The kernel normalisation of particle `i` from its active pairs, stored in its four `kern` rows; returns
/// them (SPEC §1; mirrors CpuEngine::kernel_of with physics::kernel::{KernelSums::add, correction}).
fn kernel_of(i: u32) -> array<vec4f, 4> {
    let xi = pos0[i];
    var acc = kernel_sums_self(xi.w, params.w_norm);
    for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
        if (!bit_set(active_bits[k >> 5u], k)) {
            continue;
        }
        let xj = pos0[neighbour(i, k)];
        acc = kernel_sums_add(acc, xi.xyz - xj.xyz, xj.w, params.inv_h, params.w_norm);
    }
    let rows = kernel_rows(acc, params.kernel_mode);
    kern[4u * i] = rows[0];
    kern[4u * i + 1u] = rows[1];
    kern[4u * i + 2u] = rows[2];
    kern[4u * i + 3u] = rows[3];
    return rows;
}
