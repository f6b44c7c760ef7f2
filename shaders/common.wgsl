// common.wgsl: layouts and pure functions shared by every pass; the engine prepends this file to each pass.
// Every function mirrors a function of src/physics (named in its doc comment) in f32. Tensors are
// mat3x3f used as in mathematics (`A * B`, `A * v`); WGSL matrices are column-major, so a matrix is built
// from its rows with `mat_rows` and a row is read with `row`.

/// Per-run constants (host mirror: engine::gpu::layout::Params, 64 bytes).
struct Params {
    dt: f32,
    h: f32,
    inv_h: f32,
    /// `1/(pi h^3)`, so `Wt(0) = w_norm`.
    w_norm: f32,
    n: u32,
    /// 0 shepard, 1 corrected (physics::kernel::KernelMode).
    kernel_mode: u32,
    /// Bits MODEL_* (physics::stress::ModelSwitches).
    model: u32,
    n_materials: u32,
    xsph_eps: f32,
    hourglass: f32,
    dmg_s: f32,
    dmg_t: f32,
    dmg_c: f32,
    dmg_ep_threshold: f32,
    _pad0: f32,
    _pad1: f32,
}

/// Material constants, all f32 (host mirror: engine::gpu::layout::GpuMaterial; physics::material::Material
/// plus the derived K, E, nu computed in f64 on the host).
struct Material {
    density: f32,
    shear_modulus: f32,
    jc_a: f32,
    jc_b: f32,
    n: f32,
    jc_c: f32,
    epdot0: f32,
    d_cs: f32,
    e_cs: f32,
    m: f32,
    t_melt: f32,
    t_room: f32,
    gamma: f32,
    c0: f32,
    s1: f32,
    s2: f32,
    cp: f32,
    taylor_quinney: f32,
    bulk: f32,
    youngs: f32,
    poisson: f32,
    _pad: f32,
}

const FLAG_MATERIAL: u32 = 0xffu;
const FLAG_PRESCRIBED: u32 = 0x100u;
const FLAG_FAILED: u32 = 0x200u;

const MODEL_DAMAGE: u32 = 1u;
const MODEL_EXTRA_RATE: u32 = 2u;
const MODEL_HEATING: u32 = 4u;

const KERNEL_CORRECTED: u32 = 1u;
const MIN_CORRECTED_NEIGHBOURS: u32 = 6u;
const MIN_CORRECTION_DET: f32 = 1e-2;
const RETURN_ITERATIONS: u32 = 12u;

/// Whether pair `k` is active, given word `k / 32` of the bitset (SPEC §7; mirrors State::pair_active).
fn bit_set(word: u32, k: u32) -> bool {
    return ((word >> (k & 31u)) & 1u) == 1u;
}

/// Cubic B-spline `W(q)` without `1/(pi h^3)` (SPEC §1; mirrors physics::kernel::spline).
fn spline(q: f32) -> f32 {
    if (q < 1.0) {
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q;
    } else if (q < 2.0) {
        let t = 2.0 - q;
        return 0.25 * t * t * t;
    }
    return 0.0;
}

/// `dW/dq` of the cubic B-spline without `1/(pi h^3)` (SPEC §1; mirrors physics::kernel::spline_dq).
fn spline_dq(q: f32) -> f32 {
    if (q < 1.0) {
        return -3.0 * q + 2.25 * q * q;
    } else if (q < 2.0) {
        let t = 2.0 - q;
        return -0.75 * t * t;
    }
    return 0.0;
}

/// Raw kernel pair `(gradWt_ij, Wt_ij)` packed as vec4, `xij = X_i - X_j` (SPEC §1; mirrors
/// physics::kernel::kernel_pair).
fn kernel_pair(xij: vec3f, inv_h: f32, w_norm: f32) -> vec4f {
    let r = length(xij);
    let q = r * inv_h;
    let w = w_norm * spline(q);
    if (r <= 0.0) {
        return vec4f(0.0, 0.0, 0.0, w);
    }
    let dwdr = w_norm * spline_dq(q) * inv_h;
    return vec4f(xij * (dwdr / r), w);
}

/// Raw kernel value `Wt_ij` only (SPEC §1; the `.0` of physics::kernel::kernel_pair).
fn kernel_value(xij: vec3f, inv_h: f32, w_norm: f32) -> f32 {
    return w_norm * spline(length(xij) * inv_h);
}

