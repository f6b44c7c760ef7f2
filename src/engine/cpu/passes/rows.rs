//! The neighbour loops' rows one pair at a time in AVX2 registers (`lanes::avx`), where the shipped
//! numerics and layouts allow them: the force loop's internal and hourglass forces with the hourglass term
//! alone and equal volumes, the XSPH sums with equal masses.
//! Each does the IEEE operations of its loop in `passes.rs`, in the same order, so the same bits (the
//! AVX2-against-baseline tests of `tests/threads.rs`); each checks its row's neighbours against the
//! block's interval once (`RowSlices::assert_within`) and then reads and scatters unchecked.
//! x86-64 only: `passes.rs` compiles the module there alone.

use nalgebra::Vector3;

use super::super::lanes;
use super::super::pairs::RowSlices;
use super::super::schedule::{Scatter, TO_I, TO_J};
use super::super::stabilisation::Row;
use super::ForceLoop;

/// One row of the position pass's XSPH loop with equal masses, one pair at a time in AVX2 registers
/// (`lanes::avx`): the same IEEE operations in the same order as the loop's, so the same bits (the
/// bit-identity tests of `tests/threads.rs`), and the position pass ~8% faster on the 7kv ring
/// (docs/speed-history.md). The row's indices are checked once (`assert_within`), not at every scatter:
/// ~40 instructions a pair where it took ~49 (callgrind, 7kv at 10 us, 2026-12-21). `mi` is every
/// particle's mass.
///
/// Safety: the CPU has AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn xsph_row_avx2(acc: &mut Scatter<Vector3<f64>>, i: usize, row: &RowSlices, v: &[Vector3<f64>], rho: &[f64], mi: f64) {
    use lanes::avx::{load3, store3};
    use std::arch::x86_64::*;
    let n = v.len();
    assert!(rho.len() == n, "xsph_row_avx2: one entry a particle");
    row.assert_within(acc, n);
    let (vi, rhoi) = (load3(v[i].as_ptr()), rho[i]);
    let mut sum = _mm256_setzero_pd();
    for k in 0..row.j.len() {
        // SAFETY (all reads, and `at_unchecked`): `k` is inside the row's slices, and `j` inside the block's
        // interval, below `n` (above).
        let (j, a) = (*row.j.get_unchecked(k) as usize, *row.a.get_unchecked(k));
        if a == 0 {
            continue;
        }
        let dv = _mm256_sub_pd(load3(v.as_ptr().add(j).cast()), vi);
        let rho_ij = 0.5 * (rhoi + *rho.get_unchecked(j));
        // `m_i / rho_ij Wt`, the pair's weight in both sums (equal masses).
        let d = _mm256_mul_pd(dv, _mm256_set1_pd(mi / rho_ij * *row.w.get_unchecked(k)));
        if a & TO_I != 0 {
            sum = _mm256_add_pd(sum, d);
        }
        if a & TO_J != 0 {
            let out = acc.at_unchecked(j).as_mut_ptr();
            store3(out, _mm256_sub_pd(load3(out), d));
        }
    }
    let out = acc.at(i).as_mut_ptr();
    store3(out, _mm256_add_pd(load3(out), sum));
}

