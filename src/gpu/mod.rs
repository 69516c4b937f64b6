//! The GPU context: adapter and device selection (headless natively, or handed over by eframe
//! in a window and on the web), the limits Strata asks for, and error reporting.

pub mod job;
pub mod readback;
pub mod runs;
pub mod shaders;
pub mod timer;

use std::sync::{Arc, Mutex, Weak};

/// Why no GPU context could be made; each variant is one sentence for a person.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter was found ({0}); on Debian, `apt-get install mesa-vulkan-drivers` provides the lavapipe software adapter")]
    NoAdapter(String),
    #[error("no GPU adapter matches WGPU_ADAPTER_NAME=`{wanted}`; available: {available}")]
    NoMatchingAdapter { wanted: String, available: String },
    #[error("the GPU adapter `{adapter}` refused to create a device: {reason}")]
    Device { adapter: String, reason: String },
    #[error("the GPU reported an error: {0}")]
    Reported(String),
    #[error("reading data back from the GPU failed: {0}")]
    Readback(String),
}

/// Errors the device reported asynchronously (validation errors, device loss), collected so the
/// window can show them and headless commands can fail with them instead of panicking.
#[derive(Clone, Default)]
pub struct ErrorLog(Arc<Messages>);

impl std::fmt::Debug for ErrorLog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("ErrorLog").field(&self.0.list).finish()
    }
}

impl ErrorLog {
    pub fn push(&self, message: String) {
        // In the browser the page reports each distinct error once (web/src/report.rs); an
        // error raised every frame must not flood its console.
        #[cfg(not(target_arch = "wasm32"))]
        log::error!("{message}");
        if let Ok(mut list) = self.0.list.lock() {
            list.push(message);
        }
        if let Some(wake) = self.0.wake.lock().ok().and_then(|w| w.clone()) {
            wake();
        }
    }

    /// Calls `wake` after each error pushed: an app that draws only when something changes
    /// asks for a frame to show it.
    pub fn wake_with(&self, wake: impl Fn() + Send + Sync + 'static) {
        if let Ok(mut w) = self.0.wake.lock() {
            *w = Some(Arc::new(wake));
        }
    }

    /// Takes every error reported so far.
    pub fn take(&self) -> Vec<String> {
        self.0.list.lock().map(|mut list| std::mem::take(&mut *list)).unwrap_or_default()
    }

    /// Fails with the first error reported since the last check.
    pub fn check(&self) -> Result<(), GpuError> {
        match self.take().into_iter().next() {
            Some(first) => Err(GpuError::Reported(first)),
            None => Ok(()),
        }
    }
}

/// A device and queue with what Strata knows about them.
#[derive(Clone)]
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub errors: ErrorLog,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Gpu({} on {:?})", self.info.name, self.info.backend)
    }
}

/// The largest storage buffer a device with these limits can make and bind whole (bytes).
pub fn binding_room(limits: &wgpu::Limits) -> u64 {
    limits.max_storage_buffer_binding_size.min(limits.max_buffer_size)
}

/// The device Strata asks for: WebGPU's default limits everywhere but for buffer sizes (see
/// `roomy_limits`), or the adapter's where a native one offers less (`GpuMemory::shortfall`
/// then says whether Strata fits), so that what passes natively also runs in a browser, plus timestamp queries (benchmarks) and subgroup
/// operations (the `mc_count` scan) where the adapter offers them.
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    device_descriptor_with(adapter, OPTIONAL_FEATURES, roomy_limits(adapter))
}

/// WebGPU's default limits, but for the largest buffer and storage binding: as large as the
/// adapter offers, so that the mesh pool can grow there (a fine view needs more than the
/// default 128 MiB binding holds; see [`crate::world::Quality`]).
fn roomy_limits(adapter: &wgpu::Adapter) -> wgpu::Limits {
    let (offered, default) = (adapter.limits(), wgpu::Limits::default());
    wgpu::Limits {
        max_buffer_size: offered.max_buffer_size.max(default.max_buffer_size),
        max_storage_buffer_binding_size: offered.max_storage_buffer_binding_size.max(default.max_storage_buffer_binding_size),
        ..default
    }
}

