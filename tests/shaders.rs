//! Every WGSL shader (common.wgsl + pass) parses, validates and builds a pipeline for each entry point; the
//! fused deformation and stress pass only where the adapter binds its 18 storage buffers (not on GL).

mod common;

use ringsph::engine::gpu::{device, shaders};

#[test]
fn every_shader_compiles() {
    let gpu = match device::open() {
        Ok(g) => g,
        Err(e) => {
            common::no_adapter(&e);
            return;
        }
    };
    println!("adapter: {}", gpu.describe());
    match shaders::validate_all(&gpu.device) {
        Ok(left_out) if left_out.is_empty() => {}
        Ok(left_out) => {
            assert!(gpu.limits.max_storage_buffers_per_shader_stage < ringsph::engine::gpu::passes::DeformationStressPass::STORAGE_BUFFERS, "{left_out:?} left out on an adapter that binds them");
            println!("not built on this adapter (too few storage buffers a stage): {left_out:?}");
        }
        Err(e) => panic!("shader validation failed:\n{e}"),
    }
}
