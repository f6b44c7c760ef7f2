//! Each reference pair visited once for both of its particles, on a conflict-free parallel schedule.
//!
//! The pair terms of the deformation, force and XSPH sums serve both ends of a pair (SPEC §2: the term of
//! `j` is the term of `i` with the gradient's sign flipped; §3, §4, §12: antisymmetric). So the neighbour
//! loops run over half pairs `(i, j > i)` and add each term to `i` and to `j`. The particles are cut into
//! fixed blocks of consecutive indices; a block writes its own particles and the `j`s of its pairs, an
//! index interval. Blocks whose intervals overlap get different colours; the colours run one after the
//! other, the blocks of one colour in parallel, each block in index order. Every particle's sum is then
//! added in the same order whatever the number of threads: results are bit-identical across thread counts.

use std::ops::Range;

use rayon::prelude::*;

use crate::scene::{Pairs, Scene};

/// [`HalfPairs::activity`] bit: the term goes to the lower particle `i`.
pub(super) const TO_I: u8 = 1;
/// [`HalfPairs::activity`] bit: the term goes to the upper particle `j`.
pub(super) const TO_J: u8 = 2;

/// Particles per block: small enough for several blocks per colour, large enough that one rayon task
/// amortises its scheduling over ~10^4 pairs.
const BLOCK: usize = 256;

/// The half pairs `(i, j)`, `j > i`, of the scene's reference pairs, with their blocks and colours. The
/// upper particles are not stored again: a row of the scene's CSR is sorted, so the `j > i` of `i` are its
/// tail, from `first[i]` on ([`HalfPairs::js`]).
pub(super) struct HalfPairs {
    /// CSR over particles into the half pairs.
    offsets: Vec<u32>,
    /// Per particle: the index in the scene's CSR of its first neighbour above it.
    first: Vec<u32>,
    /// Per block: its particles and the end of the interval it writes (`start..reach`).
    blocks: Vec<(Range<usize>, usize)>,
    /// Block indices per colour, in index order.
    colours: Vec<Vec<u32>>,
}

impl HalfPairs {
    pub(super) fn build(scene: &Scene) -> Self {
        let pairs = &scene.pairs;
        let n = scene.len();
        let (mut offsets, mut first) = (Vec::with_capacity(n + 1), Vec::with_capacity(n));
        offsets.push(0u32);
        for i in 0..n {
            let r = pairs.range(i);
            let below = pairs.neighbours[r.clone()].partition_point(|&nb| nb as usize <= i);
            first.push((r.start + below) as u32);
            offsets.push(offsets[i] + (r.len() - below) as u32);
        }
        // Blocks start afresh at every body, so that a body of a batched scene (`Scene::batch`) gets the
        // blocks, hence colours and summation order, of its own single scene: bit-identical to its single run.
        let mut blocks = Vec::new();
        assert!(scene.bodies.first().is_some_and(|b| b.range.start == 0) && scene.bodies.last().is_some_and(|b| b.range.end == n), "the bodies cover the particles");
        for body in &scene.bodies {
            for start in body.range.clone().step_by(BLOCK) {
                let r = start..(start + BLOCK).min(body.range.end);
                // A row's tail ends at its largest neighbour.
                let reach = r.clone().filter_map(|i| pairs.neighbours[first[i] as usize..pairs.offsets[i + 1] as usize].last()).map(|&x| x as usize + 1).max().unwrap_or(0).max(r.end);
                blocks.push((r, reach));
            }
        }
        // Greedy colouring in block order: intervals start at their block's start, so an earlier block
        // overlaps this one exactly when its reach passes this start. No pair crosses bodies, so every colour
        // is free at a body's first block and a body's colours are those of its single scene.
        let (mut colours, mut colour_reach): (Vec<Vec<u32>>, Vec<usize>) = (Vec::new(), Vec::new());
        for (b, (r, reach)) in blocks.iter().enumerate() {
            let c = colour_reach.iter().position(|&end| end <= r.start).unwrap_or_else(|| {
                colours.push(Vec::new());
                colour_reach.push(0);
                colours.len() - 1
            });
            colours[c].push(b as u32);
            colour_reach[c] = *reach;
        }
        HalfPairs { offsets, first, blocks, colours }
    }

