//! The ring of SPEC §9 (the paper's sections 2 and 5.1): about the `z` axis, centred on `z = 0`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::bar::cells;
use crate::loading::LoadingSpec;
use super::{Layout, Probes, Scene, SceneKind, Settings};

/// Ring geometry (config table `[ring]`, SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RingSpec {
    /// Mean radius.
    pub radius: f64,
    /// Radial thickness.
    pub thickness: f64,
    /// Axial height.
    pub height: f64,
    pub dx: f64,
}

impl Default for RingSpec {
    fn default() -> Self {
        RingSpec { radius: 15.5e-3, thickness: 0.5e-3, height: 1.0e-3, dx: 0.125e-3 }
    }
}

/// Reference positions of the ring layout: `int(height/dx)` planes, `int(thickness/dx)` circles per plane,
/// `int(2 pi r_c / dx)` equally spaced particles per circle from a random start angle per circle (SPEC §9).
/// Ordered by plane, circle and angle. The angles come from stream 1 of ChaCha8 seeded with `seed`
/// (stream 0 is the initial damage's).
pub fn layout(spec: &RingSpec, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let (nz, nr) = (cells(spec.height, spec.dx), cells(spec.thickness, spec.dx));
    let mut x = Vec::new();
    for k in 0..nz {
        let z = (k as f64 + 0.5) * spec.dx - 0.5 * spec.height;
        for c in 0..nr {
            let r = spec.radius - 0.5 * spec.thickness + (c as f64 + 0.5) * spec.dx;
            let count = (2.0 * std::f64::consts::PI * r / spec.dx) as usize;
            let start: f64 = rng.random::<f64>() * std::f64::consts::TAU;
            for m in 0..count {
                let th = start + std::f64::consts::TAU * m as f64 / count as f64;
                x.push([r * th.cos(), r * th.sin(), z]);
            }
        }
    }
    x
}

/// The ring with equal particle masses `rho0 * (total volume) / N` (SPEC §9), moving outward at the uniform
/// radial velocity `radial_velocity`, driven by `loading` where it has currents (SPEC §8).
pub fn build(spec: &RingSpec, set: &Settings, radial_velocity: f64, loading: Option<LoadingSpec>) -> Scene {
    let x0 = layout(spec, set.damage.seed);
    let n = x0.len();
    let volume = std::f64::consts::TAU * spec.radius * spec.thickness * spec.height;
    let v0 = x0
        .iter()
        .map(|x| {
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            [radial_velocity * x[0] / r, radial_velocity * x[1] / r, 0.0]
        })
        .collect();
    let layout = Layout {
        mass: set.material.density * volume / n as f64,
        material: vec![0; n],
        materials: vec![set.material],
        v0,
        prescribed: vec![None; n],
        probes: Probes::default(),
        ring_area0: spec.thickness * spec.height,
        loading,
        x0,
    };
    Scene::assemble(SceneKind::Ring { radius: spec.radius }, spec.dx, layout, set)
}
