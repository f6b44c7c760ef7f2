//! Host mirrors of the WGSL structs of `shaders/common.wgsl` and the bit layouts of the GPU buffers: the one
//! place that defines each layout. All fields are 4 bytes wide, so `#[repr(C)]` matches WGSL without padding.

use bytemuck::{Pod, Zeroable};

use crate::physics::kernel::KernelMode;
use crate::physics::material::Material;
use crate::scene::Scene;

/// `flags` bits: material index in the low byte, then the prescribed-velocity and failed flags.
pub const FLAG_MATERIAL: u32 = 0xff;
pub const FLAG_PRESCRIBED: u32 = 0x100;
pub const FLAG_FAILED: u32 = 0x200;

/// `Params::model` bits (physics::stress::ModelSwitches; `random_initial_damage` only shapes the scene).
pub const MODEL_DAMAGE: u32 = 1;
pub const MODEL_EXTRA_RATE: u32 = 2;
pub const MODEL_HEATING: u32 = 4;

/// Half-width, in units of `dx`, of the band about the truncated cone's surface (SPEC §7) inside which the
/// gpu fracture pass does not trust its f32 margins and takes the f64 decision from the host-built cone
/// table instead. The table holds every triple within `2 * CONE_BAND * dx` (f64 margins), so the decision is
/// the reference's whenever the f32 margins are within `CONE_BAND * dx` of the f64 ones (they are within
/// ~1e-6 dx, positions being split into f32 hi + lo parts).
pub const CONE_BAND: f64 = 5e-5;

/// Indirect dispatches of the fracture pass: at most this many workgroups (one per failure; the WebGPU
/// default limit). More failures in one step are taken in turns by the same workgroups.
pub const FRACTURE_MAX_GROUPS: u32 = 65535;

/// Per-particle vec4 counts of the multi-row buffers.
pub const KERN_ROWS: usize = 4;
pub const MAT_ROWS: usize = 3;
pub const STRESS_ROWS: usize = 2;

/// WGSL `struct Params` (uniform, 64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub dt: f32,
    pub h: f32,
    pub inv_h: f32,
    pub w_norm: f32,
    pub n: u32,
    pub kernel_mode: u32,
    pub model: u32,
    pub n_materials: u32,
    pub xsph_eps: f32,
    pub hourglass: f32,
    pub dmg_s: f32,
    pub dmg_t: f32,
    pub dmg_c: f32,
    pub dmg_ep_threshold: f32,
    /// Initial spacing `dx` [m] (the cone's diameter at the failed particle, SPEC §7).
    pub dx: f32,
    /// Half-width of the band about the cone's surface where the fracture pass defers to the host's f64
    /// decision (`CONE_BAND * dx`, see `gpu::fracture`).
    pub cone_band: f32,
}

const _: () = assert!(std::mem::size_of::<Params>().is_multiple_of(16));

impl Params {
    pub fn new(scene: &Scene, dt: f64) -> Self {
        let h = scene.numerics.h;
        let m = &scene.model;
        Params {
            dt: dt as f32,
            h: h as f32,
            inv_h: (1.0 / h) as f32,
            w_norm: crate::physics::kernel::kernel_self(h) as f32,
            n: scene.len() as u32,
            kernel_mode: match scene.numerics.kernel_mode {
                KernelMode::Shepard => 0,
                KernelMode::Corrected => 1,
            },
            model: (if m.damage { MODEL_DAMAGE } else { 0 })
                | (if m.strain_rate_extra_term { MODEL_EXTRA_RATE } else { 0 })
                | (if m.plastic_work_heating { MODEL_HEATING } else { 0 }),
            n_materials: scene.materials.len() as u32,
            xsph_eps: scene.numerics.xsph_eps as f32,
            hourglass: scene.numerics.hourglass as f32,
            dmg_s: scene.damage.s as f32,
            dmg_t: scene.damage.t as f32,
            dmg_c: scene.damage.d_c as f32,
            dmg_ep_threshold: scene.damage.ep_threshold as f32,
            dx: scene.numerics.dx as f32,
            cone_band: (CONE_BAND * scene.numerics.dx) as f32,
        }
    }
}

/// WGSL `struct Material` (storage array, stride 88 bytes): physics::material::Material in f32 plus the
/// derived moduli, computed in f64 here.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    pub density: f32,
    pub shear_modulus: f32,
    pub jc_a: f32,
    pub jc_b: f32,
    pub n: f32,
    pub jc_c: f32,
    pub epdot0: f32,
    pub d_cs: f32,
    pub e_cs: f32,
    pub m: f32,
    pub t_melt: f32,
    pub t_room: f32,
    pub gamma: f32,
    pub c0: f32,
    pub s1: f32,
    pub s2: f32,
    pub cp: f32,
    pub taylor_quinney: f32,
    pub bulk: f32,
    pub youngs: f32,
    pub poisson: f32,
    pub _pad: f32,
}

const _: () = assert!(std::mem::size_of::<GpuMaterial>() == 88);

impl From<&Material> for GpuMaterial {
    fn from(m: &Material) -> Self {
        GpuMaterial {
            density: m.density as f32,
            shear_modulus: m.shear_modulus as f32,
            jc_a: m.jc_a as f32,
            jc_b: m.jc_b as f32,
            n: m.n as f32,
            jc_c: m.jc_c as f32,
            epdot0: m.epdot0 as f32,
            d_cs: m.d_cs as f32,
            e_cs: m.e_cs as f32,
            m: m.m as f32,
            t_melt: m.t_melt as f32,
            t_room: m.t_room as f32,
            gamma: m.gamma as f32,
            c0: m.c0 as f32,
            s1: m.s1 as f32,
            s2: m.s2 as f32,
            cp: m.cp as f32,
            taylor_quinney: m.taylor_quinney as f32,
            bulk: m.bulk_modulus() as f32,
            youngs: m.youngs_modulus() as f32,
            poisson: m.poisson_ratio() as f32,
            _pad: 0.0,
        }
    }
}

/// The `flags` word of particle `i`.
pub fn particle_flags(scene: &Scene, i: usize, failed: bool) -> u32 {
    (scene.material[i] & FLAG_MATERIAL)
        | if scene.prescribed[i].is_some() { FLAG_PRESCRIBED } else { 0 }
        | if failed { FLAG_FAILED } else { 0 }
}
