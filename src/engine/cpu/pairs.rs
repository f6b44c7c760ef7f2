//! How the cpu engine visits a particle's active pairs: the reference topology, the pair kernels cached
//! once (total Lagrangian), and the row-wise on-the-fly kernel where they do not fit.

use nalgebra::Vector3;

use super::v3;
use crate::physics::kernel::Spline;
use crate::scene::Scene;

/// The reference data every neighbour loop reads: positions, pairs, their activity, the spline, and the
/// kernel values per pair where they were cached.
pub(super) struct Topology<'a> {
    pub(super) scene: &'a Scene,
    pub(super) active: &'a [u32],
    pub(super) spline: Spline,
    pub(super) cache: &'a Option<PairKernels>,
}

/// `Wt_ij` and `gradWt_ij` of every CSR pair. They depend on reference positions only (total Lagrangian),
/// so they are computed once; kept only while they fit [`PAIR_CACHE_BYTES`] (the 366k bar's 26M pairs
/// would need 0.8 GB: there the kernel is evaluated on the fly, with the same function).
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
        e.cache = PairKernels::build_within(&e.scene, e.spline, bytes);
        e
    }

    /// Whether the pair kernels are cached (else evaluated on the fly).
    pub fn pair_kernels_cached(&self) -> bool {
        self.cache.is_some()
    }
}

impl PairKernels {
    pub(super) fn build(scene: &Scene, spline: Spline) -> Option<Self> {
        Self::build_within(scene, spline, PAIR_CACHE_BYTES)
    }

    fn build_within(scene: &Scene, spline: Spline, bytes: usize) -> Option<Self> {
        let x0 = |i: usize| v3(&scene.x0[i]);
        let n = scene.pairs.len();
        if n * (8 + 24) > bytes {
            return None;
        }
        let mut w = vec![0.0; n];
        let mut g = vec![Vector3::zeros(); n];
        let mut d = Vec::new();
        for i in 0..scene.len() {
            let r = scene.pairs.range(i);
            d.clear();
            d.extend(scene.pairs.neighbours[r.clone()].iter().map(|&j| x0(i) - x0(j as usize)));
            spline.rows(&d, &mut w[r.clone()], &mut g[r]);
        }
        Some(PairKernels { w, g })
    }
}

impl Topology<'_> {
    /// Reference position `X_i`.
    #[inline]
    pub(super) fn x(&self, i: usize) -> Vector3<f64> {
        v3(&self.scene.x0[i])
    }

    /// The active neighbours `j` of `i` with `(j, Wt_ij, gradWt_ij)`. `rows` is scratch space for the
    /// on-the-fly kernel (evaluating a whole row at once lets the arithmetic vectorise). An iterator, not a
    /// callback, so that each pass's loop body and accumulators stay in one function (and in registers).
    #[inline(always)]
    pub(super) fn pairs<'s>(&'s self, i: usize, rows: &'s mut Rows) -> PairIter<'s> {
        let nb = &self.scene.pairs.neighbours;
        let range = self.scene.pairs.range(i);
        if let Some(c) = self.cache {
            return PairIter::Cached { k: range.start, end: range.end, active: self.active, nb, c };
        }
        rows.j.clear();
        rows.d.clear();
        let xi = self.x(i);
        for k in range {
            if self.active[k >> 5] >> (k & 31) & 1 == 1 {
                rows.j.push(nb[k]);
                rows.d.push(xi - self.x(nb[k] as usize));
            }
        }
        let n = rows.j.len();
        rows.w.resize(n, 0.0);
        rows.g.resize(n, Vector3::zeros());
        self.spline.rows(&rows.d, &mut rows.w, &mut rows.g);
        PairIter::Rows { rows, k: 0 }
    }
}

pub(super) enum PairIter<'a> {
    Cached { k: usize, end: usize, active: &'a [u32], nb: &'a [u32], c: &'a PairKernels },
    Rows { rows: &'a Rows, k: usize },
}

impl Iterator for PairIter<'_> {
    type Item = (usize, f64, Vector3<f64>);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            PairIter::Cached { k, end, active, nb, c } => {
                while *k < *end {
                    let kk = *k;
                    *k += 1;
                    if active[kk >> 5] >> (kk & 31) & 1 == 1 {
                        return Some((nb[kk] as usize, c.w[kk], c.g[kk]));
                    }
                }
                None
            }
            PairIter::Rows { rows, k } => {
                let kk = *k;
                if kk >= rows.j.len() {
                    return None;
                }
                *k += 1;
                Some((rows.j[kk] as usize, rows.w[kk], rows.g[kk]))
            }
        }
    }
}

/// One particle's active neighbours with their kernel values, reused across particles by each rayon task
/// (evaluating a whole row at once lets the kernel arithmetic vectorise).
#[derive(Default)]
pub(super) struct Rows {
    j: Vec<u32>,
    d: Vec<Vector3<f64>>,
    w: Vec<f64>,
    g: Vec<Vector3<f64>>,
}

