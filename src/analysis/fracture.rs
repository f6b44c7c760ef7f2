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
/// A crack that does not follow one such plane leaves every section crossed: [`cut_through`] sees it.
pub fn cut_sections(scene: &Scene, active: &[u32]) -> Vec<f64> {
    crossings(scene, active).into_iter().filter(|&(_, n)| n == 0).map(|(at, _)| at).collect()
}

/// The sections crossed by the fewest active pairs (all of them at that count), as [`cut_sections`] places
/// them: where a body that is [`cut_through`] was cut. For a planar crack these are its cut sections.
pub fn narrowest_sections(scene: &Scene, active: &[u32]) -> Vec<f64> {
    let all = crossings(scene, active);
    let Some(fewest) = all.iter().map(|&(_, n)| n).min() else { return Vec::new() };
    all.into_iter().filter(|&(_, n)| n == fewest).map(|(at, _)| at).collect()
}

/// When the body is cut through ([`cut_through`]), where ([`narrowest_sections`]); `None` while it is whole.
pub fn first_cut(scene: &Scene, active: &[u32]) -> Option<Vec<f64>> {
    cut_through(scene, active).then(|| narrowest_sections(scene, active))
}

/// Every section of [`cut_sections`] with the number of active pairs that cross it.
fn crossings(scene: &Scene, active: &[u32]) -> Vec<(f64, i64)> {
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
    let coord: Vec<f64> = (0..scene.len()).map(coord).collect();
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
        for (k, j) in scene.pairs.row(i) {
            if j < i || !is_active(active, k) {
                continue; // each pair once, from its lower index
            }
            let (mut a, mut b) = (coord[i], coord[j]);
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
    let mut out = Vec::new();
    for (k, d) in diff.iter().enumerate().take(m) {
        run += d;
        if k >= first {
            out.push((place(k), run));
        }
    }
    out
}

/// Whether the body is cut through (SPEC §11's `first_fracture_time`), by the topology of the active-pair
/// graph rather than by planes: a bar is cut through when no chain of active pairs joins its two end slabs
/// (`x < dx` and `x > L - dx`); a ring when no chain of active pairs goes once around its axis. A crack of
/// any shape counts, where [`cut_sections`] sees only one that follows a plane of the particle lattice;
/// for a planar crack the two agree (a body cut at a plane is cut through, and a cut through body whose
/// crack follows a plane has that plane in [`cut_sections`]).
pub fn cut_through(scene: &Scene, active: &[u32]) -> bool {
    let n = scene.len();
    match scene.kind {
        SceneKind::Bar { length } => {
            let dx = scene.numerics.dx;
            let mut g = pieces(scene, active);
            let mut left = std::collections::BTreeSet::new();
            for i in (0..n).filter(|&i| scene.x0[i][0] < dx) {
                left.insert(g.find(i as u32).0);
            }
            !(0..n).filter(|&i| scene.x0[i][0] > length - dx).any(|i| left.contains(&g.find(i as u32).0))
        }
        SceneKind::Ring { .. } => {
            // Lift every particle to the unwrapped angle; a pair whose shorter arc passes angle 0 changes
            // the lift by one turn. A cycle of active pairs with a net turn goes around the ring.
            let angle = |i: usize| scene.x0[i][1].atan2(scene.x0[i][0]);
            let mut g = Lifted::new(n);
            for i in 0..n {
                for (k, j) in scene.pairs.row(i) {
                    if j > i && is_active(active, k) {
                        let d = angle(j) - angle(i);
                        let w = if d > std::f64::consts::PI { -1 } else if d < -std::f64::consts::PI { 1 } else { 0 };
                        if g.join(i as u32, j as u32, w) {
                            return false;
                        }
                    }
                }
            }
            true
        }
    }
}

/// Union-find whose members carry an integer lift (turns around a ring) relative to their parent.
struct Lifted {
    parent: Vec<u32>,
    turns: Vec<i32>,
}

impl Lifted {
    fn new(n: usize) -> Lifted {
        Lifted { parent: (0..n as u32).collect(), turns: vec![0; n] }
    }

    /// The root of `i` and the lift of `i` relative to it; compresses the path.
    fn find(&mut self, i: u32) -> (u32, i32) {
        let (mut r, mut total) = (i, 0);
        while self.parent[r as usize] != r {
            total += self.turns[r as usize];
            r = self.parent[r as usize];
        }
        let (mut c, mut left) = (i, total);
        while c != r {
            let (next, own) = (self.parent[c as usize], self.turns[c as usize]);
            self.parent[c as usize] = r;
            self.turns[c as usize] = left;
            left -= own;
            c = next;
        }
        (r, total)
    }

    /// Joins `i` and `j` where `lift(j) = lift(i) + w`; true when they were already joined with another
    /// lift, i.e. the new pair closes a cycle that winds around.
    fn join(&mut self, i: u32, j: u32, w: i32) -> bool {
        let ((ri, li), (rj, lj)) = (self.find(i), self.find(j));
        if ri == rj {
            return li + w != lj;
        }
        // lift(rj) = lift(j) - lj = lift(i) + w - lj = lift(ri) + li + w - lj (and the reverse for ri).
        if ri < rj {
            self.parent[rj as usize] = ri;
            self.turns[rj as usize] = li + w - lj;
        } else {
            self.parent[ri as usize] = rj;
            self.turns[ri as usize] = lj - w - li;
        }
        false
    }
}

/// The pieces of the active-pair graph: every active pair joined, with no lift.
fn pieces(scene: &Scene, active: &[u32]) -> Lifted {
    let mut g = Lifted::new(scene.len());
    for i in 0..scene.len() {
        for (k, j) in scene.pairs.row(i) {
            if j > i && is_active(active, k) {
                g.join(i as u32, j as u32, 0);
            }
        }
    }
    g
}

/// Connected pieces of the active-pair graph holding at least `min_fraction` of the mass (SPEC §11).
pub fn fragments(scene: &Scene, active: &[u32], min_fraction: f64) -> usize {
    let n = scene.len();
    let mut g = pieces(scene, active);
    let mut mass = vec![0.0; n];
    for i in 0..n {
        mass[g.find(i as u32).0 as usize] += scene.mass[i];
    }
    let total: f64 = scene.mass.iter().sum();
    mass.iter().filter(|&&m| m >= min_fraction * total).count()
}
