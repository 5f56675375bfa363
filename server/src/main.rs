//! `kiln`: render the built-in scenes (or a scene file) through a LUT, headless.
//!
//! Exit codes: 0 success, 2 bad usage or bad input, 3 no usable GPU adapter or a GPU failure.

mod render;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "kiln",
    version,
    about = "Kiln: live HDR colour grading on a deferred scene"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene through a LUT and write the frame (and optionally the HDR frame and a
    /// timing report).
    Render(render::RenderArgs),
}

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

impl From<renderer::RenderError> for KilnError {
    fn from(e: renderer::RenderError) -> Self {
        match e {
            renderer::RenderError::Scene(e) => KilnError::Input(e.to_string()),
            renderer::RenderError::Unsupported(m) => KilnError::Input(m),
            other => KilnError::Gpu(other.to_string()),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("kiln: error: {e}");
            ExitCode::from(match e {
                KilnError::Input(_) => 2,
                KilnError::Gpu(_) => 3,
            })
        }
    }
}
