//! Electromagnetic loading of the ring (SPEC §8): coaxial-loop inductances, ring resistance, the radial
//! magnetic force and Joule heating, as pure f64 functions in SI units.
//!
//! The elliptic integrals come from the arithmetic-geometric mean. Maxwell's mutual inductance and its
//! radial derivative are not evaluated in their textbook forms, whose brackets cancel catastrophically
//! for far-apart loops (small `k`; e.g. relative errors of 2e-11 at `m = 1e-2`): both are written with
//! `X(m) = (1 - m/2) K - E = K sum_{n>=1} 2^(n-1) c_n^2`, which the AGM gives without cancellation
//! (`c_{n+1} = c_n^2 / (4 a_{n+1})`), and the AGM starts from the complementary parameter
//! `1 - m = ((a - r)^2 + z^2) / ((a + r)^2 + z^2)` formed without cancellation, so both keep ~1e-15
//! relative precision (checked against 40-digit values) from far-apart loops to a wire's width apart.

/// Vacuum permeability `mu0 = 4 pi 1e-7` (SPEC §8) [H/m].
pub const MU0: f64 = 4.0e-7 * std::f64::consts::PI;

/// Most AGM iterations (f64 converges in <= 7 for 1 - m >= 1e-12, 8 at 1e-20; the cap only guards NaN input).
const AGM_MAX_ITERATIONS: usize = 64;

/// `(K(m), E(m), X(m))` with `X = (1 - m/2) K - E` computed without cancellation, given `m` and its
/// complement `mc = 1 - m` (passed separately so that near `m = 1` it can carry more digits than `1 - m`)
/// (SPEC §8; AGM with the stable recurrence `c_{n+1} = c_n^2 / (4 a_{n+1})`, `c_0^2 = m`).
/// `m >= 1` (or `mc <= 0`) gives `(inf, 1, inf)`.
fn elliptic_k_e_x(m: f64, mc: f64) -> (f64, f64, f64) {
    if m >= 1.0 || mc <= 0.0 {
        return (f64::INFINITY, 1.0, f64::INFINITY);
    }
    let mut a = 1.0_f64;
    let mut b = mc.sqrt();
    let mut c2 = m; // c_n^2
    let mut weight = 0.5; // 2^(n-1)
    let mut tail = 0.0; // sum_{n>=1} 2^(n-1) c_n^2
    for _ in 0..AGM_MAX_ITERATIONS {
        if (a - b).abs() <= 1e-15 * a {
            break;
        }
        let a1 = 0.5 * (a + b);
        let b1 = (a * b).sqrt();
        let c = c2 / (4.0 * a1); // c_{n+1}
        c2 = c * c;
        weight *= 2.0;
        tail += weight * c2;
        a = a1;
        b = b1;
    }
    let k = std::f64::consts::PI / (a + b);
    (k, k * (1.0 - 0.5 * m - tail), k * tail)
}

/// Complete elliptic integrals (K(m), E(m)), parameter m = k^2 in [0, 1), by the AGM (SPEC §8, Maxwell's formula).
///
/// `m >= 1` is never asked for physically and gives `(inf, 1)`.
pub fn elliptic_k_e(m: f64) -> (f64, f64) {
    let (k, e, _) = elliptic_k_e_x(m, 1.0 - m);
    (k, e)
}

/// Mutual inductance of coaxial circular loops of radii r and a, axial offset z (SPEC §8 `M_loop`, Maxwell) [H].
///
/// `M = mu0 sqrt(r a) [(2/k - k) K - (2/k) E] = mu0 sqrt((r + a)^2 + z^2) X(m)`, `m = k^2 = 4 r a / ((r + a)^2 + z^2)`:
/// the second form is the same expression without the small-`k` cancellation.
pub fn loop_mutual_inductance(r: f64, a: f64, z: f64) -> f64 {
    let d_plus = (r + a) * (r + a) + z * z;
    if d_plus <= 0.0 {
        return 0.0;
    }
    let d_minus = (a - r) * (a - r) + z * z;
    let (_, _, x) = elliptic_k_e_x(4.0 * r * a / d_plus, d_minus / d_plus);
    MU0 * d_plus.sqrt() * x
}

