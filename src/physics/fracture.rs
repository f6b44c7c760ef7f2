//! Crack topology: bond removal and the truncated-cone visibility criterion (SPEC §7), in reference
//! coordinates (total Lagrangian).

use nalgebra::Vector3;

use crate::scene::Pairs;

/// Is `j` hidden from `i` behind the failed particle `f`? With axis `a = (X_f - X_i)/|X_f - X_i|`,
/// `s = (X_j - X_i).a` and `rho_j = |X_j - X_i - s a|`, `j` is hidden when `s > |X_f - X_i|` and
/// `rho_j <= (c/2) s / |X_f - X_i|`: a cone with apex at `i` and a cross-section of diameter `c` at `f`
/// (SPEC §7: `c = dx`, the initial spacing; `numerics.cone_diameter` sets another). On a lattice many
/// triples lie exactly on the cone's surface (`rho_j = (c/2) s/d`) or beside `f` (`s = d`); a tolerance of
/// [`CONE_TOLERANCE`] `c` decides them as the SPEC writes (`<=` hidden, `>` not) rather than by the
/// rounding of the positions.
pub fn hidden_behind(xi: Vector3<f64>, xf: Vector3<f64>, xj: Vector3<f64>, c: f64) -> bool {
    let axis = xf - xi;
    let d = axis.norm();
    if d <= 0.0 {
        return false;
    }
    let a = axis / d;
    let rel = xj - xi;
    let s = rel.dot(&a);
    let tol = CONE_TOLERANCE * c;
    if s <= d + tol {
        return false;
    }
    let rho = (rel - a * s).norm();
    rho <= 0.5 * c * s / d + tol
}

/// Geometric tolerance of the cone test, in units of the cone's diameter (far below any distance that matters, far above
/// the rounding of reference positions).
pub const CONE_TOLERANCE: f64 = 1e-9;

/// A set of CSR pair indices, one bit a pair (the 366k bar's 26 M pairs: 3.3 MB, whatever the number
/// removed; a list of them, with the duplicates a removal finds, had taken over 100 MB when most of the bar
/// failed at once).
#[derive(Clone, Debug, PartialEq)]
pub struct PairSet {
    bits: Vec<u32>,
}

impl PairSet {
    /// No pairs, of `pairs` in all.
    pub fn new(pairs: usize) -> PairSet {
        PairSet { bits: vec![0; pairs.div_ceil(32)] }
    }

    pub fn insert(&mut self, k: usize) {
        self.bits[k >> 5] |= 1 << (k & 31);
    }

    pub fn contains(&self, k: usize) -> bool {
        self.bits[k >> 5] >> (k & 31) & 1 == 1
    }

    /// The pairs in the set, ascending.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.bits.iter().enumerate().flat_map(|(w, &bits)| {
            let mut rest = bits;
            std::iter::from_fn(move || {
                (rest != 0).then(|| {
                    let b = rest.trailing_zeros() as usize;
                    rest &= rest - 1;
                    (w << 5) + b
                })
            })
        })
    }

    /// Number of pairs in the set.
    pub fn len(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.bits.iter().all(|&w| w == 0)
    }

    /// One bit a pair, pair `k` in bit `k % 32` of word `k / 32` (as `State::active`).
    pub fn words(&self) -> &[u32] {
        &self.bits
    }
}

/// Every pair removed when the particles `failed` fail together, decided from the activity before the
/// removal (`active(k)`), so the result does not depend on the order of the failures. Each removed pair is
/// in the set in both directions. `cone`: the cone's diameter at the failed particle [m]
/// (`Numerics::cone_diameter`).
pub fn pairs_to_remove(pairs: &Pairs, x0: &[[f64; 3]], active: impl Fn(usize) -> bool, failed: &[u32], cone: f64) -> PairSet {
    let v = |i: usize| Vector3::new(x0[i][0], x0[i][1], x0[i][2]);
    let mut out = PairSet::new(pairs.len());
    let mut remove = |i: usize, kij: usize, j: usize| {
        out.insert(kij);
        if let Some(kji) = pairs.find(j, i) {
            out.insert(kji);
        }
    };
    for &f in failed {
        let f = f as usize;
        for kf in pairs.range(f) {
            if !active(kf) {
                continue;
            }
            // `i` had `f` as a neighbour: the pair goes, and so does every pair of `i` through the cone behind `f`.
            let i = pairs.neighbour(f, kf);
            remove(f, kf, i);
            for (ki, j) in pairs.row(i) {
                if active(ki) && j != f && hidden_behind(v(i), v(f), v(j), cone) {
                    remove(i, ki, j);
                }
            }
        }
    }
    out
}

