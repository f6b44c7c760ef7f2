// kernel_of.wgsl: appended to kernel.wgsl (which calls `kernel_of`) and renormalise.wgsl (which forms the
// sums in its own loop and calls `store_kernel`); both declare `params`, `pos0`, `offsets`, `nbr`,
// `active_bits` and a writable `kern`.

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
        let xij = xi.xyz - xj.xyz;
        acc = kernel_sums_add(acc, xij, xj.w, kernel_pair(xij, params.inv_h, params.w_norm));
    }
    return store_kernel(i, acc);
}

/// The `kern` rows of particle `i` from its sums (`kernel_rows`), stored; returns them.
fn store_kernel(i: u32, acc: KernelSums) -> array<vec4f, 4> {
    let rows = kernel_rows(acc, params.kernel_mode);
    kern[4u * i] = rows[0];
    kern[4u * i + 1u] = rows[1];
    kern[4u * i + 2u] = rows[2];
    kern[4u * i + 3u] = rows[3];
    return rows;
}
