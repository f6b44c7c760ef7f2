//! The notched bar of SPEC §9 (the paper's section 5.2): along `x`, thickness along `y`, height along `z`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Layout, Probes, Scene, SceneKind, Settings};

/// Bar geometry and loading (config table `[bar]`, SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BarSpec {
    pub length: f64,
    pub thickness: f64,
    pub height: f64,
    pub dx: f64,
    /// Velocity of the moving end [m/s]; the initial velocity is linear from 0 to `v_end`.
    pub v_end: f64,
    /// Length of each end held at its prescribed velocity.
    pub grip: f64,
    /// Whether the mid-length defect (no strain hardening, or the fraction `defect_hardening` of it) is present.
    pub defect: bool,
    /// Defect extent along the axis.
    pub defect_length: f64,
    /// Defect depth into the thickness from the face `y = 0`.
    pub defect_depth: f64,
    /// The fraction of the strain hardening `B` that the defect keeps: 0, SPEC §9's defect; above 0 a
    /// diagnostic of the refinement study (whether a defect that still hardens gives a neck that converges:
    /// it did not, README "Refinement").
    #[serde(default)]
    pub defect_hardening: f64,
    /// Random particle disorder, a fraction of `dx`: each reference position is moved by a uniform random
    /// vector in `[-a, a]^3`, `a = disorder dx`, seeded by `damage.seed` (0: the regular lattice).
    #[serde(default)]
    pub disorder: f64,
}

impl Default for BarSpec {
    fn default() -> Self {
        BarSpec {
            length: 22.0e-3,
            thickness: 0.5e-3,
            height: 1.0e-3,
            dx: 0.125e-3,
            v_end: 220.0,
            grip: 0.25e-3,
            defect: true,
            defect_length: 0.25e-3,
            defect_depth: 0.25e-3,
            defect_hardening: 0.0,
            disorder: 0.0,
        }
    }
}

/// Cells of size `dx` that fit in `len` (tolerant of round-off in `len / dx`).
pub fn cells(len: f64, dx: f64) -> usize {
    (len / dx + 1e-6).floor() as usize
}

impl BarSpec {
    /// Nominal strain rate `v_end / (length - 2 grip)` [1/s].
    pub fn strain_rate(&self) -> f64 {
        self.v_end / (self.length - 2.0 * self.grip)
    }
}

/// The ChaCha8 stream of the disorder draws (the Weibull initial damage uses stream 0 of the same seed).
pub const DISORDER_STREAM: u64 = 7;

/// Particles at the centres of a cubic lattice of spacing `dx`; the defect particles get the material
/// with `B = 0` (SPEC §9). With `disorder > 0` each particle is then displaced at random (ChaCha8 stream
/// [`DISORDER_STREAM`] seeded by `damage.seed`, three draws per particle in lattice order: the same scene
/// on every engine and machine); which set a particle belongs to (grips, defect, probes) and its initial
/// velocity are decided from its undisturbed lattice position, so that disorder moves particles, not sets.
/// Masses stay equal (SPEC §1); the neighbour lists are built from the displaced positions.
pub fn build(spec: &BarSpec, set: &Settings) -> Scene {
    let dx = spec.dx;
    let (nx, ny, nz) = (cells(spec.length, dx), cells(spec.thickness, dx), cells(spec.height, dx));
    let n = nx * ny * nz;
    let mid = 0.5 * spec.length;
    let (lo, hi) = (spec.grip, spec.length - spec.grip);
    let a = spec.disorder * dx;
    let mut rng = ChaCha8Rng::seed_from_u64(set.damage.seed);
    rng.set_stream(DISORDER_STREAM); // not the stream of the initial damage drawn from the same seed
    let mut layout = Layout {
        x0: Vec::with_capacity(n),
        mass: set.material.density * spec.length * spec.thickness * spec.height / n as f64,
        material: Vec::with_capacity(n),
        materials: vec![set.material, super::Material { jc_b: spec.defect_hardening * set.material.jc_b, ..set.material }],
        v0: Vec::with_capacity(n),
        prescribed: Vec::with_capacity(n),
        probes: Probes::default(),
        ring_area0: 0.0,
        loading: None,
    };
    // Order: x slowest, so that neighbours in the CSR sit close in memory.
    for i in 0..nx {
        let x = (i as f64 + 0.5) * dx;
        for j in 0..ny {
            let y = (j as f64 + 0.5) * dx;
            for k in 0..nz {
                let z = (k as f64 + 0.5) * dx;
                let idx = layout.x0.len() as u32;
                let mut jitter = || if a > 0.0 { rng.random_range(-a..=a) } else { 0.0 };
                layout.x0.push([x + jitter(), y + jitter(), z + jitter()]);
                let in_defect = spec.defect && (x - mid).abs() < 0.5 * spec.defect_length && y < spec.defect_depth;
                layout.material.push(in_defect as u32);
                let vx = spec.v_end * ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
                layout.v0.push([vx, 0.0, 0.0]);
                layout.prescribed.push(if x < lo {
                    Some([0.0; 3])
                } else if x > hi {
                    layout.probes.moving_end.push(idx);
                    Some([spec.v_end, 0.0, 0.0])
                } else {
                    None
                });
                if (x - mid).abs() <= 0.5001 * dx {
                    layout.probes.neck.push(idx);
                }
                if (x - 0.25 * spec.length).abs() <= 0.5001 * dx {
                    layout.probes.outside.push(idx);
                }
            }
        }
    }
    Scene::assemble(SceneKind::Bar { length: spec.length }, dx, layout, set)
}
