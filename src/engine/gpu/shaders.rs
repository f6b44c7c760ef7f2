//! The WGSL sources: `shaders/common.wgsl` prepended to each pass file, and shared fragments appended to
//! the passes that declare what they use.

use super::NeighbourList;

/// Layouts and pure functions shared by every pass.
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");

/// The passes that loop over pairs: they take `neighbours.wgsl` and its override constant [`NBR_LAYOUT`].
const PAIR_LOOPS: [&str; 7] = ["kernel.wgsl", "deformation.wgsl", "deformation_stress.wgsl", "force.wgsl", "position.wgsl", "fracture.wgsl", "renormalise.wgsl"];

/// Fragments appended to some passes: source, the pass files that take it.
const FRAGMENTS: [(&str, &[&str]); 5] = [
    (include_str!("../../../shaders/kernel_of.wgsl"), &["kernel.wgsl", "renormalise.wgsl"]),
    (include_str!("../../../shaders/deformation_sums.wgsl"), &DEFORMATION),
    (include_str!("../../../shaders/material_point.wgsl"), &["stress.wgsl", "deformation_stress.wgsl"]),
    (include_str!("../../../shaders/neighbours.wgsl"), &PAIR_LOOPS),
    (include_str!("../../../shaders/em.wgsl"), &["loading.wgsl"]),
];

/// The passes that form `F` and `Fdot` (`deformation_sums.wgsl`, with its override constant [`HAS_F_OFF`]).
const DEFORMATION: [&str; 2] = ["deformation.wgsl", "deformation_stress.wgsl"];

/// Each pass shader: file name, body, entry points.
pub const PASSES: [(&str, &str, &[&str]); 10] = [
    ("kernel.wgsl", include_str!("../../../shaders/kernel.wgsl"), &["main"]),
    ("loading.wgsl", include_str!("../../../shaders/loading.wgsl"), &["reduce", "circuit", "heat"]),
    ("deformation.wgsl", include_str!("../../../shaders/deformation.wgsl"), &["main"]),
    ("stress.wgsl", include_str!("../../../shaders/stress.wgsl"), &["main", "form_q"]),
    ("deformation_stress.wgsl", include_str!("../../../shaders/deformation_stress.wgsl"), &["main"]),
    ("force.wgsl", include_str!("../../../shaders/force.wgsl"), &["main", "integrate"]),
    ("position.wgsl", include_str!("../../../shaders/position.wgsl"), &["main"]),
    ("fracture.wgsl", include_str!("../../../shaders/fracture.wgsl"), &["decide", "apply"]),
    ("renormalise.wgsl", include_str!("../../../shaders/renormalise.wgsl"), &["main"]),
    ("fracture_reset.wgsl", include_str!("../../../shaders/fracture_reset.wgsl"), &["main"]),
];

/// The override constant of `neighbours.wgsl`: the layout of `nbr` (gpu::neighbours::NeighbourList).
pub const NBR_LAYOUT: &str = "NBR_LAYOUT";

/// The override constant of `deformation_sums.wgsl`: whether `f_off` holds `F_off` for every particle
/// (gpu::buffers::Buffers::f_off_full), else it is a placeholder and `F_off` is zero.
pub const HAS_F_OFF: &str = "HAS_F_OFF";

/// The override constant of `deformation_stress.wgsl`: whether the scene has currents, so that the pass
/// does the loading pass's Joule heating (gpu::buffers::Buffers::loaded).
pub const HEAT: &str = "HEAT";

/// The override constant of `force.wgsl`: whether the viscosity is on (gpu::buffers::Buffers::viscous), and
/// so whether `integrate` updates the velocities after `main` (else `main` does).
pub const VISCOUS: &str = "VISCOUS";

/// The override constant of `force.wgsl`: every material has the same elastic constants and density
/// (gpu::buffers::Buffers::shared_elasticity).
pub const SHARED_ELASTICITY: &str = "SHARED_ELASTICITY";

/// The override constant of `position.wgsl`: every particle has the same mass
/// (gpu::buffers::Buffers::uniform_mass).
pub const UNIFORM_MASS: &str = "UNIFORM_MASS";

/// The override constant of the pair loops `deformation.wgsl`, `deformation_stress.wgsl`, `force.wgsl` and
/// `position.wgsl`: threads per particle (gpu::buffers::Buffers::threads_per_particle).
pub const TPP: &str = "TPP";

/// The pair loops that split a row between `TPP` threads.
const SPLIT_ROWS: [&str; 4] = ["deformation.wgsl", "deformation_stress.wgsl", "force.wgsl", "position.wgsl"];

/// What the override constants are set from (gpu::buffers::Buffers::overrides).
pub struct Overrides {
    /// The layout of `nbr`.
    pub neighbours: NeighbourList,
    /// Whether `f_off` holds every particle's `F_off`.
    pub f_off_full: bool,
    /// Whether the viscosity is on.
    pub viscous: bool,
    /// Whether the scene has currents (the loading pass).
    pub loaded: bool,
    /// Whether every material has the same elastic constants and density.
    pub shared_elasticity: bool,
    /// Whether every particle has the same mass.
    pub uniform_mass: bool,
    /// Threads per particle in the pair loops.
    pub threads_per_particle: u32,
}

