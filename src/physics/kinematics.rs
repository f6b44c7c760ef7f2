//! Deformation gradient, rates and PK1 stress of one particle (SPEC §2, §3).

use nalgebra::{Matrix3, Vector3};

use super::kernel::KernelCorrection;

/// `det(I + H) - 1` without cancellation: `tr H + (tr(H)^2 - tr(H^2))/2 + det H` (SPEC §2; keeps
/// `J - 1` accurate in f32 where `F = I + H` is near the identity).
pub fn det_minus_one(h: &Matrix3<f64>) -> f64 {
    let tr = h.trace();
    let tr2 = (h * h).trace();
    tr + 0.5 * (tr * tr - tr2) + h.determinant()
}

/// Raw sums of a gathered field over neighbours: `a = sum_j V_j (f_j - f_i) (x) gradWt_ij`,
/// `b = sum_j V_j (f_j - f_i) Wt_ij`.
#[derive(Clone, Copy, Debug)]
pub struct GradientSums {
    pub a: Matrix3<f64>,
    pub b: Vector3<f64>,
}

impl Default for GradientSums {
    fn default() -> Self {
        GradientSums { a: Matrix3::zeros(), b: Vector3::zeros() }
    }
}

impl GradientSums {
    #[inline(always)]
    pub fn add(&mut self, df: Vector3<f64>, vj: f64, w: f64, gw: Vector3<f64>) {
        let g = gw * vj;
        // a += df g^T, each element's product and sum rounded once (`mul_add`, as the cpu engine's
        // deformation loop forms them).
        for c in 0..3 {
            for r in 0..3 {
                self.a[(r, c)] = df[r].mul_add(g[c], self.a[(r, c)]);
            }
        }
        self.b += df * (vj * w);
    }

    /// `sum_j V_j (f_j - f_i) (x) gW_ij` with `gW_ij = L gradWt_ij + c Wt_ij` (SPEC §1, §2).
    pub fn gradient(&self, k: &KernelCorrection) -> Matrix3<f64> {
        self.a * k.l.transpose() + self.b * k.c.transpose()
    }
}

/// Velocity gradient `l = Fdot F^-1`, split into rate of deformation `d = sym(l)` and spin `w = skew(l)`
/// (SPEC §2). Returns `None` where `F` is singular.
pub fn rate_of_deformation(f: &Matrix3<f64>, fdot: &Matrix3<f64>) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let finv = f.try_inverse()?;
    let l = fdot * finv;
    let lt = l.transpose();
    Some(((l + lt) * 0.5, (l - lt) * 0.5))
}

/// First Piola-Kirchhoff stress `P = J sigma F^-T` (SPEC §3).
pub fn pk1(sigma: &Matrix3<f64>, f: &Matrix3<f64>, j: f64) -> Matrix3<f64> {
    match f.try_inverse() {
        Some(finv) => sigma * finv.transpose() * j,
        None => Matrix3::zeros(),
    }
}
