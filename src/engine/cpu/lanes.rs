//! Four half pairs at a time: the stabilisation forces of the force loop (SPEC §12: the hourglass force,
//! ~60 operations a pair, and the viscosity, two square roots, two divisions and a branch a pair) on
//! lanes of `[f64; 4]`, which the compiler turns into vector instructions (one AVX2 register a lane set
//! where the CPU has it, [`run_block`]). The loops' lighter terms (the internal force, the deformation and
//! XSPH sums) stay one pair at a time: in lanes they gained nothing (measured), their gathers costing what
//! the wider arithmetic saved. The deformation sums run through [`run_block`] too, one pair at a time in a
//! layout of runs of six (`passes.rs`, `Cols`) that AVX2 forms a register at a time, with fused
//! multiply-adds (which cut that pass's time by a fifth: its arithmetic counts). Every lane's
//! arithmetic is the scalar code's, operation for operation and in the same order (nalgebra's: `m * v` row
//! by row as `(m0 v0 + m1 v1) + m2 v2`, `a.dot(b)` as `(a0 b0 + a1 b1) + a2 b2`), so results are
//! bit-identical to computing one pair at a time (tests below).
//!
//! With the hourglass term alone (the shipped numerics) on a CPU with AVX2, the force loop forms it one
//! pair at a time instead ([`avx`]: a pair's 3-vectors in one AVX2 register each), where the lanes spend
//! most of their instructions moving each neighbour's 15 numbers (`x0`, `u`, `H`) into four lanes and
//! checking their indices: the loop is ~110 instructions a pair for the internal and hourglass forces
//! together (`objdump`; ~127 a pair over the whole pass, rows' setup included, by callgrind), where the
//! lanes took ~140 for the hourglass force and the scalar loop ~60 for the internal one (`perf annotate` of
//! the 7kv ring, 2026-12-21). Its operations are the lanes', in the same order. The XSPH loop with equal
//! masses takes its rows the same way (`passes/rows.rs`, ~33 instructions a pair by `objdump`).

use std::ops::{Add, Div, Mul, Neg, Range, Sub};
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Matrix3, Vector3};

use super::schedule::Scatter;

/// Half pairs per batch.
pub(super) const LANES: usize = 4;

/// One `f64` per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct L(pub(super) [f64; LANES]);

/// A 3-vector per lane.
pub(super) type V = [L; 3];
/// A 3x3 matrix per lane, column-major as nalgebra's: `m[c][r]` is row `r` of column `c`.
pub(super) type M = [[L; 3]; 3];

impl L {
    #[inline(always)]
    pub(super) fn splat(x: f64) -> L {
        L([x; LANES])
    }

    /// `f(k)` in lane `k`.
    #[inline(always)]
    pub(super) fn from_fn(f: impl Fn(usize) -> f64) -> L {
        let mut r = [0.0; LANES];
        for (k, x) in r.iter_mut().enumerate() {
            *x = f(k);
        }
        L(r)
    }

    /// `f(js[k])` in lane `k`.
    #[inline(always)]
    pub(super) fn gather(js: &[usize; LANES], f: impl Fn(usize) -> f64) -> L {
        L::from_fn(|k| f(js[k]))
    }

    #[inline(always)]
    fn zip(self, o: L, f: impl Fn(f64, f64) -> f64) -> L {
        L::from_fn(|k| f(self.0[k], o.0[k]))
    }

    /// `sqrt` lane by lane (correctly rounded, as `f64::sqrt`).
    #[inline(always)]
    pub(super) fn sqrt(self) -> L {
        L::from_fn(|k| self.0[k].sqrt())
    }

    /// Lane `k` of `self` where `keep(k)`, else `+0.0`.
    #[inline(always)]
    pub(super) fn keep_where(self, keep: impl Fn(usize) -> bool) -> L {
        L::from_fn(|k| if keep(k) { self.0[k] } else { 0.0 })
    }
}

impl Add for L {
    type Output = L;
    #[inline(always)]
    fn add(self, o: L) -> L {
        self.zip(o, |a, b| a + b)
    }
}

impl Sub for L {
    type Output = L;
    #[inline(always)]
    fn sub(self, o: L) -> L {
        self.zip(o, |a, b| a - b)
    }
}

impl Mul for L {
    type Output = L;
    #[inline(always)]
    fn mul(self, o: L) -> L {
        self.zip(o, |a, b| a * b)
    }
}

impl Div for L {
    type Output = L;
    #[inline(always)]
    fn div(self, o: L) -> L {
        self.zip(o, |a, b| a / b)
    }
}

impl Neg for L {
    type Output = L;
    #[inline(always)]
    fn neg(self) -> L {
        let mut r = self.0;
        for x in &mut r {
            *x = -*x;
        }
        L(r)
    }
}

