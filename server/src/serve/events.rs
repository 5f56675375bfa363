//! The event stream: `frame`, `lut`, `error` and `watch` events, broadcast to every
//! `GET /api/events` client as Server-Sent Events (event name = type, data = JSON).

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures_util::stream::{self, Stream};
use serde::Serialize;
use tokio::sync::broadcast;

use super::ingest::Source;
use super::state::AppState;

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
    fn name(&self) -> &'static str {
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

/// `GET /api/events`. The stream ends when the server shuts down.
pub async fn sse(
    State(state): State<AppState>,
) -> Sse<impl Stream<Item = Result<SseEvent, Infallible>>> {
    let rx = state.live.events.subscribe();
    let shutdown = state.shutdown.subscribe();
    let stream = stream::unfold((rx, shutdown), |(mut rx, mut shutdown)| async move {
        loop {
            if *shutdown.borrow() {
                return None;
            }
            tokio::select! {
                received = rx.recv() => match received {
                    Ok(event) => {
                        let data = serde_json::to_string(&event).unwrap_or_default();
                        let sse = SseEvent::default().event(event.name()).data(data);
                        return Some((Ok(sse), (rx, shutdown)));
                    }
                    Err(broadcast::error::RecvError::Lagged(n)) => {
                        let sse = SseEvent::default().event("lagged").data(format!("{{\"missed\":{n}}}"));
                        return Some((Ok(sse), (rx, shutdown)));
                    }
                    Err(broadcast::error::RecvError::Closed) => return None,
                },
                changed = shutdown.changed() => {
                    if changed.is_err() {
                        return None;
                    }
                }
            }
        }
    });
    Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(10)))
}