/// The features Strata uses where the adapter offers them. Subgroups natively only: the
/// subgroup scan has no `enable subgroups`, which naga 30 cannot parse and a browser requires.
#[cfg(not(target_arch = "wasm32"))]
pub const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::SUBGROUP);
#[cfg(target_arch = "wasm32")]
pub const OPTIONAL_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY;

fn device_descriptor_with(adapter: &wgpu::Adapter, optional: wgpu::Features, limits: wgpu::Limits) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some("strata device"),
        required_features: adapter.features() & optional,
        required_limits: limits.or_worse_values_from(&adapter.limits()),
        ..Default::default()
    }
}

/// Where one device's asynchronous errors go: into the [`ErrorLog`] of every app drawing with
/// it, each log seeing each error. A page's instances share one device (see web/src/gpu.rs); a
/// window or a headless run has a device of its own, and so one log.
#[derive(Clone, Default)]
pub struct DeviceErrors(Arc<Mutex<Vec<Weak<Messages>>>>);

/// What an [`ErrorLog`] holds: the messages, and what to call when one comes.
#[derive(Default)]
struct Messages {
    list: Mutex<Vec<String>>,
    wake: Mutex<Option<Arc<dyn Fn() + Send + Sync>>>,
}

impl DeviceErrors {
    /// Installs Strata's handlers on `device`: its validation errors, and its loss unless it
    /// was destroyed on purpose.
    pub fn listen(device: &wgpu::Device) -> Self {
        let errors = Self::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| sink.push(format!("{e}"))));
        let sink = errors.clone();
        device.set_device_lost_callback(move |reason, message| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                sink.push(format!("the GPU device was lost ({reason:?}: {message}); reload to start again"));
            }
        });
        errors
    }

    /// A new log that receives this device's errors from now on, until it is dropped.
    pub fn log(&self) -> ErrorLog {
        let log = ErrorLog::default();
        if let Ok(mut logs) = self.0.lock() {
            logs.push(Arc::downgrade(&log.0));
        }
        log
    }

    fn push(&self, message: String) {
        let Ok(mut logs) = self.0.lock() else { return };
        logs.retain(|log| log.strong_count() > 0);
        for log in logs.iter().filter_map(Weak::upgrade) {
            ErrorLog(log).push(message.clone());
        }
    }
}

impl Gpu {
    /// Wraps a device made elsewhere (eframe's) that is this app's alone, installing Strata's
    /// error handlers on it.
    pub fn from_parts(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo) -> Self {
        let errors = DeviceErrors::listen(&device);
        Self::sharing(device, queue, info, &errors)
    }

    /// Wraps a device that other apps draw with too; `errors` was made by
    /// [`DeviceErrors::listen`] on it.
    pub fn sharing(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo, errors: &DeviceErrors) -> Self {
        Self { device, queue, info, errors: errors.log() }
    }