/// The vectors `a[j]` of the lanes' indices.
#[inline(always)]
pub(super) fn vectors(a: &[Vector3<f64>], js: &[usize; LANES]) -> V {
    [L::gather(js, |j| a[j].x), L::gather(js, |j| a[j].y), L::gather(js, |j| a[j].z)]
}

/// The matrices `a[j]` of the lanes' indices.
#[inline(always)]
pub(super) fn matrices(a: &[Matrix3<f64>], js: &[usize; LANES]) -> M {
    let col = |c: usize| [L::gather(js, |j| a[j][(0, c)]), L::gather(js, |j| a[j][(1, c)]), L::gather(js, |j| a[j][(2, c)])];
    [col(0), col(1), col(2)]
}

/// One vector in every lane.
#[inline(always)]
pub(super) fn splat_v(a: &Vector3<f64>) -> V {
    [L::splat(a.x), L::splat(a.y), L::splat(a.z)]
}

/// One matrix in every lane.
#[inline(always)]
pub(super) fn splat_m(a: &Matrix3<f64>) -> M {
    let col = |c: usize| [L::splat(a[(0, c)]), L::splat(a[(1, c)]), L::splat(a[(2, c)])];
    [col(0), col(1), col(2)]
}

#[inline(always)]
pub(super) fn add_v(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub(super) fn sub_v(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
pub(super) fn scale_v(a: V, s: L) -> V {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
pub(super) fn add_m(a: M, b: M) -> M {
    [add_v(a[0], b[0]), add_v(a[1], b[1]), add_v(a[2], b[2])]
}

/// `m * v`, as nalgebra forms it: row `r` is `(m[r,0] v0 + m[r,1] v1) + m[r,2] v2`.
#[inline(always)]
pub(super) fn mat_vec(m: &M, v: &V) -> V {
    let row = |r: usize| m[0][r] * v[0] + m[1][r] * v[1] + m[2][r] * v[2];
    [row(0), row(1), row(2)]
}

/// `a.dot(b)`, as nalgebra forms it for 3-vectors: `(a0 b0 + a1 b1) + a2 b2`.
#[inline(always)]
pub(super) fn dot(a: &V, b: &V) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `-a`.
#[inline(always)]
pub(super) fn neg_v(a: V) -> V {
    [-a[0], -a[1], -a[2]]
}

/// `a.norm_squared()`, as nalgebra forms it (`0 + a.dot(a)`).
#[inline(always)]
pub(super) fn norm_squared(a: &V) -> L {
    L::splat(0.0) + dot(a, a)
}

/// Lane `k` of a lane vector.
#[inline(always)]
pub(super) fn lane(a: &V, k: usize) -> Vector3<f64> {
    Vector3::new(a[0].0[k], a[1].0[k], a[2].0[k])
}

/// One pair's 3-vectors and 3x3 matrices in AVX2 registers: a vector in lanes 0-2 (x, y, z) of one
/// register, lane 3 unused; a matrix as its three columns. The same IEEE operations in nalgebra's order.
/// Safety (all): the CPU has AVX2; every pointer is valid for the reads (and writes) named.
#[cfg(target_arch = "x86_64")]
pub(super) mod avx {
    use std::arch::x86_64::*;

    /// The three `f64` at `p` into lanes 0-2, lane 3 zero; reads nothing beyond them.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) unsafe fn load3(p: *const f64) -> __m256d {
        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(p)), _mm_load_sd(p.add(2)))
    }

    /// Lanes 0-2 of `a` to the three `f64` at `p`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) unsafe fn store3(p: *mut f64, a: __m256d) {
        _mm_storeu_pd(p, _mm256_castpd256_pd128(a));
        _mm_store_sd(p.add(2), _mm256_extractf128_pd::<1>(a));
    }

    /// `(a0 + a1) + a2`: nalgebra's `dot` of 3-vectors from their products `a`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) fn sum3(a: __m256d) -> f64 {
        let lo = _mm256_castpd256_pd128(a);
        _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(lo, _mm_unpackhi_pd(lo, lo)), _mm256_extractf128_pd::<1>(a)))
    }

    /// The columns of the column-major 3x3 matrix at `a` (nine `f64`).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) unsafe fn load_columns(a: *const f64) -> [__m256d; 3] {
        [load3(a), load3(a.add(3)), load3(a.add(6))]
    }

    /// The columns of `A + B`, with `a` the columns of `A` and `b` the column-major 3x3 matrix `B` (nine
    /// `f64`; its last column is read from element 5 on, so that nothing past it is read).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) unsafe fn add_columns(a: &[__m256d; 3], b: *const f64) -> [__m256d; 3] {
        let last = _mm256_permute4x64_pd::<0b11_11_10_01>(_mm256_loadu_pd(b.add(5)));
        [_mm256_add_pd(a[0], _mm256_loadu_pd(b)), _mm256_add_pd(a[1], _mm256_loadu_pd(b.add(3))), _mm256_add_pd(a[2], last)]
    }

    /// `m * v` as nalgebra forms it: row `r` is `(m[r,0] v0 + m[r,1] v1) + m[r,2] v2`, here a column at a
    /// time.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) fn mat_vec(m: &[__m256d; 3], v: __m256d) -> __m256d {
        columns_times(m, [_mm256_permute4x64_pd::<0b00_00_00_00>(v), _mm256_permute4x64_pd::<0b01_01_01_01>(v), _mm256_permute4x64_pd::<0b10_10_10_10>(v)])
    }

    /// [`mat_vec`] of the 3-vector at `v` (three `f64`), its elements broadcast from memory: the same
    /// operations, without loading the vector and spreading it across lanes.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(in super::super) unsafe fn mat_vec_at(m: &[__m256d; 3], v: *const f64) -> __m256d {
        columns_times(m, [_mm256_broadcast_sd(&*v), _mm256_broadcast_sd(&*v.add(1)), _mm256_broadcast_sd(&*v.add(2))])
    }

    /// `(m0 v0 + m1 v1) + m2 v2` over the columns `m` and the vector's elements `v`, each in every lane:
    /// the one order of [`mat_vec`] and [`mat_vec_at`].
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn columns_times(m: &[__m256d; 3], [v0, v1, v2]: [__m256d; 3]) -> __m256d {
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(m[0], v0), _mm256_mul_pd(m[1], v1)), _mm256_mul_pd(m[2], v2))
    }
}

