// common.wgsl: layouts and pure functions shared by every pass; the engine prepends this file to each pass.
// Every function mirrors a function of src/physics (named in its doc comment) in f32. Tensors are
// mat3x3f used as in mathematics (`A * B`, `A * v`); WGSL matrices are column-major, so a matrix is built
// from its rows with `mat_rows` and a row is read with `row`.

/// Per-run constants (host mirror: engine::gpu::layout::Params, 96 bytes).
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
    /// SPEC §7's cone diameter at the failed particle [m] (`dx` in the SPEC; numerics.cone_diameter).
    cone: f32,
    /// Half-width of the band about the cone's surface where the host's f64 decision is used (layout::CONE_BAND).
    cone_band: f32,
    /// Bodies with loading (SPEC §8; 0: no loading pass, no body force).
    n_bodies: u32,
    /// Reduction workgroups per body of the loading pass.
    body_groups: u32,
    /// `dt - f32(dt)` (the loading pass's compensated time).
    dt_lo: f32,
    /// 0, unknown to the compiler (loading.wgsl's `opaque`).
    opaque_zero: u32,
    /// Monaghan artificial viscosity `alpha`, `beta` (SPEC §12; 0, 0 = off).
    visc_a: f32,
    visc_b: f32,
    pad0: u32,
    pad1: u32,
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
/// The body index is `flags >> FLAG_BODY_SHIFT` (layout::FLAG_BODY_SHIFT).
const FLAG_BODY_SHIFT: u32 = 10u;
/// Length of the force pass's uniform `body_forces` (layout::MAX_BODIES).
const MAX_BODIES: u32 = 256u;

/// What every particle of a body takes this step, written by loading.wgsl (host mirror:
/// engine::gpu::layout::BodyForce): `load = (b_r, joule_dtemp, mean_er)` (loading::BodyLoad),
/// `axis = (axis - origin, 0, 0)`.
struct BodyForce {
    load: vec4f,
    axis: vec4f,
}

/// `body_forces` as the passes after the loading pass bind it: a uniform.
struct BodyForces {
    body: array<BodyForce, MAX_BODIES>,
}

const MODEL_DAMAGE: u32 = 1u;
const MODEL_EXTRA_RATE: u32 = 2u;
const MODEL_HEATING: u32 = 4u;
/// Not a model switch: `numerics.renormalisation = "continuous"` (layout::MODEL_CONTINUOUS_F).
const MODEL_CONTINUOUS_F: u32 = 8u;

const KERNEL_CORRECTED: u32 = 1u;
const MIN_CORRECTED_NEIGHBOURS: u32 = 6u;
const MIN_CORRECTION_DET: f32 = 1e-2;
const RETURN_ITERATIONS: u32 = 12u;
/// Most workgroups of an indirect fracture dispatch (layout::FRACTURE_MAX_GROUPS).
const FRACTURE_MAX_GROUPS: u32 = 65535u;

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

/// Running sums of one particle's kernel normalisation: `S`, `grad S`, `G` and the active neighbour count
/// (SPEC §1; mirrors physics::kernel::KernelSums).
struct KernelSums {
    s: f32,
    grad_s: vec3f,
    g: mat3x3f,
    count: u32,
}

/// The sums holding only the self term `V_i Wt(0)` (mirrors KernelSums::new).
fn kernel_sums_self(vi: f32, w_norm: f32) -> KernelSums {
    return KernelSums(vi * w_norm, vec3f(0.0), mat3x3f(), 0u);
}

/// Adds active neighbour `j`, `xij = X_i - X_j`, volume `vj`, `kw = kernel_pair(xij, ..)` (mirrors
/// KernelSums::add).
fn kernel_sums_add(acc: KernelSums, xij: vec3f, vj: f32, kw: vec4f) -> KernelSums {
    return KernelSums(acc.s + vj * kw.w, acc.grad_s + vj * kw.xyz, acc.g + outer(-xij * vj, kw.xyz), acc.count + 1u);
}

/// The four `kern` rows `(L_r, c_r) x3, (1/S, fallback, count, 0)` of the sums, shepard or corrected with the
/// shepard fallback (SPEC §1; mirrors physics::kernel::correction).
fn kernel_rows(acc: KernelSums, mode: u32) -> array<vec4f, 4> {
    let inv_s = 1.0 / acc.s;
    // shepard: L = I / S, c = -grad S / S^2 (physics::kernel::shepard)
    var l = identity3() * inv_s;
    var c = -acc.grad_s * (inv_s * inv_s);
    var fallback = 0.0;
    if (mode == KERNEL_CORRECTED) {
        let det = determinant(acc.g);
        if (acc.count >= MIN_CORRECTED_NEIGHBOURS && det > MIN_CORRECTION_DET) {
            // L = G^-T = cofactor(G) / det G, c = 0
            l = cofactor(acc.g) * (1.0 / det);
            c = vec3f(0.0);
        } else {
            fallback = 1.0;
        }
    }
    return array<vec4f, 4>(vec4f(row(l, 0u), c.x), vec4f(row(l, 1u), c.y), vec4f(row(l, 2u), c.z),
        vec4f(inv_s, fallback, f32(acc.count), 0.0));
}

/// The three `qmat` rows `(Q_r, q_r)` of `Q = P L`, `q = P c`, `P = J sigma F^-T = sigma cofactor(F)`, from the
/// Cauchy stress, `H = F - I` and the first three `kern` rows (SPEC §3; mirrors physics::kinematics::pk1 and
/// CpuEngine::stress_products; the caller zeroes failed particles).
fn stress_products(sigma: mat3x3f, h: mat3x3f, k0: vec4f, k1: vec4f, k2: vec4f) -> array<vec4f, 3> {
    let p = sigma * cofactor(identity3() + h);
    let q = p * mat_rows(k0.xyz, k1.xyz, k2.xyz);
    let qv = p * vec3f(k0.w, k1.w, k2.w);
    return array<vec4f, 3>(vec4f(row(q, 0u), qv.x), vec4f(row(q, 1u), qv.y), vec4f(row(q, 2u), qv.z));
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
    let h0 = johnson_cook_hardening(mat, ep) * scale;
    let sy0 = h0.x;
    if (s_eq <= sy0 || g <= 0.0) {
        return Return(trial, 0.0, 0.0);
    }
    // Newton's first iterate from dep = 0.
    var dep = (s_eq - sy0) / (3.0 * g + h0.y);
    var converged = false;
    for (var it = 0u; it < RETURN_ITERATIONS; it++) {
        let hs = johnson_cook_hardening(mat, ep + dep) * scale;
        let f = s_eq - 3.0 * g * dep - hs.x;
        let step = f / (3.0 * g + hs.y);
        dep = clamp(dep + step, 0.0, s_eq / (3.0 * g));
        if (abs(step) <= 1e-14 * (dep + 1e-30)) {
            converged = true;
            break;
        }
    }
    var sy = s_eq - 3.0 * g * dep;
    if (!converged) {
        sy = johnson_cook_hardening(mat, ep + dep).x * scale;
    }
    sy = max(sy, 0.0);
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
