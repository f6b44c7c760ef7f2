//! Stabilisation pair forces beyond the paper (SPEC §12): Ganzenmuller's hourglass penalty and Monaghan's
//! artificial viscosity. Both are pair forces, antisymmetric (`f_ji = -f_ij`, so momentum is conserved),
//! and both do work that the energy ledger counts (`State::wstab`).

use nalgebra::{Matrix3, Vector3};

/// Ganzenmuller (2015) hourglass force on `i` from the pair `(i, j)`, before the `V_i` factor.
///
/// `xij0 = X_j - X_i`, `du = u_j - u_i`, `hsum = H_i + H_j` (`H = F - I`), `vj = V_j`, `w = Wt_ij`,
/// `e` the pair's Young's modulus, `alpha` the coefficient. The pair's separation predicted by the two
/// particles' deformation gradients is `(F_i + F_j)/2 X_ij`; the penalty acts on the deviation of the
/// actual separation from it, projected on the current pair direction. It measures an error only where
/// `F` reproduces linear fields, i.e. with the `corrected` kernel (SPEC §12; the config refuses it with
/// `shepard`).
#[inline(always)]
pub fn hourglass_pair(xij0: Vector3<f64>, du: Vector3<f64>, hsum: &Matrix3<f64>, vj: f64, w: f64, e: f64, alpha: f64) -> Vector3<f64> {
    let xij = xij0 + du;
    // The deviation `delta = (hsum X_ij - 2 du).x_ij / r` and the direction `x_ij / r` meet in one
    // division by `r^2`: no square root, one division per pair.
    let dot = (hsum * xij0 - du * 2.0).dot(&xij);
    -xij * (0.5 * alpha * vj * w * e * dot / (xij0.norm_squared() * xij.norm_squared()))
}

/// Monaghan (1992) artificial viscosity force on `i` from the pair `(i, j)`, before the `V_i` factor, in
/// total Lagrangian form (`m = rho0 V`): `f_ij = -m_i m_j Pi_ij gradW = V_i V_j rho0^2 Pi_ij |gradWt_ij| x_ij/|x_ij|` with
/// `Pi_ij = (-a c mu + b mu^2)/rho0`, `mu = h v_ij.x_ij / (|x_ij|^2 + 0.01 h^2)` for approaching pairs
/// (`v_ij.x_ij < 0`), else 0. `x_ij = x_i - x_j` and `v_ij = v_i - v_j` are current; the kernel gradient's
/// magnitude is the reference one (`dwdr = dWt/dr < 0` at `|X_ij|`), directed along the current separation so
/// that the force is central. `c` is the pair's wave speed, `rho0` its reference density. Dissipative:
/// `f_ij . v_ij <= 0`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn viscosity_pair(xij: Vector3<f64>, vij: Vector3<f64>, dwdr: f64, vj: f64, rho0: f64, c: f64, h: f64, a: f64, b: f64) -> Vector3<f64> {
    let vr = vij.dot(&xij);
    if vr >= 0.0 {
        return Vector3::zeros();
    }
    let r2 = xij.norm_squared();
    let mu = h * vr / (r2 + 0.01 * h * h);
    let pi_rho = -a * c * mu + b * mu * mu; // rho0 Pi_ij >= 0
    // V_j rho0^2 Pi |g| x/r with |g| = -dwdr.
    -xij * (vj * rho0 * pi_rho * dwdr / r2.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hourglass_vanishes_for_a_linear_field() {
        // u = H X exactly: the pair deviation and the force are zero.
        let h = Matrix3::new(0.01, 0.002, 0.0, -0.003, 0.02, 0.001, 0.0, 0.004, -0.005);
        let (xi, xj) = (Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.15, 0.18, 0.33));
        let du = h * (xj - xi);
        let f = hourglass_pair(xj - xi, du, &(h * 2.0), 1.0, 1.0, 70e9, 1.0);
        assert!(f.norm() < 1e-6 * 70e9 * 1e-2, "{f}");
        // A pure deviation along the pair pulls i toward j's displaced position (restoring).
        let extra = (xj - xi) * 0.01;
        let f = hourglass_pair(xj - xi, du + extra, &(h * 2.0), 1.0, 1.0, 70e9, 1.0);
        assert!(f.dot(&(xj - xi)) > 0.0);
    }

    #[test]
    fn viscosity_is_dissipative_and_only_in_compression() {
        let x = Vector3::new(1e-4, 2e-5, 0.0);
        let approaching = Vector3::new(-3.0, 0.5, 0.0);
        let f = viscosity_pair(x, approaching, -1e12, 1e-12, 2700.0, 6000.0, 1.6e-4, 1.0, 2.0);
        assert!(f.dot(&approaching) < 0.0, "{f}");
        assert!(f.dot(&x) > 0.0, "repulsive: {f}");
        assert_eq!(viscosity_pair(x, -approaching, -1e12, 1e-12, 2700.0, 6000.0, 1.6e-4, 1.0, 2.0), Vector3::zeros());
    }
}