    /// A device without a window. `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and
    /// `WGPU_POWER_PREF` choose the adapter; `software` insists on a CPU adapter (lavapipe).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn headless(software: bool) -> Result<Self, GpuError> {
        Self::headless_with(software, OPTIONAL_FEATURES)
    }

    /// A headless context that takes only the `optional` features the adapter offers (tests of
    /// the paths for devices without one).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn headless_with(software: bool, optional: wgpu::Features) -> Result<Self, GpuError> {
        pollster::block_on(Self::headless_async(software, optional, None))
    }

    /// A headless context on a device with these limits (tests of devices that offer less).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn headless_limited(software: bool, limits: wgpu::Limits) -> Result<Self, GpuError> {
        pollster::block_on(Self::headless_async(software, OPTIONAL_FEATURES, Some(limits)))
    }

    #[cfg(not(target_arch = "wasm32"))]
    /// `limits`: `None` for [`roomy_limits`].
    async fn headless_async(software: bool, optional: wgpu::Features, limits: Option<wgpu::Limits>) -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let adapters = instance.enumerate_adapters(backends).await;
        let describe = |list: &[wgpu::Adapter]| {
            let names: Vec<String> = list.iter().map(|a| format!("{} ({:?})", a.get_info().name, a.get_info().backend)).collect();
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        };
        let wanted = std::env::var("WGPU_ADAPTER_NAME").ok().filter(|s| !s.is_empty());
        let adapter = if let Some(wanted) = wanted {
            let pick = adapters.iter().find(|a| a.get_info().name.to_lowercase().contains(&wanted.to_lowercase()));
            pick.cloned().ok_or_else(|| GpuError::NoMatchingAdapter { wanted, available: describe(&adapters) })?
        } else if software {
            let pick = adapters.iter().find(|a| a.get_info().device_type == wgpu::DeviceType::Cpu);
            pick.cloned().ok_or_else(|| GpuError::NoAdapter(format!("no software (CPU) adapter among: {}", describe(&adapters))))?
        } else {
            let options = wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::from_env().unwrap_or(wgpu::PowerPreference::HighPerformance),
                ..Default::default()
            };
            instance.request_adapter(&options).await.map_err(|e| GpuError::NoAdapter(e.to_string()))?
        };
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&device_descriptor_with(&adapter, optional, limits.unwrap_or_else(|| roomy_limits(&adapter))))
            .await
            .map_err(|e| GpuError::Device { adapter: info.name.clone(), reason: e.to_string() })?;
        log::info!("GPU: {} ({:?}, {:?})", info.name, info.backend, info.device_type);
        Ok(Self::from_parts(device, queue, info))
    }

    /// Blocks until the GPU has done all submitted work and its callbacks have run.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map(|_| ()).map_err(|e| GpuError::Reported(e.to_string()))
    }

    /// Waits for the GPU, then reports any error it raised meanwhile.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn finish(&self) -> Result<(), GpuError> {
        self.wait()?;
        self.errors.check()
    }

    /// Whether the device has subgroup operations (natively, where the adapter offers them).
    pub fn has_subgroups(&self) -> bool {
        self.device.features().contains(wgpu::Features::SUBGROUP)
    }

    pub fn has_timestamps(&self) -> bool {
        self.device.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    }
}

/// Creates a storage buffer of `size` bytes (at least 4) with extra usages.
pub fn storage_buffer(device: &wgpu::Device, label: &str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(4).next_multiple_of(4),
        usage: wgpu::BufferUsages::STORAGE | extra,
        mapped_at_creation: false,
    })
}

/// A bind group whose entries are whole buffers bound at bindings 0, 1, 2, ...
pub fn bind_buffers(device: &wgpu::Device, label: &str, layout: &wgpu::BindGroupLayout, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> =
        buffers.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() }).collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
}

/// A compute pipeline for a shader's `main`, its layout derived from the shader.
pub fn compute_pipeline(device: &wgpu::Device, shader: &shaders::Shader) -> wgpu::ComputePipeline {
    compute_pipeline_in(device, &shader.module(device), shader.name, "main", &[])
}

/// A compute pipeline for entry point `entry` of a shader module, with values for the shader's
/// `override` constants, its layout derived from the shader.
pub fn compute_pipeline_in(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    label: &str,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: None,
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
        cache: None,
    })
}

/// A buffer mapping for reading, on its way: started after the submit that fills the buffer,
/// checked once a frame, so nothing waits for it.
#[derive(Clone, Debug, Default)]
pub struct PendingMap(Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>>);

impl PendingMap {
    /// Starts mapping the first `bytes` of `buffer` (`MAP_READ`).
    pub fn read(buffer: &wgpu::Buffer, bytes: u64) -> Self {
        let pending = Self::default();
        let slot = pending.0.clone();
        buffer.map_async(wgpu::MapMode::Read, ..bytes, move |r| {
            if let Ok(mut s) = slot.lock() {
                *s = Some(r);
            }
        });
        pending
    }

    /// The mapping's outcome once it has arrived (once).
    pub fn take(&self) -> Option<Result<(), GpuError>> {
        let r = self.0.lock().ok()?.take()?;
        Some(r.map_err(|e| GpuError::Readback(e.to_string())))
    }
}
