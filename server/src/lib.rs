//! Kiln's `kiln` binary as a library: `kiln render` (one frame to files) and `kiln serve` (the
//! live service), so that the tests and benchmarks can drive the service in-process.

pub mod capture;
pub mod render;
pub mod serve;

#[derive(Debug, thiserror::Error)]
pub enum KilnError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Gpu(String),
}

impl From<lut_tools::Error> for KilnError {
    fn from(e: lut_tools::Error) -> Self {
        KilnError::Input(e.to_string())
    }
}

/// Through the engine's error, which already tells bad input from a GPU failure.
impl From<renderer::RenderError> for KilnError {
    fn from(e: renderer::RenderError) -> Self {
        serve::engine::EngineError::from(e).into()
    }
}