/// The override constants of pass `file` (only a shader that declares one may be given it).
pub fn overrides(file: &str, b: &Overrides) -> Vec<(&'static str, f64)> {
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let mut out = Vec::new();
    if PAIR_LOOPS.contains(&file) {
        out.push((NBR_LAYOUT, b.neighbours.code() as f64));
    }
    if DEFORMATION.contains(&file) {
        out.push((HAS_F_OFF, flag(b.f_off_full)));
    }
    if file == "deformation_stress.wgsl" {
        out.push((HEAT, flag(b.loaded)));
    }
    if file == "force.wgsl" {
        out.push((VISCOUS, flag(b.viscous)));
        out.push((SHARED_ELASTICITY, flag(b.shared_elasticity)));
    }
    if file == "position.wgsl" {
        out.push((UNIFORM_MASS, flag(b.uniform_mass)));
    }
    if SPLIT_ROWS.contains(&file) {
        out.push((TPP, b.threads_per_particle as f64));
    }
    out
}

/// The full source of a pass shader (`common.wgsl` first, then the pass, then its fragments).
pub fn source(file: &str) -> String {
    let body = PASSES.iter().find(|p| p.0 == file).map(|p| p.1).unwrap_or_else(|| panic!("no shader {file}"));
    let mut src = format!("{COMMON}\n{body}");
    for (fragment, users) in FRAGMENTS {
        if users.contains(&file) {
            src.push('\n');
            src.push_str(fragment);
        }
    }
    src
}

/// Compiles every shader and builds a pipeline for each entry point (layouts derived from the shader),
/// collecting validation errors instead of panicking. Used by the shader compile test. The fused deformation
/// and stress pass is left out where the device cannot bind it (`DeformationStressPass::fits`: the engine
/// does not build it there either); the files left out are returned.
pub fn validate_all(device: &wgpu::Device) -> Result<Vec<&'static str>, String> {
    let mut errors = Vec::new();
    let mut left_out = Vec::new();
    for (file, _, entries) in PASSES {
        if file == super::passes::DeformationStressPass::FILE && !super::passes::DeformationStressPass::fits(&device.limits()) {
            left_out.push(file);
            continue;
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(file),
            source: wgpu::ShaderSource::Wgsl(source(file).into()),
        });
        for entry in entries {
            let _pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(file),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            errors.push(format!("{file}: {e}"));
        }
    }
    if errors.is_empty() {
        Ok(left_out)
    } else {
        Err(errors.join("\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::gpu::layout;

    /// Every pass that binds `nbr` takes `neighbours.wgsl` and its override, and no other does.
    #[test]
    fn the_pair_loops_are_the_passes_that_bind_nbr() {
        for (file, body, _) in PASSES {
            assert_eq!(body.contains("> nbr: array<u32>"), PAIR_LOOPS.contains(&file), "{file}");
            let all = Overrides { neighbours: NeighbourList::Packed, f_off_full: true, viscous: true, loaded: true, shared_elasticity: true, uniform_mass: true, threads_per_particle: 2 };
            let given = overrides(file, &all);
            assert_eq!(source(file).contains(&format!("override {NBR_LAYOUT}")), given.iter().any(|c| c.0 == NBR_LAYOUT), "{file}");
            assert_eq!(source(file).contains(&format!("override {HAS_F_OFF}")), given.iter().any(|c| c.0 == HAS_F_OFF), "{file}");
            for name in [HEAT, VISCOUS, SHARED_ELASTICITY, UNIFORM_MASS, TPP] {
                assert_eq!(source(file).contains(&format!("override {name}")), given.iter().any(|c| c.0 == name), "{file}: {name}");
            }
        }
    }

    /// The constants the shaders repeat from `layout.rs` have the host's values.
    #[test]
    fn shader_constants_match_the_layout() {
        let loading = source("loading.wgsl");
        for (decl, src) in [
            (format!("const FLAG_BODY_SHIFT: u32 = {}u;", layout::FLAG_BODY_SHIFT), COMMON.to_string()),
            (format!("const MAX_BODIES: u32 = {}u;", layout::MAX_BODIES), COMMON.to_string()),
            (format!("const LOADING_BLOCK: u32 = {}u;", layout::LOADING_BLOCK), loading.clone()),
            (format!("const SOURCE_TABLE: u32 = {}u;", layout::SOURCE_TABLE), loading.clone()),
            (format!("turns: array<vec2f, {}>,", layout::MAX_TURNS), loading.clone()),
            (format!("coil_terms: array<vec2f, {}>;", 3 * layout::MAX_TURNS), loading.clone()),
        ] {
            assert!(src.contains(&decl), "the shaders lack `{decl}`");
        }
    }
}
