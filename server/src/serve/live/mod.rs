//! The live state, over the engine: the LUT, camera and interpolation in use (written only as
//! frames show them), the event bus, the stats, and the ingest of new LUTs. Every front end
//! (HTTP, the file watcher) holds a [`Core`].

pub mod events;
pub mod ingest;
pub mod stats;

use std::sync::{Arc, RwLock};
use std::time::Instant;

use renderer::scene::Camera;
use renderer::LutMode;
use tokio::sync::watch;

use super::engine::{Current, Engine, FrameInfo, Observer};
use super::limits::Limits;
use events::{Event, Events};
use stats::Stats;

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

    pub fn camera(&self) -> Option<Camera> {
        *self.camera.read().unwrap_or_else(|e| e.into_inner())
    }

    pub fn set_camera(&self, camera: Camera) {
        *self.camera.write().unwrap_or_else(|e| e.into_inner()) = Some(camera);
    }

    pub fn interpolation(&self) -> LutMode {
        *self.interpolation.read().unwrap_or_else(|e| e.into_inner())
    }
}

impl Observer for Live {
    fn lut_applied(&self, current: Current, latency_ms: f64) {
        let event = Event::Lut {
            id: current.meta.id.clone(),
            source: current.meta.source,
            frame: current.frame,
            latency_ms,
            path: current.meta.path.clone(),
        };
        self.stats.reload(current.meta.source, latency_ms);
        *self.current.write().unwrap_or_else(|e| e.into_inner()) = current;
        self.events.send(event);
    }

    fn frame_finished(&self, info: &FrameInfo, lut_only: bool, end: Instant) {
        if lut_only {
            self.stats.lut_only_frame(info.ms);
        } else {
            self.stats.frame(info.ms, end);
        }
        self.events.send(Event::Frame {
            frame: info.frame,
            ms: info.ms,
            lut: info.lut_id.clone(),
        });
    }

    fn frame_failed(&self, message: &str) {
        self.stats.failed_frame();
        self.events.send(Event::Error {
            source: "render",
            message: message.to_string(),
            path: None,
        });
    }

    fn lut_superseded(&self) {
        self.stats.superseded();
    }

    fn camera_used(&self, camera: Camera) {
        self.set_camera(camera);
    }

    fn interpolation_used(&self, mode: LutMode) {
        *self
            .interpolation
            .write()
            .unwrap_or_else(|e| e.into_inner()) = mode;
    }
}

/// The engine and the live state it feeds, with what every front end shares: the limits, the
/// one parse slot, and the shutdown signal.
pub struct Core {
    pub live: Arc<Live>,
    pub engine: Engine,
    pub limits: Limits,
    pub ingest: ingest::Slot,
    pub shutdown: watch::Sender<bool>,
}

impl Core {
    pub fn new(live: Arc<Live>, engine: Engine, limits: Limits) -> Self {
        Self {
            live,
            engine,
            limits,
            ingest: ingest::Slot::default(),
            shutdown: watch::channel(false).0,
        }
    }
}
