//! Host mirrors of the WGSL structs of `shaders/common.wgsl` and the bit layouts of the GPU buffers: the one
//! place that defines each layout. All fields are 4 bytes wide, so `#[repr(C)]` matches WGSL without padding.

use bytemuck::{Pod, Zeroable};

use crate::loading::{BodyLoading, CurrentSource, CurrentTable, LoadingSpec};
use crate::physics::kernel::KernelMode;
use crate::physics::material::Material;
use crate::scene::{Body, Scene};

/// `flags` bits: material index in the low byte, then the prescribed-velocity and failed flags, then the
/// body index (`flags >> FLAG_BODY_SHIFT`, `Scene::body`).
pub const FLAG_MATERIAL: u32 = 0xff;
pub const FLAG_PRESCRIBED: u32 = 0x100;
pub const FLAG_FAILED: u32 = 0x200;
pub const FLAG_BODY_SHIFT: u32 = 10;
/// Bodies the `flags` word can name.
pub const FLAG_MAX_BODIES: usize = 1 << (32 - FLAG_BODY_SHIFT);

/// Most bodies of a scene with loading: the length of the uniform array `body_forces` the force pass reads
/// (`BodyForce`, 32 bytes each: 8 KiB, well inside every adapter's uniform binding limit).
pub const MAX_BODIES: usize = 256;
/// Most coil turns the gpu loading pass takes (`GpuBody::turns`; three threads per turn evaluate the coil).
pub const MAX_TURNS: usize = 16;
// loading.wgsl's `circuit` evaluates the coil with one thread per (stage radius, turn) of its 64.
const _: () = assert!(3 * MAX_TURNS <= 64);
/// Particles per workgroup of the loading pass's reduction: 64 threads x 16 (physics-side
/// `loading::body_means` sums blocks of 1024 too).
pub const LOADING_BLOCK: u32 = 1024;
/// `GpuBody::source`: the coupled circuit, or the measured table.
pub const SOURCE_CIRCUIT: u32 = 0;
pub const SOURCE_TABLE: u32 = 1;

/// Words of the `counters` buffer: the cumulative count of failed particles (stress.wgsl's
/// `record_failure`; set by a load).
pub const COUNTER_FAILURES: usize = 0;
pub const COUNTERS: usize = 4;

/// `Params::model` bits (physics::stress::ModelSwitches; `random_initial_damage` only shapes the scene).
pub const MODEL_DAMAGE: u32 = 1;
pub const MODEL_EXTRA_RATE: u32 = 2;
pub const MODEL_HEATING: u32 = 4;
/// And one numerics switch in the same word: `numerics.renormalisation = "continuous"` (SPEC §12).
pub const MODEL_CONTINUOUS_F: u32 = 8;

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

/// WGSL `struct Params` (uniform, 96 bytes).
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
    /// The cone's diameter at the failed particle [m] (SPEC §7: `dx`; `Numerics::cone_diameter`).
    pub cone: f32,
    /// Half-width of the band about the cone's surface where the fracture pass defers to the host's f64
    /// decision (`CONE_BAND * dx`, see `gpu::fracture`).
    pub cone_band: f32,
    /// Bodies with loading (SPEC §8): `scene.bodies.len()` with currents, else 0 (no loading pass, no body
    /// force).
    pub n_bodies: u32,
    /// Reduction workgroups per body of the loading pass: `ceil(largest body / LOADING_BLOCK)`.
    pub body_groups: u32,
    /// `dt - f32(dt)`: the loading pass advances its compensated time by `dt` to f64 precision.
    pub dt_lo: f32,
    /// 0, unknown to the shader compilers: loading.wgsl's `opaque` XORs a float's bits with it, so that
    /// they cannot simplify its compensated sums away (`(a + d) - a` is `d` to an optimiser free to
    /// reassociate, as SPIR-V drivers are unless told otherwise, which WGSL cannot say; Mesa's lavapipe
    /// does it, and sees through a multiplication by a uniform 1.0).
    pub opaque_zero: u32,
    /// Monaghan artificial viscosity `alpha`, `beta` (SPEC §12).
    pub visc_a: f32,
    pub visc_b: f32,
    pub pad: [u32; 2],
}

