//! Request bodies: read whole, within the size limit, and within a budget for the bytes that
//! all connections together may have buffered at once, so that stalled uploads cannot pin
//! memory. A body that would go past the budget is refused at once with 503.

use std::sync::Arc;

use axum::body::Body;
use axum::http::{header, HeaderMap};
use futures_util::StreamExt;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

use super::errors::ApiError;
use super::AppState;

/// Bytes of request bodies buffered over all connections, as semaphore permits.
pub struct Budget {
    bytes: Arc<Semaphore>,
}

impl Budget {
    pub fn new(bytes: usize) -> Self {
        Self {
            bytes: Arc::new(Semaphore::new(bytes.min(Semaphore::MAX_PERMITS))),
        }
    }

    /// Bytes free now.
    pub fn available(&self) -> usize {
        self.bytes.available_permits()
    }

    fn take(&self, n: usize) -> Result<OwnedSemaphorePermit, ApiError> {
        u32::try_from(n)
            .ok()
            .and_then(|n| self.bytes.clone().try_acquire_many_owned(n).ok())
            .ok_or_else(busy)
    }
}

fn busy() -> ApiError {
    ApiError::unavailable(
        "too many request bodies are being received at once (--body-budget-bytes); try again",
    )
}

/// A body read whole: the bytes, and its share of the budget (given back on drop).
pub struct Buffered {
    pub bytes: Vec<u8>,
    _budget: Option<OwnedSemaphorePermit>,
}

impl Buffered {
    pub fn into_vec(self) -> Vec<u8> {
        self.bytes
    }
}

/// The body, refusing more than the budget has left. Its size limit is tower-http's
/// `RequestBodyLimitLayer` (by Content-Length, then as it streams); its end of the stream is
/// answered here as 413.
pub async fn read(state: &AppState, headers: &HeaderMap, body: Body) -> Result<Buffered, ApiError> {
    let limit = state.limits.max_body_bytes;
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let mut held: Option<OwnedSemaphorePermit> = None;
    let mut reserved = 0usize;
    if let Some(n) = declared {
        held = Some(state.bodies.take(n as usize)?);
        reserved = n as usize;
    }
    let mut out = Vec::with_capacity(declared.unwrap_or(0) as usize);
    let mut stream = body.into_data_stream();
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(|e| {
            if is_length_limit(&e) {
                ApiError::too_large(limit)
            } else {
                ApiError::malformed(format!("reading the body failed: {e}"))
            }
        })?;
        let len = out.len() + chunk.len();
        if len > reserved {
            let more = state.bodies.take(len - reserved)?;
            match held.as_mut() {
                Some(h) => h.merge(more),
                None => held = Some(more),
            }
            reserved = len;
        }
        out.extend_from_slice(&chunk);
    }
    Ok(Buffered {
        bytes: out,
        _budget: held,
    })
}

/// Whether tower-http's body limit ended the stream.
fn is_length_limit(e: &axum::Error) -> bool {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if s.is::<http_body_util::LengthLimitError>() {
            return true;
        }
        source = s.source();
    }
    false
}