/// A neighbour loop's work on one block of the schedule ([`HalfPairs::run`](super::schedule::HalfPairs::run)),
/// run by [`run_block`]. Implementations mark `block` `#[inline(always)]`, so that it is compiled into
/// each of `run_block`'s variants.
pub(super) trait BlockLoop {
    type Acc;
    fn block(&self, acc: &mut Scatter<Self::Acc>, block: Range<usize>);
}

/// Whether [`run_block`] keeps to the baseline variant where the CPU has AVX2 too
/// ([`use_baseline_simd`](super::use_baseline_simd)).
pub(super) static BASELINE: AtomicBool = AtomicBool::new(false);

/// Whether the loops take their AVX2 and FMA code: the CPU has both and [`BASELINE`] is not set.
#[inline]
pub(super) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return !BASELINE.load(Ordering::Relaxed) && std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Runs `l.block` compiled for AVX2 and FMA where the CPU has both (four lanes a register; x86-64's
/// baseline, SSE2, has two), else as compiled for the baseline. The same IEEE operations run either way, so
/// results do not depend on which variant runs: the compiler fuses no multiply and add by itself (Rust does
/// not contract), and where the code asks for one, `f64::mul_add` (the deformation sums, `passes.rs`), it
/// is rounded once in both variants (the FMA instruction here, libm's `fma` in the baseline).
pub(super) fn run_block<T: BlockLoop>(l: &T, acc: &mut Scatter<T::Acc>, block: Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn avx2_block<T: BlockLoop>(l: &T, acc: &mut Scatter<T::Acc>, block: Range<usize>) {
            l.block(acc, block)
        }
        // SAFETY: the CPU has AVX2 (checked at run time).
        return unsafe { avx2_block(l, acc, block) };
    }
    l.block(acc, block)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((*seed % 7) as i32 - 3)
    }

    /// Lane arithmetic against nalgebra's, bit for bit, on random values of mixed magnitudes.
    #[test]
    fn lanes_match_nalgebra_bit_for_bit() {
        let mut seed = 7;
        for _ in 0..1000 {
            let ms: Vec<Matrix3<f64>> = (0..LANES).map(|_| Matrix3::from_fn(|_, _| lcg(&mut seed))).collect();
            let vs: Vec<Vector3<f64>> = (0..LANES).map(|_| Vector3::from_fn(|_, _| lcg(&mut seed))).collect();
            let ws: Vec<Vector3<f64>> = (0..LANES).map(|_| Vector3::from_fn(|_, _| lcg(&mut seed))).collect();
            let js = [0, 1, 2, 3];
            let (m, v, w) = (matrices(&ms, &js), vectors(&vs, &js), vectors(&ws, &js));
            let (mv, d, n, s) = (mat_vec(&m, &v), dot(&v, &w), norm_squared(&v), add_m(m, m));
            for k in 0..LANES {
                let bits = |a: Vector3<f64>| a.map(f64::to_bits);
                assert_eq!(bits(lane(&mv, k)), bits(ms[k] * vs[k]));
                assert_eq!(d.0[k].to_bits(), vs[k].dot(&ws[k]).to_bits());
                assert_eq!(n.0[k].to_bits(), vs[k].norm_squared().to_bits());
                assert_eq!(lane(&s[1], k), (ms[k] + ms[k]).column(1).into_owned());
            }
        }
    }
}
