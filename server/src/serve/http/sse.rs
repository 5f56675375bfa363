//! `GET /api/events`: the event bus as Server-Sent Events (event name = type, data = JSON).

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures_util::stream::{self, Stream};
use tokio::sync::broadcast;

use super::AppState;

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
