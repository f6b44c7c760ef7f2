// em.wgsl: the electromagnetic loading laws of SPEC §8 in f32, functions only (no bindings, no entry points);
// appended to the passes that use them (loading.wgsl; shaders.rs FRAGMENTS). Every function mirrors the f64 function of the same name in src/physics/em.rs
// (named in its doc comment), in SI units.

/// `pi` (f32).
const EM_PI: f32 = 3.14159265358979;
/// Vacuum permeability `mu0 = 4 pi 1e-7` (SPEC §8; mirrors physics::em::MU0) [H/m].
const MU0: f32 = 1.2566370614359173e-6;
/// Stands for the f64 code's infinity (WGSL constant expressions may not be infinite).
const EM_HUGE: f32 = 3.0e38;
/// Most AGM iterations in f32 (converges in <= 5 for the m of a ring and its coil).
const AGM_ITERATIONS: u32 = 10u;

/// `(K(m), E(m), X(m))`, `X = (1 - m/2) K - E` without cancellation, from `m` and `mc = 1 - m` (SPEC §8;
/// AGM with `c_{n+1} = c_n^2 / (4 a_{n+1})`; mirrors physics::em::elliptic_k_e_x). `m >= 1` gives K = EM_HUGE.
fn elliptic_k_e_x(m: f32, mc: f32) -> vec3f {
    if (m >= 1.0 || mc <= 0.0) {
        return vec3f(EM_HUGE, 1.0, EM_HUGE);
    }
    var a = 1.0;
    var b = sqrt(mc);
    var c2 = m;
    var weight = 0.5;
    var tail = 0.0;
    for (var it = 0u; it < AGM_ITERATIONS; it++) {
        if (abs(a - b) <= 1e-7 * a) {
            break;
        }
        let a1 = 0.5 * (a + b);
        let b1 = sqrt(a * b);
        let c = c2 / (4.0 * a1);
        c2 = c * c;
        weight *= 2.0;
        tail += weight * c2;
        a = a1;
        b = b1;
    }
    let k = EM_PI / (a + b);
    return vec3f(k, k * (1.0 - 0.5 * m - tail), k * tail);
}

/// Complete elliptic integrals `(K(m), E(m))` of parameter `m = k^2` in [0, 1), by the arithmetic-geometric
/// mean (SPEC §8, for Maxwell's formula; mirrors physics::em::elliptic_k_e).
fn elliptic_k_e(m: f32) -> vec2f {
    return elliptic_k_e_x(m, 1.0 - m).xy;
}

/// Mutual inductance of coaxial loops of radii `r` and `a`, axial offset `z`: Maxwell's formula written as
/// `mu0 sqrt((r + a)^2 + z^2) X(m)`, without the small-`k` cancellation (SPEC §8 `M_loop`; mirrors
/// physics::em::loop_mutual_inductance) [H].
fn loop_mutual_inductance(r: f32, a: f32, z: f32) -> f32 {
    let d_plus = (r + a) * (r + a) + z * z;
    if (d_plus <= 0.0) {
        return 0.0;
    }
    let d_minus = (a - r) * (a - r) + z * z;
    let kex = elliptic_k_e_x(4.0 * r * a / d_plus, d_minus / d_plus);
    return MU0 * sqrt(d_plus) * kex.z;
}

/// `d/dr` of the mutual inductance of coaxial loops of radii `r` and `a`, axial offset `z`
/// (`= 2 pi r B_z(r, z) / I`, the paper's eq. 33, SPEC §8; mirrors physics::em::loop_mutual_inductance_dr) [H/m].
fn loop_mutual_inductance_dr(r: f32, a: f32, z: f32) -> f32 {
    let d_plus = (r + a) * (r + a) + z * z;
    let d_minus = (a - r) * (a - r) + z * z;
    if (d_plus <= 0.0) {
        return 0.0;
    }
    let kex = elliptic_k_e_x(4.0 * r * a / d_plus, d_minus / d_plus);
    let a2 = a * a;
    let r2 = r * r;
    let z2 = z * z;
    let bracket = (2.0 * a2 * (a2 - r2 + z2) * kex.x / d_plus - (a2 - r2 - z2) * kex.z) / d_minus;
    return MU0 * r / sqrt(d_plus) * bracket;
}

/// Mean current section `A(r) = A0 r0 / r` (SPEC §8 `A(t)`; mirrors physics::em::current_section) [m2].
fn current_section(area0: f32, r0: f32, r: f32) -> f32 {
    return area0 * r0 / r;
}

/// Ring self-inductance `L22 = mu0 r (ln(8 r / r_w) - 7/4)`, `r_w = sqrt(A / pi)` (SPEC §8, eq. 31; mirrors
/// physics::em::ring_self_inductance) [H].
fn ring_self_inductance(r: f32, area: f32) -> f32 {
    let r_w = sqrt(area / EM_PI);
    return MU0 * r * (log(8.0 * r / r_w) - 1.75);
}

/// Total derivative `dL22/dr = mu0 (ln(8 r / r_w) - 7/4 + 3/2)` with `A = A0 r0 / r` (SPEC §8, eq. 31
/// differentiated; mirrors physics::em::ring_self_inductance_dr) [H/m].
fn ring_self_inductance_dr(r: f32, area0: f32, r0: f32) -> f32 {
    let r_w = sqrt(area0 * r0 / r / EM_PI);
    return MU0 * (log(8.0 * r / r_w) - 1.75 + 1.5);
}

/// Resistivity `eta(T) = eta0 (1 + alpha (T - t_ref))` (SPEC §8 `eta_e(T)`; mirrors physics::em::resistivity) [Ohm m].
fn resistivity(eta0: f32, alpha: f32, t_ref: f32, temp: f32) -> f32 {
    return eta0 * (1.0 + alpha * (temp - t_ref));
}

/// Ring resistance `R2 = eta 2 pi r / A` (SPEC §8, eq. 34; mirrors physics::em::ring_resistance) [Ohm].
fn ring_resistance(eta: f32, r: f32, area: f32) -> f32 {
    return eta * 2.0 * EM_PI * r / area;
}

/// Generalised radial magnetic force `Q_r = I1 I2 dM/dr + 0.5 I2^2 dL22/dr` (SPEC §8, eq. 30; mirrors
/// physics::em::radial_force) [N].
fn radial_force(i1: f32, i2: f32, dm_dr: f32, dl22_dr: f32) -> f32 {
    return i1 * i2 * dm_dr + 0.5 * i2 * i2 * dl22_dr;
}

/// Joule heating rate of the ring `Tdot = R2 I2^2 / (m_ring Cp)` (SPEC §8, eq. 34 first term; mirrors
/// physics::em::joule_heating_rate) [K/s].
fn joule_heating_rate(r2: f32, i2: f32, m_ring: f32, cp: f32) -> f32 {
    return r2 * i2 * i2 / (m_ring * cp);
}