const _: () = assert!(std::mem::size_of::<Params>() == 96);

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
                | (if m.plastic_work_heating { MODEL_HEATING } else { 0 })
                | (if scene.numerics.renormalisation == crate::scene::Renormalisation::Continuous { MODEL_CONTINUOUS_F } else { 0 }),
            n_materials: scene.materials.len() as u32,
            xsph_eps: scene.numerics.xsph_eps as f32,
            hourglass: scene.numerics.hourglass as f32,
            dmg_s: scene.damage.s as f32,
            dmg_t: scene.damage.t as f32,
            dmg_c: scene.damage.d_c as f32,
            dmg_ep_threshold: scene.damage.ep_threshold as f32,
            cone: scene.numerics.cone_diameter as f32,
            cone_band: (CONE_BAND * scene.numerics.dx) as f32,
            n_bodies: if scene.loading.is_some() { scene.bodies.len() as u32 } else { 0 },
            body_groups: scene.bodies.iter().map(|b| (b.range.len() as u32).div_ceil(LOADING_BLOCK)).max().unwrap_or(0).max(1),
            dt_lo: (dt - dt as f32 as f64) as f32,
            opaque_zero: 0,
            visc_a: scene.numerics.viscosity[0] as f32,
            visc_b: scene.numerics.viscosity[1] as f32,
            pad: [0; 2],
        }
    }

    /// Sets the time step (`dt` and its f32 remainder `dt_lo`).
    pub fn set_dt(&mut self, dt: f64) {
        self.dt = dt as f32;
        self.dt_lo = (dt - self.dt as f64) as f32;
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
        | scene.body[i] << FLAG_BODY_SHIFT
}

/// A compensated f32 `(value, error)`: `value + error` carries ~48 bits of `x` (the loading state, SPEC §8).
pub fn split(x: f64) -> [f32; 2] {
    let hi = x as f32;
    [hi, (x - hi as f64) as f32]
}

/// The f64 of a compensated f32 pair.
pub fn join(x: [f32; 2]) -> f64 {
    x[0] as f64 + x[1] as f64
}

/// WGSL `struct Body` (loading.wgsl; storage array, stride 208 bytes): what the loading pass needs of one
/// body and of the scene's `LoadingSpec` (SPEC §8), f32, derived constants computed in f64 here. The axis is
/// relative to `Buffers::origin`, as `pos0`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBody {
    /// Particle range `[start, end)`.
    pub start: u32,
    pub end: u32,
    /// SOURCE_CIRCUIT or SOURCE_TABLE.
    pub source: u32,
    pub n_turns: u32,
    /// Axis `(x, y)` minus the buffers' origin [m].
    pub axis: [f32; 2],
    /// RingGeometry: reference mean radius [m], section [m2], mass [kg], specific heat [J/(kg K)].
    pub r0: f32,
    pub area0: f32,
    pub mass: f32,
    pub cp: f32,
    /// Circuit: `L11` = external + coil inductance [H] (Circuit::primary_inductance), `C` [F], `R1` [Ohm].
    pub l11: f32,
    pub capacitance: f32,
    pub r1: f32,
    /// Conductor: `eta0` [Ohm m], `alpha` [1/K].
    pub eta0: f32,
    pub alpha: f32,
    /// `t_room - t_ref` [K]: the body's `T - Tr` (the particles' `scal.z`) plus this is `T - t_ref`.
    pub room_minus_ref: f32,
    /// The body's reference temperature `Tr` (its first particle's material's) [K].
    pub t_room: f32,
    /// Table: its rows in `current_rows` `[row0, row0 + rows)`.
    pub row0: u32,
    pub rows: u32,
    pub _pad: u32,
    /// Coil turns `(radius, z)` [m], the first `n_turns` used.
    pub turns: [[f32; 2]; MAX_TURNS],
}

const _: () = assert!(std::mem::size_of::<GpuBody>() == 208);

impl GpuBody {
    /// The table row of body `b` of `scene` with loading `spec`; `Err` where the gpu pass cannot take it.
    pub fn new(scene: &Scene, body: &Body, spec: &LoadingSpec, origin: [f64; 3], row0: u32, rows: u32) -> Result<GpuBody, String> {
        let turns = &spec.coil.turns;
        if turns.len() > MAX_TURNS {
            return Err(format!("scene {}: the gpu loading pass takes at most {MAX_TURNS} coil turns, not {}", scene.name, turns.len()));
        }
        let t_room = body_t_room(scene, body);
        let (source, l11, capacitance, r1) = match &spec.currents {
            CurrentSource::Circuit(c) => (SOURCE_CIRCUIT, c.primary_inductance(&spec.coil), c.capacitance, c.primary_resistance),
            CurrentSource::Table(_) => (SOURCE_TABLE, 0.0, 0.0, 0.0),
        };
        let mut g = GpuBody {
            start: body.range.start as u32,
            end: body.range.end as u32,
            source,
            n_turns: turns.len() as u32,
            axis: [(body.axis[0] - origin[0]) as f32, (body.axis[1] - origin[1]) as f32],
            r0: body.ring.r0 as f32,
            area0: body.ring.area0 as f32,
            mass: body.ring.mass as f32,
            cp: body.ring.cp as f32,
            l11: l11 as f32,
            capacitance: capacitance as f32,
            r1: r1 as f32,
            eta0: spec.conductor.resistivity as f32,
            alpha: spec.conductor.resistivity_temp_coeff as f32,
            room_minus_ref: (t_room - spec.conductor.reference_temperature) as f32,
            t_room: t_room as f32,
            row0,
            rows,
            ..Default::default()
        };
        for (k, t) in turns.iter().enumerate() {
            g.turns[k] = [t[0] as f32, t[1] as f32];
        }
        Ok(g)
    }
}

