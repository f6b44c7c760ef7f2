// neighbours.wgsl: appended to every pass that declares `nbr` (the CSR neighbour list, gpu::buffers::NeighbourList).

/// Set by the host (gpu::buffers::NeighbourList::Packed): `nbr` holds each pair's offset `j - i` in 16 bits,
/// two pairs a word (pair `k` in the low half of word `k / 2` when `k` is even); otherwise `nbr[k]` is `j`.
override NBR_PACKED: bool = false;

/// The neighbour `j` of CSR pair `k`, which is in particle `i`'s row.
fn neighbour(i: u32, k: u32) -> u32 {
    if (NBR_PACKED) {
        let half = (nbr[k >> 1u] >> ((k & 1u) << 4u)) & 0xffffu;
        // Sign-extend the 16-bit offset.
        return u32(i32(i) + (i32(half << 16u) >> 16u));
    }
    return nbr[k];
}
