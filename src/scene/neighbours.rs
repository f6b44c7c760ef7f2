//! Reference neighbour search: a cell list on `X`, once, into CSR (SPEC §1). Pairs never cross bodies.

use rayon::prelude::*;

/// Neighbour lists in compressed-sparse-row form: the neighbours of `i` are the CSR entries
/// `offsets[i]..offsets[i+1]`, sorted ascending, self excluded. Pair `k` is `(i, neighbour(i, k))`.
///
/// Each entry is stored as the offset `j - i` in 16 bits wherever every offset of the scene fits (all the
/// shipped scenes: the largest is 73 in bar-5k, 1,057 in bar-366k, 28,067 in the 8 kV ring at 0.0625 mm),
/// else as `j` in 32 bits: the 366k bar's 26 M pairs take 52 MB instead of 105. Where many rows are the
/// same list of offsets (a lattice: every particle of a bar away from its ends and its defect sees the
/// neighbours its row of the lattice does), [`Pairs::share_rows`] keeps each distinct row once. The
/// device's neighbour list (`gpu::NeighbourList`) uses the same 16-bit offsets, shared the same way.
///
/// Equality is of the pairs, whatever the storage.
#[derive(Clone, Debug)]
pub struct Pairs {
    pub offsets: Vec<u32>,
    store: Store,
}

#[derive(Clone, Debug)]
enum Store {
    /// `j - i` of each entry.
    Offsets(Vec<i16>),
    /// `j` of each entry.
    Plain(Vec<u32>),
    /// `j - i` of the entries of row `i` at `table[at[i]..]`, rows that are the same list of offsets stored
    /// once.
    Shared { table: Vec<i16>, at: Vec<u32> },
}

impl PartialEq for Pairs {
    fn eq(&self, other: &Pairs) -> bool {
        self.offsets == other.offsets && (0..self.particles()).all(|i| self.js(i, self.range(i)).eq(other.js(i, other.range(i))))
    }
}

impl Default for Pairs {
    fn default() -> Self {
        Pairs { offsets: vec![0], store: Store::Offsets(Vec::new()) }
    }
}

/// The neighbours `j` of one particle at a run of its CSR entries, in order ([`Pairs::js`]).
#[derive(Clone)]
pub enum Js<'a> {
    /// The offsets `j - i` of particle `i`'s entries (the offsets and shared stores).
    Offsets { i: isize, it: std::slice::Iter<'a, i16> },
    Plain(std::slice::Iter<'a, u32>),
}

impl Iterator for Js<'_> {
    type Item = usize;

    #[inline(always)]
    fn next(&mut self) -> Option<usize> {
        match self {
            Js::Offsets { i, it } => it.next().map(|&o| (*i + o as isize) as usize),
            Js::Plain(it) => it.next().map(|&j| j as usize),
        }
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        match self {
            Js::Offsets { it, .. } => it.size_hint(),
            Js::Plain(it) => it.size_hint(),
        }
    }
}

impl ExactSizeIterator for Js<'_> {}

impl Pairs {
    /// The pairs of `rows` (row `i`: the sorted neighbours of particle `i`), in 16-bit offsets where every
    /// one fits.
    pub fn from_rows<R: AsRef<[u32]>>(rows: impl IntoIterator<Item = R>) -> Pairs {
        let mut p = Pairs::default();
        for r in rows {
            p.push_row(r.as_ref());
        }
        p
    }

    /// No pairs yet, with room for `particles` rows and `entries` pairs (in the 16-bit store).
    pub fn with_capacity(particles: usize, entries: usize) -> Pairs {
        let mut offsets = Vec::with_capacity(particles + 1);
        offsets.push(0);
        Pairs { offsets, store: Store::Offsets(Vec::with_capacity(entries)) }
    }