/// d/dr of loop_mutual_inductance in the first radius r, = 2 pi r B_z(r, z) / I of loop a (SPEC §8, eq. 33) [H/m].
///
/// `dM/dr = mu0 r / sqrt(D+) [K + (a^2 - r^2 - z^2) / D- E]`, `D+- = (a +- r)^2 + z^2`, evaluated as
/// `mu0 r / sqrt(D+) [2 a^2 (a^2 - r^2 + z^2) K / D+ - (a^2 - r^2 - z^2) X] / D-` (identical, no small-`k`
/// cancellation). Infinite on the other loop's wire (`r = a`, `z = 0`).
pub fn loop_mutual_inductance_dr(r: f64, a: f64, z: f64) -> f64 {
    let d_plus = (r + a) * (r + a) + z * z;
    let d_minus = (a - r) * (a - r) + z * z;
    if d_plus <= 0.0 {
        return 0.0;
    }
    let (k, _, x) = elliptic_k_e_x(4.0 * r * a / d_plus, d_minus / d_plus);
    let (a2, r2, z2) = (a * a, r * r, z * z);
    let bracket = (2.0 * a2 * (a2 - r2 + z2) * k / d_plus - (a2 - r2 - z2) * x) / d_minus;
    MU0 * r / d_plus.sqrt() * bracket
}

/// Mean current section A(r) = A0 r0 / r (volume conserved; SPEC §8 `A(t)`) [m^2].
pub fn current_section(area0: f64, r0: f64, r: f64) -> f64 {
    area0 * r0 / r
}

/// Ring self-inductance L22 = mu0 r (ln(8 r / r_w) - 7/4), r_w = sqrt(A / pi) (SPEC §8, eq. 31) [H].
pub fn ring_self_inductance(r: f64, area: f64) -> f64 {
    let r_w = (area / std::f64::consts::PI).sqrt();
    MU0 * r * ((8.0 * r / r_w).ln() - 1.75)
}

/// Total derivative dL22/dr with A = A0 r0 / r: mu0 (ln(8 r / r_w) - 7/4 + 3/2) (SPEC §8, d/dr of eq. 31) [H/m].
///
/// `r_w` shrinks as the ring grows. This is exactly `d/dr ring_self_inductance(r, current_section(area0, r0, r))`,
/// as the circuit's energy balance (`d(L22 I2)/dt` and the force `0.5 I2^2 dL22/dr`) needs:
/// `ln(8 r / r_w) = ln 8 + 1.5 ln r - 0.5 ln(A0 r0 / pi)`.
pub fn ring_self_inductance_dr(r: f64, area0: f64, r0: f64) -> f64 {
    let r_w = (current_section(area0, r0, r) / std::f64::consts::PI).sqrt();
    MU0 * ((8.0 * r / r_w).ln() - 1.75 + 1.5)
}

/// Resistivity eta(T) = eta0 (1 + alpha (T - t_ref)) (SPEC §8 `eta_e(T)`, linear in T) [Ohm m].
pub fn resistivity(eta0: f64, alpha: f64, t_ref: f64, temp: f64) -> f64 {
    eta0 * (1.0 + alpha * (temp - t_ref))
}

/// Ring resistance R2 = eta 2 pi r / A (SPEC §8, eq. 34) [Ohm].
pub fn ring_resistance(eta: f64, r: f64, area: f64) -> f64 {
    eta * 2.0 * std::f64::consts::PI * r / area
}

/// Generalised radial magnetic force on the ring radius Q_r = I1 I2 dM/dr + 0.5 I2^2 dL22/dr (SPEC §8, eq. 30) [N].
pub fn radial_force(i1: f64, i2: f64, dm_dr: f64, dl22_dr: f64) -> f64 {
    i1 * i2 * dm_dr + 0.5 * i2 * i2 * dl22_dr
}

