//! The engine's errors, typed so that each layer above can say them its own way (an HTTP
//! status, an exit code, a log line).

#[derive(Debug, Clone, thiserror::Error)]
pub enum EngineError {
    /// No adapter, or the renderer could not be built for the scene.
    #[error("{0}")]
    Start(String),
    /// The scene or a setting cannot be rendered (bad input, not a GPU fault).
    #[error("{0}")]
    Scene(String),
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error("the render loop stopped")]
    Stopped,
    /// The GPU refused a LUT, or a frame failed.
    #[error("{0}")]
    Frame(String),
}

impl From<renderer::RenderError> for EngineError {
    fn from(e: renderer::RenderError) -> Self {
        match e {
            renderer::RenderError::Scene(e) => EngineError::Scene(e.to_string()),
            renderer::RenderError::Unsupported(m) => EngineError::Scene(m),
            other => EngineError::Start(other.to_string()),
        }
    }
}
