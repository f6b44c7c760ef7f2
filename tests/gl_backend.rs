//! The gpu engine on wgpu's GL backend (`WGPU_BACKEND=gl`; Mesa llvmpipe on a machine without a GPU),
//! issue 9. wgpu reads `WGPU_BACKEND` when the engine opens its adapter and the README's test command sets
//! it to `vulkan`, so the GL checks run in a child process: this test binary again, this test alone, with
//! `WGPU_BACKEND=gl`. The child asserts that its adapter is a GL one and compares the gpu engine with the cpu
//! engine on the bar (every pass of a bar step, hourglass and XSPH on) and on a coarse ring (the loading
//! pass: circuit, EM force, Joule heating), with the tolerances of `equivalence.rs` and
//! `equivalence_ring.rs`, and on a coarse ring where particles fail (the outcome: fragments, failed
//! particles). Without a GL adapter the child skips, or fails where `RINGSPH_REQUIRE_GPU=1`.

mod common;

use std::sync::Arc;

use ringsph::engine::EngineKind;

const CHILD: &str = "RINGSPH_GL_CHILD";
const RAN_ON_GL: &str = "ran on the GL adapter:";

#[test]
fn gpu_engine_on_gl_matches_cpu() {
    if std::env::var_os(CHILD).is_none() {
        let exe = std::env::current_exe().expect("test binary");
        let out = std::process::Command::new(exe)
            .args(["--exact", "gpu_engine_on_gl_matches_cpu", "--nocapture", "--test-threads=1"])
            .env(CHILD, "1")
            .env("WGPU_BACKEND", "gl")
            .output()
            .expect("child test process");
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        println!("{text}");
        assert!(out.status.success(), "the GL child failed");
        if !text.contains(RAN_ON_GL) {
            // The child found no adapter and was allowed to skip (RINGSPH_REQUIRE_GPU unset).
            assert!(std::env::var("RINGSPH_REQUIRE_GPU").as_deref() != Ok("1"), "the GL child ran nothing");
            println!("skipped: no GL adapter");
        }
        return;
    }
    use ringsph::engine::Engine;
    let cfg = ringsph::config::Config::shipped("bar-5k", &[]).unwrap();
    let Some(gpu) = common::gpu_engine(&Arc::new(cfg.build_scene())) else { return };
    let adapter = gpu.adapter();
    assert!(adapter.contains("[Gl,"), "WGPU_BACKEND=gl gave a non-GL adapter: {adapter}");
    // GL binds 16 storage buffers a stage: its steps run the deformation and stress passes apart (the
    // fused pass is the Vulkan adapters'), so the runs below check that path.
    assert!(!gpu.fuses_deformation_and_stress(), "GL bound the fused deformation and stress pass's 18 storage buffers");
    drop(gpu);

    let mut r = common::Report::new();
    let cpu = common::run_case("bar-5k", &[], EngineKind::Cpu, Some(200), "gl-bar-cpu");
    let gl = common::run_case("bar-5k", &[], EngineKind::Gpu, Some(200), "gl-bar-gpu");
    assert_eq!((gl.summary.engine.as_str(), gl.summary.steps), ("gpu", 200));
    assert!(gl.summary.adapter.contains("[Gl,"), "{}", gl.summary.adapter);
    for (name, figure) in common::series_differences(&gl, &cpu) {
        r.check(&format!("bar-5k, 200 steps: {name}"), figure, common::series_tolerance(&cpu, &name, 1e-3));
    }
    let sets = ["ring.dx=0.25 mm"];
    let cpu = common::run_case("8kv", &sets, EngineKind::Cpu, Some(200), "gl-ring-cpu");
    let gl = common::run_case("8kv", &sets, EngineKind::Gpu, Some(200), "gl-ring-gpu");
    for (name, figure) in common::series_differences(&gl, &cpu) {
        r.check(&format!("8kv at 0.25 mm, 200 steps: {name}"), figure, common::series_tolerance(&cpu, &name, 1e-3));
    }
    r.finish();
    // Failures with `F` kept continuous across the renormalisation (the default numerics): a coarse 5 kV
    // ring whose damage law is fast enough that ~340 particles fail in bursts by 12 us. Before the
    // renormalisation took its kernel and its displacement gradient in one loop (renormalise.wgsl), GL
    // runs of it gave 2,051-2,494 failed particles and 4-9 fragments, different ones run to run (four
    // runs). Measured now: cpu 341 failed, 16 fragments; GL and lavapipe 340, 16. The outcome is not
    // fragile: with `damage.S` 1% off either way the cpu engine gives 16 fragments, 340-343 failed, and
    // with `numerics.xsph_eps` moved by 2e-6 both engines give 16 and 340-341.
    let cpu = common::run_case("5kv", &common::FAST_DAMAGE_RING, EngineKind::Cpu, None, "gl-fail-cpu");
    let gl = common::run_case("5kv", &common::FAST_DAMAGE_RING, EngineKind::Gpu, None, "gl-fail-gpu");
    let (c, g) = (&cpu.summary, &gl.summary);
    println!("5kv at 0.25 mm with fast damage: cpu {} failed, {} fragments; GL {} failed, {} fragments", c.failed_particles, c.fragments, g.failed_particles, g.fragments);
    assert!(c.failed_particles > 100, "the run should fail many particles: {}", c.failed_particles);
    common::assert_same_breakup(c, g);
    println!("{RAN_ON_GL} {adapter}");
}