    /// Appends the row of the next particle (its sorted neighbours).
    pub fn push_row(&mut self, js: &[u32]) {
        let i = self.offsets.len() as i64 - 1;
        let fits = js.iter().all(|&j| i16::try_from(j as i64 - i).is_ok());
        if let Store::Shared { .. } = self.store {
            self.store = Store::Offsets(self.offsets16().expect("shared rows are offsets").into_owned());
        }
        if !fits && matches!(self.store, Store::Offsets(_)) {
            self.store = Store::Plain(self.plain_entries());
        }
        let len = self.len();
        match &mut self.store {
            Store::Offsets(o) => o.extend(js.iter().map(|&j| (j as i64 - i) as i16)),
            Store::Plain(p) => p.extend_from_slice(js),
            Store::Shared { .. } => unreachable!("unshared above"),
        }
        self.offsets.push((len + js.len()) as u32);
    }

    /// Every entry's `j` (u32), whatever the storage.
    fn plain_entries(&self) -> Vec<u32> {
        (0..self.particles()).flat_map(|i| self.js(i, self.range(i)).map(|j| j as u32)).collect()
    }

    /// The offsets `j - i` of row `i`'s entries, where they are offsets (stored or shared).
    #[inline(always)]
    fn row_offsets(&self, i: usize) -> Option<&[i16]> {
        match &self.store {
            Store::Offsets(o) => Some(&o[self.range(i)]),
            Store::Plain(_) => None,
            Store::Shared { table, at } => Some(&table[at[i] as usize..][..self.range(i).len()]),
        }
    }

    /// Number of pairs (CSR entries).
    pub fn len(&self) -> usize {
        *self.offsets.last().expect("offsets start with 0") as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of particles.
    pub fn particles(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// The neighbours `j` of particle `i` at its CSR entries `ks` (a part of `range(i)`), in order.
    #[inline(always)]
    pub fn js(&self, i: usize, ks: std::ops::Range<usize>) -> Js<'_> {
        match (&self.store, self.row_offsets(i)) {
            (Store::Plain(p), _) => Js::Plain(p[ks].iter()),
            (_, Some(row)) => {
                let s = ks.start - self.offsets[i] as usize;
                Js::Offsets { i: i as isize, it: row[s..s + ks.len()].iter() }
            }
            (_, None) => unreachable!("only the plain store has no offsets"),
        }
    }

    /// The pairs of particle `i`: `(k, j)` for each of its CSR entries `k`.
    #[inline]
    pub fn row(&self, i: usize) -> std::iter::Zip<std::ops::Range<usize>, Js<'_>> {
        let r = self.range(i);
        r.clone().zip(self.js(i, r))
    }

    /// The neighbour `j` of pair `k` of particle `i` (`k` in `range(i)`).
    #[inline]
    pub fn neighbour(&self, i: usize, k: usize) -> usize {
        match (&self.store, self.row_offsets(i)) {
            (Store::Plain(p), _) => p[k] as usize,
            (_, Some(row)) => (i as isize + row[k - self.offsets[i] as usize] as isize) as usize,
            (_, None) => unreachable!("only the plain store has no offsets"),
        }
    }

    /// The particle whose row holds CSR entry `k`.
    pub fn owner(&self, k: usize) -> usize {
        self.offsets.partition_point(|&o| o as usize <= k) - 1
    }