/// The particles whose pair set a removal changes (both ends of every removed pair), ascending.
pub fn touched_particles(pairs: &Pairs, removed: &PairSet) -> Vec<u32> {
    let mut touched = vec![false; pairs.particles()];
    for k in removed.iter() {
        let i = pairs.owner(k);
        touched[i] = true;
        touched[pairs.neighbour(i, k)] = true;
    }
    (0..touched.len()).filter(|&i| touched[i]).map(|i| i as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DX: f64 = 1.0;

    fn hidden(j: [f64; 3]) -> bool {
        // i at the origin, f one spacing along +x.
        hidden_behind(Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), Vector3::from(j), DX)
    }

    #[test]
    fn straight_behind_is_hidden() {
        assert!(hidden([2.0, 0.0, 0.0]));
        assert!(hidden([1.5, 0.1, -0.1]));
    }

    #[test]
    fn beside_or_in_front_is_visible() {
        assert!(!hidden([0.5, 0.0, 0.0]), "in front of f");
        assert!(!hidden([1.0, 0.0, 0.0]), "at f's distance (s = |X_f - X_i|): not behind");
        assert!(!hidden([1.0, 1.0, 0.0]), "beside f");
        assert!(!hidden([0.0, 1.0, 0.0]), "beside i");
        assert!(!hidden([-2.0, 0.0, 0.0]), "behind i");
        assert!(!hidden([2.0, 1.01, 0.0]), "just outside the cone (radius dx/2 * s/d = 1 at s = 2)");
    }

    #[test]
    fn boundary_is_as_the_spec_writes() {
        // rho = (dx/2) s / d exactly is hidden (<=); s = d exactly is not (>).
        assert!(hidden([2.0, 1.0, 0.0]));
        assert!(hidden([4.0, 0.0, 2.0]));
        assert!(!hidden([1.0, 0.0, 0.0]));
        // The same on a lattice of a real spacing, whose positions do not round exactly.
        let dx = 0.125e-3;
        let p = |a: f64, b: f64, c: f64| Vector3::new((a + 0.5) * dx, (b + 0.5) * dx, (c + 0.5) * dx);
        for k in 0..50 {
            let o = k as f64 * 7.0;
            assert!(hidden_behind(p(o, 3.0, 1.0), p(o + 1.0, 3.0, 1.0), p(o + 2.0, 4.0, 1.0), dx), "on the surface: hidden");
            assert!(!hidden_behind(p(o, 3.0, 1.0), p(o + 1.0, 3.0, 1.0), p(o + 1.0, 4.0, 1.0), dx), "beside f: visible");
        }
    }

    #[test]
    fn removal_is_symmetric_and_order_free() {
        // A 1-D chain 0..6 with all pairs within 2.5: failing 3 cuts the chain at 3.
        let x: Vec<[f64; 3]> = (0..7).map(|i| [i as f64, 0.0, 0.0]).collect();
        let body = vec![0; 7];
        let pairs = crate::scene::neighbours::build(&x, &body, 2.5);
        let all = |_: usize| true;
        let removed = pairs_to_remove(&pairs, &x, all, &[3], DX);
        let has = |i: usize, j: usize| removed.contains(pairs.find(i, j).unwrap());
        for (i, j) in [(3, 1), (3, 2), (3, 4), (3, 5), (2, 4)] {
            assert!(has(i, j) && has(j, i), "pair ({i}, {j})");
        }
        assert!(!has(1, 2) && !has(4, 5), "pairs on one side stay");
        let two = pairs_to_remove(&pairs, &x, all, &[1, 5], DX);
        assert_eq!(two, pairs_to_remove(&pairs, &x, all, &[5, 1], DX));
        assert_eq!(touched_particles(&pairs, &removed), vec![1, 2, 3, 4, 5]);
        assert_eq!(removed.len(), 10, "five pairs, both ways");
        let listed: Vec<usize> = removed.iter().collect();
        assert!(listed.windows(2).all(|w| w[0] < w[1]) && listed.iter().all(|&k| removed.contains(k)));
        assert_eq!(listed.len(), removed.len());
    }

    #[test]
    fn pair_set_lists_its_pairs_in_order() {
        let mut s = PairSet::new(100);
        assert!(s.is_empty());
        for k in [99, 0, 31, 32, 64, 31] {
            s.insert(k);
        }
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![0, 31, 32, 64, 99]);
        assert_eq!(s.len(), 5);
        assert_eq!(s.words().len(), 4);
        assert!(s.contains(64) && !s.contains(63));
    }
}
