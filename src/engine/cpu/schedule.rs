//! Each reference pair visited once for both of its particles, on a conflict-free parallel schedule.
//!
//! The pair terms of the deformation, force and XSPH sums serve both ends of a pair (SPEC §2: the term of
//! `j` is the term of `i` with the gradient's sign flipped; §3, §4, §12: antisymmetric). So the neighbour
//! loops run over half pairs `(i, j > i)` and add each term to `i` and to `j`. The particles are cut into
//! fixed blocks of consecutive indices; a block writes its own particles and the `j`s of its pairs, a set
//! of index intervals (one in a bar, ordered along its length, and in a ring, which the engine orders by
//! angle, `order.rs`; two for the ring's blocks next to the angle pi, whose neighbours beyond it have the
//! lowest indices). Blocks whose write sets meet get different colours; the colours run one after the other, the blocks of
//! one colour in parallel, each block in index order. Every particle's sum is then added in the same order
//! whatever the number of threads: results are bit-identical across thread counts.

use std::ops::Range;

use rayon::prelude::*;

use crate::scene::Scene;

/// [`HalfPairs::activity`] bit: the term goes to the lower particle `i`.
pub(super) const TO_I: u8 = 1;
/// [`HalfPairs::activity`] bit: the term goes to the upper particle `j`.
pub(super) const TO_J: u8 = 2;

/// Particles per block: small enough for several blocks per colour, large enough that one rayon task
/// amortises its scheduling over ~10^4 pairs.
const BLOCK: usize = 256;

/// The half pairs `(i, j)`, `j > i`, of the scene's reference pairs, with their blocks and colours. Their
/// upper particles are kept as plain indices (the tail of each sorted row of the scene's CSR, which stores
/// them as 16-bit offsets): the neighbour loops walk them as a slice of u32, which the loops' code needs to
/// stay as fast as it was (decoding the offsets in the loops cost 14% on bar-45k, measured). 4 B a half
/// pair: 52 MB at 366k.
pub(super) struct HalfPairs {
    /// CSR over particles into the half pairs.
    offsets: Vec<u32>,
    /// The upper particle `j` of each half pair, by particle (`offsets`) and ascending.
    upper: Vec<u32>,
    /// Per block: its particles and the hull of the indices it writes (`start..reach`; the write set
    /// itself, which colours are built from, is a union of intervals inside it).
    blocks: Vec<(Range<usize>, usize)>,
    /// Block indices per colour, in index order.
    colours: Vec<Vec<u32>>,
}

