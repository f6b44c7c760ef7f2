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
//!   deeper one stops inside the deeper dip, so its maximum on that side is the ridge. Exact ties between
//!   two minima are broken by position so that the same holds for them (see [`neck_depths`]).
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

use std::f64::consts::TAU;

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
pub fn wrap_to_pi(x: f64) -> f64 {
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
/// Current length of a bin: ring, `r_b width (1 + wrap(dth_{b+1} - dth_{b-1}) / (Th_{b+1} - Th_{b-1}))` with
/// `r_b` the mean current radius of the bin's particles, `dth_b` the circular mean of their angular offsets
/// `theta - Theta` (circular, and the difference wrapped, so a rigid rotation of any size changes nothing) and
/// `Th_b` the mean reference angle of the same particles; bar, `width (1 + (ux_{b+1} - ux_{b-1}) /
/// (X_{b+1} - X_{b-1}))` with `ux_b` the mean `x` displacement and `X_b` the mean reference `x` of slab `b`,
/// one-sided at the ends. This is `r_b (width + (dth_{b+1} - dth_{b-1}) / 2)` when the particles of a bin sit
/// at its centre on average (the bar's lattice); on the ring, dividing by the actual separation of the means
/// makes a uniform hoop stretch come out exact despite the per-bin scatter of particle angles (else an error
/// of ~1e-4 of the stretch's departure from 1). The neighbours are the nearest non-empty bins. A bin's
/// positions come from its intact particles, or from all of them when all failed. The length is kept above
/// `1e-3` of the bin's reference length (only a folded, unphysical state gets there). The reference area uses
/// the same formula with zero displacement over all of the bin's particles. Empty bins: see the module notes.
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
                // sit in them (positive: bins are disjoint).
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
/// length is even). Exact ties between separate minima are broken by position: an equal value earlier in the
/// profile (periodic: in the order of its runs, which starts at the first bin whose value differs from the one
/// before it) counts as lower, so two equal minima behave like a deeper and a shallower one — the later of
/// them is a neck only if the ridge between them passes the depth test (else both would take the full depth
/// however low the ridge; the close-necks rule of the module notes). The ends of a non-periodic profile are
/// never minima (not bracketed, see the module notes). A constant profile has none. The profile is meant to
/// be positive (areas); a minimum whose reference is not positive is left out. Non-finite values are never
/// minima. Cost: O(n) per minimum.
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
                    // Ties: an equal minimum earlier in run order counts as lower (see above).
                    Some(next) if runs[next].2 > v || (runs[next].2 == v && next > j) => {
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
