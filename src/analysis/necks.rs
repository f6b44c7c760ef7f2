//! Necks (SPEC §11): "local minima of the cross-section area along the circumference (the bar: along its
//! length) whose depth is at least a configurable fraction (default 10%) below the neighbouring maxima".
//! Read-only on scene and state; pure functions.
//!
//! Three steps:
//! * [`bins`]: angular (ring) or axial (bar) bins of the particles by reference position `X` (total Lagrangian:
//!   a particle stays in its bin for the whole run).
//! * [`profile`]: per bin, the current cross-section area (SPEC §11: current volume of its particles divided by
//!   the bin's current length), that area relative to the bin's own reference area, and the mean plastic strain.
//! * [`find_necks`]: the minima of a profile whose topographic prominence, relative to the lower of the two
//!   bracketing maxima, is at least `min_depth` ([`neck_depths`] gives every minimum with its depth).
//!
//! Decisions (each tested below):
//! * **Close necks.** Two minima are two necks only if the ridge between them rises at least `min_depth`
//!   (relative) above the shallower one; otherwise the shallower is a notch in the flank of the deeper and
//!   only the deeper counts. This is what prominence gives: the walk from the shallower minimum towards the
//!   deeper one stops inside the deeper dip, so its maximum on that side is the ridge.
//! * **Empty bins** (no particle's reference angle falls in them; possible on the ring since the circles hold
//!   different particle counts, though the default ring has none): their `area`, `area_ratio` and `ep_mean`
//!   are linearly interpolated between the nearest non-empty bins on either side (the mean of the two
//!   neighbours for a one-bin gap; at a bar's end, a copy of the nearest). The current length of a non-empty
//!   bin is taken from its nearest non-empty neighbours, so gaps do not distort their neighbours either.
//!   No NaN is produced; a scene with no particles gives zeros.
//! * **Bar ends.** An end bin is never a neck: the free end offers no maximum beyond it, so a minimum there is
//!   not bracketed (prominence zero, as in `scipy.signal.peak_prominences`). A dip whose minimum lies inside
//!   the bar, however near the end, is found; on its end side the reference is the highest value between it
//!   and the end. A neck really sitting at the grip shows as a minimum one bin in, or not at all.
//! * **Failed particles** carry no current volume (a bin whose particles all failed has area 0 — a cut is
//!   the deepest neck); they still count in `ep_mean`, and in the bin's position only when the bin has no
//!   intact particle left.

use std::f64::consts::{PI, TAU};

use crate::engine::State;
use crate::scene::bar::cells;
use crate::scene::{Scene, SceneKind};

/// SPEC §11's default depth fraction for a neck.
pub const DEFAULT_MIN_DEPTH: f64 = 0.1;

/// Angular (ring) or axial (bar) bins of a scene's particles, by reference position (total Lagrangian).
#[derive(Clone, Debug, PartialEq)]
pub struct Bins {
    pub count: usize,
    /// Ring: the bins close on themselves (bin `count - 1` neighbours bin 0).
    pub periodic: bool,
    /// Bin of each particle.
    pub of: Vec<u32>,
    /// Ring: reference angle [rad] of the centre of bin `k`, `k 2 pi / M`; bar: `x` [m] of the centre of slab
    /// `k`, `(k + 1/2) dx`.
    pub centre: Vec<f64>,
    /// Ring: `2 pi / M` [rad]; bar: `dx` [m].
    pub width: f64,
}

/// The bins of SPEC §11's cross-section profile.
///
/// Ring: `M = int(2 pi R / dx)` bins; bin `k` covers reference angles `[(k - 1/2) 2pi/M, (k + 1/2) 2pi/M)`
/// (mod 2 pi), so the cut planes of [`super::fracture::cut_sections`] (at `(k + 1/2) 2 pi / M`) are bin
/// boundaries; the bin of a particle is computed with the same arithmetic as that function's plane coordinate,
/// so a particle is on the same side of every plane in both. Bar: slabs of width `dx` along `x` (slab `k` =
/// particles with `X` in `[k dx, (k+1) dx)`, `int(L/dx)` slabs, the planes `x = k dx` of `cut_sections` between
/// them), not periodic.
pub fn bins(scene: &Scene) -> Bins {
    let dx = scene.numerics.dx;
    match scene.kind {
        SceneKind::Ring { radius } => {
            let m = ((TAU * radius / dx) as usize).max(1);
            let per = m as f64 / TAU;
            let of = scene
                .x0
                .iter()
                .map(|p| {
                    // cut_sections' coordinate: plane k at c = k; bin k between planes k-1 and k.
                    let c = p[1].atan2(p[0]).rem_euclid(TAU) * per - 0.5;
                    (c.floor() as i64 + 1).rem_euclid(m as i64) as u32
                })
                .collect();
            Bins { count: m, periodic: true, of, centre: (0..m).map(|k| k as f64 / per).collect(), width: 1.0 / per }
        }
        SceneKind::Bar { length } => {
            let nx = cells(length, dx).max(1);
            let of = scene.x0.iter().map(|p| ((p[0] / dx).floor() as i64).clamp(0, nx as i64 - 1) as u32).collect();
            Bins { count: nx, periodic: false, of, centre: (0..nx).map(|k| (k as f64 + 0.5) * dx).collect(), width: dx }
        }
    }
}

