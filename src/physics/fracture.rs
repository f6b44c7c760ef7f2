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

/// The CSR indices of every pair removed when the particles `failed` fail together, decided from the
/// activity before the removal (`active(k)`), so the result does not depend on the order of the failures.
/// Each removed pair appears in both directions. Sorted, without duplicates. `cone`: the cone's diameter at
/// the failed particle [m] (`Numerics::cone_diameter`).
pub fn pairs_to_remove(pairs: &Pairs, x0: &[[f64; 3]], active: impl Fn(usize) -> bool, failed: &[u32], cone: f64) -> Vec<usize> {
    let v = |i: usize| Vector3::new(x0[i][0], x0[i][1], x0[i][2]);
    let mut out = Vec::new();
    let mut remove = |i: usize, kij: usize, j: usize| {
        out.push(kij);
        if let Some(kji) = pairs.find(j, i) {
            out.push(kji);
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
    out.sort_unstable();
    out.dedup();
    out
}

/// The particles whose pair set a removal changes (both ends of every removed pair), sorted.
pub fn touched_particles(pairs: &Pairs, removed: &[usize]) -> Vec<u32> {
    let mut owner = Vec::with_capacity(removed.len() * 2);
    for &k in removed {
        let i = pairs.owner(k);
        owner.push(i as u32);
        owner.push(pairs.neighbour(i, k) as u32);
    }
    owner.sort_unstable();
    owner.dedup();
    owner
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
        let has = |i: usize, j: usize| removed.contains(&pairs.find(i, j).unwrap());
        for (i, j) in [(3, 1), (3, 2), (3, 4), (3, 5), (2, 4)] {
            assert!(has(i, j) && has(j, i), "pair ({i}, {j})");
        }
        assert!(!has(1, 2) && !has(4, 5), "pairs on one side stay");
        let two = pairs_to_remove(&pairs, &x, all, &[1, 5], DX);
        assert_eq!(two, pairs_to_remove(&pairs, &x, all, &[5, 1], DX));
        assert_eq!(touched_particles(&pairs, &removed), vec![1, 2, 3, 4, 5]);
    }
}
