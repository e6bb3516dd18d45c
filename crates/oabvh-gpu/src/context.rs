//! The wgpu device: one adapter, asked for its own limits so large meshes fit where the
//! hardware allows, with errors captured rather than panicking.

use std::fmt;

/// Why the GPU path could not run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GpuError {
    /// No adapter (no GPU, no driver such as Mesa's lavapipe).
    NoAdapter(String),
    /// The adapter refused a device.
    Device(String),
    /// The scene does not fit the adapter's limits.
    TooLarge(String),
    /// Validation, out-of-memory or device-lost errors reported by wgpu.
    Runtime(String),
}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::NoAdapter(m) => write!(f, "no GPU adapter: {m}"),
            GpuError::Device(m) => write!(f, "GPU device: {m}"),
            GpuError::TooLarge(m) => write!(f, "too large for the GPU: {m}"),
            GpuError::Runtime(m) => write!(f, "GPU error: {m}"),
        }
    }
}

impl std::error::Error for GpuError {}

/// A GPU device and its queue.
pub struct Gpu {
    /// The adapter the device was opened on.
    pub adapter: wgpu::Adapter,
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is.
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with (the adapter's own).
    pub limits: wgpu::Limits,
}

impl Gpu {
    /// Opens the first adapter that the environment allows (`WGPU_BACKEND`,
    /// `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF` are honoured), preferring a discrete GPU.
    pub fn new() -> Result<Self, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::with_instance(&instance, None)
    }

    /// Opens an adapter of `instance`, compatible with `surface` if one is given.
    pub fn with_instance(
        instance: &wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, GpuError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env()
                .unwrap_or(wgpu::PowerPreference::HighPerformance),
            force_fallback_adapter: false,
            compatible_surface: surface,
            apply_limit_buckets: false,
        }))
        .map_err(|e| {
            GpuError::NoAdapter(format!(
                "{e} (install a Vulkan driver, e.g. Debian's mesa-vulkan-drivers, or render on the CPU)"
            ))
        })?;
        Self::with_adapter(adapter)
    }

    /// Opens a device on `adapter` with the adapter's own limits.
    pub fn with_adapter(adapter: wgpu::Adapter) -> Result<Self, GpuError> {
        let limits = adapter.limits();
        Self::with_limits(adapter, limits)
    }

    /// Opens the environment's adapter (as [`Gpu::new`]) with storage buffers limited to
    /// `bytes`: how a small GPU behaves, for tests of the too-large errors.
    pub fn with_storage_limit(bytes: u64) -> Result<Self, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let mut limits = adapter.limits();
        limits.max_storage_buffer_binding_size = bytes.min(limits.max_storage_buffer_binding_size);
        Self::with_limits(adapter, limits)
    }

    /// Opens a device on `adapter` with the given limits (at most the adapter's).
    pub fn with_limits(adapter: wgpu::Adapter, limits: wgpu::Limits) -> Result<Self, GpuError> {
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("oabvh"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device(format!("{}: {e}", info.name)))?;
        Ok(Self {
            adapter,
            device,
            queue,
            info,
            limits,
        })
    }

    /// The most bytes one storage buffer binding may hold on this device.
    pub fn storage_limit(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }

    /// The adapter in words, e.g. "llvmpipe (LLVM 15.0.6, 256 bits), Vulkan, Cpu".
    pub fn describe(&self) -> String {
        format!(
            "{}, {:?}, {:?}",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// Runs `f`, turning any validation or out-of-memory error wgpu reports into a
    /// [`GpuError`] instead of the default panic.
    pub fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let e1 = pollster::block_on(val.pop());
        let e2 = pollster::block_on(oom.pop());
        match e1.or(e2) {
            Some(e) => Err(GpuError::Runtime(format!("{what}: {e}"))),
            None => Ok(out),
        }
    }
}
