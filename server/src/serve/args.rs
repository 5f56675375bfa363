//! `kiln serve`'s flags, and the start-up rules they must obey (a non-loopback bind needs a
//! token).

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::Args;
use renderer::Grading;

use super::limits::Limits;
use crate::render::parse_size;
use crate::KilnError;

#[derive(Args, Clone, Debug)]
pub struct ServeArgs {
    /// Address to listen on. Anything but a loopback address requires a token.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// `default`, `minimal`, or a scene JSON file.
    #[arg(long, default_value = "default")]
    pub scene: String,
    /// The starting LUT: a file in any format lut-tools reads.
    #[arg(long, conflicts_with = "recipe")]
    pub lut: Option<PathBuf>,
    /// The starting recipe JSON, baked at 33³ (without --lut or --recipe: uncharted2-blog).
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    /// Reload the LUT when this file (or any LUT file in this folder) changes. It need not
    /// exist yet.
    #[arg(long)]
    pub watch: Option<PathBuf>,
    /// Grade a capture from your own engine instead of the scene: a linear, scene-referred
    /// `.exr`, or a folder of them played in name order at `--fps` (with `--render continuous`).
    /// The frame size is the capture's; there is no camera.
    #[arg(long, conflicts_with_all = ["scene", "size"])]
    pub image: Option<PathBuf>,
    /// Frame size, WxH.
    #[arg(long, default_value = "960x540", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Bearer token required by every mutating route (PUT/POST).
    #[arg(long, env = "KILN_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Most frames per second the render loop runs (0: as fast as it can). A LUT or camera
    /// change starts a frame at once.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// `continuous` renders the scene at `--fps` all the time, as a game would; `on-change` only
    /// when the camera moves (a new LUT re-runs just the LUT pass either way), which leaves the
    /// cores to the grading tool, the browser and the bakes.
    #[arg(long, value_enum, default_value_t = RenderMode::Continuous)]
    pub render: RenderMode,
    /// Allow cross-origin requests from this origin (repeatable; `*` for any), such as a
    /// grading tool's page on another port. Off by default: only the page Kiln serves may
    /// change the grade.
    #[arg(long = "cors")]
    pub cors: Vec<String>,
    /// Also answer requests whose `Host` is this name (repeatable). IP addresses and
    /// `localhost` are always answered; any other name gets 421, which stops DNS rebinding.
    #[arg(long = "allow-host")]
    pub allow_hosts: Vec<String>,
    /// The folder of static files served at `/` (default: `web-ui` beside the sources).
    #[arg(long)]
    pub web_ui: Option<PathBuf>,
    /// How long a watched file may stay unparseable (still being written) before its
    /// change is reported as an error, in milliseconds.
    #[arg(long, default_value_t = 700)]
    pub watch_timeout_ms: u64,
    /// Quiet time after a watched file's last change before it is read, in milliseconds.
    #[arg(long, default_value_t = 15)]
    pub debounce_ms: u64,
    /// Where frames are graded (the LUT stage of scene frames and LUT-only frames): `auto`
    /// takes the CPU on a software adapter such as lavapipe, where lut-tools' apply costs a
    /// fraction of the rasteriser's LUT pass, and the GPU otherwise.
    #[arg(long, default_value = "auto")]
    pub grading: Grading,
    #[command(flatten)]
    pub limits: Limits,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderMode {
    Continuous,
    OnChange,
}

impl ServeArgs {
    /// Defaults for in-process use (tests, benchmarks): an ephemeral loopback port.
    pub fn local(size: (u32, u32)) -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
            scene: "default".into(),
            image: None,
            lut: None,
            recipe: None,
            watch: None,
            size,
            token: None,
            fps: 30,
            render: RenderMode::Continuous,
            cors: Vec::new(),
            allow_hosts: Vec::new(),
            web_ui: None,
            watch_timeout_ms: 700,
            debounce_ms: 15,
            grading: Grading::Auto,
            limits: Limits::default(),
        }
    }

    /// Refuses set-ups that would expose the service: a non-loopback bind without a token, an
    /// empty token.
    pub fn check(&self) -> Result<(), KilnError> {
        if let Some(token) = &self.token {
            if token.trim().is_empty() {
                return Err(KilnError::Input("--token / KILN_TOKEN is empty".into()));
            }
        }
        if !self.addr.ip().is_loopback() && self.token.is_none() {
            return Err(KilnError::Input(format!(
                "binding to {} (not loopback) requires a token: pass --token or set KILN_TOKEN",
                self.addr
            )));
        }
        self.limits.check().map_err(KilnError::Input)?;
        Ok(())
    }

    pub fn web_ui_dir(&self) -> PathBuf {
        if let Some(dir) = &self.web_ui {
            return dir.clone();
        }
        let local = PathBuf::from("web-ui");
        if local.is_dir() {
            local
        } else {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../web-ui"))
        }
    }
}