/// The cross-section profile along the circumference (ring) or length (bar) (SPEC §11).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Current cross-section area of each bin [m2] = current volume of its non-failed particles
    /// (`sum V_i J_i`, `J = det F`) divided by the bin's current length (ring: arc length at the bin's mean
    /// current radius).
    pub area: Vec<f64>,
    /// `area` / the same bin's area in the reference state (removes the scatter of particles per bin that the
    /// random start angle per circle gives; this is what the neck detector reads).
    pub area_ratio: Vec<f64>,
    /// Mean effective plastic strain of the bin's particles (failed ones included).
    pub ep_mean: Vec<f64>,
}

/// `x` wrapped to `[-pi, pi]`.
fn wrap_to_pi(x: f64) -> f64 {
    x - TAU * (x / TAU).round()
}

fn det3(f: &[f64; 9]) -> f64 {
    f[0] * (f[4] * f[8] - f[5] * f[7]) - f[1] * (f[3] * f[8] - f[5] * f[6]) + f[2] * (f[3] * f[7] - f[4] * f[6])
}

/// Sums over one set of a bin's particles: count, current radius, `sin`/`cos` of the angular offset (ring),
/// `x` displacement (bar), reference position relative to the bin centre (ring: angle, bar: `x`).
#[derive(Clone, Copy, Default)]
struct Acc {
    n: usize,
    r: f64,
    sin: f64,
    cos: f64,
    ux: f64,
    x0: f64,
}

/// The nearest bin to `b` in direction `step` (+1 / -1) for which `present` holds, and its distance in bins;
/// `b` itself excluded. Periodic: at most `m - 1` steps; otherwise stops at the ends.
fn nearest(present: &[bool], b: usize, step: i64, periodic: bool) -> Option<(usize, usize)> {
    let m = present.len() as i64;
    for d in 1..m {
        let q = b as i64 + step * d;
        let q = if periodic {
            q.rem_euclid(m)
        } else if q < 0 || q >= m {
            return None;
        } else {
            q
        };
        if present[q as usize] {
            return Some((q as usize, d as usize));
        }
    }
    None
}

/// Fills the bins where `present` is false by linear interpolation between the nearest present bins on either
/// side (a copy of the only one at a non-periodic end; zero if none is present).
fn fill_gaps(v: &mut [f64], present: &[bool], periodic: bool) {
    for b in 0..v.len() {
        if present[b] {
            continue;
        }
        v[b] = match (nearest(present, b, -1, periodic), nearest(present, b, 1, periodic)) {
            (Some((l, dl)), Some((r, dr))) => (v[l] * dr as f64 + v[r] * dl as f64) / (dl + dr) as f64,
            (Some((q, _)), None) | (None, Some((q, _))) => v[q],
            (None, None) => 0.0,
        };
    }
}

