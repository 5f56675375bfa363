//! Kiln's headless renderer on wgpu. So far: the GPU set-up and the HDR LUT pass that ends every
//! frame (the talk's 0–2 sRGB-input LUT, tetrahedral or trilinear). The deferred scene comes next.

pub mod gpu;
pub mod lut_pass;

pub use gpu::Gpu;
pub use lut_pass::{LutMode, LutPass};

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no GPU adapter (tried Vulkan, then GL); on Debian install mesa-vulkan-drivers for lavapipe")]
    NoAdapter,
    #[error("the GPU device could not be created: {0}")]
    Device(String),
    #[error("{0}")]
    Unsupported(String),
    #[error("GPU error: {0}")]
    Gpu(String),
}