/// Joule heating rate of the ring Tdot = R2 I2^2 / (m_ring Cp) (SPEC §8, eq. 34 first term) [K/s].
pub fn joule_heating_rate(r2: f64, i2: f64, m_ring: f64, cp: f64) -> f64 {
    r2 * i2 * i2 / (m_ring * cp)
}

/// A coil: turns as coaxial loops `[radius, z]` (z from the ring's mid-plane) and the wire radius (SPEC §8) [m].
#[derive(Clone, Debug, PartialEq)]
pub struct Coil {
    /// `[radius, z]` of each turn [m].
    pub turns: Vec<[f64; 2]>,
    /// Radius of the coil's wire, for the turns' self-inductance [m].
    pub wire_radius: f64,
}

impl Coil {
    /// Single-layer helix of `n` turns of `radius`, `pitch`, centred: z_k = (k - (n-1)/2) pitch (SPEC §8) [m].
    pub fn helix(n: usize, radius: f64, pitch: f64, wire_radius: f64) -> Coil {
        let mid = 0.5 * (n as f64 - 1.0);
        let turns = (0..n).map(|k| [radius, (k as f64 - mid) * pitch]).collect();
        Coil { turns, wire_radius }
    }

    /// Mutual inductance of the coil and a ring loop of radius r at z = 0, summed over turns (SPEC §8 `M = L12`) [H].
    pub fn mutual(&self, r: f64) -> f64 {
        self.turns.iter().map(|&[a, z]| loop_mutual_inductance(r, a, z)).sum()
    }

    /// Its derivative d/dr, summed over turns (SPEC §8 `dM/dr`, eq. 33) [H/m].
    pub fn mutual_dr(&self, r: f64) -> f64 {
        self.turns.iter().map(|&[a, z]| loop_mutual_inductance_dr(r, a, z)).sum()
    }

    /// Coil self-inductance: turns' mu0 a (ln(8a/wire) - 7/4) plus sum_{k != l} M_kl (SPEC §8, part of `L11`) [H].
    pub fn self_inductance(&self) -> f64 {
        let w = self.wire_radius;
        let mut l = 0.0;
        for (k, &[ak, zk]) in self.turns.iter().enumerate() {
            l += MU0 * ak * ((8.0 * ak / w).ln() - 1.75);
            for (j, &[aj, zj]) in self.turns.iter().enumerate() {
                if j != k {
                    l += loop_mutual_inductance(ak, aj, zk - zj);
                }
            }
        }
        l
    }
}

