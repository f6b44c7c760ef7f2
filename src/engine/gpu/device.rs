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

/// Opens the adapter the environment asks for (or the default one). `Err("no GPU adapter ...")` when none.
pub fn open() -> Result<Gpu, String> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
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
