//! How the cpu engine visits the active pairs: half pairs (each pair once, for both particles) with the
//! pair kernels cached once (total Lagrangian), or evaluated on the fly row by row where they do not fit.

use nalgebra::Vector3;

use super::schedule::{HalfPairs, Scatter, TO_I, TO_J};
use super::v3;
use crate::physics::kernel::Spline;
use crate::scene::Scene;

/// The reference data every neighbour loop reads: positions, half pairs, their activity, the spline, and
/// the kernel values per half pair where they were cached.
pub(super) struct Topology<'a> {
    pub(super) scene: &'a Scene,
    pub(super) half: &'a HalfPairs,
    pub(super) active: &'a [u32],
    /// Per half pair: [`TO_I`], [`TO_J`] from `active`.
    pub(super) half_active: &'a [u8],
    pub(super) spline: Spline,
    pub(super) cache: &'a Option<PairKernels>,
}

/// `Wt_ij` and `gradWt_ij` (for `X_i - X_j`) of every half pair `(i, j > i)`; the pair `(j, i)` has the
/// same value and the gradient negated, exactly. They depend on reference positions only (total
/// Lagrangian), so they are computed once; kept only while they fit [`PAIR_CACHE_BYTES`] (the 366k bar's
/// 13M half pairs would need 0.42 GB: there the kernel is evaluated on the fly, with the same function).
pub(super) struct PairKernels {
    w: Vec<f64>,
    g: Vec<Vector3<f64>>,
}

/// Memory the cpu engine may spend on cached pair kernels.
pub const PAIR_CACHE_BYTES: usize = 256 << 20;

impl super::CpuEngine {
    /// As [`CpuEngine::new`](super::CpuEngine::new), with the pair kernels cached only while they fit
    /// `bytes` instead of [`PAIR_CACHE_BYTES`] (0: always on the fly, as the largest scenes run).
    pub fn with_pair_cache_bytes(scene: std::sync::Arc<Scene>, bytes: usize) -> Self {
        let mut e = Self::new(scene);
        e.cache = PairKernels::build_within(&e.scene, &e.half, e.spline, bytes);
        e
    }

    /// Whether the pair kernels are cached (else evaluated on the fly).
    pub fn pair_kernels_cached(&self) -> bool {
        self.cache.is_some()
    }
}

impl PairKernels {
    pub(super) fn build(scene: &Scene, half: &HalfPairs, spline: Spline) -> Option<Self> {
        Self::build_within(scene, half, spline, PAIR_CACHE_BYTES)
    }

    fn build_within(scene: &Scene, half: &HalfPairs, spline: Spline, bytes: usize) -> Option<Self> {
        let n = half.len();
        if n * (8 + 24) > bytes {
            return None;
        }
        let mut w = vec![0.0; n];
        let mut g = vec![Vector3::zeros(); n];
        let mut d = Vec::new();
        for i in 0..scene.len() {
            let r = half.range(i);
            d.clear();
            d.extend(half.js(i).iter().map(|&j| v3(&scene.x0[i]) - v3(&scene.x0[j as usize])));
            spline.rows(&d, &mut w[r.clone()], &mut g[r]);
        }
        Some(PairKernels { w, g })
    }
}

/// One half pair `(i, j > i)` as the loops see it: whether its term goes to `i` and to `j` (the activity
/// of `(i, j)` and `(j, i)`), `Wt_ij` and `gradWt_ij`.
#[derive(Clone, Copy)]
pub(super) struct HalfPair {
    pub(super) j: usize,
    pub(super) to_i: bool,
    pub(super) to_j: bool,
    pub(super) w: f64,
    pub(super) g: Vector3<f64>,
}

