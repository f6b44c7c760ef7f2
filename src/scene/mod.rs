//! A scene: particles, reference pairs, material, loading and the numerics one run needs. Built once on the
//! host from a validated config; read-only afterwards (data flows config -> scene -> engine).

pub mod bar;
pub mod batch;
pub mod neighbours;
pub mod ring;

use crate::loading::{LoadingSpec, RingGeometry};
use crate::physics::damage::DamageParams;
use crate::physics::kernel::KernelMode;
use crate::physics::material::Material;
use crate::physics::stress::ModelSwitches;

pub use neighbours::Pairs;

/// What a scene is, and the geometry its measurements need.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneKind {
    /// A bar along `x` from 0 to `length`.
    Bar { length: f64 },
    /// A ring about the `z` axis.
    Ring { radius: f64 },
}

/// Particle sets whose histories a run reports (indices into the particle arrays).
#[derive(Clone, Debug, Default)]
pub struct Probes {
    /// Bar: the cross-section at mid-defect (mid-length).
    pub neck: Vec<u32>,
    /// Bar: the cross-section at a quarter of the length.
    pub outside: Vec<u32>,
    /// Bar: the particles of the moving grip, whose internal force is the end force.
    pub moving_end: Vec<u32>,
}

/// Numerical switches of the passes (SPEC §1, §4, §12).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Numerics {
    pub kernel_mode: KernelMode,
    /// Smoothing length [m].
    pub h: f64,
    /// Initial particle spacing [m].
    pub dx: f64,
    /// XSPH factor (0 disables the XSPH pass).
    pub xsph_eps: f64,
    /// Ganzenmuller hourglass coefficient (0 = off).
    pub hourglass: f64,
    /// Monaghan artificial viscosity `[alpha, beta]` (`[0, 0]` = off).
    pub viscosity: [f64; 2],
    /// CFL number.
    pub cfl: f64,
    /// What `F` does when a particle's kernel is renormalised after pair removal (SPEC §7, §12).
    pub renormalisation: Renormalisation,
    /// Diameter of the visibility cone at the failed particle [m] (SPEC §7: `dx`; `numerics.cone_diameter`).
    pub cone_diameter: f64,
}

impl Numerics {
    /// Whether the Monaghan viscosity is on (either coefficient positive).
    pub fn viscosity_on(&self) -> bool {
        self.viscosity.iter().any(|&x| x > 0.0)
    }
}

/// Config `numerics.renormalisation` (SPEC §12): after pair removal changes a particle's kernel, `F` is
/// either recomputed from the total displacement with the new kernel (`recompute`: `F`, `J` and the pressure
/// jump), or kept continuous (`continuous`): the jump `H_old - H_new` at the renormalisation is added to a
/// per-particle offset `F_off` (`State::f_offset`), and every deformation pass forms `F = I + H + F_off`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Renormalisation {
    #[default]
    Recompute,
    Continuous,
}

impl Renormalisation {
    pub const CHOICES: [&'static str; 2] = ["recompute", "continuous"];

    pub fn as_str(self) -> &'static str {
        match self {
            Renormalisation::Recompute => "recompute",
            Renormalisation::Continuous => "continuous",
        }
    }
}

/// One body of a scene: a contiguous range of particles that share no pair with any other body, with its
/// own loading state and measurements (several rings may share one scene).
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub range: std::ops::Range<usize>,
    /// Axis `(x, y)` about which the body's cylindrical radius is measured [m].
    pub axis: [f64; 2],
    /// The ring as the circuit sees it (rings; for bars its radius and section are zero).
    pub ring: RingGeometry,
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub kind: SceneKind,
    pub numerics: Numerics,
    /// Reference positions `X_i` [m].
    pub x0: Vec<[f64; 3]>,
    /// Particle masses [kg].
    pub mass: Vec<f64>,
    /// Reference volumes `V_i = m_i / rho0` [m3].
    pub volume: Vec<f64>,
    /// Body index of each particle (pairs never cross bodies; reductions are per body).
    pub body: Vec<u32>,
    /// Index into `materials`.
    pub material: Vec<u32>,
    pub materials: Vec<Material>,
    /// Initial velocity [m/s].
    pub v0: Vec<[f64; 3]>,
    /// Prescribed velocity of each particle, if any (SPEC §4: applied after the update).
    pub prescribed: Vec<Option<[f64; 3]>>,
    /// Initial damage of each particle (SPEC §6).
    pub d0: Vec<f64>,
    pub model: ModelSwitches,
    pub damage: DamageParams,
    /// Reference neighbour lists (CSR), built once.
    pub pairs: Pairs,
    pub probes: Probes,
    /// Simulated time [s].
    pub end_time: f64,
    /// The bodies, in particle order (`body[i]` indexes this).
    pub bodies: Vec<Body>,
    /// Electromagnetic loading of every ring body (SPEC §8); `None` for bars and unloaded rings.
    pub loading: Option<LoadingSpec>,
}

