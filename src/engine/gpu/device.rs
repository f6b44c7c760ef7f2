//! Adapter and device: chosen from the environment (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`),
//! with the adapter's own limits so that big scenes get its largest bindings.

/// An open device with its queue and a description of the adapter.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// Whether the device has timestamp queries between commands (`TIMESTAMP_QUERY` with
    /// `TIMESTAMP_QUERY_INSIDE_ENCODERS`), for the per-pass device times of `ringsph-gpu bench`.
    pub timestamps: bool,
}

impl Gpu {
    /// The adapter in words, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) [Vulkan, Cpu]`.
    pub fn describe(&self) -> String {
        let i = &self.info;
        let mut s = format!("{} [{:?}, {:?}]", i.name, i.backend, i.device_type);
        if !i.driver_info.is_empty() {
            s.push_str(&format!(" driver {}", i.driver_info));
        }
        s
    }

    /// Blocks until all submitted work is done.
    pub fn wait(&self) {
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// wgpu's instance options from the environment, except that indirect dispatches are not validated unless
/// `WGPU_VALIDATION_INDIRECT_CALL` asks for it. That validation (on in release builds) adds a dispatch and
/// its barriers before each of the fracture pass's three indirect dispatches in every step, to clamp
/// arguments that the shaders already keep within the limits: `fail_args` at most FRACTURE_MAX_GROUPS
/// (65,535, the least `max_compute_workgroups_per_dimension` an adapter may have), `touch_args` at most
/// `ceil(n / 64)`, the workgroups of every per-particle pass (checked against the adapter's limit in
/// `Buffers::new`).
pub fn instance_descriptor() -> wgpu::InstanceDescriptor {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.flags.remove(wgpu::InstanceFlags::VALIDATION_INDIRECT_CALL);
    desc.with_env()
}

/// Opens the adapter the environment asks for (or the default one). `Err("no GPU adapter ...")` when none.
pub fn open() -> Result<Gpu, String> {
    let instance = wgpu::Instance::new(instance_descriptor());
    let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(&instance, None))
        .map_err(|e| format!("no GPU adapter ({e}); install a Vulkan driver (e.g. mesa lavapipe) or set WGPU_BACKEND"))?;
    let limits = adapter.limits();
    let ts = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS;
    let timestamps = adapter.features().contains(ts);
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("ringsph"),
        required_features: if timestamps { ts } else { wgpu::Features::empty() },
        required_limits: limits.clone(),
        memory_hints: wgpu::MemoryHints::MemoryUsage,
        ..Default::default()
    }))
    .map_err(|e| format!("GPU adapter {} refused a device: {e}", adapter.get_info().name))?;
    Ok(Gpu { device, queue, info: adapter.get_info(), limits, timestamps })
}