impl HalfPairs {
    pub(super) fn build(scene: &Scene) -> Self {
        let pairs = &scene.pairs;
        let n = scene.len();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u32);
        let mut upper = Vec::with_capacity(pairs.len() / 2);
        for i in 0..n {
            upper.extend(pairs.row(i).map(|(_, j)| j).filter(|&j| j > i).map(|j| j as u32));
            offsets.push(upper.len() as u32);
        }
        let mut h = HalfPairs { offsets, upper, blocks: Vec::new(), colours: Vec::new() };
        // Blocks start afresh at every body, so that a body of a batched scene (`Scene::batch`) gets the
        // blocks, hence colours and summation order, of its own single scene: bit-identical to its single run.
        let mut blocks = Vec::new();
        let mut writes = Vec::new();
        assert!(scene.bodies.first().is_some_and(|b| b.range.start == 0) && scene.bodies.last().is_some_and(|b| b.range.end == n), "the bodies cover the particles");
        for body in &scene.bodies {
            for start in body.range.clone().step_by(BLOCK) {
                let r = start..(start + BLOCK).min(body.range.end);
                let set = h.write_set(r.clone());
                blocks.push((r, set.last().map_or(start, |w| w.end)));
                writes.push(set);
            }
        }
        // Greedy colouring in block order: a block takes the first colour none of whose blocks writes an
        // index it writes. No pair crosses bodies, so a body's blocks meet no earlier body's writes and get
        // the colours of its single scene (`Scene::batch`: bit-identical to its single run).
        let (mut colours, mut colour_writes): (Vec<Vec<u32>>, Vec<Vec<Range<usize>>>) = (Vec::new(), Vec::new());
        for (b, set) in writes.iter().enumerate() {
            let c = colour_writes.iter().position(|used| !meet(used, set)).unwrap_or_else(|| {
                colours.push(Vec::new());
                colour_writes.push(Vec::new());
                colours.len() - 1
            });
            colours[c].push(b as u32);
            colour_writes[c] = union(&colour_writes[c], set);
        }
        (h.blocks, h.colours) = (blocks, colours);
        h
    }

    /// Number of colours (barriers per neighbour loop).
    #[cfg(test)]
    pub(super) fn colour_count(&self) -> usize {
        self.colours.len()
    }

    /// Per half pair, which ends its term goes to: bit [`TO_I`] where the scene's pair `(i, j)` is active,
    /// bit [`TO_J`] where `(j, i)` is (`active`: the scene's CSR activity bits).
    pub(super) fn activity(&self, scene: &Scene, active: impl Fn(usize) -> bool) -> Vec<u8> {
        let pairs = &scene.pairs;
        let mut out = vec![0u8; self.len()];
        for i in 0..scene.len() {
            let mut h = self.range(i).start;
            for (k, j) in pairs.row(i) {
                if j > i {
                    // Reference pairs are symmetric (one radius search): the mirror exists.
                    let back = pairs.find(j, i).is_some_and(&active);
                    out[h] = (active(k) as u8 * TO_I) | (back as u8 * TO_J);
                    h += 1;
                }
            }
        }
        out
    }

    /// The upper particles of the half pairs of `i` (of `range(i)`, in order).
    #[inline(always)]
    pub(super) fn js(&self, i: usize) -> &[u32] {
        &self.upper[self.range(i)]
    }

    /// Clears in `activity` the end of the scene's pair `(i, j)`, removed by the fracture pass.
    pub(super) fn remove(&self, activity: &mut [u8], i: usize, j: usize) {
        let (lo, hi, bit) = if i < j { (i, j, TO_I) } else { (j, i, TO_J) };
        let r = self.range(lo);
        if let Ok(h) = self.js(lo).binary_search(&(hi as u32)) {
            activity[r.start + h] &= !bit;
        }
    }

    /// The indices the block `r` writes: its particles and the upper ends of their half pairs, as sorted
    /// disjoint intervals.
    fn write_set(&self, r: Range<usize>) -> Vec<Range<usize>> {
        let mut js: Vec<usize> = r.clone().flat_map(|i| self.js(i).iter().map(|&j| j as usize)).collect();
        js.extend(r.start..r.end);
        js.sort_unstable();
        js.dedup();
        let mut out: Vec<Range<usize>> = Vec::new();
        for j in js {
            match out.last_mut() {
                Some(last) if last.end == j => last.end = j + 1,
                _ => out.push(j..j + 1),
            }
        }
        out
    }

    /// The half pairs of particle `i` (indices into the activity and the cached kernels).
    #[inline]
    pub(super) fn range(&self, i: usize) -> Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// Number of half pairs.
    pub(super) fn len(&self) -> usize {
        *self.offsets.last().unwrap() as usize
    }

    /// Runs `body(scatter, particles)` over every block on the coloured schedule; `scatter` hands out the
    /// entries of `acc` that the block may write (its interval).
    pub(super) fn run<A: Send>(&self, acc: &mut [A], body: impl Fn(&mut Scatter<A>, Range<usize>) + Sync) {
        assert_eq!(acc.len() + 1, self.offsets.len(), "one accumulator per particle");
        let base = SharedPtr(acc.as_mut_ptr());
        for colour in &self.colours {
            colour.par_iter().for_each(|&b| {
                let (r, reach) = &self.blocks[b as usize];
                let mut s = Scatter { ptr: base.get(), lo: r.start, hi: *reach, _acc: std::marker::PhantomData };
                body(&mut s, r.clone());
            });
        }
    }
}

/// Whether two sorted lists of disjoint intervals share an index.
fn meet(a: &[Range<usize>], b: &[Range<usize>]) -> bool {
    let (mut x, mut y) = (0, 0);
    while x < a.len() && y < b.len() {
        if a[x].end <= b[y].start {
            x += 1;
        } else if b[y].end <= a[x].start {
            y += 1;
        } else {
            return true;
        }
    }
    false
}

/// The union of two sorted lists of disjoint intervals, sorted, with touching intervals merged.
fn union(a: &[Range<usize>], b: &[Range<usize>]) -> Vec<Range<usize>> {
    let mut all: Vec<Range<usize>> = a.iter().chain(b).cloned().collect();
    all.sort_unstable_by_key(|r| r.start);
    let mut out: Vec<Range<usize>> = Vec::with_capacity(all.len());
    for r in all {
        match out.last_mut() {
            Some(last) if r.start <= last.end => last.end = last.end.max(r.end),
            _ => out.push(r),
        }
    }
    out
}

/// `acc`'s base pointer, shared by the blocks of one colour (their write sets are disjoint).
struct SharedPtr<A>(*mut A);

