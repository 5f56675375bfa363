//! The HTTP API's handlers (see `openapi.json`). Parsing, baking and encoding run on blocking
//! threads; the render loop only ever sees a finished, validated LUT.

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::extract::{RawQuery, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use lut_tools::domain::INPUT_MAX_LIMIT;
use lut_tools::formats::{Format, WriteOptions};
use lut_tools::Lut;
use renderer::scene::Camera;
use renderer::LutMode;
use serde::{Deserialize, Serialize};

use super::body;
use super::errors::ApiError;
use super::frames::Encoding;
use super::AppState;
use crate::serve::engine::{LutMeta, Outcome, PendingLut, Source, Stage};
use crate::serve::live::ingest;

/// How long a request waits for the frame that shows its LUT.
const APPLY_TIMEOUT: Duration = Duration::from_secs(15);

/// One `key=value` from a query string (values here are plain names and numbers).
pub fn query_param<'a>(raw: &'a Option<String>, key: &str) -> Option<&'a str> {
    raw.as_deref()?
        .split('&')
        .filter_map(|kv| kv.split_once('=').or(Some((kv, ""))))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

pub async fn healthz() -> &'static str {
    "ok\n"
}

/// What a LUT or recipe request is told.
#[derive(Debug, Serialize)]
pub struct ApplyResponse {
    /// Whether a frame showed this LUT. `false`: a newer LUT replaced it first (`superseded_by`).
    pub applied: bool,
    #[serde(flatten)]
    pub meta: LutMeta,
    /// The first frame rendered with it.
    pub frame: Option<u64>,
    /// Request received → that frame finished.
    pub latency_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub superseded_by: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bake_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warnings: Option<Vec<String>>,
}

/// Hands a validated LUT to the render loop and waits for the frame that shows it.
pub async fn apply(
    state: &AppState,
    lut: Lut,
    meta: LutMeta,
    origin: Instant,
) -> Result<ApplyResponse, ApiError> {
    let (reply, rx) = tokio::sync::oneshot::channel();
    state
        .engine
        .submit_lut(PendingLut {
            lut: Arc::new(lut),
            meta: meta.clone(),
            origin,
            reply: Some(reply),
        })
        .map_err(ApiError::from)?;
    let outcome = tokio::time::timeout(APPLY_TIMEOUT, rx)
        .await
        .map_err(|_| {
            ApiError::unavailable("no frame showed the LUT in time; it may still be applied")
        })?
        .map_err(|_| ApiError::unavailable("the render loop stopped"))?;
    let mut response = ApplyResponse {
        applied: false,
        meta,
        frame: None,
        latency_ms: None,
        superseded_by: None,
        bake_ms: None,
        warnings: None,
    };
    match outcome {
        Outcome::Applied { frame, latency_ms } => {
            response.applied = true;
            response.frame = Some(frame);
            response.latency_ms = Some((latency_ms * 1000.0).round() / 1000.0);
        }
        Outcome::Superseded { by } => response.superseded_by = Some(by),
        Outcome::Failed(message) => return Err(ApiError::invalid(message)),
    }
    Ok(response)
}

