//! Every WGSL shader (common.wgsl + pass) parses, validates and builds a pipeline for each entry point.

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
    if let Err(e) = shaders::validate_all(&gpu.device) {
        panic!("shader validation failed:\n{e}");
    }
}
