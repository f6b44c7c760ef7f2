//! The estimated memory traffic of a step [bytes per particle-step], for the fraction of the copy bandwidth
//! a run reaches. The model counts, for every pass a step runs, the per-particle arrays the pass reads and
//! writes (each once: read + written bytes), plus, for each neighbour loop, what is streamed per pair (the
//! neighbour index and active bit; on the cpu engine also the cached kernel value and gradient where the
//! pair cache is on). Neighbours' particle data are counted as cache hits: it is the compulsory traffic, a
//! lower bound on what the memory system moves. Byte counts follow the gpu buffers of
//! `engine::gpu::buffers` (f32, vec4 rows) and the cpu engine's f64 arrays (nalgebra vectors and matrices,
//! `MaterialPoint`, `KernelCorrection`).

use crate::engine::PassPlan;
use crate::scene::Scene;

/// Per pass: its name, bytes per particle (gpu, cpu), and whether it loops over the pairs.
const PASSES: [(&str, f64, f64, bool); 5] = [
    // loading: pos0 + disp + vel + flags read, scal (temperature) read and written | u, v read, mp.temp r/w.
    ("loading", 16.0 * 3.0 + 4.0 + 32.0, 24.0 * 2.0 + 16.0, false),
    // deformation: pos0, disp, vel, kern (4 rows), flags, offsets, f_off (3 rows) read, hdef, fdot written |
    // u, v, kernel (L, c, 1/S), failed, F_off read, F, Fdot written.
    ("deformation", 16.0 * 3.0 + 64.0 + 8.0 + 48.0 + 96.0, 48.0 + 112.0 + 8.0 + 72.0 + 144.0, true),
    // stress: kern, hdef, fdot read, flags, stress (2 rows), scal, scal2 read and written, qmat (3 rows)
    // written | F, Fdot, kernel read, the material point (136 B) read and written, Q, q written.
    ("stress", 64.0 + 96.0 + 8.0 + 64.0 + 64.0 + 48.0, 144.0 + 112.0 + 272.0 + 96.0, false),
    // force: pos0, disp, hdef, qmat, flags, offsets, bcvel read, vel, scal2 read and written, acc written (with
    // viscosity the velocities are updated by a second dispatch, `GPU_INTEGRATE`) | Q, q, u, v, F read, the
    // force scratch written and read, acc written, v and the three works read and written.
    ("force", 16.0 * 2.0 + 96.0 + 8.0 + 16.0 + 32.0 + 32.0 + 16.0, 96.0 + 48.0 + 72.0 + 144.0 + 24.0 + 48.0 + 48.0, true),
    // position: pos0, vel, hdef (first row), kern (last row), flags, offsets read, disp read and written |
    // v, F, failed, 1/S read, u read and written.
    ("position", 16.0 * 4.0 + 8.0 + 32.0, 24.0 + 72.0 + 16.0 + 48.0, true),
];

/// The gpu force pass's second dispatch, `integrate`, which runs only with viscosity: `acc`, `flags` and `vel`
/// read once more.
const GPU_INTEGRATE: f64 = 16.0 + 4.0 + 16.0;

/// What the gpu engine's step does not move where it fuses the deformation and stress passes
/// (`deformation_stress.wgsl`): `fdot` written and read back, `hdef` and the kernel rows read again.
const GPU_FUSED_SAVES: f64 = 48.0 + 48.0 + 48.0 + 64.0;
/// And in a scene with currents, where the fused pass does the loading pass's heating: `scal` read and
/// written, `flags` read, once less.
const GPU_FUSED_HEAT_SAVES: f64 = 32.0 + 4.0;

/// Bytes streamed per pair visit besides the neighbour index (`NeighbourList::bytes_per_pair` on the gpu
/// engine; [`CPU_INDEX`] on the cpu engine): the active bit.
const ACTIVE_BIT: f64 = 0.125;
/// The cpu engine's neighbour index a pair visit: its half pairs keep the upper particle in 4 bytes, one
/// half pair for the two visits of a pair.
const CPU_INDEX: f64 = 2.0;
/// The cpu engine's cached kernel value and gradient per pair (f64).
const CPU_PAIR_CACHE: f64 = 32.0;

/// Estimated bytes moved per particle-step by `engine` (`cpu` or `gpu`) on `scene` with `plan`'s passes,
/// the deformation and stress passes `fused` in one (`Engine::fuses_deformation_and_stress`).
pub fn bytes_per_particle_step(scene: &Scene, engine: &str, plan: &PassPlan, fused: bool) -> f64 {
    let runs = |p: &str| plan.run.iter().any(|r| r == p);
    let pairs_per_particle = scene.pairs.len() as f64 / scene.len().max(1) as f64;
    let cached = scene.pairs.len() * CPU_PAIR_CACHE as usize <= crate::engine::cpu::PAIR_CACHE_BYTES;
    let index = if engine == "cpu" { CPU_INDEX } else { crate::engine::gpu::NeighbourList::of(&scene.pairs).bytes_per_pair(&scene.pairs) };
    let per_pair = if engine == "cpu" && cached { index + ACTIVE_BIT + CPU_PAIR_CACHE } else { index + ACTIVE_BIT };
    let fused_saves = if engine == "gpu" && fused { GPU_FUSED_SAVES + if runs("loading") { GPU_FUSED_HEAT_SAVES } else { 0.0 } } else { 0.0 };
    let passes: f64 = PASSES
        .iter()
        .filter(|(p, ..)| runs(p))
        .map(|&(p, gpu, cpu, loops)| {
            let particle = if engine == "cpu" { cpu } else { gpu };
            // The position pass loops over pairs only with XSPH on.
            let loops = loops && (p != "position" || runs("xsph"));
            let integrate = if engine == "gpu" && p == "force" && runs("viscosity") { GPU_INTEGRATE } else { 0.0 };
            particle + integrate + if loops { pairs_per_particle * per_pair } else { 0.0 }
        })
        .sum();
    passes - fused_saves
}
