//! The layout of the device's neighbour list `nbr` (`shaders/neighbours.wgsl`) and its words from the
//! host's pairs (`scene::Pairs`).

use crate::scene::Pairs;

/// The layout of the device's neighbour list `nbr` (`shaders/neighbours.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NeighbourList {
    /// `nbr[k] = j`: 4 bytes a pair.
    Plain,
    /// The offset `j - i` of pair `k` of row `i` as a 16-bit two's complement number, pair `k` in the low half
    /// of word `k / 2` when `k` is even, else the high half: 2 bytes a pair. Taken where every offset fits
    /// (the shipped scenes' particle order keeps neighbours close: at most 73 apart in bar-5k, 1,057 in
    /// bar-366k, 28,067 in the 8 kV ring at 0.0625 mm).
    Packed,
    /// The host's shared rows ([`Pairs::shared`]): word `i` of the first N is where row `i`'s 16-bit offsets
    /// start, counted in half words of `nbr` and less `offsets[i]` (modulo 2^32), so that pair `k` of row `i`
    /// is half word `nbr[i] + k`; the distinct rows' offsets follow, two a word as in `Packed`. Taken where
    /// the host shares rows (the bars: 4 bytes a particle and a few kB of table).
    Shared,
}

impl NeighbourList {
    /// The layout of the host's pairs: shared where the host shares rows, else packed where every
    /// `j - i` fits in 16 bits, else plain.
    pub fn of(pairs: &Pairs) -> NeighbourList {
        if pairs.shared().is_some() {
            NeighbourList::Shared
        } else if pairs.fits16() {
            NeighbourList::Packed
        } else {
            NeighbourList::Plain
        }
    }

    /// Whether `pairs` can be laid out so.
    pub fn fits(self, pairs: &Pairs) -> bool {
        match self {
            NeighbourList::Plain => true,
            NeighbourList::Packed => pairs.fits16(),
            NeighbourList::Shared => pairs.shared().is_some(),
        }
    }

    /// The shaders' `NBR_LAYOUT`.
    pub fn code(self) -> u32 {
        match self {
            NeighbourList::Plain => 0,
            NeighbourList::Packed => 1,
            NeighbourList::Shared => 2,
        }
    }

    /// Bytes of `nbr` for `pairs`.
    pub fn bytes(self, pairs: &Pairs) -> u64 {
        let npairs = pairs.len() as u64;
        match self {
            NeighbourList::Plain => npairs * 4,
            NeighbourList::Packed => npairs.div_ceil(2) * 4,
            NeighbourList::Shared => Self::shared_words(pairs) as u64 * 4,
        }
    }

    /// Words of a shared `nbr`: one a particle, then the table two offsets a word.
    pub(super) fn shared_words(pairs: &Pairs) -> usize {
        pairs.particles() + pairs.shared().map_or(0, |(table, _)| table.len().div_ceil(2))
    }

    /// Bytes of `nbr` read a pair visit (for the traffic estimate): a shared table is read from cache,
    /// so only the word a particle counts, spread over its pairs.
    pub fn bytes_per_pair(self, pairs: &Pairs) -> f64 {
        match self {
            NeighbourList::Plain => 4.0,
            NeighbourList::Packed => 2.0,
            NeighbourList::Shared => 4.0 * pairs.particles() as f64 / pairs.len().max(1) as f64,
        }
    }
}

/// Word `w` of the packed neighbour list from the host's 16-bit offsets: pair `2w` in the low half, `2w + 1`
/// in the high half (0 past the end).
pub(super) fn packed_word(offsets: &[i16], w: usize) -> u32 {
    let half = |k: usize| offsets.get(k).map_or(0, |&o| o as u16 as u32);
    half(2 * w) | (half(2 * w + 1) << 16)
}

