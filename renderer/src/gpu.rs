//! The wgpu instance, adapter, device and queue, headless. Vulkan first (lavapipe where there is
//! no GPU), then GL.

use std::sync::{Arc, Mutex};

use crate::RenderError;

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Rgba32Float can be filtered: the LUT texture keeps full f32 precision.
    pub float32_filterable: bool,
    /// Timestamp queries inside passes (per-pass GPU time).
    pub timestamps: bool,
    /// A depth attachment can be read-only and sampled in the same pass (not on GL).
    pub read_only_depth: bool,
    /// The first error no error scope caught since [`Gpu::take_error`] last looked: kept
    /// instead of wgpu's default handler, which panics.
    uncaptured: Arc<Mutex<Option<String>>>,
}

impl Gpu {
    pub fn new() -> Result<Self, RenderError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, RenderError> {
        let mut last_error = RenderError::NoAdapter;
        for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
            let backends = wgpu::Backends::from_env().unwrap_or(backends);
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                flags: wgpu::InstanceFlags::from_build_config().with_env(),
                ..wgpu::InstanceDescriptor::new_without_display_handle()
            });
            let Ok(adapter) = instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })
                .await
            else {
                continue;
            };
            let float32_filterable = adapter
                .features()
                .contains(wgpu::Features::FLOAT32_FILTERABLE);
            let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
            let mut required_features = wgpu::Features::empty();
            if float32_filterable {
                required_features |= wgpu::Features::FLOAT32_FILTERABLE;
            }
            if timestamps {
                required_features |= wgpu::Features::TIMESTAMP_QUERY;
            }
            match adapter
                .request_device(&wgpu::DeviceDescriptor {
                    label: Some("kiln"),
                    required_features,
                    required_limits: adapter.limits(),
                    ..Default::default()
                })
                .await
            {
                Ok((device, queue)) => {
                    let uncaptured: Arc<Mutex<Option<String>>> = Arc::default();
                    let sink = uncaptured.clone();
                    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                        let mut first = sink.lock().unwrap_or_else(|p| p.into_inner());
                        first.get_or_insert_with(|| e.to_string());
                    }));
                    return Ok(Self {
                        device,
                        queue,
                        info: adapter.get_info(),
                        float32_filterable,
                        timestamps,
                        read_only_depth: adapter
                            .get_downlevel_capabilities()
                            .flags
                            .contains(wgpu::DownlevelFlags::READ_ONLY_DEPTH_STENCIL),
                        uncaptured,
                    });
                }
                Err(e) => last_error = RenderError::Device(e.to_string()),
            }
        }
        Err(last_error)
    }
}

impl Gpu {
    /// Takes the first uncaught GPU error (a validation error while encoding a frame, say).
    pub fn take_error(&self) -> Option<String> {
        self.uncaptured
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }
}