/// The cross-section profile of a state over `bins` (SPEC §11).
///
/// Current length of a bin: ring, `r_b (width + wrap(dth_{b+1} - dth_{b-1}) / 2)` with `r_b` the mean current
/// radius of the bin's particles and `dth_b` the circular mean of their angular offsets `theta - Theta`
/// (circular, and the difference wrapped, so a rigid rotation of any size changes nothing); bar,
/// `width + (ux_{b+1} - ux_{b-1}) / 2` with `ux_b` the mean `x` displacement of slab `b`, one-sided at the
/// ends. The neighbours are the nearest non-empty bins (the difference divided by their distance in bins
/// accordingly). A bin's positions come from its intact particles, or from all of them when all failed. The
/// length is kept above `1e-3` of the bin's reference length (only a folded, unphysical state gets there).
/// The reference area uses the same formula with zero displacement over all of the bin's particles.
/// Empty bins: see the module notes.
pub fn profile(scene: &Scene, st: &State, bins: &Bins) -> Profile {
    let n = scene.len();
    assert_eq!(st.len(), n, "state and scene differ in particle count");
    assert_eq!(bins.of.len(), n, "bins and scene differ in particle count");
    let m = bins.count;
    let ring = bins.periodic;
    let (mut all, mut live) = (vec![Acc::default(); m], vec![Acc::default(); m]);
    let (mut vol0, mut vol, mut ep, mut r0) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    for i in 0..n {
        let b = bins.of[i] as usize;
        let (xr, u) = (scene.x0[i], st.u[i]);
        let x = [xr[0] + u[0], xr[1] + u[1]];
        let mut a = Acc { n: 1, ux: u[0], x0: xr[0] - bins.centre[b], ..Acc::default() };
        if ring {
            let th0 = xr[1].atan2(xr[0]);
            let d = x[1].atan2(x[0]) - th0;
            a.r = x[0].hypot(x[1]);
            (a.sin, a.cos) = d.sin_cos();
            a.x0 = wrap_to_pi(th0 - bins.centre[b]);
            r0[b] += xr[0].hypot(xr[1]);
        }
        let add = |s: &mut Acc| {
            s.n += a.n;
            s.r += a.r;
            s.sin += a.sin;
            s.cos += a.cos;
            s.ux += a.ux;
            s.x0 += a.x0;
        };
        add(&mut all[b]);
        vol0[b] += scene.volume[i];
        ep[b] += st.ep[i];
        if !st.failed[i] {
            add(&mut live[b]);
            vol[b] += scene.volume[i] * det3(&st.f[i]);
        }
    }
    let present: Vec<bool> = all.iter().map(|a| a.n > 0).collect();
    // Per non-empty bin: current radius (ring), displacement (ring: angle, bar: x) and reference position
    // relative to the bin centre, means over the same particles.
    let geo: Vec<(f64, f64, f64)> = (0..m)
        .map(|b| {
            let s = if live[b].n > 0 { live[b] } else { all[b] };
            if s.n == 0 {
                (0.0, 0.0, 0.0)
            } else if ring {
                (s.r / s.n as f64, s.sin.atan2(s.cos), s.x0 / s.n as f64)
            } else {
                (1.0, s.ux / s.n as f64, s.x0 / s.n as f64)
            }
        })
        .collect();
    let w = bins.width;
    let mut area = vec![0.0; m];
    let mut area_ratio = vec![0.0; m];
    let mut ep_mean = vec![0.0; m];
    for b in (0..m).filter(|&b| present[b]) {
        let (l, r) = (nearest(&present, b, -1, ring), nearest(&present, b, 1, ring));
        // Non-periodic ends: one-sided, from the bin itself.
        let (l, r) = if ring { (l, r) } else { (l.or(Some((b, 0))), r.or(Some((b, 0)))) };
        let stretch = match (l, r) {
            (Some((l, dl)), Some((r, dr))) if dl + dr > 0 => {
                let d = geo[r].1 - geo[l].1;
                let d = if ring { wrap_to_pi(d) } else { d };
                // The neighbours' reference separation: (dl + dr) widths, corrected by where their particles
                // sit in them (>= (dl + dr - 1) widths, as bins are disjoint).
                d / (w * (dl + dr) as f64 + geo[r].2 - geo[l].2) + 1.0
            }
            _ => 1.0,
        };
        let radius0 = if ring { r0[b] / all[b].n as f64 } else { 1.0 };
        let (len0, len) = (radius0 * w, geo[b].0 * w * stretch);
        let len = len.max(1e-3 * len0);
        area[b] = vol[b] / len;
        area_ratio[b] = area[b] / (vol0[b] / len0);
        ep_mean[b] = ep[b] / all[b].n as f64;
    }
    for v in [&mut area, &mut area_ratio, &mut ep_mean] {
        fill_gaps(v, &present, ring);
    }
    Profile { area, area_ratio, ep_mean }
}

