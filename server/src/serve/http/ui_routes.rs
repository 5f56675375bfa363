//! Read-only routes the web UI needs: the frame before the LUT (for its before/after split), the
//! next frame as soon as it is finished (a long poll), and the identity lattice image (to grade
//! in an external tool and upload back).

use std::time::Duration;

use axum::extract::{RawQuery, State};
use axum::http::{HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use lut_tools::color::srgb;
use lut_tools::domain::{DEFAULT_INPUT_MAX, INPUT_MAX_LIMIT};
use lut_tools::formats::{Format, WriteOptions};

use super::errors::ApiError;
use super::frames::{self, Encoding};
use super::routes::{bake_size, lut_download, query_param};
use super::AppState;
use crate::serve::engine::{EngineError, Pixels, Snapshot, Stage};

/// `GET /api/frame/before?format=jpeg|png|rgba`: the latest frame without the LUT, i.e. the HDR
/// frame through an identity LUT: sRGB-encoded and clamped to [0, 1], as 8-bit display values.
pub async fn get_frame_before(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<Response, ApiError> {
    let name = query_param(&query, "format").unwrap_or("jpeg");
    let encoding = Encoding::from_name(name)
        .filter(|e| *e != Encoding::Exr)
        .ok_or_else(|| {
            ApiError::bad_query(format!(
                "format `{name}`: png, jpeg or rgba (the linear frame is /api/frame?stage=hdr)"
            ))
        })?;
    let hdr = state.engine.read(Stage::Hdr).await?;
    // Normal priority, unlike the pullers' encodes: the page waits on it.
    let encoded = tokio::task::spawn_blocking(move || {
        let Pixels::Hdr(pixels) = &*hdr.pixels else {
            return Err(ApiError::internal("the read-back was not the HDR frame"));
        };
        let code = |v: f32| {
            let v = if v > 0.0 { f64::from(v).min(1.0) } else { 0.0 };
            (srgb::encode(v) * 255.0).round() as u8
        };
        let display: Vec<[u8; 4]> = pixels
            .iter()
            .map(|p| [code(p[0]), code(p[1]), code(p[2]), 255])
            .collect();
        let snapshot = Snapshot {
            pixels: std::sync::Arc::new(Pixels::Final(std::sync::Arc::new(display))),
            ..hdr
        };
        frames::encode(&snapshot, encoding)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    Ok(encoded.into_image_response(encoding, false))
}

/// `GET /api/identity?size=33&format=png|exr|tif&max=2`: the identity lattice as an image strip,
/// as `lut identity` writes it (EXR holds the input values, PNG and TIFF a fraction of the
/// domain).
pub async fn get_identity(RawQuery(query): RawQuery) -> Result<Response, ApiError> {
    let size = bake_size(&query)?;
    let max = match query_param(&query, "max") {
        None => DEFAULT_INPUT_MAX as f32,
        Some(s) => s
            .parse::<f32>()
            .ok()
            .filter(|m| m.is_finite() && *m > 0.0 && f64::from(*m) <= INPUT_MAX_LIMIT)
            .ok_or_else(|| {
                ApiError::bad_query(format!("max `{s}` is not in (0, {INPUT_MAX_LIMIT}]"))
            })?,
    };
    let format = match query_param(&query, "format").unwrap_or("png") {
        "png" => Format::Png,
        "exr" => Format::Exr,
        "tif" | "tiff" => Format::Tiff,
        other => {
            return Err(ApiError::bad_query(format!(
                "format `{other}`: png, exr or tif"
            )))
        }
    };
    let bytes = tokio::task::spawn_blocking(move || {
        format.write(
            &format.grading_identity(size, max)?,
            WriteOptions::default(),
        )
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))?
    .map_err(|e| ApiError::from_lut(&e))?;
    Ok(lut_download(
        bytes,
        format,
        &format!("kiln-identity-{size}"),
    ))
}

/// The longest `GET /api/frame/next` waits for a newer frame (`?wait_ms=` asks for less).
const NEXT_TIMEOUT: Duration = Duration::from_secs(10);

/// `GET /api/frame/next?after=N&format=jpeg|png|rgba`: the first finished frame newer than
/// `N`. The read-back waits in the render loop, which answers it as soon as such a frame ends,
/// before it starts another (the frame that a LUT sent just before shows up in); the page asks
/// for one only while it waits for a change, so this is a long poll, never a polling loop.
/// Clients asking for the same frame and format share one encode.
/// With no newer frame within `wait_ms` (default and most 10 000) the answer is 204 No Content:
/// with `--render on-change` nothing renders until something changes.
pub async fn get_frame_next(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<Response, ApiError> {
    let after = match query_param(&query, "after") {
        None => 0,
        Some(s) => s
            .parse::<u64>()
            .map_err(|_| ApiError::bad_query(format!("after `{s}` is not a frame number")))?,
    };
    let name = query_param(&query, "format").unwrap_or("jpeg");
    let encoding = Encoding::from_name(name)
        .filter(|e| *e != Encoding::Exr)
        .ok_or_else(|| ApiError::bad_query(format!("format `{name}`: png, jpeg or rgba")))?;
    let wait = match query_param(&query, "wait_ms") {
        None => NEXT_TIMEOUT,
        Some(s) => s
            .parse::<u64>()
            .ok()
            .map(|ms| Duration::from_millis(ms).min(NEXT_TIMEOUT))
            .ok_or_else(|| ApiError::bad_query(format!("wait_ms `{s}` is not a count of ms")))?,
    };
    let mut shutdown = state.shutdown.subscribe();
    let waited = tokio::select! {
        read = tokio::time::timeout(wait, state.engine.read_after(Stage::Final, after)) => read,
        // A long poll must not hold up a shutdown.
        _ = shutdown.wait_for(|stop| *stop) => return Err(EngineError::ShuttingDown.into()),
    };
    let snapshot = match waited {
        Ok(read) => read?,
        Err(_) => {
            let mut response = StatusCode::NO_CONTENT.into_response();
            let latest = state.engine.latest().frame;
            response
                .headers_mut()
                .insert("x-kiln-frame", HeaderValue::from(latest));
            return Ok(response);
        }
    };
    let encoded = state
        .frames
        .encode(snapshot, Stage::Final, encoding)
        .await?;
    Ok(encoded.into_image_response(encoding, true))
}