    /// Per half pair, which ends its term goes to: bit [`TO_I`] where the scene's pair `(i, j)` is active,
    /// bit [`TO_J`] where `(j, i)` is (`active`: the scene's CSR activity bits).
    pub(super) fn activity(&self, scene: &Scene, active: impl Fn(usize) -> bool) -> Vec<u8> {
        let pairs = &scene.pairs;
        let mut out = vec![0u8; self.len()];
        for i in 0..scene.len() {
            let mut h = self.range(i).start;
            for k in pairs.range(i) {
                let j = pairs.neighbours[k];
                if j as usize > i {
                    // Reference pairs are symmetric (one radius search): the mirror exists.
                    let back = pairs.find(j as usize, i as u32).is_some_and(&active);
                    out[h] = (active(k) as u8 * TO_I) | (back as u8 * TO_J);
                    h += 1;
                }
            }
        }
        out
    }

    /// The upper particles of the half pairs of `i` (of `range(i)`, in order): the tail of its row in `pairs`,
    /// the scene's CSR these half pairs were built from.
    #[inline(always)]
    pub(super) fn js<'a>(&self, pairs: &'a Pairs, i: usize) -> &'a [u32] {
        &pairs.neighbours[self.first[i] as usize..pairs.offsets[i + 1] as usize]
    }

    /// Clears in `activity` the end of the scene's pair `(i, j)`, removed by the fracture pass.
    pub(super) fn remove(&self, pairs: &Pairs, activity: &mut [u8], i: usize, j: usize) {
        let (lo, hi, bit) = if i < j { (i, j, TO_I) } else { (j, i, TO_J) };
        let r = self.range(lo);
        if let Ok(h) = self.js(pairs, lo).binary_search(&(hi as u32)) {
            activity[r.start + h] &= !bit;
        }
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

/// `acc`'s base pointer, shared by the blocks of one colour (their intervals are disjoint).
struct SharedPtr<A>(*mut A);

// SAFETY: the pointer is only dereferenced through `Scatter::at`, within intervals that no two
// concurrently running blocks share (`HalfPairs::run`); `A: Send` lets the entries move across threads.
unsafe impl<A: Send> Sync for SharedPtr<A> {}

impl<A> SharedPtr<A> {
    fn get(&self) -> *mut A {
        self.0
    }
}

/// A block's write access to the accumulators of its interval.
pub(super) struct Scatter<'a, A> {
    ptr: *mut A,
    lo: usize,
    hi: usize,
    _acc: std::marker::PhantomData<&'a mut [A]>,
}

impl<A> Scatter<'_, A> {
    /// The accumulator of particle `p`, which must lie in the block's interval.
    #[inline(always)]
    pub(super) fn at(&mut self, p: usize) -> &mut A {
        assert!(p >= self.lo && p < self.hi, "particle {p} outside the block's interval {}..{}", self.lo, self.hi);
        // SAFETY: `p` is inside this block's interval, which no other running block writes, and within
        // `acc` (the interval ends at most at the particle count); `&mut self` keeps one borrow at a time.
        unsafe { &mut *self.ptr.add(p) }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn colours_never_share_an_interval() {
        let cfg = crate::config::Config::shipped("bar-5k", &[]).unwrap();
        let scene = cfg.build_scene();
        let h = super::HalfPairs::build(&scene);
        assert_eq!(h.len() * 2, scene.pairs.len());
        for colour in &h.colours {
            for w in colour.windows(2) {
                let (a, b) = (&h.blocks[w[0] as usize], &h.blocks[w[1] as usize]);
                assert!(a.1 <= b.0.start, "blocks {} and {} of one colour overlap", w[0], w[1]);
            }
        }
        assert!(h.colours.len() < h.blocks.len(), "the bar's blocks should share colours");
    }
}