impl Topology<'_> {
    /// Reference position `X_i`.
    #[inline]
    pub(super) fn x(&self, i: usize) -> Vector3<f64> {
        v3(&self.scene.x0[i])
    }

    #[inline(always)]
    fn is_active(&self, k: usize) -> bool {
        self.active[k >> 5] >> (k & 31) & 1 == 1
    }

    /// The half pairs of `i` with an active end, with their kernels: [`Topology::row_slices`] one pair at a
    /// time. `rows` is scratch space for the on-the-fly kernel. An iterator, not a callback, so that each
    /// pass's loop body and accumulators stay in one function (and in registers).
    #[inline(always)]
    pub(super) fn half_pairs<'s>(&'s self, i: usize, rows: &'s mut Rows) -> impl Iterator<Item = HalfPair> + 's {
        let row = self.row_slices(i, rows);
        // Zipped slices: no bounds check per pair.
        row.j.iter().zip(row.a).zip(row.w).zip(row.g).filter(|(((_, &a), _), _)| a != 0).map(|(((&j, &a), &w), &g)| HalfPair {
            j: j as usize,
            to_i: a & TO_I != 0,
            to_j: a & TO_J != 0,
            w,
            g,
        })
    }

    /// The half pairs of `i` as parallel slices (upper particle, activity, `Wt`, `gradWt`): the cached row
    /// as it is stored (pairs inactive both ways included, with activity 0), or the row's pairs with an
    /// active end evaluated on the fly into `rows`.
    #[inline(always)]
    pub(super) fn row_slices<'s>(&'s self, i: usize, rows: &'s mut Rows) -> RowSlices<'s> {
        let range = self.half.range(i);
        match self.cache {
            Some(c) => RowSlices { j: self.half.js(i), a: &self.half_active[range.clone()], w: &c.w[range.clone()], g: &c.g[range] },
            None => {
                self.fill(i, rows);
                RowSlices { j: &rows.j, a: &rows.a, w: &rows.w, g: &rows.g }
            }
        }
    }

    /// `rows`: the half pairs of `i` with an active end, their kernels evaluated on the fly (a whole row at
    /// once lets the kernel arithmetic vectorise).
    #[inline(always)]
    fn fill(&self, i: usize, rows: &mut Rows) {
        rows.j.clear();
        rows.a.clear();
        rows.d.clear();
        let xi = self.x(i);
        for (k, &j) in self.half.range(i).zip(self.half.js(i)) {
            let a = self.half_active[k];
            if a != 0 {
                rows.j.push(j);
                rows.a.push(a);
                rows.d.push(xi - self.x(j as usize));
            }
        }
        let n = rows.j.len();
        rows.w.resize(n, 0.0);
        rows.g.resize(n, Vector3::zeros());
        self.spline.rows(&rows.d, &mut rows.w, &mut rows.g);
    }

    /// The active neighbours `j` of `i` (its full row) with `(j, Wt_ij, gradWt_ij)`, evaluated on the fly
    /// on both paths (the fracture pass needs a few particles' rows only).
    pub(super) fn full_row(&self, i: usize) -> Vec<(usize, f64, Vector3<f64>)> {
        let pairs = &self.scene.pairs;
        let js: Vec<usize> = pairs.row(i).filter(|&(k, _)| self.is_active(k)).map(|(_, j)| j).collect();
        let d: Vec<Vector3<f64>> = js.iter().map(|&j| self.x(i) - self.x(j)).collect();
        let (mut w, mut g) = (vec![0.0; d.len()], vec![Vector3::zeros(); d.len()]);
        self.spline.rows(&d, &mut w, &mut g);
        js.into_iter().zip(w).zip(g).map(|((j, w), g)| (j, w, g)).collect()
    }
}

/// A row's half pairs as parallel slices ([`Topology::row_slices`]): the upper particle `j`, the activity
/// (`TO_I | TO_J` bits), `Wt_ij` and `gradWt_ij`.
pub(super) struct RowSlices<'s> {
    pub(super) j: &'s [u32],
    pub(super) a: &'s [u8],
    pub(super) w: &'s [f64],
    pub(super) g: &'s [Vector3<f64>],
}

impl RowSlices<'_> {
    /// Asserts what the AVX2 rows' unchecked reads and writes (`passes/rows.rs`) rely on: one entry a pair in each
    /// slice, and every neighbour inside the interval the block `acc` writes, which lies below `n`, the
    /// number of particles ([`Scatter::assert_holds`]).
    pub(super) fn assert_within<A>(&self, acc: &Scatter<A>, n: usize) {
        let len = self.j.len();
        assert!(self.a.len() == len && self.w.len() == len && self.g.len() == len, "a row's slices: one entry a pair");
        acc.assert_holds(self.j, n);
    }
}

/// One particle's half pairs with their kernel values, reused across particles by each block (evaluating
/// a whole row at once lets the kernel arithmetic vectorise).
#[derive(Default)]
pub(super) struct Rows {
    j: Vec<u32>,
    a: Vec<u8>,
    d: Vec<Vector3<f64>>,
    w: Vec<f64>,
    g: Vec<Vector3<f64>>,
}