/// The reference temperature of a body's loading state on the GPU: its first particle's material's `t_room`
/// (temperatures travel as `T - t_room`).
pub fn body_t_room(scene: &Scene, body: &Body) -> f64 {
    if body.range.is_empty() {
        0.0
    } else {
        scene.mat(body.range.start).t_room
    }
}

/// A row of the `current_rows` buffer: `(t hi, t lo, I1, I2)` of `CurrentTable`, the time compensated so
/// that the shader's `t - t_k` is exact near the row.
pub fn table_rows(tab: &CurrentTable) -> Vec<glam::Vec4> {
    (0..tab.t.len())
        .map(|k| {
            let t = split(tab.t[k]);
            glam::Vec4::new(t[0], t[1], tab.i1[k] as f32, tab.i2[k] as f32)
        })
        .collect()
}

/// WGSL `struct BodyState` (loading.wgsl; storage array, stride 96 bytes): `loading::BodyLoading` with the
/// integrated quantities as compensated pairs (`split`/`join`), so that 1e5 steps of small increments keep
/// f64-like sums; `temperature` relative to `GpuBody::t_room`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBodyState {
    pub t: [f32; 2],
    pub q: [f32; 2],
    pub i1: [f32; 2],
    pub i2: [f32; 2],
    pub primary_joule: [f32; 2],
    pub ring_joule: [f32; 2],
    pub magnetic_work: [f32; 2],
    pub peak_i1: f32,
    pub peak_i2: f32,
    pub radius: f32,
    pub radial_velocity: f32,
    /// Mean `T - t_room` of the last step [K].
    pub temperature: f32,
    pub force: f32,
    pub mean_er: [f32; 2],
    pub _pad: [f32; 2],
}

const _: () = assert!(std::mem::size_of::<GpuBodyState>() == 96);

impl GpuBodyState {
    pub fn from_loading(l: &BodyLoading, t_room: f64) -> Self {
        GpuBodyState {
            t: split(l.t),
            q: split(l.q),
            i1: split(l.i1),
            i2: split(l.i2),
            primary_joule: split(l.primary_joule),
            ring_joule: split(l.ring_joule),
            magnetic_work: split(l.magnetic_work),
            peak_i1: l.peak_i1 as f32,
            peak_i2: l.peak_i2 as f32,
            radius: l.radius as f32,
            radial_velocity: l.radial_velocity as f32,
            temperature: (l.temperature - t_room) as f32,
            force: l.force as f32,
            mean_er: [l.mean_er[0] as f32, l.mean_er[1] as f32],
            _pad: [0.0; 2],
        }
    }

    pub fn to_loading(&self, t_room: f64) -> BodyLoading {
        BodyLoading {
            t: join(self.t),
            q: join(self.q),
            i1: join(self.i1),
            i2: join(self.i2),
            peak_i1: self.peak_i1 as f64,
            peak_i2: self.peak_i2 as f64,
            primary_joule: join(self.primary_joule),
            ring_joule: join(self.ring_joule),
            magnetic_work: join(self.magnetic_work),
            radius: self.radius as f64,
            radial_velocity: self.radial_velocity as f64,
            temperature: t_room + self.temperature as f64,
            force: self.force as f64,
            mean_er: [self.mean_er[0] as f64, self.mean_er[1] as f64],
        }
    }
}

/// WGSL `struct BodyForce` (32 bytes): what the loading pass gives every particle of a body this step,
/// `load = (b_r, joule_dtemp, mean_er.x, mean_er.y)` (`loading::BodyLoad`) and `axis = (x, y, 0, 0)` minus
/// the origin. Written by the loading pass into `body_forces` as storage; the force pass reads that buffer
/// as a uniform (so that it stays within MAX_STORAGE_BUFFERS).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BodyForce {
    pub load: glam::Vec4,
    pub axis: glam::Vec4,
}
