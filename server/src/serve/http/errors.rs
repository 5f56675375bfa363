//! The one JSON error shape every failed request gets — `{"error", "detail", "line"}` — and the
//! mapping from the lower layers' errors (lut-tools, ingest, the engine) to HTTP statuses.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use crate::serve::engine::EngineError;
use crate::serve::live::ingest::IngestError;

#[derive(Debug, Clone, Serialize)]
pub struct ApiError {
    #[serde(skip)]
    pub status: StatusCode,
    /// A short machine-readable code: `malformed`, `too_large`, `unknown_format`, `invalid`, …
    pub error: &'static str,
    /// What is wrong, for a person.
    pub detail: String,
    /// The line of a text LUT or JSON body the problem is on, when known.
    pub line: Option<usize>,
}

impl ApiError {
    pub fn new(status: StatusCode, error: &'static str, detail: impl Into<String>) -> Self {
        Self {
            status,
            error,
            detail: detail.into(),
            line: None,
        }
    }

    pub fn malformed(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "malformed", detail)
    }

    pub fn bad_query(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "bad_query", detail)
    }

    pub fn misdirected(host: &str) -> Self {
        Self::new(
            StatusCode::MISDIRECTED_REQUEST,
            "unknown_host",
            format!(
                "this server does not answer to the host `{host}` (pass --allow-host to add it)"
            ),
        )
    }

    pub fn forbidden(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, "forbidden", detail)
    }

    pub fn timed_out(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::REQUEST_TIMEOUT, "timeout", detail)
    }

    pub fn too_large(limit: usize) -> Self {
        Self::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            format!("the body is over the {limit}-byte limit"),
        )
    }

    pub fn unknown_format(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::UNSUPPORTED_MEDIA_TYPE, "unknown_format", detail)
    }

    pub fn invalid(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid", detail)
    }

    pub fn unauthorized() -> Self {
        Self::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "this route needs `Authorization: Bearer <token>`",
        )
    }

    pub fn not_found(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", detail)
    }

    pub fn internal(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", detail)
    }

    pub fn unavailable(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", detail)
    }

    pub fn at_line(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }

    /// Maps a lut-tools error: malformed input is 400 (with its line); input that is
    /// well-formed but breaks a rule (non-finite entries, a wrong entry count, an out-of-range
    /// size, JSON that is not a recipe, a recipe that cannot be baked) is 422.
    pub fn from_lut(e: &lut_tools::Error) -> Self {
        use lut_tools::{Error, ParseKind};
        match e {
            Error::Parse { location, kind, .. } => match kind {
                ParseKind::Malformed => Self::malformed(e.to_string()),
                ParseKind::Invalid => Self::invalid(e.to_string()),
            }
            .at_line(location.line),
            Error::Recipe { .. } | Error::Unsupported(_) | Error::Usage(_) => {
                Self::invalid(e.to_string())
            }
            Error::Io { .. } => Self::internal(e.to_string()),
            Error::Cancelled => Self::unavailable(e.to_string()),
        }
    }
}

impl From<IngestError> for ApiError {
    fn from(e: IngestError) -> Self {
        match e {
            IngestError::Lut(e) => Self::from_lut(&e),
            IngestError::Empty => Self::malformed(e.to_string()),
            IngestError::UnknownFormat(m) => Self::unknown_format(m),
            IngestError::OverLimit(m) => Self::invalid(m),
            IngestError::Cancelled => Self::unavailable(e.to_string()),
            IngestError::Internal(m) => Self::internal(m),
        }
    }
}

impl From<EngineError> for ApiError {
    fn from(e: EngineError) -> Self {
        match e {
            EngineError::Scene(m) => Self::invalid(m),
            EngineError::Frame(m) => Self::unavailable(m),
            other => Self::unavailable(other.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body =
            serde_json::to_vec(&self).unwrap_or_else(|_| b"{\"error\":\"internal\"}".to_vec());
        let mut response = (self.status, body).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        );
        if self.status == StatusCode::UNAUTHORIZED {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}