#[cfg(test)]
#[allow(clippy::excessive_precision)] // reference values quoted to the digits of their source
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const MM: f64 = 1e-3;
    const RADII: [f64; 4] = [12.0, 15.5, 17.0, 25.0];
    const COIL_RADII: [f64; 3] = [5.0, 11.0, 14.0];
    const OFFSETS: [f64; 5] = [0.0, 1.0, -1.0, 2.0, 5.0];
    /// Points of the periodic trapezoid rule (exponentially convergent; the nearest grid point, 1 mm from
    /// the other wire, needs a few hundred).
    const QUAD_POINTS: usize = 1 << 15;

    /// Neumaier-compensated periodic trapezoid rule over [0, 2 pi).
    fn trapezoid(f: impl Fn(f64) -> f64) -> f64 {
        let h = 2.0 * PI / QUAD_POINTS as f64;
        let (mut s, mut comp) = (0.0_f64, 0.0_f64);
        for j in 0..QUAD_POINTS {
            let v = f(j as f64 * h);
            let t = s + v;
            comp += if s.abs() >= v.abs() { (s - t) + v } else { (v - t) + s };
            s = t;
        }
        (s + comp) * h
    }

    /// Neumann's formula for two coaxial loops.
    fn neumann(r: f64, a: f64, z: f64) -> f64 {
        MU0 * r * a / 2.0 * trapezoid(|p| p.cos() / (r * r + a * a + z * z - 2.0 * r * a * p.cos()).sqrt())
    }

    /// `2 pi r B_z(r, z) / I` of a loop of radius a, by Biot-Savart quadrature (the paper's eq. 33).
    fn biot_savart_dm_dr(r: f64, a: f64, z: f64) -> f64 {
        let bz = MU0 * a / (4.0 * PI)
            * trapezoid(|p| (a - r * p.cos()) / (r * r + a * a + z * z - 2.0 * a * r * p.cos()).powf(1.5));
        2.0 * PI * r * bz
    }

    fn grid() -> impl Iterator<Item = (f64, f64, f64)> {
        RADII.iter().flat_map(|&r| {
            COIL_RADII.iter().flat_map(move |&a| OFFSETS.iter().map(move |&z| (r * MM, a * MM, z * MM)))
        })
    }

    fn rel(x: f64, y: f64) -> f64 {
        (x - y).abs() / y.abs()
    }

    #[test]
    fn elliptic_known_values() {
        let cases = [
            (0.0, PI / 2.0, PI / 2.0),
            (0.5, 1.8540746773013719, 1.3506438810476755),
            (0.9, 2.5780921133481733, 1.1047747327040733),
        ];
        let mut worst = 0.0_f64;
        for (m, k_ref, e_ref) in cases {
            let (k, e) = elliptic_k_e(m);
            worst = worst.max((k - k_ref).abs()).max((e - e_ref).abs());
            assert!((k - k_ref).abs() <= 1e-14, "K({m}) = {k:e}, want {k_ref:e}");
            assert!((e - e_ref).abs() <= 1e-14, "E({m}) = {e:e}, want {e_ref:e}");
        }
        eprintln!("elliptic_k_e: max abs error {worst:.2e}");
        // Legendre's relation E K' + E' K - K K' = pi/2 (m' = 1 - m) over the whole range, near 0 and 1 too
        let mut worst_legendre = 0.0_f64;
        for m in [1e-12, 1e-6, 0.01, 0.1, 0.3, 0.7, 0.99, 1.0 - 1e-6] {
            let (k, e) = elliptic_k_e(m);
            let (k1, e1) = elliptic_k_e(1.0 - m);
            let d = (e * k1 + e1 * k - k * k1 - PI / 2.0).abs();
            worst_legendre = worst_legendre.max(d);
            assert!(d <= 1e-13, "Legendre's relation off by {d:e} at m = {m}");
        }
        eprintln!("elliptic_k_e: Legendre relation max abs error {worst_legendre:.2e}");
        assert_eq!(elliptic_k_e(1.0).0, f64::INFINITY);
        assert!(elliptic_k_e(1.0 - 1e-15).0.is_finite());
    }

    #[test]
    fn maxwell_matches_neumann_quadrature() {
        let mut worst = 0.0_f64;
        for (r, a, z) in grid() {
            let e = rel(loop_mutual_inductance(r, a, z), neumann(r, a, z));
            worst = worst.max(e);
            assert!(e <= 1e-6, "M({r}, {a}, {z}): rel error {e:e}");
        }
        eprintln!("M vs Neumann quadrature: max rel error {worst:.2e} over the grid");
        assert!(worst <= 1e-12, "far worse than expected: {worst:e}");
        // the textbook form agrees where it does not cancel (circuit-start coil turn vs the ring)
        let (r, a, z) = (15.5 * MM, 11.0 * MM, 2.0 * MM);
        let m = 4.0 * r * a / ((r + a).powi(2) + z * z);
        let k = m.sqrt();
        let (kk, ee) = elliptic_k_e(m);
        let textbook = MU0 * (r * a).sqrt() * ((2.0 / k - k) * kk - 2.0 / k * ee);
        assert!(rel(loop_mutual_inductance(r, a, z), textbook) <= 1e-13);
        // far apart (m ~ 1e-4 .. 1e-6), where the textbook form loses most digits: still exact
        let mut worst_far = 0.0_f64;
        for (r, a, z) in [(25.0, 1.0, 100.0), (25.0, 0.5, 400.0), (200.0, 1.0, 0.0)] {
            let (r, a, z) = (r * MM, a * MM, z * MM);
            let e = rel(loop_mutual_inductance(r, a, z), neumann(r, a, z));
            worst_far = worst_far.max(e);
            assert!(e <= 1e-9, "far M({r}, {a}, {z}): rel error {e:e}");
            // and the dipole limit mu0 pi r^2 a^2 / (2 R^3) holds to O(m)
            let big_r = ((r + a).powi(2) + z * z).sqrt();
            let dipole = MU0 * PI * r * r * a * a / (2.0 * big_r.powi(3));
            assert!(rel(loop_mutual_inductance(r, a, z), dipole) <= 0.1);
        }
        eprintln!("M vs Neumann quadrature, far-apart loops: max rel error {worst_far:.2e}");
        assert_eq!(loop_mutual_inductance(0.0, a, z), 0.0);
    }

    #[test]
    fn dm_dr_matches_biot_savart_quadrature() {
        let mut worst = 0.0_f64;
        for (r, a, z) in grid() {
            let e = rel(loop_mutual_inductance_dr(r, a, z), biot_savart_dm_dr(r, a, z));
            worst = worst.max(e);
            assert!(e <= 1e-6, "dM/dr({r}, {a}, {z}): rel error {e:e}");
        }
        eprintln!("dM/dr vs Biot-Savart quadrature (eq. 33): max rel error {worst:.2e} over the grid");
        assert!(worst <= 1e-12, "far worse than expected: {worst:e}");
        // the form of the brief, mu0 r / sqrt(D+) [K + (a^2 - r^2 - z^2) / D- E], agrees where it does not cancel
        let (r, a, z) = (15.5 * MM, 11.0 * MM, 2.0 * MM);
        let d_plus = (a + r).powi(2) + z * z;
        let d_minus = (a - r).powi(2) + z * z;
        let (kk, ee) = elliptic_k_e(4.0 * r * a / d_plus);
        let textbook = MU0 * r / d_plus.sqrt() * (kk + (a * a - r * r - z * z) / d_minus * ee);
        assert!(rel(loop_mutual_inductance_dr(r, a, z), textbook) <= 1e-13);
        // far apart and close to the wire
        let mut worst_extra = 0.0_f64;
        for (r, a, z) in [(25.0, 1.0, 100.0), (200.0, 1.0, 0.0), (15.5, 15.0, 0.1), (15.5, 15.4, 0.0)] {
            let (r, a, z) = (r * MM, a * MM, z * MM);
            let e = rel(loop_mutual_inductance_dr(r, a, z), biot_savart_dm_dr(r, a, z));
            worst_extra = worst_extra.max(e);
            assert!(e <= 1e-9, "dM/dr({r}, {a}, {z}): rel error {e:e}");
        }
        eprintln!("dM/dr vs Biot-Savart quadrature, far apart / near the wire: max rel error {worst_extra:.2e}");
    }

    #[test]
    fn loops_match_forty_digit_values() {
        // (r, a, z) [mm], M [H], dM/dr [H/m]: mpmath at 40 digits (ellipk, ellipe of the textbook form and
        // its numerical derivative), from far apart (m ~ 3e-4) to 10 um from the other wire (m ~ 1 - 1e-7)
        let cases = [
            (25.0, 1.0, 100.0, 1.1263141713775963309e-12, 8.21562541202618486e-11),
            (25.0, 0.5, 400.0, 4.7910317295743399303e-15, 3.8104548854919082661e-13),
            (200.0, 1.0, 0.0, 9.8696969300763874354e-12, -4.934940995471018387e-11),
            (15.5, 11.0, 2.0, 1.8485683185444947292e-8, -1.6263741747073524972e-6),
            (15.5, 15.4, 0.0, 9.9398356764956357775e-8, -0.00019029761036554300146),
            (15.5, 15.0, 0.1, 6.6652063525947729443e-8, -0.000034009630125471522802),
            (12.0, 11.0, 0.0, 3.6480903924375989433e-8, -0.000012171258970174476411),
            (25.0, 5.0, 5.0, 1.8831437198016963245e-9, -6.7929544896025250502e-8),
            (15.5, 15.5, 0.01, 1.446320307899811187e-7, 5.293867068388490952e-6),
        ];
        let (mut worst_m, mut worst_dm) = (0.0_f64, 0.0_f64);
        for (r, a, z, m_ref, dm_ref) in cases {
            let (r, a, z) = (r * MM, a * MM, z * MM);
            let em = rel(loop_mutual_inductance(r, a, z), m_ref);
            let edm = rel(loop_mutual_inductance_dr(r, a, z), dm_ref);
            worst_m = worst_m.max(em);
            worst_dm = worst_dm.max(edm);
            assert!(em <= 1e-14 && edm <= 1e-14, "({r}, {a}, {z}): M rel error {em:e}, dM/dr {edm:e}");
        }
        eprintln!("vs 40-digit values: M max rel error {worst_m:.2e}, dM/dr {worst_dm:.2e}");
    }

    #[test]
    fn dm_dr_matches_finite_difference() {
        let h = 1e-7;
        let mut worst = 0.0_f64;
        for (r, a, z) in grid() {
            let fd = (loop_mutual_inductance(r + h, a, z) - loop_mutual_inductance(r - h, a, z)) / (2.0 * h);
            let e = rel(loop_mutual_inductance_dr(r, a, z), fd);
            worst = worst.max(e);
            assert!(e <= 1e-7, "dM/dr({r}, {a}, {z}) vs finite difference: rel error {e:e}");
        }
        eprintln!("dM/dr vs central difference of M (h = 1e-7 m): max rel error {worst:.2e}");
    }

    #[test]
    fn ring_self_inductance_eq31_and_total_derivative() {
        // eq. 31 written out: r_w = sqrt(A / pi), hand values (python) for the 15.5 mm ring and at 20 mm
        let area0 = 0.5 * MM * 1.0 * MM;
        let r0 = 15.5 * MM;
        let l0 = ring_self_inductance(r0, area0);
        assert!(rel(l0, 7.770152824703466e-08) <= 1e-14, "{l0:e}");
        let r1 = 20.0 * MM;
        let a1 = current_section(area0, r0, r1);
        assert!(rel(a1, 3.875e-7) <= 1e-14);
        let l1 = ring_self_inductance(r1, a1);
        assert!(rel(l1, 1.0986924787447606e-07) <= 1e-14, "{l1:e}");
        for (r, area) in [(r0, area0), (r1, a1)] {
            let by_hand = 4e-7 * PI * r * ((8.0 * r * (PI / area).sqrt()).ln() - 7.0 / 4.0);
            assert!(rel(ring_self_inductance(r, area), by_hand) <= 1e-14);
        }
        // total derivative vs central difference of r -> L22(r, A(r))
        let l_of = |r: f64| ring_self_inductance(r, current_section(area0, r0, r));
        let h = 1e-7;
        let mut worst = 0.0_f64;
        for r in [12.0 * MM, r0, r1, 30.0 * MM] {
            let fd = (l_of(r + h) - l_of(r - h)) / (2.0 * h);
            let e = rel(ring_self_inductance_dr(r, area0, r0), fd);
            worst = worst.max(e);
            assert!(e <= 1e-7, "dL22/dr at {r}: rel error {e:e}");
        }
        eprintln!("dL22/dr vs central difference: max rel error {worst:.2e}");
        // the partial derivative at fixed A (missing the 3/2) would be off by mu0 * 3/2 ~ 2e-6 H/m
        let partial = MU0 * ((8.0 * r0 / (area0 / PI).sqrt()).ln() - 1.75 + 1.0);
        assert!(rel(partial, ring_self_inductance_dr(r0, area0, r0)) > 1e-2);
    }

    #[test]
    fn coil_helix_mutual_and_self_inductance() {
        let coil = Coil::helix(3, 11.0 * MM, 2.0 * MM, 0.5 * MM);
        assert_eq!(coil.turns, vec![[11.0 * MM, -2.0 * MM], [11.0 * MM, 0.0], [11.0 * MM, 2.0 * MM]]);
        assert_eq!(coil.wire_radius, 0.5 * MM);
        let even = Coil::helix(2, 5.0, 1.0, 0.1);
        assert_eq!(even.turns, vec![[5.0, -0.5], [5.0, 0.5]]);

        let r = 15.5 * MM;
        let sum: f64 = [-2.0, 0.0, 2.0].iter().map(|&z| loop_mutual_inductance(r, 11.0 * MM, z * MM)).sum();
        assert!(rel(coil.mutual(r), sum) <= 1e-15);
        let sum_dr: f64 = [-2.0, 0.0, 2.0].iter().map(|&z| loop_mutual_inductance_dr(r, 11.0 * MM, z * MM)).sum();
        assert!(rel(coil.mutual_dr(r), sum_dr) <= 1e-15);

        let single = Coil::helix(1, 11.0 * MM, 2.0 * MM, 0.5 * MM);
        assert_eq!(single.turns, vec![[11.0 * MM, 0.0]]);
        let by_hand = 4e-7 * PI * 11e-3 * ((8.0 * 11e-3 / 0.5e-3_f64).ln() - 1.75);
        assert!(rel(single.self_inductance(), by_hand) <= 1e-14);

        // three turns: 3 L_turn + 2 (2 M(2 mm) + M(4 mm))
        let m2 = loop_mutual_inductance(11.0 * MM, 11.0 * MM, 2.0 * MM);
        let m4 = loop_mutual_inductance(11.0 * MM, 11.0 * MM, 4.0 * MM);
        let l = coil.self_inductance();
        assert!(rel(l, 3.0 * by_hand + 2.0 * (2.0 * m2 + m4)) <= 1e-14);

        eprintln!(
            "circuit-start coil (3 turns, a = 11 mm, pitch 2 mm, wire 0.5 mm): L_coil = {:.9e} H; \
             at r = 15.5 mm: M = {:.9e} H, dM/dr = {:.9e} H/m; L22(15.5 mm, 0.5 mm^2) = {:.9e} H, \
             dL22/dr = {:.9e} H/m",
            l,
            coil.mutual(r),
            coil.mutual_dr(r),
            ring_self_inductance(r, 0.5e-6),
            ring_self_inductance_dr(r, 0.5e-6, r),
        );
    }

    #[test]
    fn resistance_heating_force_exact() {
        assert_eq!(resistivity(3.66e-8, 0.0039, 293.0, 293.0), 3.66e-8);
        assert!(rel(resistivity(3.66e-8, 0.0039, 293.0, 493.0), 3.66e-8 * 1.78) <= 1e-15);
        // 15.5 mm ring, 0.5 mm^2, 293 K: 3.66e-8 * 2 pi 0.0155 / 0.5e-6 (by hand, python)
        let r2 = ring_resistance(resistivity(3.66e-8, 0.0039, 293.0, 293.0), 15.5e-3, 0.5e-6);
        assert!(rel(r2, 0.007128902049525958) <= 1e-15, "{r2:e}");
        assert_eq!(radial_force(3.0, -2.0, 0.5, 0.25), -2.5);
        assert_eq!(radial_force(0.0, 4.0, 1.0, 0.5), 4.0);
        assert_eq!(joule_heating_rate(2.0, 3.0, 0.5, 4.0), 9.0);
        assert_eq!(current_section(2.0, 3.0, 4.0), 1.5);
    }
}
