//! Cubic B-spline kernel and its per-particle normalisation/correction (SPEC §1).
//!
//! Every normalised gradient is written in one form, `gW_ij = L_i gradWt_ij + c_i Wt_ij`:
//! * `shepard`:   `L_i = I / S_i`, `c_i = -grad S_i / S_i^2`;
//! * `corrected`: `L_i = G_i^-T`, `c_i = 0`.
//!
//! The per-particle pieces `(L_i, c_i, 1/S_i)` are all a pass needs; per pair only the neighbour index is
//! stored and `Wt_ij`, `gradWt_ij` are recomputed from reference positions.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Kernel normalisation mode (SPEC §1, config `kernel.mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelMode {
    Shepard,
    Corrected,
}

impl KernelMode {
    pub fn as_str(self) -> &'static str {
        match self {
            KernelMode::Shepard => "shepard",
            KernelMode::Corrected => "corrected",
        }
    }
}

/// Below this many active neighbours a `corrected` particle falls back to `shepard` (SPEC §7).
pub const MIN_CORRECTED_NEIGHBOURS: u32 = 6;
/// Below this determinant of `G_i` (dimensionless, 1 in the bulk) the correction is not trusted.
pub const MIN_CORRECTION_DET: f64 = 1e-2;

/// Cubic B-spline `W(q)` without the `1/(pi h^3)` factor (SPEC §1).
pub fn spline(q: f64) -> f64 {
    if q < 1.0 {
        1.0 - 1.5 * q * q + 0.75 * q * q * q
    } else if q < 2.0 {
        0.25 * (2.0 - q).powi(3)
    } else {
        0.0
    }
}

/// `dW/dq` of the cubic B-spline without the `1/(pi h^3)` factor (SPEC §1).
pub fn spline_dq(q: f64) -> f64 {
    if q < 1.0 {
        -3.0 * q + 2.25 * q * q
    } else if q < 2.0 {
        -0.75 * (2.0 - q) * (2.0 - q)
    } else {
        0.0
    }
}

/// Raw kernel value and gradient w.r.t. `X_i` for the pair `(i, j)`: `(Wt_ij, grad Wt_ij)` (SPEC §1).
/// `xij = X_i - X_j`.
pub fn kernel_pair(xij: Vector3<f64>, h: f64) -> (f64, Vector3<f64>) {
    Spline::new(h).pair(xij)
}

/// The cubic B-spline of one smoothing length with its constants folded, for the hot loops.
#[derive(Clone, Copy, Debug)]
pub struct Spline {
    inv_h: f64,
    /// `1/(pi h^3)`
    cw: f64,
    /// `1/(pi h^4)`
    cg: f64,
}

impl Spline {
    pub fn new(h: f64) -> Self {
        let cw = 1.0 / (std::f64::consts::PI * h * h * h);
        Spline { inv_h: 1.0 / h, cw, cg: cw / h }
    }

    /// `(Wt_ij, grad Wt_ij)` for `xij = X_i - X_j` (SPEC §1).
    #[inline]
    pub fn pair(&self, xij: Vector3<f64>) -> (f64, Vector3<f64>) {
        let r = xij.norm();
        let q = r * self.inv_h;
        let (w, dw) = if q < 1.0 {
            (1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q)
        } else if q < 2.0 {
            let a = 2.0 - q;
            (0.25 * a * a * a, -0.75 * a * a)
        } else {
            (0.0, 0.0)
        };
        if r <= 0.0 {
            return (self.cw * w, Vector3::zeros());
        }
        (self.cw * w, xij * (self.cg * dw / r))
    }

    /// `pair` for a whole neighbour row at once, branch-free so that the compiler can vectorise it:
    /// `w[k], g[k]` from `d[k] = X_i - X_j`.
    pub fn rows(&self, d: &[Vector3<f64>], w: &mut [f64], g: &mut [Vector3<f64>]) {
        for ((d, w), g) in d.iter().zip(w.iter_mut()).zip(g.iter_mut()) {
            let r = d.norm();
            let q = r * self.inv_h;
            let a = (2.0 - q).max(0.0);
            let inner = q < 1.0;
            let wq = if inner { 1.0 - 1.5 * q * q + 0.75 * q * q * q } else { 0.25 * a * a * a };
            let dq = if inner { -3.0 * q + 2.25 * q * q } else { -0.75 * a * a };
            *w = self.cw * wq;
            *g = d * if r > 0.0 { self.cg * dq / r } else { 0.0 };
        }
    }
}

