//! Headless device set-up: prefers a real GPU, falls back to a software
//! adapter (lavapipe / llvmpipe); respects `WGPU_BACKEND`, `WGPU_ADAPTER_NAME`
//! and `WGPU_POWER_PREF`.

use super::RenderError;

/// Optional features the renderer uses when the adapter has them.
pub fn wanted_features(adapter: &wgpu::Adapter) -> wgpu::Features {
    // Timestamps for GPU timing; a filterable single-channel format for scalar
    // volumes (render::volume_texture::ScalarFormat).
    adapter.features()
        & (wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS
            | wgpu::Features::TEXTURE_FORMAT_16BIT_NORM
            | wgpu::Features::FLOAT32_FILTERABLE)
}

/// The device the renderer asks for: its optional features, and the adapter's
/// own limits so the largest volume it can hold can be used. eframe and the
/// kittest harness open their devices with this too.
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some("volwb"),
        required_features: wanted_features(adapter),
        required_limits: adapter.limits(),
        ..Default::default()
    }
}

/// `WGPU_ADAPTER_NAME` picks an adapter by name; otherwise the high-performance
/// one (a real GPU when there is one; wgpu offers software adapters such as
/// lavapipe only after hardware ones), or what `WGPU_POWER_PREF` asks for.
/// `WGPU_BACKEND` limits the backends through the instance.
async fn select_adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter, RenderError> {
    if std::env::var_os("WGPU_ADAPTER_NAME").is_some() {
        return wgpu::util::initialize_adapter_from_env(instance, None)
            .await
            .map_err(|e| RenderError::NoAdapter(format!("WGPU_ADAPTER_NAME: {e}")));
    }
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or(wgpu::PowerPreference::HighPerformance),
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        })
        .await
        .map_err(|e| RenderError::NoAdapter(e.to_string()))
}

/// A device and queue with what is known about them.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Opens a device without a window.
    pub fn new_headless() -> Result<Self, RenderError> {
        Self::new_headless_with(|_| {})
    }

    /// Opens a device without a window, letting `adjust` change the device
    /// request first (tests use it to lower limits).
    pub fn new_headless_with(adjust: impl FnOnce(&mut wgpu::DeviceDescriptor<'static>)) -> Result<Self, RenderError> {
        // Mesa complains on stderr without a private runtime folder.
        crate::files::ensure_private_runtime_dir();
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(select_adapter(&instance))?;
        let adapter_info = adapter.get_info();
        let mut descriptor = device_descriptor(&adapter);
        adjust(&mut descriptor);
        let (device, queue) = pollster::block_on(adapter.request_device(&descriptor))
            .map_err(|e| RenderError::RequestDevice { adapter: adapter_info.name.clone(), message: e.to_string() })?;
        Ok(Self { device, queue, adapter_info })
    }

    /// From a device someone else opened (eframe, kittest).
    pub fn from_parts(device: wgpu::Device, queue: wgpu::Queue, adapter_info: wgpu::AdapterInfo) -> Self {
        Self { device, queue, adapter_info }
    }

    pub fn has_timestamps(&self) -> bool {
        self.device.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// "name (backend)", for logs and the UI.
    pub fn adapter_label(&self) -> String {
        format!("{} ({})", self.adapter_info.name, backend_name(self.adapter_info.backend))
    }
}

pub fn backend_name(backend: wgpu::Backend) -> &'static str {
    match backend {
        wgpu::Backend::Vulkan => "vulkan",
        wgpu::Backend::Metal => "metal",
        wgpu::Backend::Dx12 => "dx12",
        wgpu::Backend::Gl => "gl",
        wgpu::Backend::BrowserWebGpu => "webgpu",
        wgpu::Backend::Noop => "noop",
    }
}

/// Tells whether a device is lost or destroyed. wgpu reports no errors on
/// such a device (as WebGPU says), and a destroyed one calls its lost
/// callback only once its queue is empty, if ever; but a staging write cannot
/// be made on it. That is how egui-wgpu's painter meets a lost device (and
/// panics), so the workbench asks before each frame.
pub struct DeviceProbe {
    buffer: wgpu::Buffer,
}

impl DeviceProbe {
    pub fn new(device: &wgpu::Device) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("device probe"),
            size: 4,
            usage: wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { buffer }
    }

    /// One 4-byte staging write: refused on a lost device.
    pub fn is_lost(&self, queue: &wgpu::Queue) -> bool {
        queue.write_buffer_with(&self.buffer, 0, std::num::NonZeroU64::new(4).expect("4 > 0")).is_none()
    }
}

/// Whether `device` is lost or destroyed ([`DeviceProbe`]).
pub fn device_is_lost(device: &wgpu::Device, queue: &wgpu::Queue) -> bool {
    DeviceProbe::new(device).is_lost(queue)
}
