//! The HTTP layer, over the live state: routes, guards, the body budget, and the connection
//! loop with its header-read timeout. tower-http does CORS, static files, the body limit and
//! the request timeout; what is left here is what no crate does.

pub mod body;
pub mod errors;
pub mod frames;
mod guard;
pub mod routes;
mod sse;
pub mod static_files;
pub mod ui_routes;

use std::ops::Deref;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, MethodRouter};
use axum::Router;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::timeout::{RequestBodyTimeoutLayer, TimeoutLayer};

use super::live::Core;
use errors::ApiError;
use frames::FrameCache;

/// The HTTP side's own settings.
pub struct Config {
    pub token: Option<String>,
    pub cors: Vec<String>,
    pub allow_hosts: Vec<String>,
    pub web_ui: PathBuf,
    pub watch: Option<PathBuf>,
    /// The capture graded instead of the scene, if any.
    pub capture: Option<PathBuf>,
}

pub struct Inner {
    pub core: Arc<Core>,
    pub config: Config,
    pub frames: FrameCache,
    pub bodies: body::Budget,
}

/// What every handler gets: the core (through `Deref`: `state.live`, `state.engine`, …), the
/// HTTP settings, the frame cache and the body budget.
#[derive(Clone)]
pub struct AppState(pub Arc<Inner>);

impl AppState {
    pub fn new(core: Arc<Core>, config: Config) -> Self {
        let bodies = body::Budget::new(core.limits.body_budget_bytes);
        AppState(Arc::new(Inner {
            core,
            config,
            frames: FrameCache::default(),
            bodies,
        }))
    }

    /// Whether this request carries the token (always true where none is set).
    pub fn authorised(&self, headers: &axum::http::HeaderMap) -> bool {
        self.config
            .token
            .as_deref()
            .is_none_or(|t| guard::bearer_matches(headers, t))
    }
}

impl Deref for AppState {
    type Target = Inner;

    fn deref(&self) -> &Inner {
        &self.0
    }
}

impl Deref for Inner {
    type Target = Core;

    fn deref(&self) -> &Core {
        &self.core
    }
}

/// A route that changes state: its whole request, body included, must finish within the body
/// timeout (408), and dropping it cancels its bake.
fn mutation(route: MethodRouter<AppState>, timeout: Duration) -> MethodRouter<AppState> {
    route.layer(TimeoutLayer::with_status_code(
        StatusCode::REQUEST_TIMEOUT,
        timeout,
    ))
}

/// Every route, with the guards, CORS, the body limit and the timeouts.
pub fn router(state: AppState) -> Router {
    let limits = state.limits.clone();
    let t = limits.body_timeout();
    let api = Router::new()
        .route("/healthz", get(routes::healthz))
        .route(
            "/api/lut",
            mutation(axum::routing::put(routes::put_lut).post(routes::put_lut), t)
                .get(routes::get_lut),
        )
        .route(
            "/api/recipe",
            mutation(
                axum::routing::put(routes::put_recipe).post(routes::put_recipe),
                t,
            )
            .get(routes::get_recipe),
        )
        .route("/api/frame", get(routes::get_frame))
        .route("/api/frame/before", get(ui_routes::get_frame_before))
        .route("/api/frame/next", get(ui_routes::get_frame_next))
        .route("/api/identity", get(ui_routes::get_identity))
        .route("/api/events", get(sse::sse))
        .route(
            "/api/camera",
            mutation(axum::routing::put(routes::put_camera), t).get(routes::get_camera),
        )
        .route(
            "/api/settings",
            mutation(axum::routing::put(routes::put_settings), t).get(routes::get_settings),
        )
        .route("/api/stats", get(routes::get_stats))
        .route("/metrics", get(routes::metrics))
        .route("/api/openapi.json", get(routes::openapi))
        .fallback(static_file)
        .method_not_allowed_fallback(routes::method_not_allowed)
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::mutations,
        ))
        .layer(RequestBodyLimitLayer::new(limits.max_body_bytes))
        .layer(RequestBodyTimeoutLayer::new(t));
    let api = match cors(&state.config.cors) {
        Some(layer) => api.layer(layer),
        None => api,
    };
    api.layer(axum::middleware::from_fn(json_errors))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::host,
        ))
        .with_state(state)
}

async fn static_file(State(state): State<AppState>, request: Request) -> Response {
    static_files::serve(state.config.web_ui.clone(), request).await
}

/// CORS for the origins `--cors` names (none: no CORS headers at all, so no other page can
/// read an answer).
fn cors(origins: &[String]) -> Option<CorsLayer> {
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.iter().any(|o| o == "*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|o| HeaderValue::from_str(o).ok()))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::PUT, Method::POST, Method::OPTIONS])
            .allow_headers([
                header::AUTHORIZATION,
                header::CONTENT_TYPE,
                HeaderName::from_static("x-kiln"),
            ])
            .expose_headers([
                HeaderName::from_static("x-kiln-frame"),
                HeaderName::from_static("x-kiln-lut-id"),
                HeaderName::from_static("x-kiln-width"),
                HeaderName::from_static("x-kiln-height"),
            ])
            .max_age(Duration::from_secs(600)),
    )
}

/// The tower-http layers answer with empty or plain-text bodies; every error here is JSON.
async fn json_errors(request: Request, next: Next) -> Response {
    let response = next.run(request).await;
    let json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(b"application/json"));
    if json {
        return response;
    }
    match response.status() {
        StatusCode::REQUEST_TIMEOUT => {
            ApiError::timed_out("the request did not finish in time (--body-timeout-ms)")
                .into_response()
        }
        StatusCode::PAYLOAD_TOO_LARGE => ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "too_large",
            "the body is over the size limit (--max-body-bytes)",
        )
        .into_response(),
        _ => response,
    }
}

/// Accepts connections until `stop` is set, then gives the open ones `grace` to finish.
/// Returns how many were still open and were dropped.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    header_timeout: Duration,
    mut stop: tokio::sync::watch::Receiver<bool>,
    grace: Duration,
) -> usize {
    let mut builder = auto::Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(header_timeout);
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    loop {
        tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => {
                    let service = TowerToHyperService::new(app.clone());
                    let connection = builder
                        .serve_connection_with_upgrades(TokioIo::new(stream), service)
                        .into_owned();
                    let connection = graceful.watch(connection);
                    tokio::spawn(async move {
                        let _ = connection.await;
                    });
                }
                // Out of descriptors, say: the open connections time out and free some.
                Err(e) => {
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            _ = async { let _ = stop.wait_for(|s| *s).await; } => break,
        }
    }
    drop(listener);
    let open = graceful.count();
    match tokio::time::timeout(grace, graceful.shutdown()).await {
        Ok(()) => 0,
        Err(_) => open,
    }
}
