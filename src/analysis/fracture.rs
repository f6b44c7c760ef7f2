//! Fracture measurements on the active-pair graph (SPEC §11): cut sections and fragments.

use crate::scene::{Scene, SceneKind};

fn is_active(active: &[u32], k: usize) -> bool {
    active[k / 32] >> (k % 32) & 1 == 1
}

/// A particle's (or plane's) index to a coordinate.
type Map<'a> = Box<dyn Fn(usize) -> f64 + 'a>;

/// The sections that no active pair crosses (`active`: one bit per CSR pair, as `State::active`) (bar: their `x` [m]; ring: their angle [rad]).
/// Bar: the planes `x = k dx` between particle slabs, `k = 1 .. nx-1`. Ring: `M = int(2 pi R / dx)` planes
/// at angles `(k + 1/2) 2 pi / M`; a pair covers the planes on the shorter arc between its particles.
pub fn cut_sections(scene: &Scene, active: &[u32]) -> Vec<f64> {
    let dx = scene.numerics.dx;
    // Plane k sits at coordinate k of `coord`, which maps it back to metres or radians by `place`.
    let (m, periodic, coord, place): (usize, bool, Map, Map) = match scene.kind {
        SceneKind::Bar { length } => {
            let nx = (length / dx + 1e-6).floor() as usize;
            (nx, false, Box::new(move |i| scene.x0[i][0] / dx), Box::new(move |k| k as f64 * dx))
        }
        SceneKind::Ring { radius } => {
            let m = (std::f64::consts::TAU * radius / dx) as usize;
            let per = m as f64 / std::f64::consts::TAU;
            (
                m,
                true,
                Box::new(move |i| scene.x0[i][1].atan2(scene.x0[i][0]).rem_euclid(std::f64::consts::TAU) * per - 0.5),
                Box::new(move |k| (k as f64 + 0.5) / per),
            )
        }
    };
    if m < 2 {
        return Vec::new();
    }
    // Difference array over plane indices: a pair from coordinate a to b (a < b) covers planes k with a < k < b.
    let mut diff = vec![0i64; m + 1];
    let mut cover = |lo: f64, hi: f64| {
        let k0 = lo.floor() as i64 + 1;
        let k1 = hi.ceil() as i64 - 1;
        if k1 >= k0 {
            let (a, b) = (k0.clamp(0, m as i64) as usize, (k1 + 1).clamp(0, m as i64) as usize);
            diff[a] += 1;
            diff[b] -= 1;
        }
    };
    for i in 0..scene.len() {
        for k in scene.pairs.range(i) {
            let j = scene.pairs.neighbours[k] as usize;
            if j < i || !is_active(active, k) {
                continue; // each pair once, from its lower index
            }
            let (mut a, mut b) = (coord(i), coord(j));
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            if periodic && b - a > 0.5 * m as f64 {
                // The shorter arc wraps through angle 0: [b, m) and [0, a + m - m).
                cover(b, m as f64 + a);
                cover(b - m as f64, a);
            } else {
                cover(a, b);
            }
        }
    }
    let mut run = 0i64;
    let first = if periodic { 0 } else { 1 };
    let mut cuts = Vec::new();
    for (k, d) in diff.iter().enumerate().take(m) {
        run += d;
        if k >= first && run == 0 {
            cuts.push(place(k));
        }
    }
    cuts
}

/// Connected pieces of the active-pair graph holding at least `min_fraction` of the mass (SPEC §11).
pub fn fragments(scene: &Scene, active: &[u32], min_fraction: f64) -> usize {
    let n = scene.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    for i in 0..n {
        for k in scene.pairs.range(i) {
            if is_active(active, k) {
                let (a, b) = (root(&mut parent, i as u32), root(&mut parent, scene.pairs.neighbours[k]));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
    }
    let mut mass = vec![0.0; n];
    for i in 0..n {
        let r = root(&mut parent, i as u32) as usize;
        mass[r] += scene.mass[i];
    }
    let total: f64 = scene.mass.iter().sum();
    mass.iter().filter(|&&m| m >= min_fraction * total).count()
}
