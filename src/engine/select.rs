//! `--engine auto|gpu|cpu`: which engine runs, and a sentence saying why (stderr and summary.json's
//! `engine_choice`). `auto` takes the gpu engine on a hardware adapter (AdapterInfo.device_type not `Cpu`)
//! and the cpu engine where the only adapters are software ones (lavapipe, llvmpipe report `Cpu`): on those
//! the f64 cpu engine is the faster.

use std::sync::Arc;

use super::cpu::CpuEngine;
use super::gpu::GpuEngine;
use super::{Engine, EngineKind};
use crate::scene::Scene;

/// The adapters the environment allows (`WGPU_BACKEND` respected), as `name [Backend, DeviceType]`.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    pollster::block_on(instance.enumerate_adapters(backends)).iter().map(|a| a.get_info()).collect()
}

fn describe(a: &wgpu::AdapterInfo) -> String {
    format!("{} [{:?}, {:?}]", a.name, a.backend, a.device_type)
}

/// Whether `auto` should take the gpu engine on these adapters, and why (the text after `auto: gpu` or
/// `auto: cpu`).
pub fn auto_choice(adapters: &[wgpu::AdapterInfo]) -> (EngineKind, String) {
    match adapters.iter().find(|a| a.device_type != wgpu::DeviceType::Cpu) {
        Some(hw) => (EngineKind::Gpu, format!("hardware adapter: {}", describe(hw))),
        None if adapters.is_empty() => (EngineKind::Cpu, "no GPU adapter".to_string()),
        None => {
            let names: Vec<String> = adapters.iter().map(describe).collect();
            (EngineKind::Cpu, format!("only software adapters: {}", names.join(", ")))
        }
    }
}

/// The engine of `kind` for a scene and the sentence saying which and why, e.g. `auto: cpu (only software
/// adapters: llvmpipe (LLVM 15.0.6, 256 bits) [Vulkan, Cpu])`. `gpu` runs on any adapter and falls back to
/// `cpu` (with a notice) when there is none; so does `auto` when the gpu engine fails on a hardware adapter.
/// The sentence is printed on stderr unless `quiet`. A bad engine setting ([`check_setting`]) is refused
/// first, rather than taken for a gpu engine that cannot start.
pub fn make(kind: EngineKind, scene: Arc<Scene>, quiet: bool) -> Result<(Box<dyn Engine>, String), String> {
    check_setting(kind)?;
    Ok(make_checked(kind, scene, quiet))
}

/// The engine settings from the environment that `kind` may use, refused by name where bad (the gpu engine's
/// [`THREADS_PER_PARTICLE`](super::gpu::THREADS_PER_PARTICLE); nothing for the cpu engine).
pub fn check_setting(kind: EngineKind) -> Result<(), String> {
    if !matches!(kind, EngineKind::Cpu) {
        super::gpu::threads_per_particle_setting()?;
    }
    Ok(())
}

/// [`make`] once the settings are checked.
fn make_checked(kind: EngineKind, scene: Arc<Scene>, quiet: bool) -> (Box<dyn Engine>, String) {
    let say = |line: String| {
        if !quiet {
            eprintln!("{line}");
        }
    };
    let cpu = || Box::new(CpuEngine::new(scene.clone())) as Box<dyn Engine>;
    let (prefix, why) = match kind {
        EngineKind::Cpu => {
            say("engine: --engine cpu".to_string());
            return (cpu(), "--engine cpu".to_string());
        }
        EngineKind::Gpu => ("--engine gpu", None),
        EngineKind::Auto => match auto_choice(&adapters()) {
            (EngineKind::Gpu, why) => ("auto", Some(why)),
            (_, why) => {
                let choice = format!("auto: cpu ({why})");
                say(format!("engine: {choice}"));
                return (cpu(), choice);
            }
        },
    };
    match GpuEngine::new(scene.clone()) {
        Ok(e) => {
            let choice = match why {
                Some(why) => format!("{prefix}: gpu on {} ({why})", e.adapter()),
                None => format!("{prefix}: gpu on {}", e.adapter()),
            };
            say(format!("engine: {choice}"));
            (Box::new(e), choice)
        }
        Err(e) => {
            say(format!("notice: gpu engine unavailable ({e}); running the cpu engine"));
            (cpu(), format!("{prefix}: cpu (gpu engine unavailable: {e})"))
        }
    }
}