impl Scene {
    pub fn len(&self) -> usize {
        self.x0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x0.is_empty()
    }

    /// The material of particle `i`.
    pub fn mat(&self, i: usize) -> &Material {
        &self.materials[self.material[i] as usize]
    }

    /// Stable time step `C_cfl dx / (c_max + v_max)` (SPEC §4), with `c_max` the largest longitudinal wave
    /// speed at the lowest current density `rho0 / j_max`.
    pub fn stable_dt(&self, v_max: f64, j_max: f64) -> f64 {
        let c_max = self
            .materials
            .iter()
            .map(|m| m.longitudinal_wave_speed(m.density / j_max.max(1.0)))
            .fold(0.0, f64::max);
        self.numerics.cfl * self.numerics.dx / (c_max + v_max)
    }
}

/// The axis-aligned bounding box `(lo, hi)` of a set of points (`None` for none).
pub fn bounds(x: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    if x.is_empty() {
        return None;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in x {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    Some((lo, hi))
}

/// What every scene takes from the config besides its geometry.
#[derive(Clone, Debug)]
pub struct Settings {
    pub name: String,
    pub material: Material,
    pub kernel_mode: KernelMode,
    pub h_over_dx: f64,
    pub xsph_eps: f64,
    pub hourglass: f64,
    /// Monaghan artificial viscosity `[alpha, beta]`.
    pub viscosity: [f64; 2],
    pub cfl: f64,
    pub model: ModelSwitches,
    pub damage: DamageParams,
    pub end_time: f64,
}

/// Common assembly of a one-material-or-more scene: neighbour search, initial damage, numerics.
pub(crate) struct Layout {
    pub x0: Vec<[f64; 3]>,
    pub mass: f64,
    pub material: Vec<u32>,
    pub materials: Vec<Material>,
    pub v0: Vec<[f64; 3]>,
    pub prescribed: Vec<Option<[f64; 3]>>,
    pub probes: Probes,
    /// Ring: reference section `A0` (for the circuit); zero for bars.
    pub ring_area0: f64,
    pub loading: Option<LoadingSpec>,
}

impl Scene {
    pub(crate) fn assemble(kind: SceneKind, dx: f64, layout: Layout, set: &Settings) -> Scene {
        let n = layout.x0.len();
        let h = set.h_over_dx * dx;
        let body = vec![0u32; n];
        let mut pairs = neighbours::build(&layout.x0, &body, 2.0 * h);
        pairs.share_rows(neighbours::SHARE_AT_MOST);
        let d0 = if set.model.random_initial_damage {
            crate::physics::damage::initial_damage(&set.damage, n)
        } else {
            vec![0.0; n]
        };
        let volume = layout.material.iter().map(|&m| layout.mass / layout.materials[m as usize].density).collect();
        let total_mass = layout.mass * n as f64;
        let r0 = if n == 0 { 0.0 } else { layout.x0.iter().map(|x| (x[0] * x[0] + x[1] * x[1]).sqrt()).sum::<f64>() / n as f64 };
        let ring = RingGeometry { r0, area0: layout.ring_area0, mass: total_mass, cp: layout.materials[0].cp };
        let bodies = vec![Body { range: 0..n, axis: [0.0, 0.0], ring }];
        Scene {
            name: set.name.clone(),
            kind,
            numerics: Numerics {
                kernel_mode: set.kernel_mode,
                h,
                dx,
                xsph_eps: set.xsph_eps,
                hourglass: set.hourglass,
                viscosity: set.viscosity,
                cfl: set.cfl,
                renormalisation: Renormalisation::Recompute,
                cone_diameter: dx,
            },
            x0: layout.x0,
            mass: vec![layout.mass; n],
            volume,
            body,
            material: layout.material,
            materials: layout.materials,
            v0: layout.v0,
            prescribed: layout.prescribed,
            d0,
            model: set.model,
            damage: set.damage,
            pairs,
            probes: layout.probes,
            end_time: set.end_time,
            bodies,
            loading: layout.loading,
        }
    }
}
