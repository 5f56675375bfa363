//! The HTTP API's handlers (see `openapi.json`). Parsing, baking and encoding run on blocking
//! threads; the render loop only ever sees a finished, validated LUT.

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::body::Body;
use axum::extract::{RawQuery, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use futures_util::StreamExt;
use lut_tools::formats::{Format, WriteOptions};
use lut_tools::{bake, Lut, Recipe};
use renderer::scene::Camera;
use renderer::LutMode;
use serde::{Deserialize, Serialize};

use super::errors::ApiError;
use super::frames::Encoding;
use super::ingest::{self, LutMeta, Source};
use super::render_loop::{Outcome, PendingLut, Stage};
use super::state::AppState;

/// Largest request body: a 65³ text `.cube` with long numbers fits with room to spare.
pub const MAX_BODY: usize = 16 << 20;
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

/// The body, refusing more than [`MAX_BODY`] bytes (by Content-Length, then as it streams).
pub async fn read_body(headers: &HeaderMap, body: Body) -> Result<Vec<u8>, ApiError> {
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > MAX_BODY as u64) {
        return Err(ApiError::too_large(MAX_BODY));
    }
    let mut out = Vec::with_capacity(declared.unwrap_or(0) as usize);
    let mut stream = body.into_data_stream();
    while let Some(chunk) = stream.next().await {
        let chunk =
            chunk.map_err(|e| ApiError::malformed(format!("reading the body failed: {e}")))?;
        if out.len() + chunk.len() > MAX_BODY {
            return Err(ApiError::too_large(MAX_BODY));
        }
        out.extend_from_slice(&chunk);
    }
    Ok(out)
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
        .map_err(|e| ApiError::unavailable(e.to_string()))?;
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
    let bytes = read_body(&headers, body).await?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok());
    let hint = ingest::format_hint(query_param(&query, "format"), content_type)?;
    let (lut, format) = ingest::off_loop(move || ingest::parse(&bytes, hint, "<body>")).await?;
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
    let bytes = read_body(&headers, body).await?;
    let text = String::from_utf8(bytes)
        .map_err(|e| ApiError::malformed(format!("the recipe is not UTF-8: {e}")))?;
    let (lut, warnings, bake_ms, text) = ingest::off_loop(move || {
        let recipe = Recipe::from_json(&text, "<body>").map_err(|e| ApiError::from_lut(&e))?;
        let start = Instant::now();
        let baked = bake(&recipe, size).map_err(|e| ApiError::from_lut(&e))?;
        let bake_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok((baked.lut, baked.warnings, bake_ms, text))
    })
    .await?;
    let mut meta = LutMeta::of(&lut, "recipe", Source::Http);
    meta.recipe = Some(Arc::new(text));
    let mut response = apply(&state, lut, meta, origin).await?;
    response.bake_ms = Some((bake_ms * 1000.0).round() / 1000.0);
    response.warnings = Some(warnings);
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
    what: &str,
    headers: &HeaderMap,
    body: Body,
) -> Result<T, ApiError> {
    let bytes = read_body(headers, body).await?;
    serde_json::from_slice(&bytes).map_err(|e| {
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
    let patch: CameraBody = json_body("camera", &headers, body).await?;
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
    if c.position == c.target {
        return Err(ApiError::invalid("camera position and target must differ"));
    }
    if !(c.fov_degrees > 0.0 && c.fov_degrees < 180.0) {
        return Err(ApiError::invalid("fov must be in (0, 180) degrees"));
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
    pub stats: super::stats::Snapshot,
    pub size: [u32; 2],
    pub lut: LutMeta,
    pub lut_frame: u64,
    pub watch: Option<String>,
    /// Where LUT-only frames are graded: `cpu` or `gpu`.
    pub grading: &'static str,
}

pub async fn get_stats(State(state): State<AppState>) -> Json<StatsResponse> {
    let current = state.live.current();
    Json(StatsResponse {
        stats: state.live.stats.snapshot(),
        size: [state.engine.size.0, state.engine.size.1],
        lut: current.meta,
        lut_frame: current.frame,
        watch: state.config.watch.as_ref().map(|p| p.display().to_string()),
        grading: if state.engine.grades_on_cpu {
            "cpu"
        } else {
            "gpu"
        },
    })
}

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

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// The LUT pass's interpolation: `tetrahedral` (exact weights) or `trilinear` (hardware).
    pub interpolation: String,
    /// The first frame rendered with them (PUT only).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub frame: Option<u64>,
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
    let wanted: Settings = json_body("settings", &headers, body).await?;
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
        frame,
    }))
}
