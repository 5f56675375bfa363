//! The device set-up: errors that no error scope catches.

/// A GPU error no error scope catches comes back from `take_error`, not as wgpu's panic.
#[test]
fn uncaught_gpu_errors_are_kept_not_panicked() {
    let gpu = renderer::Gpu::new().expect("a GPU adapter");
    assert_eq!(gpu.take_error(), None);
    // MAP_READ may only be combined with COPY_DST: a validation error.
    let _ = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("invalid"),
        size: 16,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let error = gpu.take_error().expect("the validation error");
    assert!(
        error.contains("invalid") || error.contains("usage"),
        "{error}"
    );
    assert_eq!(gpu.take_error(), None, "taken once");
}
