// neighbours.wgsl: appended to every pass that declares `nbr` (the CSR neighbour list, gpu::neighbours::NeighbourList).

/// Set by the host (gpu::neighbours::NeighbourList::code): 0, `nbr[k]` is `j`; 1, `nbr` holds each pair's offset
/// `j - i` in 16 bits, two pairs a word (pair `k` in the low half of word `k / 2` when `k` is even); 2, rows
/// shared: `nbr[i] + k` (modulo 2^32) is the half word of `nbr` that holds pair `k`'s offset.
override NBR_LAYOUT: u32 = 0u;

/// The 16-bit offset in half word `h` of `nbr`, sign-extended.
fn nbr_half(h: u32) -> i32 {
    let half = (nbr[h >> 1u] >> ((h & 1u) << 4u)) & 0xffffu;
    return i32(half << 16u) >> 16u;
}

/// The neighbour `j` of CSR pair `k`, which is in particle `i`'s row.
fn neighbour(i: u32, k: u32) -> u32 {
    if (NBR_LAYOUT == 1u) {
        return u32(i32(i) + nbr_half(k));
    }
    if (NBR_LAYOUT == 2u) {
        return u32(i32(i) + nbr_half(nbr[i] + k));
    }
    return nbr[k];
}
