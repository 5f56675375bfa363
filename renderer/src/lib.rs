//! Kiln's headless renderer on wgpu: the talk's deferred scene (G-buffer, Disney/GGX lighting,
//! sun shadows, micro-shadows, AO Fresnel, moss, wetness, mip fog, glass) into an HDR target,
//! then the live 3D LUT (tonemap + grade) as the last pass. The passes and shader features a
//! frame uses are derived from its scene.

pub mod features;
pub mod gpu;
pub mod gpu_scene;
pub mod passes;
pub mod renderer;
pub mod scene;
pub mod shaders;
mod sky;

pub use features::{Feature, FeatureSet, Pass};
pub use gpu::Gpu;
pub use passes::lut::{LutMode, LutPass};
pub use passes::lut_cpu::Grading;
pub use renderer::{PassTime, RenderOptions, Renderer};
pub use scene::{Scene, SceneError};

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
    #[error(transparent)]
    Scene(#[from] SceneError),
}