/// `PUT /api/lut` (and POST): a LUT file in the body.
pub async fn put_lut(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Json<ApplyResponse>, ApiError> {
    let origin = Instant::now();
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let hint = ingest::format_hint(query_param(&query, "format"), content_type)?;
    let body = body::read(&state, &headers, body).await?;
    let limits = state.limits.clone();
    let (lut, format) = state
        .ingest
        .run(move |_| ingest::parse(&body.bytes, hint, "<body>", &limits))
        .await?;
    let meta = LutMeta::of(&lut, format.name(), Source::Http);
    Ok(Json(apply(&state, lut, meta, origin).await?))
}

/// `PUT /api/recipe`: a recipe JSON, baked at `?size=` (default 33).
pub async fn put_recipe(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
    headers: HeaderMap,
    body: Body,
) -> Result<Json<ApplyResponse>, ApiError> {
    let origin = Instant::now();
    let size = bake_size(&query)?;
    let text = String::from_utf8(body::read(&state, &headers, body).await?.into_vec())
        .map_err(|e| ApiError::malformed(format!("the recipe is not UTF-8: {e}")))?;
    let limits = state.limits.clone();
    let (baked, text) = state
        .ingest
        .run(move |cancel| Ok((ingest::bake_recipe(&text, size, &limits, cancel)?, text)))
        .await?;
    let mut meta = LutMeta::of(&baked.lut, "recipe", Source::Http);
    meta.recipe = Some(Arc::new(text));
    let mut response = apply(&state, baked.lut, meta, origin).await?;
    response.bake_ms = Some((baked.bake_ms * 1000.0).round() / 1000.0);
    response.warnings = Some(baked.warnings);
    Ok(Json(response))
}

/// `GET /api/recipe`: the recipe the LUT in use was baked from.
pub async fn get_recipe(State(state): State<AppState>) -> Result<Response, ApiError> {
    let current = state.live.current();
    let recipe = current.meta.recipe.ok_or_else(|| {
        ApiError::not_found(format!(
            "the LUT in use ({}) did not come from a recipe",
            current.meta.id
        ))
    })?;
    Ok((
        [(header::CONTENT_TYPE, "application/json")],
        recipe.as_str().to_owned(),
    )
        .into_response())
}

/// `GET /api/lut?format=`: the LUT in use (default `.cube`).
pub async fn get_lut(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<Response, ApiError> {
    let name = query_param(&query, "format").unwrap_or("cube");
    let format = Format::from_name(name).ok_or_else(|| {
        ApiError::bad_query(format!("unknown format `{name}`; {}", ingest::known()))
    })?;
    let current = state.live.current();
    let lut = current.lut.clone();
    let bytes = tokio::task::spawn_blocking(move || format.write(&lut, WriteOptions::default()))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
        .map_err(|e| ApiError::from_lut(&e))?;
    let mut response = lut_download(bytes, format, &format!("kiln-{}", current.meta.id));
    if let Ok(v) = HeaderValue::from_str(&current.meta.id) {
        response.headers_mut().insert("x-kiln-lut-id", v);
    }
    Ok(response)
}

/// A LUT file as a download: its format's content type, saved as `{stem}.{extension}`.
pub(super) fn lut_download(bytes: Vec<u8>, format: Format, stem: &str) -> Response {
    let content_type = match format {
        Format::Exr => "image/x-exr",
        Format::Png | Format::Hald => "image/png",
        Format::Tiff => "image/tiff",
        Format::Clf => "application/xml",
        _ => "text/plain; charset=utf-8",
    };
    let disposition = format!("attachment; filename=\"{stem}.{}\"", format.extension());
    let mut response = bytes.into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    response
}

/// `GET /api/frame?format=png|jpeg|exr&stage=final|hdr`.
pub async fn get_frame(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<Response, ApiError> {
    let stage = match query_param(&query, "stage").unwrap_or("final") {
        "final" => Stage::Final,
        "hdr" => Stage::Hdr,
        other => {
            return Err(ApiError::bad_query(format!(
                "stage `{other}`: final or hdr"
            )))
        }
    };
    let default = if stage == Stage::Hdr { "exr" } else { "png" };
    let name = query_param(&query, "format").unwrap_or(default);
    let encoding = Encoding::from_name(name)
        .ok_or_else(|| ApiError::bad_query(format!("format `{name}`: png, jpeg, rgba or exr")))?;
    if stage == Stage::Hdr && encoding != Encoding::Exr {
        return Err(ApiError::bad_query(
            "the HDR frame is linear float: ask for format=exr",
        ));
    }
    let encoded = state.frames.get(&state.engine, stage, encoding).await?;
    Ok(encoded.into_image_response(encoding, true))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraBody {
    pub position: Option<[f32; 3]>,
    pub target: Option<[f32; 3]>,
    /// Vertical field of view, degrees.
    #[serde(alias = "fov_degrees")]
    pub fov: Option<f32>,
    pub near: Option<f32>,
    pub far: Option<f32>,
    pub exposure: Option<f32>,
}

#[derive(Debug, Serialize)]
pub struct CameraResponse {
    pub camera: Camera,
    /// The first frame rendered from it (PUT only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<u64>,
}

pub async fn get_camera(State(state): State<AppState>) -> Result<Json<CameraResponse>, ApiError> {
    no_camera(&state)?;
    let camera = state
        .live
        .camera()
        .ok_or_else(|| ApiError::unavailable("no frame yet"))?;
    Ok(Json(CameraResponse {
        camera,
        frame: None,
    }))
}

/// A JSON request body as `T`: 400 where it is not JSON, 422 where it is JSON of the wrong shape
/// or values, with the line; `what` names it in the message.
async fn json_body<T: serde::de::DeserializeOwned>(
    state: &AppState,
    what: &str,
    headers: &HeaderMap,
    body: Body,
) -> Result<T, ApiError> {
    let bytes = body::read(state, headers, body).await?;
    serde_json::from_slice(&bytes.bytes).map_err(|e| {
        let error = if e.is_data() {
            ApiError::invalid(format!("{what}: {e}"))
        } else {
            ApiError::malformed(format!("{what}: {e}"))
        };
        error.at_line(Some(e.line()))
    })
}

/// The `?size=` of a bake: 2..=129, default 33.
pub fn bake_size(query: &Option<String>) -> Result<usize, ApiError> {
    match query_param(query, "size") {
        None => Ok(lut_tools::bake::DEFAULT_SIZE),
        Some(s) => s
            .parse::<usize>()
            .ok()
            .filter(|n| (2..=lut_tools::lut::MAX_BAKE_SIZE).contains(n))
            .ok_or_else(|| {
                ApiError::bad_query(format!(
                    "size `{s}` is not an integer in 2..={}",
                    lut_tools::lut::MAX_BAKE_SIZE
                ))
            }),
    }
}

/// `PUT /api/camera`: any of position, target, fov, near, far, exposure; the rest stay.
pub async fn put_camera(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Body,
) -> Result<Json<CameraResponse>, ApiError> {
    no_camera(&state)?;
    let patch: CameraBody = json_body(&state, "camera", &headers, body).await?;
    let mut camera = state
        .live
        .camera()
        .ok_or_else(|| ApiError::unavailable("no frame yet"))?;
    if let Some(p) = patch.position {
        camera.position = p;
    }
    if let Some(t) = patch.target {
        camera.target = t;
    }
    if let Some(f) = patch.fov {
        camera.fov_degrees = f;
    }
    if let Some(n) = patch.near {
        camera.near = n;
    }
    if let Some(f) = patch.far {
        camera.far = f;
    }
    if let Some(e) = patch.exposure {
        camera.exposure = e;
    }
    check_camera(&camera)?;
    let frame = tokio::time::timeout(APPLY_TIMEOUT, state.engine.submit_camera(camera))
        .await
        .map_err(|_| ApiError::unavailable("no frame used the camera in time"))?
        .ok();
    Ok(Json(CameraResponse { camera, frame }))
}

/// The furthest a camera may be from the origin, in metres.
pub const MAX_CAMERA_DISTANCE: f32 = 1e6;
/// The closest its target may be, in metres.
pub const MIN_TARGET_DISTANCE: f32 = 1e-4;
/// Its vertical field of view, in degrees.
pub const FOV_DEGREES: std::ops::RangeInclusive<f32> = 1.0..=170.0;

/// Refuses a camera that would render nothing useful: finite values alone still allow a
/// camera at 1e38 or a 1e-30° view, which give a one-colour frame.
fn check_camera(c: &Camera) -> Result<(), ApiError> {
    let finite = c
        .position
        .iter()
        .chain(&c.target)
        .chain([&c.fov_degrees, &c.near, &c.far, &c.exposure])
        .all(|v| v.is_finite());
    if !finite {
        return Err(ApiError::invalid("camera values must be finite"));
    }
    let length = |v: [f32; 3]| {
        let v = v.map(f64::from);
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    };
    for (field, p) in [("position", c.position), ("target", c.target)] {
        if length(p) > f64::from(MAX_CAMERA_DISTANCE) {
            return Err(ApiError::invalid(format!(
                "camera {field} is more than {MAX_CAMERA_DISTANCE:e} m from the origin"
            )));
        }
    }
    let to_target = [0, 1, 2].map(|i| c.target[i] - c.position[i]);
    if length(to_target) < f64::from(MIN_TARGET_DISTANCE) {
        return Err(ApiError::invalid(format!(
            "camera target must be at least {MIN_TARGET_DISTANCE:e} m from its position"
        )));
    }
    if !FOV_DEGREES.contains(&c.fov_degrees) {
        return Err(ApiError::invalid(format!(
            "fov must be in [{}, {}] degrees",
            FOV_DEGREES.start(),
            FOV_DEGREES.end()
        )));
    }
    if !(c.near > 0.0 && c.far > c.near) {
        return Err(ApiError::invalid("camera needs 0 < near < far"));
    }
    if c.exposure.abs() > 32.0 {
        return Err(ApiError::invalid("exposure must be within ±32 stops"));
    }
    Ok(())
}

#[derive(Debug, Serialize)]
pub struct StatsResponse {
    #[serde(flatten)]
    pub stats: crate::serve::live::stats::Snapshot,
    pub size: [u32; 2],
    pub lut: LutMeta,
    pub lut_frame: u64,
    pub watch: Option<String>,
    /// Where LUT-only frames are graded: `cpu` or `gpu`.
    pub grading: &'static str,
    /// Bakes stopped early because their request was dropped (its client gone, or its time up).
    pub bakes_cancelled: u64,
    /// `scene` (the renderer's scene and camera) or `capture` (HDR frames from a file).
    pub mode: &'static str,
    /// The capture's path, in capture mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capture: Option<String>,
}

/// `GET /api/stats`. Where a token is set and not sent, paths and file content are left out:
/// the watched path, the LUT's path, and the last watch error's text.
pub async fn get_stats(State(state): State<AppState>, headers: HeaderMap) -> Json<StatsResponse> {
    let current = state.live.current();
    let mut stats = state.live.stats.snapshot();
    let mut lut = current.meta;
    let mut watch = state.config.watch.as_ref().map(|p| p.display().to_string());
    let mut capture = state
        .config
        .capture
        .as_ref()
        .map(|p| p.display().to_string());
    if !state.authorised(&headers) {
        lut.path = None;
        watch = watch.map(|_| REDACTED.into());
        capture = capture.map(|_| REDACTED.into());
        stats.last_watch_error = stats.last_watch_error.map(|_| REDACTED.into());
    }
    Json(StatsResponse {
        stats,
        size: [state.engine.size.0, state.engine.size.1],
        lut,
        lut_frame: current.frame,
        watch,
        grading: if state.engine.grades_on_cpu {
            "cpu"
        } else {
            "gpu"
        },
        bakes_cancelled: state.ingest.cancelled(),
        mode: if state.config.capture.is_some() {
            "capture"
        } else {
            "scene"
        },
        capture,
    })
}

/// A capture has no camera.
fn no_camera(state: &AppState) -> Result<(), ApiError> {
    match state.config.capture {
        Some(_) => Err(ApiError::new(
            StatusCode::CONFLICT,
            "no_camera",
            "this server grades a capture (--image): there is no camera to read or move",
        )),
        None => Ok(()),
    }
}

/// What a redacted field says.
const REDACTED: &str = "(send the token to see this)";

/// `GET /metrics`: counters and timings only, no paths or file content.
pub async fn metrics(State(state): State<AppState>) -> Response {
    let id = state.live.current().meta.id;
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        state.live.stats.prometheus(&id),
    )
        .into_response()
}

pub async fn openapi() -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        include_str!("openapi.json"),
    )
        .into_response()
}

pub async fn not_found() -> ApiError {
    ApiError::not_found("no such route; see /api/openapi.json")
}

pub async fn method_not_allowed() -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method_not_allowed",
        "see /api/openapi.json",
    )
}