impl ForceLoop<'_> {
    /// One row of [`ForceLoop::block`] with the hourglass term alone on, no `q = P c` term and equal
    /// volumes (the shipped numerics and layouts), one pair at a time in AVX2 registers
    /// ([`Stabilisation::hourglass_avx2`], `lanes::avx`): the internal and hourglass forces of each pair
    /// formed and added in one loop, with the same IEEE operations in the same order as the two loops of
    /// `block`, so the same bits (the bit-identity tests of `tests/threads.rs` compare this path against the
    /// baseline's lanes). With equal volumes a pair's terms times `V_j` (its share of `i`'s sums) and times
    /// `V_i` (of `j`'s) are one product; the pair's six numbers `[t, s]` are packed into one register and a
    /// half, as the accumulator `[internal, stabilisation]` lies in memory, so that `j`'s is updated by two
    /// loads and two stores (it took four of each, with four shuffles), and the row's indices are checked
    /// against the block's interval once (`assert_within`), not at every scatter: ~127 instructions a pair
    /// where it took ~138 (callgrind, 7kv at 10 us, 2026-12-21), though the pass's time moved by ~1% only.
    ///
    /// Safety: the CPU has AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn row_avx2(&self, acc: &mut Scatter<[Vector3<f64>; 2]>, i: usize, row: &RowSlices, ri: &Row) {
        use lanes::avx::{add_columns, load_columns, mat_vec_at};
        use std::arch::x86_64::*;
        // The slices in locals, the lower particle's values in registers (`hourglass_row`): read through
        // `self`, they were read again every pair (the scatters might have written them).
        let ForceLoop { sc, q_mat, u, h, stab, .. } = *self;
        let x0 = &sc.x0[..];
        let n = sc.len();
        assert!(q_mat.len() == n && u.len() == n && h.len() == n && x0.len() == n, "row_avx2: one entry a particle");
        row.assert_within(acc, n);
        // Every particle's volume (`CpuEngine::uniform_volume`): `V_j` and `V_i` alike.
        let (vol, vol2) = (_mm256_set1_pd(sc.volume[i]), _mm_set1_pd(sc.volume[i]));
        let qi = load_columns(q_mat[i].as_ptr());
        let hr = stab.hourglass_row(ri);
        // `i`'s sums `[force, fstab]` as they lie in memory: `[f0, f1, f2, s0]` and `[s1, s2]`.
        let (mut own_lo, mut own_hi) = (_mm256_setzero_pd(), _mm_setzero_pd());
        for k in 0..row.j.len() {
            // SAFETY (all reads, and `at_unchecked`): `k` is inside the row's slices, and `j` inside the
            // block's interval, below `n` (above).
            let (j, a) = (*row.j.get_unchecked(k) as usize, *row.a.get_unchecked(k));
            if a == 0 {
                continue;
            }
            debug_assert_eq!(sc.volume[j], sc.volume[i], "row_avx2 takes equal volumes");
            let s = stab.hourglass_avx2(sc, x0, u, h, &hr, j, *row.w.get_unchecked(k));
            // The internal force `(Q_i + Q_j) gradWt_ij`; the term of `(j, i)` is `-t`.
            let t = mat_vec_at(&add_columns(&qi, q_mat.as_ptr().add(j).cast()), row.g.get_unchecked(k).as_ptr());
            // `[t, s] V`, element by element the products `t V_j`, `s V_j` (and `t V_i`, `s V_i`) of before.
            let lo = _mm256_mul_pd(_mm256_blend_pd::<0b1000>(t, _mm256_permute4x64_pd::<0b00_00_00_00>(s)), vol);
            let hi = _mm_mul_pd(_mm256_castpd256_pd128(_mm256_permute4x64_pd::<0b11_11_10_01>(s)), vol2);
            if a & TO_I != 0 {
                own_lo = _mm256_add_pd(own_lo, lo);
                own_hi = _mm_add_pd(own_hi, hi);
            }
            if a & TO_J != 0 {
                let out = acc.at_unchecked(j).as_mut_ptr().cast::<f64>();
                _mm256_storeu_pd(out, _mm256_sub_pd(_mm256_loadu_pd(out), lo));
                _mm_storeu_pd(out.add(4), _mm_sub_pd(_mm_loadu_pd(out.add(4)), hi));
            }
        }
        let out = acc.at(i).as_mut_ptr().cast::<f64>();
        _mm256_storeu_pd(out, _mm256_add_pd(_mm256_loadu_pd(out), own_lo));
        _mm_storeu_pd(out.add(4), _mm_add_pd(_mm_loadu_pd(out.add(4)), own_hi));
    }
}