/// The matrix with rows `r0, r1, r2`.
fn mat_rows(r0: vec3f, r1: vec3f, r2: vec3f) -> mat3x3f {
    return transpose(mat3x3f(r0, r1, r2));
}

/// Row `a` of `m`.
fn row(m: mat3x3f, a: u32) -> vec3f {
    return vec3f(m[0][a], m[1][a], m[2][a]);
}

/// Outer product `a (x) b`, entries `a_r b_c`.
fn outer(a: vec3f, b: vec3f) -> mat3x3f {
    return mat3x3f(a * b.x, a * b.y, a * b.z);
}

/// Double contraction `a : b = sum a_rc b_rc` (nalgebra `component_mul(..).sum()`).
fn ddot(a: mat3x3f, b: mat3x3f) -> f32 {
    return dot(a[0], b[0]) + dot(a[1], b[1]) + dot(a[2], b[2]);
}

/// Trace (nalgebra `Matrix3::trace`).
fn trace3(a: mat3x3f) -> f32 {
    return a[0][0] + a[1][1] + a[2][2];
}

/// The identity (nalgebra `Matrix3::identity`).
fn identity3() -> mat3x3f {
    return mat3x3f(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 1.0, 0.0), vec3f(0.0, 0.0, 1.0));
}

/// Cofactor matrix, so `inverse(m) = transpose(cofactor(m)) / det(m)` and `m^-T = cofactor(m) / det(m)`.
fn cofactor(m: mat3x3f) -> mat3x3f {
    let r0 = row(m, 0u);
    let r1 = row(m, 1u);
    let r2 = row(m, 2u);
    return mat_rows(cross(r1, r2), cross(r2, r0), cross(r0, r1));
}

/// The symmetric matrix of `[xx, yy, zz]` and `[xy, yz, xz]`.
fn sym3(diag: vec3f, off: vec3f) -> mat3x3f {
    return mat3x3f(vec3f(diag.x, off.x, off.z), vec3f(off.x, diag.y, off.y), vec3f(off.z, off.y, diag.z));
}

/// `det(I + H) - 1 = tr H + (tr(H)^2 - tr(H^2))/2 + det H` (SPEC §2; mirrors physics::kinematics::det_minus_one).
fn det_minus_one(h: mat3x3f) -> f32 {
    let tr = trace3(h);
    let tr2 = trace3(h * h);
    return tr + 0.5 * (tr * tr - tr2) + determinant(h);
}

/// `x^y` for `x >= 0` with Rust's `powf` values at `x = 0` (WGSL `pow` is undefined there).
fn pow_nonneg(x: f32, y: f32) -> f32 {
    if (x <= 0.0) {
        return select(0.0, 1.0, y == 0.0);
    }
    return pow(x, y);
}

/// Johnson-Cook rate factor `1 + C ln(max(epdot/epdot0, 1)) [+ (epdot/d_cs)^E_cs]` (SPEC §5 eq. 25; mirrors
/// physics::material::johnson_cook_rate_factor).
fn johnson_cook_rate_factor(mat: Material, epdot: f32, extra_term: bool) -> f32 {
    var f = 1.0 + mat.jc_c * log(max(epdot / mat.epdot0, 1.0));
    if (extra_term) {
        f += pow_nonneg(max(epdot, 0.0) / mat.d_cs, mat.e_cs);
    }
    return f;
}

/// Thermal factor `1 - Tstar^m` from the temperature rise `dtemp = T - Tr` (SPEC §5; mirrors
/// physics::material::johnson_cook_thermal_factor; the GPU keeps `T - Tr` for f32 accuracy).
fn johnson_cook_thermal_factor(mat: Material, dtemp: f32) -> f32 {
    let ts = clamp(dtemp / (mat.t_melt - mat.t_room), 0.0, 1.0);
    return 1.0 - pow_nonneg(ts, mat.m);
}

/// Hardening `(A + B ep^n, B n max(ep, 1e-9)^(n-1))` (SPEC §5; mirrors physics::material::johnson_cook_hardening).
fn johnson_cook_hardening(mat: Material, ep_in: f32) -> vec2f {
    let ep = max(ep_in, 0.0);
    let hard = mat.jc_a + mat.jc_b * pow_nonneg(ep, mat.n);
    let slope = mat.jc_b * mat.n * pow(max(ep, 1e-9), mat.n - 1.0);
    return vec2f(hard, slope);
}