    /// The index of pair `(i, j)` in the CSR arrays, if `j` is a reference neighbour of `i`.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        let r = self.range(i);
        let at = match (&self.store, self.row_offsets(i)) {
            (Store::Plain(p), _) => p[r.clone()].binary_search(&(j as u32)).ok(),
            (_, row) => i16::try_from(j as i64 - i as i64).ok().and_then(|d| row?.binary_search(&d).ok()),
        };
        at.map(|k| r.start + k)
    }

    /// Whether every entry is a 16-bit offset `j - i` (stored or shared).
    pub fn fits16(&self) -> bool {
        !matches!(self.store, Store::Plain(_))
    }

    /// The entries as 16-bit offsets `j - i` (a copy where rows are shared), where every one fits.
    pub fn offsets16(&self) -> Option<std::borrow::Cow<'_, [i16]>> {
        match &self.store {
            Store::Offsets(o) => Some(std::borrow::Cow::Borrowed(o)),
            Store::Plain(_) => None,
            Store::Shared { .. } => Some(std::borrow::Cow::Owned((0..self.particles()).flat_map(|i| self.row_offsets(i).unwrap_or_default()).copied().collect())),
        }
    }

    /// The shared rows, where [`Pairs::share_rows`] kept them: the distinct rows' offsets `table`, and where
    /// each particle's row starts in it, `at` (row `i` is `table[at[i]..at[i] + range(i).len()]`).
    pub fn shared(&self) -> Option<(&[i16], &[u32])> {
        match &self.store {
            Store::Shared { table, at } => Some((table, at)),
            _ => None,
        }
    }

    /// Keeps each distinct row of offsets once, where that takes at most the fraction `at_most` of the bytes
    /// they take unshared (2 an entry; shared, 2 an entry of the table and 4 a row). A lattice gains most:
    /// the scenes share with `at_most` = 0.5 ([`SHARE_AT_MOST`]). The pairs and their CSR indices are
    /// unchanged.
    pub fn share_rows(&mut self, at_most: f64) {
        let Store::Offsets(o) = &self.store else { return };
        let n = self.particles();
        let budget = (at_most * o.len() as f64).min(usize::MAX as f64) as usize;
        let mut seen: std::collections::HashMap<&[i16], u32> = std::collections::HashMap::new();
        let (mut table, mut at) = (Vec::new(), Vec::with_capacity(n));
        for i in 0..n {
            let row = &o[self.range(i)];
            let start = *seen.entry(row).or_insert_with(|| {
                table.extend_from_slice(row);
                (table.len() - row.len()) as u32
            });
            at.push(start);
            if table.len() + 2 * n > budget {
                return;
            }
        }
        drop(seen);
        table.shrink_to_fit();
        self.store = Store::Shared { table, at };
    }

    /// The entries as `j` in 32 bits (a copy where they are stored as offsets).
    pub fn plain(&self) -> std::borrow::Cow<'_, [u32]> {
        match &self.store {
            Store::Plain(p) => std::borrow::Cow::Borrowed(p),
            _ => std::borrow::Cow::Owned(self.plain_entries()),
        }
    }

    /// `self` followed by `other`, whose particle indices are shifted by `self.particles()`. Rows are shared
    /// again where either side's were.
    pub fn append(&mut self, other: &Pairs) {
        let (shift, base) = (self.particles(), self.len() as u32);
        let share = self.shared().is_some() || other.shared().is_some();
        match (self.offsets16().map(std::borrow::Cow::into_owned), other.offsets16()) {
            // An offset j - i is the same after both ends are shifted.
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(&b);
                self.store = Store::Offsets(a);
            }
            _ => {
                let mut a = self.plain().into_owned();
                a.extend(other.plain().iter().map(|&j| j + shift as u32));
                self.store = Store::Plain(a);
            }
        }
        self.offsets.extend(other.offsets[1..].iter().map(|&o| o + base));
        if share {
            self.share_rows(SHARE_AT_MOST);
        }
    }
}

/// The scenes' [`Pairs::share_rows`] fraction: rows are shared where that at least halves their bytes.
pub const SHARE_AT_MOST: f64 = 0.5;