/// Every local minimum of `profile` with its depth, sorted by bin: `(bin, depth)`.
///
/// Depth is topographic prominence relative to the reference level: from the minimum (value `v`), walk left
/// until a value strictly lower than `v` is found — or the walk has covered the whole ring (periodic), or
/// reached the bar's end — taking the maximum on the way, `maxL`; the same to the right, `maxR`;
/// `reference = min(maxL, maxR)`, `depth = (reference - v) / reference`. The global minimum of a periodic
/// profile therefore has the global maximum as reference. A plateau (a run of equal values, across the seam
/// too when periodic) is one minimum, reported at its middle bin (the left of the two middle bins when its
/// length is even). The ends of a non-periodic profile are never minima (not bracketed, see the module notes).
/// A constant profile has none. The profile is meant to be positive (areas); a minimum whose reference is not
/// positive is left out. Non-finite values are never minima. Cost: O(n) per minimum.
pub fn neck_depths(profile: &[f64], periodic: bool) -> Vec<(usize, f64)> {
    let n = profile.len();
    if n < 3 {
        return Vec::new();
    }
    // Runs of equal values, starting where a run starts (periodic: so that none straddles the seam).
    let start = if periodic {
        match (0..n).find(|&i| profile[i] != profile[(i + n - 1) % n]) {
            Some(s) => s,
            None => return Vec::new(),
        }
    } else {
        0
    };
    let mut runs: Vec<(usize, usize, f64)> = Vec::new(); // (first bin, length, value)
    for t in 0..n {
        let i = (start + t) % n;
        match runs.last_mut() {
            Some(last) if last.2 == profile[i] => last.1 += 1,
            _ => runs.push((i, 1, profile[i])),
        }
    }
    let m = runs.len();
    let step = |j: usize, dir: i64| -> Option<usize> {
        let q = j as i64 + dir;
        if periodic {
            Some(q.rem_euclid(m as i64) as usize)
        } else {
            (0..m as i64).contains(&q).then_some(q as usize)
        }
    };
    let mut out = Vec::new();
    for j in 0..m {
        let v = runs[j].2;
        let (Some(l), Some(r)) = (step(j, -1), step(j, 1)) else { continue };
        if !(runs[l].2 > v && runs[r].2 > v) {
            continue;
        }
        let walk = |dir: i64| -> f64 {
            let (mut hi, mut q) = (f64::NEG_INFINITY, j);
            for _ in 0..m - 1 {
                match step(q, dir) {
                    Some(next) if runs[next].2 >= v => {
                        q = next;
                        hi = hi.max(runs[q].2);
                    }
                    _ => break,
                }
            }
            hi
        };
        let reference = walk(-1).min(walk(1));
        if reference > 0.0 && reference.is_finite() {
            out.push(((runs[j].0 + (runs[j].1 - 1) / 2) % n, (reference - v) / reference));
        }
    }
    out.sort_by_key(|&(k, _)| k);
    out
}

