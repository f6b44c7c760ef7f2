// material_point.wgsl: appended to the passes that update the material points (stress.wgsl, and
// deformation_stress.wgsl, which forms `F` and `Fdot` in the same dispatch). They bind `params`,
// `materials`, `kern`, `hdef`, `flags` (read-write), `stress`, `scal`, `scal2`, `qmat`, `fail_list`,
// `fail_args` and `counters`.

/// What the stress pass keeps per particle (mirrors physics::stress::MaterialPoint; `dtemp = T - Tr`).
struct MaterialPoint {
    s: mat3x3f,
    p: f32,
    ep: f32,
    d: f32,
    dtemp: f32,
    e: f32,
    wp: f32,
    epdot: f32,
    failed: bool,
}

/// One material point over `dt` from `F = I + h` and `Fdot` (SPEC §5, §6, §3 energy; mirrors
/// physics::stress::update_material_point).
fn update_material_point(mp: MaterialPoint, h: mat3x3f, fd: mat3x3f, dt: f32, mat: Material) -> MaterialPoint {
    if (mp.failed) {
        var out = mp;
        out.s = mat3x3f();
        out.p = 0.0;
        out.epdot = 0.0;
        return out;
    }
    let jm1 = det_minus_one(h);
    let j = 1.0 + jm1;
    if (j == 0.0) {
        return mp;
    }
    let rho = mat.density / j;
    // l = Fdot F^-1, F^-1 = cofactor(F)^T / J (physics::kinematics::rate_of_deformation)
    let finv = transpose(cofactor(identity3() + h)) * (1.0 / j);
    let l = fd * finv;
    let lt = transpose(l);
    let d = (l + lt) * 0.5;
    let w = (l - lt) * 0.5;
    let d_dev = deviator(d);
    let epdot = sqrt(2.0 / 3.0 * ddot(d_dev, d_dev));

    let om = 1.0 - mp.d;
    let g_d = om * mat.shear_modulus;
    let trial = jaumann_trial(mp.s, d_dev, w, g_d, dt);
    let extra = (params.model & MODEL_EXTRA_RATE) != 0u;
    let scale = om * johnson_cook_rate_factor(mat, epdot, extra) * johnson_cook_thermal_factor(mat, mp.dtemp);
    let ret = radial_return(trial, mp.ep, g_d, mat, scale);
    let ep = mp.ep + ret.dep;
    var dtemp = mp.dtemp;
    if ((params.model & MODEL_HEATING) != 0u) {
        dtemp += mat.taylor_quinney * ret.yield_stress * ret.dep / (rho * mat.cp);
    }
    let wp = mp.wp + ret.yield_stress * ret.dep / rho;

    let mu = -jm1 / j;
    let p = mie_gruneisen_pressure(mat, mu, mat.density * mp.e);

    var dmg_new = mp.d;
    var failed = false;
    if ((params.model & MODEL_DAMAGE) != 0u) {
        let y = lemaitre_y(von_mises(ret.s), p, mat.youngs, mat.poisson, mp.d);
        dmg_new = min(mp.d + lemaitre_increment(params.dmg_s, params.dmg_t, params.dmg_ep_threshold, y, ep, ret.dep), 1.0);
        failed = dmg_new >= params.dmg_c;
    }

    let sigma_old = mp.s - identity3() * mp.p;
    let sigma_new = ret.s - identity3() * p;
    let e = mp.e + dt * 0.5 * ddot(sigma_old + sigma_new, d) / rho;

    var out = MaterialPoint(ret.s, p, ep, dmg_new, dtemp, e, wp, epdot, failed);
    if (failed) {
        out.s = mat3x3f();
        out.p = 0.0;
    }
    return out;
}

/// `H = F - I` of particle `i` from its three rows.
fn load_h(i: u32) -> mat3x3f {
    return mat_rows(hdef[3u * i].xyz, hdef[3u * i + 1u].xyz, hdef[3u * i + 2u].xyz);
}

/// The material point of particle `i` from `stress`, `scal`, `scal2`, `flags` (CpuEngine::load's `MaterialPoint`).
fn load_point(i: u32) -> MaterialPoint {
    let s0 = stress[2u * i];
    let s1 = stress[2u * i + 1u];
    let sc = scal[i];
    let sc2 = scal2[i];
    return MaterialPoint(sym3(s0.xyz, vec3f(s0.w, s1.x, s1.y)), s1.z, sc.x, sc.y, sc.z, sc.w, sc2.x, sc2.y,
        (flags[i] & FLAG_FAILED) != 0u);
}

/// Stores a material point (symmetric `s` by its upper triangle, as CpuEngine::snapshot's `sym_out`); sets the failed flag.
fn store_point(i: u32, mp: MaterialPoint) {
    let s = mp.s;
    stress[2u * i] = vec4f(s[0][0], s[1][1], s[2][2], s[1][0]);
    stress[2u * i + 1u] = vec4f(s[2][1], s[2][0], mp.p, 0.0);
    scal[i] = vec4f(mp.ep, mp.d, mp.dtemp, mp.e);
    scal2[i] = vec4f(mp.wp, mp.epdot, scal2[i].z, scal2[i].w);
    if (mp.failed) {
        flags[i] = flags[i] | FLAG_FAILED;
    }
}

/// `Q = P L`, `q = P c` (SPEC §3; common.wgsl's stress_products, as the end of CpuEngine::stress_pass);
/// zero for failed particles.
fn store_q(i: u32, mp: MaterialPoint, h: mat3x3f) {
    var rows = array<vec4f, 3>(vec4f(0.0), vec4f(0.0), vec4f(0.0));
    if (!mp.failed && 1.0 + det_minus_one(h) != 0.0) {
        rows = stress_products(mp.s - identity3() * mp.p, h, kern[4u * i], kern[4u * i + 1u], kern[4u * i + 2u]);
    }
    qmat[3u * i] = rows[0];
    qmat[3u * i + 1u] = rows[1];
    qmat[3u * i + 2u] = rows[2];
}

/// Appends `i` to the step's new failures and adds its workgroup to the fracture pass's indirect dispatch
/// (the `newly_failed` of CpuEngine::stress_pass; the order of the list does not matter, SPEC §7), and
/// counts it in the cumulative `counters[0]` (CpuEngine's `failures`).
fn record_failure(i: u32) {
    atomicAdd(&counters[0], 1u);
    let slot = atomicAdd(&fail_list[0], 1u);
    if (slot + 1u < arrayLength(&fail_list)) {
        atomicStore(&fail_list[slot + 1u], i);
    }
    if (slot < FRACTURE_MAX_GROUPS) {
        atomicAdd(&fail_args[0], 1u);
    }
}

/// The stress update of particle `i` from its `F = I + h` and `Fdot` (SPEC §5, §6; mirrors
/// CpuEngine::stress_pass): its material point, `Q` and `q`, and its failure where it fails in this step.
fn update_particle(i: u32, h: mat3x3f, fd: mat3x3f) {
    let mat = materials[flags[i] & FLAG_MATERIAL];
    let before = load_point(i);
    let mp = update_material_point(before, h, fd, params.dt, mat);
    store_point(i, mp);
    store_q(i, mp, h);
    if (mp.failed && !before.failed) {
        record_failure(i);
    }
}
