//! `kiln`: render the built-in scenes (or a scene file) through a LUT, headless, or serve them
//! live (`kiln serve`).
//!
//! Exit codes: 0 success, 2 bad usage or bad input, 3 no usable GPU adapter or a GPU failure.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use server::{render, serve, KilnError};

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
    /// Serve the scene live over HTTP: LUTs posted or saved to a watched file reach the frame.
    Serve(serve::ServeArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render::run(&args),
        Command::Serve(args) => serve::run(args),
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