/// Mie-Gruneisen pressure, LS-DYNA form, `e_vol` per reference volume (SPEC §5; mirrors
/// physics::material::mie_gruneisen_pressure).
fn mie_gruneisen_pressure(mat: Material, mu: f32, e_vol: f32) -> f32 {
    let k = mat.bulk;
    if (mu > 0.0) {
        let den = 1.0 - (mat.s1 - 1.0) * mu - mat.s2 * mu * mu / (mu + 1.0);
        return k * mu * (1.0 + (1.0 - 0.5 * mat.gamma) * mu) / (den * den) + mat.gamma * e_vol;
    }
    return k * mu + mat.gamma * e_vol;
}

/// Von Mises equivalent `sqrt(1.5 s:s)` (SPEC §5; mirrors physics::material::von_mises).
fn von_mises(s: mat3x3f) -> f32 {
    return sqrt(1.5 * ddot(s, s));
}

/// Deviatoric part (SPEC §5; mirrors physics::material::deviator).
fn deviator(a: mat3x3f) -> mat3x3f {
    return a - identity3() * (trace3(a) / 3.0);
}

/// Jaumann trial `s + dt (2 G d' + w s - s w)` (SPEC §5; mirrors physics::material::jaumann_trial).
fn jaumann_trial(s: mat3x3f, d_dev: mat3x3f, w: mat3x3f, g: f32, dt: f32) -> mat3x3f {
    return s + (d_dev * (2.0 * g) + w * s - s * w) * dt;
}

/// Result of a radial return (mirrors physics::material::Return).
struct Return {
    s: mat3x3f,
    dep: f32,
    yield_stress: f32,
}

/// J2 radial return on the Johnson-Cook curve scaled by `scale`, solving
/// `s_eq - 3 G dep = scale * hard(ep + dep)` by Newton (SPEC §5; mirrors physics::material::radial_return
/// with the `yield_at` closure of physics::stress::update_material_point).
fn radial_return(trial: mat3x3f, ep: f32, g: f32, mat: Material, scale: f32) -> Return {
    let s_eq = von_mises(trial);
    let sy0 = johnson_cook_hardening(mat, ep).x * scale;
    if (s_eq <= sy0 || g <= 0.0) {
        return Return(trial, 0.0, 0.0);
    }
    var dep = (s_eq - sy0) / (3.0 * g);
    for (var it = 0u; it < RETURN_ITERATIONS; it++) {
        let hs = johnson_cook_hardening(mat, ep + dep) * scale;
        let f = s_eq - 3.0 * g * dep - hs.x;
        let step = f / (3.0 * g + hs.y);
        dep = clamp(dep + step, 0.0, s_eq / (3.0 * g));
        if (abs(step) <= 1e-14 * (dep + 1e-30)) {
            break;
        }
    }
    let sy = max(johnson_cook_hardening(mat, ep + dep).x * scale, 0.0);
    return Return(trial * (sy / s_eq), dep, sy);
}

/// Lemaitre energy release rate `Y` (SPEC §6 eq. 27; mirrors physics::damage::lemaitre_y).
fn lemaitre_y(s_eq: f32, p: f32, e: f32, nu: f32, d: f32) -> f32 {
    if (s_eq <= 0.0) {
        return 0.0;
    }
    let triax = p / s_eq;
    let om = 1.0 - d;
    return s_eq * s_eq / (2.0 * e * om * om) * (2.0 / 3.0 * (1.0 + nu) + 3.0 * (1.0 - 2.0 * nu) * triax * triax);
}

/// Damage increment `(Y/S)^t dep` above the threshold (SPEC §6 eq. 26; mirrors physics::damage::lemaitre_increment).
fn lemaitre_increment(s_dmg: f32, t_dmg: f32, ep_threshold: f32, y: f32, ep: f32, dep: f32) -> f32 {
    if (ep < ep_threshold || dep <= 0.0) {
        return 0.0;
    }
    return pow_nonneg(y / s_dmg, t_dmg) * dep;
}