// SAFETY: the pointer is only dereferenced through `Scatter::at`, by a block's loop body, at the block's
// own particles and the upper ends of its half pairs, i.e. within its write set, which no other block of
// its colour (the only ones running at the same time, `HalfPairs::run`) shares; `A: Send` lets the entries
// move across threads.
unsafe impl<A: Send> Sync for SharedPtr<A> {}

impl<A> SharedPtr<A> {
    fn get(&self) -> *mut A {
        self.0
    }
}

/// A block's write access to the accumulators of its write set (checked against the set's hull).
pub(super) struct Scatter<'a, A> {
    ptr: *mut A,
    lo: usize,
    hi: usize,
    _acc: std::marker::PhantomData<&'a mut [A]>,
}

impl<A> Scatter<'_, A> {
    /// The accumulator of particle `p`, which must be in the block's write set (its particles and the
    /// upper ends of their half pairs); the check here is against the set's hull.
    #[inline(always)]
    pub(super) fn at(&mut self, p: usize) -> &mut A {
        assert!(p >= self.lo && p < self.hi, "particle {p} outside the block's interval {}..{}", self.lo, self.hi);
        // SAFETY: callers pass the block's own particles and the upper ends of its half pairs: its write
        // set, which no other running block writes; `p` is within `acc` (the hull ends at most at the
        // particle count); `&mut self` keeps one borrow at a time.
        unsafe { &mut *self.ptr.add(p) }
    }

    /// Asserts that the block's interval ends at most at `n` and holds every index of `js`: the check
    /// [`Scatter::at`] makes, for a whole row at once, so that the row's indices may be taken by
    /// [`Scatter::at_unchecked`] (and read from arrays of `n` entries). One compare an index, not
    /// short-circuited, so that it vectorises.
    pub(super) fn assert_holds(&self, js: &[u32], n: usize) {
        let (lo, span) = (self.lo, self.hi.saturating_sub(self.lo));
        assert!(self.hi <= n, "the block's interval {lo}..{} beyond the {n} particles", self.hi);
        assert!(js.iter().fold(true, |ok, &j| ok & ((j as usize).wrapping_sub(lo) < span)), "a row's neighbour outside the block's interval {lo}..{}", self.hi);
    }

    /// [`Scatter::at`] without its check, for the indices of a row that [`Scatter::assert_holds`] passed.
    ///
    /// Safety: `p` is one of those indices (and, as for `at`, in the block's write set).
    #[inline(always)]
    pub(super) unsafe fn at_unchecked(&mut self, p: usize) -> &mut A {
        // SAFETY: `p` is inside the block's interval (`assert_holds`), which ends within `acc`; see `at`.
        unsafe { &mut *self.ptr.add(p) }
    }
}

#[cfg(test)]
mod tests {
    use super::{meet, union, HalfPairs};

    /// No two blocks of one colour write a common index, checked on the exact write sets of the scene in
    /// the cpu engine's order.
    fn check(case: &str, sets: &[&str]) -> HalfPairs {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let scene = crate::config::Config::shipped(case, &sets).unwrap().build_scene();
        let scene = super::super::order::Order::of(&scene).map_or(scene, |(_, s)| s);
        let h = HalfPairs::build(&scene);
        assert_eq!(h.len() * 2, scene.pairs.len());
        for (c, colour) in h.colours.iter().enumerate() {
            let mut used = Vec::new();
            for &b in colour {
                let set = h.write_set(h.blocks[b as usize].0.clone());
                assert!(!meet(&used, &set), "{case}: block {b} of colour {c} writes an index another block of it writes");
                used = union(&used, &set);
            }
        }
        println!("{case}: {} blocks in {} colours", h.blocks.len(), h.colour_count());
        h
    }

    #[test]
    fn blocks_of_one_colour_never_write_the_same_particle() {
        let bar = check("bar-5k", &[]);
        assert_eq!(bar.colour_count(), 2, "a bar's blocks interleave in two colours");
        // The ring in the engine's order (by angle): its blocks next to the angle pi also write the lowest
        // indices, so a few colours more than a bar's.
        let ring = check("7kv", &[]);
        assert!(ring.colour_count() <= 4, "the ring's blocks should share a few colours: {}", ring.colour_count());
    }

    #[test]
    fn interval_sets() {
        assert!(!meet(&[0..2, 5..7], &[2..5, 7..9]));
        assert!(meet(&[0..2, 5..7], &[6..7, 8..9]));
        assert_eq!(union(&[0..2, 5..7], &[2..3, 9..10]), [0..3, 5..7, 9..10]);
    }
}
