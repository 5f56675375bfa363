//! The state every route shares: the LUT, camera and interpolation in use (written only by the render loop,
//! once a frame has shown them), the engine handle, events, stats, and the server's settings.

use std::ops::Deref;
use std::path::PathBuf;
use std::sync::{Arc, RwLock};

use lut_tools::Lut;
use renderer::scene::Camera;
use renderer::LutMode;
use tokio::sync::watch;

use super::events::Events;
use super::frames::FrameCache;
use super::ingest::LutMeta;
use super::render_loop::Engine;
use super::stats::Stats;

/// The LUT in use and the first frame that showed it.
#[derive(Debug, Clone)]
pub struct Current {
    pub lut: Arc<Lut>,
    pub meta: LutMeta,
    pub frame: u64,
}

/// What the render loop publishes and the routes read.
pub struct Live {
    current: RwLock<Current>,
    camera: RwLock<Option<Camera>>,
    interpolation: RwLock<LutMode>,
    pub events: Events,
    pub stats: Stats,
}

impl Live {
    pub fn new(current: Current) -> Self {
        Self {
            current: RwLock::new(current),
            camera: RwLock::new(None),
            interpolation: RwLock::new(LutMode::Tetrahedral),
            events: Events::default(),
            stats: Stats::default(),
        }
    }

    pub fn current(&self) -> Current {
        self.current
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    pub fn set_current(&self, current: Current) {
        *self.current.write().unwrap_or_else(|e| e.into_inner()) = current;
    }

    pub fn camera(&self) -> Option<Camera> {
        *self.camera.read().unwrap_or_else(|e| e.into_inner())
    }

    pub fn set_camera(&self, camera: Camera) {
        *self.camera.write().unwrap_or_else(|e| e.into_inner()) = Some(camera);
    }

    pub fn interpolation(&self) -> LutMode {
        *self.interpolation.read().unwrap_or_else(|e| e.into_inner())
    }

    pub fn set_interpolation(&self, mode: LutMode) {
        *self
            .interpolation
            .write()
            .unwrap_or_else(|e| e.into_inner()) = mode;
    }
}

pub struct Config {
    pub token: Option<String>,
    pub cors: Vec<String>,
    pub web_ui: PathBuf,
    pub watch: Option<PathBuf>,
}

pub struct Inner {
    pub live: Arc<Live>,
    pub engine: Engine,
    pub config: Config,
    pub frames: FrameCache,
    pub shutdown: watch::Sender<bool>,
}

#[derive(Clone)]
pub struct AppState(pub Arc<Inner>);

impl Deref for AppState {
    type Target = Inner;

    fn deref(&self) -> &Inner {
        &self.0
    }
}