/// `Wt(0)`, the self term of the Shepard sum.
pub fn kernel_self(h: f64) -> f64 {
    1.0 / (std::f64::consts::PI * h * h * h)
}

/// Per-particle normalisation: `gW_ij = l * gradWt_ij + c * Wt_ij`; `inv_s = 1/S_i` (used by XSPH).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelCorrection {
    pub l: Matrix3<f64>,
    pub c: Vector3<f64>,
    pub inv_s: f64,
    /// true where `corrected` was asked for but the particle fell back to `shepard` (SPEC §7).
    pub fallback: bool,
}

impl KernelCorrection {
    /// The normalised gradient `gW_ij` from the raw pair values (SPEC §1).
    pub fn grad(&self, w: f64, gw: Vector3<f64>) -> Vector3<f64> {
        self.l * gw + self.c * w
    }
}

/// Sums over a particle's active neighbours that define its correction (SPEC §1).
#[derive(Clone, Copy, Debug)]
pub struct KernelSums {
    /// `S_i = sum_k V_k Wt_ik`, self included.
    pub s: f64,
    /// `grad S_i = sum_k V_k gradWt_ik`.
    pub grad_s: Vector3<f64>,
    /// `G_i = sum_j V_j (X_j - X_i) (x) gradWt_ij`.
    pub g: Matrix3<f64>,
    pub count: u32,
}

impl KernelSums {
    pub fn new(self_volume: f64, h: f64) -> Self {
        KernelSums { s: self_volume * kernel_self(h), grad_s: Vector3::zeros(), g: Matrix3::zeros(), count: 0 }
    }

    /// Adds neighbour `j` with `xij = X_i - X_j` and volume `vj`.
    pub fn add(&mut self, xij: Vector3<f64>, vj: f64, h: f64) {
        let (w, gw) = kernel_pair(xij, h);
        self.s += vj * w;
        self.grad_s += vj * gw;
        self.g += vj * (-xij) * gw.transpose();
        self.count += 1;
    }
}

/// Shepard normalisation from the sums (SPEC §1, the paper's eq. 23).
pub fn shepard(sums: &KernelSums) -> KernelCorrection {
    let inv_s = 1.0 / sums.s;
    KernelCorrection {
        l: Matrix3::identity() * inv_s,
        c: -sums.grad_s * (inv_s * inv_s),
        inv_s,
        fallback: false,
    }
}

/// The correction of one particle in the requested mode, falling back to `shepard` where `G_i`
/// cannot be inverted (SPEC §1, §7).
pub fn correction(sums: &KernelSums, mode: KernelMode) -> KernelCorrection {
    match mode {
        KernelMode::Shepard => shepard(sums),
        KernelMode::Corrected => {
            let det = sums.g.determinant();
            match sums.g.try_inverse() {
                Some(ginv) if sums.count >= MIN_CORRECTED_NEIGHBOURS && det > MIN_CORRECTION_DET => {
                    KernelCorrection { l: ginv.transpose(), c: Vector3::zeros(), inv_s: 1.0 / sums.s, fallback: false }
                }
                _ => KernelCorrection { fallback: true, ..shepard(sums) },
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_is_continuous_and_normalised() {
        assert!((spline(1.0 - 1e-12) - spline(1.0 + 1e-12)).abs() < 1e-9);
        assert!((spline_dq(1.0 - 1e-12) - spline_dq(1.0 + 1e-12)).abs() < 1e-9);
        assert_eq!(spline(2.0), 0.0);
        // integral of W over R^3 = 1 (1/(pi h^3) normalisation): 4 pi int_0^2 q^2 w(q) dq / pi = 1
        let n = 200_000;
        let dq = 2.0 / n as f64;
        let s: f64 = (0..n).map(|k| { let q = (k as f64 + 0.5) * dq; q * q * spline(q) }).sum::<f64>() * dq;
        assert!((4.0 * s - 1.0).abs() < 1e-8, "{}", 4.0 * s);
    }

    #[test]
    fn gradient_matches_finite_difference() {
        let h = 1.3;
        let x = Vector3::new(0.7, -0.4, 0.9);
        let (_, g) = kernel_pair(x, h);
        for a in 0..3 {
            let mut e = Vector3::zeros();
            e[a] = 1e-6;
            let fd = (kernel_pair(x + e, h).0 - kernel_pair(x - e, h).0) / 2e-6;
            assert!((fd - g[a]).abs() < 1e-8, "{a}: {fd} vs {}", g[a]);
        }
    }
}