/// All pairs closer than `radius` in the reference configuration, within the same body.
pub fn build(x: &[[f64; 3]], body: &[u32], radius: f64) -> Pairs {
    let n = x.len();
    if n == 0 {
        return Pairs::default();
    }
    let (lo, hi) = super::bounds(x).expect("non-empty");
    let dims: [usize; 3] = std::array::from_fn(|a| (((hi[a] - lo[a]) / radius).floor() as usize + 1).max(1));
    let cell_of = |p: &[f64; 3]| -> [usize; 3] {
        std::array::from_fn(|a| (((p[a] - lo[a]) / radius) as usize).min(dims[a] - 1))
    };
    let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    // Counting sort of particles by cell.
    let ncell = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; ncell + 1];
    let cells: Vec<usize> = x.iter().map(|p| flat(cell_of(p))).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &c) in cells.iter().enumerate() {
        sorted[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let r2 = radius * radius;
    let search = |i: usize| {
            let c = cell_of(&x[i]);
            let mut out = Vec::with_capacity(96);
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dxc in -1i64..=1 {
                        let cc = [c[0] as i64 + dxc, c[1] as i64 + dy, c[2] as i64 + dz];
                        if (0..3).any(|a| cc[a] < 0 || cc[a] >= dims[a] as i64) {
                            continue;
                        }
                        let f = flat([cc[0] as usize, cc[1] as usize, cc[2] as usize]);
                        for &j in &sorted[start[f] as usize..start[f + 1] as usize] {
                            let j_us = j as usize;
                            if j_us == i || body[j_us] != body[i] {
                                continue;
                            }
                            let d2: f64 = (0..3).map(|a| (x[j_us][a] - x[i][a]).powi(2)).sum();
                            if d2 < r2 {
                                out.push(j);
                            }
                        }
                    }
                }
            }
            out.sort_unstable();
            out
    };
    // Blocks of particles searched in parallel and appended in order: the transient lists stay small
    // (the 366k bar has ~28M pairs; one Vec per particle for all of them would double the peak memory).
    let total: usize = (0..n).into_par_iter().map(|i| search(i).len()).sum();
    let mut pairs = Pairs::with_capacity(n, total);
    for block in (0..n).collect::<Vec<_>>().chunks(8192) {
        let lists: Vec<Vec<u32>> = block.par_iter().map(|&i| search(i)).collect();
        for l in lists {
            pairs.push_row(&l);
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force_and_is_symmetric() {
        let mut x = Vec::new();
        for i in 0..7 {
            for j in 0..5 {
                for k in 0..3 {
                    x.push([i as f64 * 0.1 + 0.01 * (j as f64).sin(), j as f64 * 0.1, k as f64 * 0.1]);
                }
            }
        }
        let body: Vec<u32> = (0..x.len()).map(|i| (i >= 60) as u32).collect();
        let r = 0.26;
        let p = build(&x, &body, r);
        for i in 0..x.len() {
            let brute: Vec<u32> = (0..x.len())
                .filter(|&j| j != i && body[i] == body[j] && (0..3).map(|a| (x[i][a] - x[j][a]).powi(2)).sum::<f64>() < r * r)
                .map(|j| j as u32)
                .collect();
            let row: Vec<u32> = p.row(i).map(|(_, j)| j as u32).collect();
            assert_eq!(row, brute);
            for &j in &brute {
                assert!(p.find(j as usize, i).is_some());
            }
        }
        assert!(p.offsets16().is_some(), "small offsets are stored in 16 bits");
    }

    /// The same pairs stored as 16-bit offsets and, once one offset does not fit, as plain indices: every
    /// accessor gives the same answers, and appending shifts the second scene's indices.
    #[test]
    fn both_stores_read_alike() {
        let rows: Vec<Vec<u32>> = vec![vec![1, 2], vec![0, 2], vec![0, 1]];
        let small = Pairs::from_rows(&rows);
        assert!(small.offsets16().is_some());
        let mut far = rows.clone();
        far.push(vec![40_000]);
        far.extend((4..40_000).map(|_| vec![]));
        far.push(vec![3]);
        let big = Pairs::from_rows(&far);
        assert!(big.offsets16().is_none(), "an offset of 39,997 takes the plain store");
        let mut shared = small.clone();
        shared.share_rows(f64::INFINITY);
        assert!(shared.shared().is_some() && shared.fits16());
        assert_eq!(shared, small);
        for (i, r) in rows.iter().enumerate() {
            for p in [&small, &big, &shared] {
                assert_eq!(p.row(i).map(|(_, j)| j as u32).collect::<Vec<_>>(), *r);
                for (k, j) in p.row(i) {
                    assert_eq!(p.neighbour(i, k), j);
                    assert_eq!(p.find(i, j), Some(k));
                    assert_eq!(p.owner(k), i);
                }
                assert_eq!(p.find(i, i), None);
            }
        }
        assert_eq!(big.find(3, 40_000), Some(6));
        assert_eq!(big.find(40_000, 3), Some(7));
        assert_eq!(&*small.plain(), &[1, 2, 0, 2, 0, 1]);
        assert_eq!(&*shared.plain(), &[1, 2, 0, 2, 0, 1]);
        assert_eq!(shared.offsets16(), small.offsets16());
        let mut two = small.clone();
        two.append(&small);
        assert!(two.offsets16().is_some());
        assert_eq!(two.row(4).map(|(_, j)| j).collect::<Vec<_>>(), vec![3, 5]);
        let mut mixed = small.clone();
        mixed.append(&big);
        assert!(mixed.offsets16().is_none());
        assert_eq!(mixed.particles(), 3 + far.len());
        assert_eq!(mixed.row(4).map(|(_, j)| j).collect::<Vec<_>>(), vec![3, 5]);
        assert_eq!(mixed.row(6).map(|(_, j)| j).collect::<Vec<_>>(), vec![40_003]);
        assert_eq!(mixed.row(3 + far.len() - 1).map(|(_, j)| j).collect::<Vec<_>>(), vec![6]);
        // A pushed row unshares; appending to shared rows shares again where that pays.
        let mut pushed = shared.clone();
        pushed.push_row(&[0]);
        assert!(pushed.shared().is_none() && pushed.fits16());
        assert_eq!(pushed.row(3).map(|(_, j)| j).collect::<Vec<_>>(), vec![0]);
        assert_eq!(pushed.row(2).map(|(_, j)| j).collect::<Vec<_>>(), vec![0, 1]);
        let mut far_shared = shared.clone();
        far_shared.append(&big);
        assert_eq!(far_shared, mixed, "shared then plain is the plain append");
    }

    /// Rows that are the same offsets are kept once, the CSR indices unchanged, and only where that pays.
    #[test]
    fn lattice_rows_are_shared() {
        let mut x = Vec::new();
        for i in 0..40 {
            for j in 0..4 {
                for k in 0..4 {
                    x.push([i as f64 * 0.1, j as f64 * 0.1, k as f64 * 0.1]);
                }
            }
        }
        let body = vec![0u32; x.len()];
        let full = build(&x, &body, 0.25);
        let mut p = full.clone();
        p.share_rows(SHARE_AT_MOST);
        let (table, at) = p.shared().expect("a lattice's rows repeat");
        // The end layers (two at each end) and the interior layer, each of 16 positions in its layer.
        let distinct: std::collections::HashSet<&[i16]> = (0..p.particles()).map(|i| &table[at[i] as usize..][..p.range(i).len()]).collect();
        assert_eq!(distinct.len(), 5 * 16);
        assert_eq!(p, full);
        for i in 0..p.particles() {
            assert_eq!(p.range(i), full.range(i));
            for (k, j) in full.row(i) {
                assert_eq!(p.neighbour(i, k), j);
                assert_eq!(p.find(i, j), Some(k));
            }
        }
        // Scattered particles: no two rows alike, nothing shared.
        let scattered: Vec<[f64; 3]> = (0..200).map(|i| [(i as f64 * 0.7).sin(), (i as f64 * 1.3).cos(), (i as f64 * 0.37).sin()]).collect();
        let mut q = build(&scattered, &vec![0; 200], 0.6);
        q.share_rows(SHARE_AT_MOST);
        assert!(q.shared().is_none() && !q.is_empty());
    }
}
