//! The event bus: `frame`, `lut`, `error` and `watch` events, broadcast to every subscriber
//! (the `GET /api/events` streams).

use serde::Serialize;
use tokio::sync::broadcast;

use crate::serve::engine::Source;

#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Event {
    /// A frame finished.
    Frame { frame: u64, ms: f64, lut: String },
    /// A new LUT reached a frame; `latency_ms` runs from the request's arrival (or the watched
    /// file's modification time) to that frame's end.
    Lut {
        id: String,
        source: Source,
        frame: u64,
        latency_ms: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        path: Option<String>,
    },
    /// Something failed that no request is waiting on (a watched file, a frame).
    Error {
        source: &'static str,
        message: String,
        #[serde(skip_serializing_if = "Option::is_none")]
        path: Option<String>,
    },
    /// The watched path changed in a way that loads nothing (removed, waiting to appear).
    Watch { path: String, change: &'static str },
}

impl Event {
    pub fn name(&self) -> &'static str {
        match self {
            Event::Frame { .. } => "frame",
            Event::Lut { .. } => "lut",
            Event::Error { .. } => "error",
            Event::Watch { .. } => "watch",
        }
    }
}

#[derive(Clone)]
pub struct Events {
    tx: broadcast::Sender<Event>,
}

impl Default for Events {
    fn default() -> Self {
        Self {
            tx: broadcast::channel(256).0,
        }
    }
}

impl Events {
    pub fn send(&self, event: Event) {
        // No subscribers is fine.
        let _ = self.tx.send(event);
    }

    pub fn subscribe(&self) -> broadcast::Receiver<Event> {
        self.tx.subscribe()
    }
}