/// Local minima of `profile` whose depth is at least `min_depth` (a fraction, SPEC §11's default
/// [`DEFAULT_MIN_DEPTH`] = 0.1) below the neighbouring maxima (SPEC §11), depth as in [`neck_depths`].
/// Returns bin indices, sorted.
pub fn find_necks(profile: &[f64], min_depth: f64, periodic: bool) -> Vec<usize> {
    neck_depths(profile, periodic).into_iter().filter(|&(_, d)| d >= min_depth).map(|(k, _)| k).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    // ---------- synthetic profiles ----------

    /// `1 - sum depth exp(-d^2 / 2 sigma^2)` (FWHM `fwhm` bins, periodic distance when `periodic`) plus
    /// uniform noise in `[-noise, noise]`.
    fn synth(n: usize, dips: &[(f64, f64, f64)], noise: f64, seed: u64, periodic: bool) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|k| {
                let dip: f64 = dips
                    .iter()
                    .map(|&(c, depth, fwhm)| {
                        let mut d = k as f64 - c;
                        if periodic {
                            d -= n as f64 * (d / n as f64).round();
                        }
                        let s = fwhm / 2.354_820_045;
                        depth * (-d * d / (2.0 * s * s)).exp()
                    })
                    .sum();
                1.0 - dip + noise * (2.0 * rng.random::<f64>() - 1.0)
            })
            .collect()
    }

    /// Asserts that `found` matches `expected` one to one within `tol` bins (periodic distance on `n`).
    fn assert_match(found: &[usize], expected: &[usize], tol: usize, n: usize, what: &str) {
        assert_eq!(found.len(), expected.len(), "{what}: found {found:?}, expected {expected:?}");
        let dist = |a: usize, b: usize| {
            let d = a.abs_diff(b);
            d.min(n - d)
        };
        for &e in expected {
            assert!(found.iter().any(|&f| dist(f, e) <= tol), "{what}: no neck near {e} in {found:?}");
        }
    }

    const M: usize = 779;

    /// Two dips of FWHM 8 bins, 35% and 30% deep, `sep` bins apart: sep 9 leaves a ridge 5.7% above the
    /// shallower minimum (one neck), sep 12 a ridge 19% above it (two necks).
    fn pair(at: f64, sep: f64) -> [(f64, f64, f64); 2] {
        [(at, 0.35, 8.0), (at + sep, 0.30, 8.0)]
    }

    /// The ridge between the two dips of `pair` relative to the shallower minimum, on the clean profile.
    fn ridge(sep: f64) -> f64 {
        let p = synth(60, &pair(20.0, sep), 0.0, 0, false);
        let (a, b) = (20, 20 + sep as usize);
        let hump = p[a..=b].iter().cloned().fold(f64::MIN, f64::max);
        let shallow = p[b - 1..=b + 1].iter().cloned().fold(f64::MAX, f64::min);
        (hump - shallow) / hump
    }

    #[test]
    fn planted_dips_on_a_noisy_ring_are_found_exactly() {
        let (one, two) = (ridge(9.0), ridge(12.0));
        assert!((0.04..0.07).contains(&one), "ridge of the close pair {one}");
        assert!((0.15..0.25).contains(&two), "ridge of the separated pair {two}");
        // (centre, depth, FWHM): 15..40% deep, 3..10 bins wide.
        let common = [(60.0, 0.15, 3.0), (150.0, 0.40, 10.0), (255.0, 0.25, 6.0), (520.0, 0.30, 8.0), (650.0, 0.20, 4.0)];
        // Layout A: a neck at bin 0; layout B: one at bin 777 (2 bins from 0, so never both in one profile).
        for (seam, seam_dip) in [(0usize, (0.0, 0.35, 5.0)), (777, (777.0, 0.25, 10.0))] {
            for seed in 0..40 {
                let mut dips = common.to_vec();
                dips.push(seam_dip);
                dips.extend(pair(380.0, 9.0)); // one neck, at 380
                dips.extend(pair(440.0, 12.0)); // two necks, at 440 and 452
                let p = synth(M, &dips, 0.01, seed, true);
                let expected = [seam, 60, 150, 255, 380, 440, 452, 520, 650];
                let found = find_necks(&p, DEFAULT_MIN_DEPTH, true);
                assert_match(&found, &expected, 2, M, &format!("seam {seam}, seed {seed}"));
            }
        }
        // The seam bins themselves, and a profile rotated so that the neck lies in bin M-1 and bin 0 equally.
        let mut p = vec![1.0; M];
        p[M - 1] = 0.5;
        p[0] = 0.5;
        assert_eq!(find_necks(&p, 0.1, true), vec![M - 1], "plateau across the seam counts once, at its left middle");
        p[1] = 0.5;
        assert_eq!(find_necks(&p, 0.1, true), vec![0], "3-bin plateau across the seam counts once, at its middle");
    }

    #[test]
    fn close_minima_count_by_the_ridge_between_them() {
        for (sep, count) in [(9.0, 1usize), (12.0, 2)] {
            let p = synth(M, &pair(400.0, sep), 0.0, 0, true);
            let d = neck_depths(&p, true);
            let found = find_necks(&p, 0.1, true);
            assert_eq!(found.len(), count, "sep {sep}: {d:?}");
            assert_eq!(found[0], 400);
            // The deeper is the global minimum: its reference is the global maximum, depth 35%.
            let deep = d.iter().find(|&&(k, _)| k == 400).unwrap().1;
            assert!((deep - 0.35).abs() < 2e-3, "{deep}");
        }
    }

    #[test]
    fn shallow_dip_depends_on_min_depth() {
        for noise in [0.0, 0.01] {
            for seed in 0..20 {
                let p = synth(M, &[(300.0, 0.05, 6.0)], noise, seed, true);
                assert!(find_necks(&p, 0.1, true).is_empty(), "noise {noise} seed {seed}: {:?}", neck_depths(&p, true));
                assert_match(&find_necks(&p, 0.04, true), &[300], 2, M, &format!("noise {noise} seed {seed}"));
            }
        }
    }

    #[test]
    fn uniform_and_constant_profiles_have_no_necks() {
        let mut worst: f64 = 0.0;
        for seed in 0..50 {
            for periodic in [true, false] {
                let p = synth(M, &[], 0.01, seed, periodic);
                assert!(find_necks(&p, 0.1, periodic).is_empty());
                worst = worst.max(neck_depths(&p, periodic).iter().map(|d| d.1).fold(0.0, f64::max));
            }
        }
        // Uniform noise in [-1%, 1%] cannot make a minimum deeper than (1.01 - 0.99) / 1.01.
        assert!(worst > 0.015 && worst < 0.0199, "deepest noise minimum {worst}");
        for periodic in [true, false] {
            assert!(neck_depths(&[0.7; M], periodic).is_empty());
            assert!(neck_depths(&[], periodic).is_empty());
            assert!(neck_depths(&[1.0, 0.5], periodic).is_empty());
        }
        // A plateau minimum counts once, at its middle.
        let mut p = vec![1.0; 100];
        p[40..44].fill(0.6);
        assert_eq!(find_necks(&p, 0.1, false), vec![41]);
        assert_eq!(find_necks(&p, 0.1, true), vec![41]);
    }

    #[test]
    fn bar_profiles_ends_are_not_minima() {
        let n = 176;
        for seed in 0..20 {
            // A dip whose minimum is 4 bins from the end is found.
            let p = synth(n, &[(4.0, 0.3, 5.0), (100.0, 0.2, 6.0)], 0.01, seed, false);
            assert_match(&find_necks(&p, 0.1, false), &[4, 100], 2, n, &format!("seed {seed}"));
            // A dip at bin 1: bracketed by bin 0 (0.85), so its depth is measured against bin 0, not 1.0.
            let p = synth(n, &[(1.0, 0.3, 2.0)], 0.01, seed, false);
            let d = neck_depths(&p, false);
            let at1 = d.iter().find(|&&(k, _)| k == 1).expect("minimum at bin 1").1;
            assert!((at1 - 0.176).abs() < 0.035, "{at1}");
            assert_eq!(find_necks(&p, 0.1, false), vec![1]);
        }
        // Half dips centred on the ends, and a ramp down to the end: the end bins are not necks on a bar...
        let mut p = synth(n, &[(0.0, 0.3, 6.0), (175.0, 0.3, 6.0)], 0.0, 0, false);
        assert!(find_necks(&p, 0.1, false).is_empty(), "{:?}", neck_depths(&p, false));
        // ... but the same values closed into a ring are one neck across the seam.
        let d = neck_depths(&p, true);
        assert_eq!(find_necks(&p, 0.1, true), vec![0], "{d:?}");
        p = (0..n).map(|k| if k > 170 { 1.0 - 0.06 * (k - 170) as f64 } else { 1.0 }).collect();
        assert!(neck_depths(&p, false).is_empty());
        // An end lower than its neighbour is still not a minimum, however deep.
        p = vec![1.0; n];
        p[0] = 0.1;
        p[n - 1] = 0.1;
        assert!(neck_depths(&p, false).is_empty());
    }

    // ---------- real scenes ----------

    fn scene_of(text: &str) -> Scene {
        crate::config::Config::from_table(&toml::from_str(text).unwrap(), "t").unwrap().build_scene()
    }

    fn ring() -> Scene {
        scene_of("scene = \"ring\"\nmodel = \"model1\"\n")
    }

    /// The ring expanded radially by 5% (`r = 1.05 R`), rotated by `rot`, with the hoop stretch raised by a
    /// cosine bump of relative amplitude `a` and half-width `w` [rad] about angle `at`, and the axial stretch
    /// `1 / (lambda_r lambda_theta)` so that `J = 1`. `theta = Theta + rot + g(Theta)`, `g` periodic with
    /// `g' = a (b - w / 2 pi)`; `u` and `F` exact (`F = dx/dX` in cylindrical components).
    fn ring_state(scene: &Scene, rot: f64, a: f64, at: f64, w: f64) -> State {
        let mut st = State::initial(scene);
        let lr = 1.05;
        for i in 0..scene.len() {
            let x = scene.x0[i];
            let (rr, th0) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
            let t = wrap_to_pi(th0 - at);
            let (bump, big_b, dbump) = if t.abs() < w {
                let (s, c) = (PI * t / w).sin_cos();
                (0.5 * (1.0 + c), 0.5 * ((t + w) + w / PI * s), -0.5 * PI / w * s)
            } else {
                (0.0, if t < 0.0 { 0.0 } else { w }, 0.0)
            };
            let g = a * (big_b - w * (t + PI) / TAU);
            let gp = a * (bump - w / TAU);
            let lt = lr * (1.0 + gp);
            let lz = 1.0 / (lr * lt);
            let dlz = -lz * lr * a * dbump / lt; // d lambda_z / d Theta
            let th = th0 + rot + g;
            let (r, z) = (lr * rr, lz * x[2]);
            st.u[i] = [r * th.cos() - x[0], r * th.sin() - x[1], z - x[2]];
            let (er, et) = ([th.cos(), th.sin(), 0.0], [-th.sin(), th.cos(), 0.0]);
            let (e_r, e_t) = ([th0.cos(), th0.sin(), 0.0], [-th0.sin(), th0.cos(), 0.0]);
            let mut f = [0.0; 9];
            for p in 0..3 {
                for q in 0..3 {
                    let ez = |k: usize| if k == 2 { 1.0 } else { 0.0 };
                    f[3 * p + q] = lr * er[p] * e_r[q] + lt * et[p] * e_t[q] + lz * ez(p) * ez(q) + x[2] * dlz / rr * ez(p) * e_t[q];
                }
            }
            st.f[i] = f;
        }
        st
    }

    fn spread(v: &[f64]) -> f64 {
        let (lo, hi) = v.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        hi / lo - 1.0
    }

    #[test]
    fn ring_bins_follow_the_cut_planes() {
        let scene = ring();
        let b = bins(&scene);
        assert_eq!(b.count, 779);
        assert!(b.periodic);
        let mut per = vec![0usize; b.count];
        for (i, &k) in b.of.iter().enumerate() {
            per[k as usize] += 1;
            let th = scene.x0[i][1].atan2(scene.x0[i][0]);
            let off = wrap_to_pi(th - b.centre[k as usize]);
            assert!(off.abs() <= 0.5 * b.width * (1.0 + 1e-9), "particle {i} at {off} from its bin centre");
        }
        let (lo, hi) = (per.iter().min().unwrap(), per.iter().max().unwrap());
        assert!(*lo > 0, "empty bin in the default ring");
        assert!((28..=36).contains(lo) && (28..=36).contains(hi), "{lo}..{hi} particles per bin");
        // Removing exactly the pairs between bins 194 and 195 cuts the ring at the plane between them.
        let signed = |k: u32| ((k as i64 - 195 + b.count as i64 / 2).rem_euclid(b.count as i64)) - b.count as i64 / 2;
        let mut st = State::initial(&scene);
        for i in 0..scene.len() {
            for k in scene.pairs.range(i) {
                let j = scene.pairs.neighbours[k] as usize;
                if (signed(b.of[i]) < 0) != (signed(b.of[j]) < 0) && signed(b.of[i]).abs() < 20 {
                    st.active[k / 32] &= !(1 << (k % 32));
                }
            }
        }
        let cuts = crate::analysis::fracture::cut_sections(&scene, &st.active);
        assert_eq!(cuts.len(), 1, "{cuts:?}");
        assert!((cuts[0] - (b.centre[194] + 0.5 * b.width)).abs() < 1e-12, "{} vs {}", cuts[0], b.centre[194] + 0.5 * b.width);
    }

    #[test]
    fn ring_uniform_expansion_is_flat_and_a_planted_neck_is_found() {
        let scene = ring();
        let b = bins(&scene);
        for rot in [0.0, 0.3, PI] {
            let st = ring_state(&scene, rot, 0.0, 0.0, 0.0);
            let p = profile(&scene, &st, &b);
            let s = spread(&p.area_ratio);
            assert!(s < 1e-12, "rot {rot}: area_ratio spread {s:e}");
            assert!(((p.area_ratio[0] - 1.0 / 1.05) / p.area_ratio[0]).abs() < 1e-12, "{}", p.area_ratio[0]);
            assert!(find_necks(&p.area_ratio, 0.1, true).is_empty());
            // The raw area carries the particles-per-bin scatter the ratio removes.
            let raw = spread(&p.area);
            assert!(raw > 0.05, "raw area spread {raw}");
            if rot == 0.0 {
                eprintln!("uniform: area_ratio spread {s:e}, raw area spread {raw:.4}");
            }
        }
        // Plant a neck: hoop stretch up by 30% within +-2 degrees of 90 degrees.
        let quarter = (b.count as f64 / 4.0).round() as usize; // bin 195, centre 90.12 degrees
        for rot in [0.0, PI] {
            let st = ring_state(&scene, rot, 0.3, 0.5 * PI, 2f64.to_radians());
            let p = profile(&scene, &st, &b);
            let d = neck_depths(&p.area_ratio, true);
            let found = find_necks(&p.area_ratio, 0.1, true);
            assert_eq!(found.len(), 1, "{found:?}");
            assert!(found[0].abs_diff(quarter) <= 1, "neck at bin {} ({:.2} deg)", found[0], b.centre[found[0]].to_degrees());
            let depth = d.iter().find(|&&(k, _)| k == found[0]).unwrap().1;
            // Continuum: 1 - (1 - 0.3 w / 2 pi) / (1 + 0.3 (1 - w / 2 pi)) = 0.231.
            assert!((0.20..0.24).contains(&depth), "depth {depth}");
            // Away from the neck the ratio is flat: 1 / (1.05 (1 - 0.3 w / 2 pi)).
            let far = 1.0 / (1.05 * (1.0 - 0.3 * 2f64.to_radians() / TAU));
            let off = (0..b.count).filter(|k| k.abs_diff(quarter) > 8).map(|k| (p.area_ratio[k] / far - 1.0).abs()).fold(0.0, f64::max);
            assert!(off < 1e-9, "off-neck deviation {off:e}");
            if rot == 0.0 {
                eprintln!("planted neck at bin {} ({:.3} deg), depth {depth:.4}", found[0], b.centre[found[0]].to_degrees());
            }
        }
    }

    /// The ring without the particles of some bins: particle fields filtered, no pairs (profile reads none).
    fn without_bins(scene: &Scene, b: &Bins, gone: &[u32]) -> Scene {
        let keep: Vec<usize> = (0..scene.len()).filter(|&i| !gone.contains(&b.of[i])).collect();
        let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let mut s = scene.clone();
        s.x0 = keep.iter().map(|&i| scene.x0[i]).collect();
        s.v0 = keep.iter().map(|&i| scene.v0[i]).collect();
        s.prescribed = keep.iter().map(|&i| scene.prescribed[i]).collect();
        s.body = keep.iter().map(|&i| scene.body[i]).collect();
        s.material = keep.iter().map(|&i| scene.material[i]).collect();
        s.mass = pick(&scene.mass);
        s.volume = pick(&scene.volume);
        s.d0 = pick(&scene.d0);
        s.pairs = crate::scene::Pairs { offsets: vec![0; keep.len() + 1], neighbours: Vec::new() };
        s
    }

    #[test]
    fn empty_and_failed_bins() {
        let full = ring();
        let scene = without_bins(&full, &bins(&full), &[100, 300, 301, 778, 0]);
        let b = bins(&scene);
        assert!(![100, 300, 301, 778, 0].iter().any(|k| b.of.contains(k)));
        let mut st = ring_state(&scene, 0.3, 0.0, 0.0, 0.0);
        // Plastic strain linear in the bin index, to check the interpolation.
        for i in 0..scene.len() {
            st.ep[i] = 0.001 * b.of[i] as f64;
        }
        let p = profile(&scene, &st, &b);
        assert!(p.area.iter().chain(&p.area_ratio).chain(&p.ep_mean).all(|x| x.is_finite()));
        let s = spread(&p.area_ratio);
        assert!(s < 1e-12, "area_ratio spread with empty bins {s:e}");
        assert!(find_necks(&p.area_ratio, 0.1, true).is_empty());
        assert!((p.ep_mean[100] - 0.100).abs() < 1e-12 && (p.ep_mean[300] - 0.300).abs() < 1e-12, "{} {}", p.ep_mean[100], p.ep_mean[300]);
        assert!((p.area[100] - 0.5 * (p.area[99] + p.area[101])).abs() < 1e-12 * p.area[100]);
        // Across the seam: bins 778 and 0 empty, 777 and 1 present: 778 = 777 + (1 - 777) / 3 of the way.
        let seam = p.ep_mean[777] + (p.ep_mean[1] - p.ep_mean[777]) / 3.0;
        assert!((p.ep_mean[778] - seam).abs() < 1e-12, "{} vs {seam}", p.ep_mean[778]);
        // A bin whose particles all failed has no area: the deepest neck.
        for i in 0..scene.len() {
            st.failed[i] = b.of[i] == 400;
        }
        let p = profile(&scene, &st, &b);
        assert_eq!(p.area_ratio[400], 0.0);
        assert!((p.ep_mean[400] - 0.4).abs() < 1e-12);
        assert_eq!(find_necks(&p.area_ratio, 0.1, true), vec![400]);
    }

    #[test]
    fn bar_uniform_stretch_and_a_planted_neck() {
        let scene = scene_of("scene = \"bar\"\nmodel = \"model1\"\n");
        let b = bins(&scene);
        assert_eq!(b.count, 176);
        assert!(!b.periodic);
        for (i, &k) in b.of.iter().enumerate() {
            assert!((scene.x0[i][0] - b.centre[k as usize]).abs() < 0.5 * b.width);
        }
        // u_x = s(X) with stretch 1.1 everywhere plus a bump of 30% more near mid-length; J = 1.
        let (mid, w) = (11e-3, 0.5e-3);
        let bar_state = |a: f64| {
            let mut st = State::initial(&scene);
            for i in 0..scene.len() {
                let x = scene.x0[i];
                let t = x[0] - mid;
                let (bump, big) = if t.abs() < w {
                    let (s, c) = (PI * t / w).sin_cos();
                    (0.5 * (1.0 + c), 0.5 * ((t + w) + w / PI * s))
                } else {
                    (0.0, if t < 0.0 { 0.0 } else { w })
                };
                let lx = 1.1 * (1.0 + a * bump);
                st.u[i][0] = 0.1 * x[0] + 1.1 * a * big;
                let lt = 1.0 / lx.sqrt();
                st.u[i][1] = (lt - 1.0) * x[1];
                st.u[i][2] = (lt - 1.0) * x[2];
                st.f[i] = [lx, 0.0, 0.0, 0.0, lt, 0.0, 0.0, 0.0, lt];
            }
            st
        };
        let p = profile(&scene, &bar_state(0.0), &b);
        let s = spread(&p.area_ratio);
        assert!(s < 1e-12, "bar area_ratio spread {s:e}");
        assert!((p.area_ratio[0] * 1.1 - 1.0).abs() < 1e-12);
        assert!(find_necks(&p.area_ratio, 0.1, false).is_empty());
        let p = profile(&scene, &bar_state(0.3), &b);
        let found = find_necks(&p.area_ratio, 0.1, false);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].abs_diff(88) <= 1, "{found:?}");
        let depth = neck_depths(&p.area_ratio, false).into_iter().find(|&(k, _)| k == found[0]).unwrap().1;
        assert!((0.15..0.24).contains(&depth), "bar neck depth {depth}");
        eprintln!("bar: planted neck at slab {} (x = {:.4} mm), depth {depth:.4}", found[0], b.centre[found[0]] * 1e3);
    }
}