/// Word `w` of the shared neighbour list (`NeighbourList::Shared`) from the host's shared rows.
pub(super) fn shared_word(table: &[i16], at: &[u32], offsets: &[u32], w: usize) -> u32 {
    let n = at.len();
    if w < n {
        (2 * n as u32).wrapping_add(at[w]).wrapping_sub(offsets[w])
    } else {
        packed_word(table, w - n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `neighbours.wgsl`'s `neighbour(i, k)` on the host.
    fn unpack(words: &[u32], i: usize, k: usize) -> u32 {
        let half = (words[k >> 1] >> ((k & 1) << 4)) & 0xffff;
        (i as i32 + (((half << 16) as i32) >> 16)) as u32
    }

    fn pairs(rows: &[&[u32]]) -> Pairs {
        Pairs::from_rows(rows)
    }

    #[test]
    fn packed_list_round_trips_offsets_of_both_signs() {
        // Row 0 of 40,000 particles reaches +32,767; row 32,768 reaches -32,768; odd pair count; an empty row.
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); 40_000];
        rows[0] = vec![1, 5, 32_767];
        rows[2] = vec![];
        rows[3] = vec![0, 2, 4];
        rows[32_768] = vec![0, 32_767, 39_999];
        let refs: Vec<&[u32]> = rows.iter().map(|r| r.as_slice()).collect();
        let p = pairs(&refs);
        assert_eq!(p.len() % 2, 1);
        assert_eq!(NeighbourList::of(&p), NeighbourList::Packed);
        let words: Vec<u32> = (0..p.len().div_ceil(2)).map(|w| packed_word(&p.offsets16().unwrap(), w)).collect();
        assert_eq!(NeighbourList::Packed.bytes(&p), 4 * words.len() as u64);
        for i in 0..rows.len() {
            for (k, j) in p.row(i) {
                assert_eq!(unpack(&words, i, k) as usize, j, "pair {k} of row {i}");
            }
        }
    }

    /// `neighbours.wgsl`'s `neighbour(i, k)` on the host with `NBR_LAYOUT` = 2 (u32 arithmetic wraps).
    fn unshare(words: &[u32], i: usize, k: usize) -> u32 {
        unpack(words, i, words[i].wrapping_add(k as u32) as usize)
    }

    /// A lattice's rows shared: each pair's `j` read back from the shared words, with offsets of both signs
    /// and rows that start before and after the table's half word (so the header's `2N + at - offsets`
    /// wraps below zero for the later rows).
    #[test]
    fn shared_list_round_trips_a_lattice() {
        // A chain of 5,000 particles, each the neighbour of the three on either side: 6 distinct rows.
        let n = 5_000u32;
        let rows: Vec<Vec<u32>> = (0..n).map(|i| (i.saturating_sub(3)..(i + 4).min(n)).filter(|&j| j != i).collect()).collect();
        let mut p = Pairs::from_rows(&rows);
        let plain = p.clone();
        p.share_rows(crate::scene::neighbours::SHARE_AT_MOST);
        let (table, at) = p.shared().expect("a chain shares its rows");
        assert_eq!(table.len(), 3 + 4 + 5 + 6 + 5 + 4 + 3, "the first three, the middle and the last three rows");
        assert_eq!(NeighbourList::of(&p), NeighbourList::Shared);
        assert_eq!(p, plain, "sharing keeps the pairs");
        let words: Vec<u32> = (0..NeighbourList::shared_words(&p)).map(|w| shared_word(table, at, &p.offsets, w)).collect();
        assert_eq!(NeighbourList::Shared.bytes(&p), 4 * words.len() as u64);
        assert!(words[n as usize - 1] > u32::MAX / 2, "the last row's header wraps: {}", words[n as usize - 1]);
        for i in 0..n as usize {
            for (k, j) in plain.row(i) {
                assert_eq!(unshare(&words, i, k) as usize, j, "pair {k} of row {i}");
            }
        }
    }

    #[test]
    fn offsets_beyond_16_bits_keep_the_plain_list() {
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); 40_000];
        rows[0] = vec![32_768];
        let refs: Vec<&[u32]> = rows.iter().map(|r| r.as_slice()).collect();
        assert_eq!(NeighbourList::of(&pairs(&refs)), NeighbourList::Plain);
        rows[0] = vec![];
        rows[32_769] = vec![0];
        let refs: Vec<&[u32]> = rows.iter().map(|r| r.as_slice()).collect();
        assert_eq!(NeighbourList::of(&pairs(&refs)), NeighbourList::Plain);
        assert_eq!(NeighbourList::Plain.bytes(&pairs(&[&[1], &[0, 2], &[]])), 12);
    }
}