/// `GET` and `PUT /api/settings`'s reply.
#[derive(Debug, Serialize)]
pub struct Settings {
    /// The LUT pass's interpolation: `tetrahedral` (exact weights) or `trilinear` (hardware).
    pub interpolation: String,
    /// The largest `domain.max` a recipe may have ([`INPUT_MAX_LIMIT`]), so that the page
    /// checks recipes against the bound lut-tools enforces rather than a copy of it.
    pub domain_max_limit: f64,
    /// The first frame rendered with them (PUT only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<u64>,
}

/// `PUT /api/settings`'s body.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsChange {
    pub interpolation: String,
}

fn mode_name(mode: LutMode) -> &'static str {
    match mode {
        LutMode::Tetrahedral => "tetrahedral",
        LutMode::Trilinear => "trilinear",
    }
}

pub async fn get_settings(State(state): State<AppState>) -> Json<Settings> {
    Json(Settings {
        interpolation: mode_name(state.live.interpolation()).into(),
        domain_max_limit: INPUT_MAX_LIMIT,
        frame: None,
    })
}

/// `PUT /api/settings`: `{"interpolation": "tetrahedral"|"trilinear"}`; the LUT pass re-runs
/// with it over the last frame.
pub async fn put_settings(
    State(state): State<AppState>,
    headers: HeaderMap,
    body: Body,
) -> Result<Json<Settings>, ApiError> {
    let wanted: SettingsChange = json_body(&state, "settings", &headers, body).await?;
    let mode = match wanted.interpolation.as_str() {
        "tetrahedral" => LutMode::Tetrahedral,
        "trilinear" => LutMode::Trilinear,
        other => {
            return Err(ApiError::invalid(format!(
                "settings: interpolation `{other}`: tetrahedral or trilinear"
            )))
        }
    };
    let frame = tokio::time::timeout(APPLY_TIMEOUT, state.engine.submit_interpolation(mode))
        .await
        .map_err(|_| ApiError::unavailable("no frame used the setting in time"))?
        .ok();
    Ok(Json(Settings {
        interpolation: mode_name(mode).into(),
        domain_max_limit: INPUT_MAX_LIMIT,
        frame,
    }))
}
