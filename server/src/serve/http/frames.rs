//! `GET /api/frame`: the latest frame read back (once per frame, however many clients ask),
//! encoded as PNG, JPEG, EXR or raw RGBA off the render loop, and kept per frame number and
//! format.

use std::sync::{Arc, Mutex, OnceLock};

use axum::body::Bytes;
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use lut_tools::image_io::{encode_exr, RgbImage};
use tokio::sync::OnceCell;

use super::errors::ApiError;
use crate::serve::engine::{Engine, Pixels, Snapshot, Stage};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Encoding {
    Png,
    Jpeg,
    Exr,
    /// Raw 8-bit RGBA rows, top row first, no padding: for the page on loopback, where an
    /// encode and a decode cost more than the bytes.
    Rgba,
}

impl Encoding {
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "png" => Some(Self::Png),
            "jpeg" | "jpg" => Some(Self::Jpeg),
            "exr" => Some(Self::Exr),
            "rgba" => Some(Self::Rgba),
            _ => None,
        }
    }

    pub fn content_type(self) -> &'static str {
        match self {
            Self::Png => "image/png",
            Self::Jpeg => "image/jpeg",
            Self::Exr => "image/x-exr",
            Self::Rgba => "application/octet-stream",
        }
    }
}

/// An encoded frame.
#[derive(Debug, Clone)]
pub struct Encoded {
    pub frame: u64,
    pub width: u32,
    pub height: u32,
    pub lut_id: String,
    pub bytes: Bytes,
}

impl Encoded {
    /// The image as a response: its content type, not cached, `X-Kiln-Frame`,
    /// `X-Kiln-Width` and `X-Kiln-Height` (which raw RGBA needs) and (with `with_lut`)
    /// `X-Kiln-Lut-Id`.
    pub fn into_image_response(self, encoding: Encoding, with_lut: bool) -> Response {
        let mut response = self.bytes.into_response();
        let h = response.headers_mut();
        h.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static(encoding.content_type()),
        );
        h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
        h.insert("x-kiln-frame", HeaderValue::from(self.frame));
        h.insert("x-kiln-width", HeaderValue::from(self.width));
        h.insert("x-kiln-height", HeaderValue::from(self.height));
        if with_lut {
            if let Ok(v) = HeaderValue::from_str(&self.lut_id) {
                h.insert("x-kiln-lut-id", v);
            }
        }
        response
    }
}

type Key = (u64, Stage, Encoding);
type Cell = Arc<OnceCell<Encoded>>;

#[derive(Default)]
pub struct FrameCache {
    entries: Mutex<Vec<(Key, Cell)>>,
}

impl FrameCache {
    /// The latest frame as `encoding`. Concurrent requests for the same frame share one
    /// read-back and one encode.
    pub async fn get(
        &self,
        engine: &Engine,
        stage: Stage,
        encoding: Encoding,
    ) -> Result<Encoded, ApiError> {
        let cell = self.cell((engine.latest().frame, stage, encoding));
        cell.get_or_try_init(|| async {
            let snapshot = engine.read(stage).await?;
            encode_soon(snapshot, encoding).await
        })
        .await
        .cloned()
    }

    /// `snapshot` (a frame already read back) as `encoding`, encoded once for every request
    /// for the same frame and format.
    pub async fn encode(
        &self,
        snapshot: Snapshot,
        stage: Stage,
        encoding: Encoding,
    ) -> Result<Encoded, ApiError> {
        let cell = self.cell((snapshot.frame, stage, encoding));
        cell.get_or_try_init(|| async { encode_soon(snapshot, encoding).await })
            .await
            .cloned()
    }

    /// The entry for `key`, made if new; entries two or more frames old are dropped.
    fn cell(&self, key: Key) -> Cell {
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        entries.retain(|(k, _)| k.0 + 2 >= key.0);
        match entries.iter().find(|(k, _)| *k == key) {
            Some((_, c)) => c.clone(),
            None => {
                let c: Cell = Arc::default();
                entries.push((key, c.clone()));
                c
            }
        }
    }
}

/// Raw RGBA (a copy) right here; the encodes proper on the encode threads.
async fn encode_soon(snapshot: Snapshot, encoding: Encoding) -> Result<Encoded, ApiError> {
    if encoding == Encoding::Rgba {
        return encode(&snapshot, encoding);
    }
    in_background(move || encode(&snapshot, encoding)).await?
}

/// Runs `work` (a frame encode) on the encode threads, which run only when the cores are
/// otherwise idle: under load, clients' encodes would otherwise take the cores from the
/// renderer, and a frame served a little later costs less than a frame not rendered.
pub async fn in_background<T: Send + 'static>(
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    let Some(pool) = encode_pool() else {
        return tokio::task::spawn_blocking(work)
            .await
            .map_err(|e| ApiError::internal(e.to_string()));
    };
    let (tx, rx) = tokio::sync::oneshot::channel();
    pool.spawn(move || {
        let _ = tx.send(work());
    });
    rx.await
        .map_err(|_| ApiError::internal("the frame encode stopped"))
}

/// One encode thread per core, at idle priority (none where the pool cannot start: the
/// blocking pool then encodes at normal priority).
fn encode_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("kiln-encode-{i}"))
            .start_handler(|_| lower_this_threads_priority())
            .build()
            .map_err(
                |e| tracing::warn!(error = %e, "no encode threads; encoding on the blocking pool"),
            )
            .ok()
    })
    .as_ref()
}

/// Linux's `SCHED_IDLE` where it can be had: the thread runs only on a core nothing else
/// wants, and a waking render or rasteriser thread takes the core back at once, where nice 19
/// still takes a share of a busy core (the load bench loses less frame rate this way).
/// Elsewhere, or if that fails, nice 19.
fn lower_this_threads_priority() {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `param` is a valid, initialised `sched_param` that outlives the call, and pid
        // 0 names the calling thread (on Linux the policy is per thread).
        #[allow(unsafe_code)]
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
        if rc == 0 {
            return;
        }
        let e = std::io::Error::last_os_error();
        tracing::debug!(error = %e, "no SCHED_IDLE for the encode thread; nice 19 instead");
    }
    // On Linux the nice value, too, belongs to the calling thread, not the process.
    if let Err(e) = rustix::process::setpriority_process(None, 19) {
        tracing::debug!(error = %e, "could not lower the encode thread's priority");
    }
}

pub fn encode(snapshot: &Snapshot, encoding: Encoding) -> Result<Encoded, ApiError> {
    let (w, h) = (snapshot.width, snapshot.height);
    let failed = |e: String| ApiError::internal(format!("encoding the frame failed: {e}"));
    let bytes = match (&*snapshot.pixels, encoding) {
        (Pixels::Final(p), Encoding::Png) => {
            // Live frames go out many times a second: fast compression.
            crate::render::encode_png(w, h, p, png::Compression::Fast)
                .map_err(|e| failed(e.to_string()))?
        }
        (Pixels::Final(p), Encoding::Jpeg) => {
            let rgb: Vec<u8> = p.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
            let mut out = Vec::new();
            let encoder = jpeg_encoder::Encoder::new(&mut out, 90);
            let (w16, h16) = (
                u16::try_from(w).map_err(|e| failed(e.to_string()))?,
                u16::try_from(h).map_err(|e| failed(e.to_string()))?,
            );
            encoder
                .encode(&rgb, w16, h16, jpeg_encoder::ColorType::Rgb)
                .map_err(|e| failed(e.to_string()))?;
            out
        }
        (Pixels::Final(p), Encoding::Rgba) => p.concat(),
        (Pixels::Final(p), Encoding::Exr) => {
            let image = RgbImage {
                width: w as usize,
                height: h as usize,
                pixels: p
                    .iter()
                    .map(|p| [p[0], p[1], p[2]].map(|c| f32::from(c) / 255.0))
                    .collect(),
                alpha: None,
            };
            encode_exr(&image).map_err(|e| failed(e.to_string()))?
        }
        (Pixels::Hdr(p), Encoding::Exr) => {
            let image = RgbImage {
                width: w as usize,
                height: h as usize,
                pixels: p.iter().map(|p| [p[0], p[1], p[2]]).collect(),
                alpha: None,
            };
            encode_exr(&image).map_err(|e| failed(e.to_string()))?
        }
        (Pixels::Hdr(_), _) => {
            return Err(ApiError::bad_query(
                "the HDR frame is linear float: ask for format=exr",
            ))
        }
    };
    Ok(Encoded {
        frame: snapshot.frame,
        width: w,
        height: h,
        lut_id: snapshot.lut_id.clone(),
        bytes: Bytes::from(bytes),
    })
}

#[cfg(test)]
mod tests {
    use super::in_background;

    #[cfg(target_os = "linux")]
    #[tokio::test]
    async fn frame_encodes_run_at_idle_priority() {
        // SAFETY: `sched_getscheduler` takes no pointers; pid 0 is the calling thread.
        #[allow(unsafe_code)]
        let policy = in_background(|| unsafe { libc::sched_getscheduler(0) })
            .await
            .expect("the encode ran");
        // Moving one's own thread to SCHED_IDLE needs no privilege.
        assert_eq!(policy, libc::SCHED_IDLE, "the encode thread's policy");
        // SAFETY: as above.
        #[allow(unsafe_code)]
        let caller = unsafe { libc::sched_getscheduler(0) };
        assert_eq!(
            caller,
            libc::SCHED_OTHER,
            "the test's own thread is untouched"
        );
    }

    #[cfg(not(target_os = "linux"))]
    #[tokio::test]
    async fn frame_encodes_run_below_the_render_loop_priority() {
        let encoder = in_background(|| rustix::process::getpriority_process(None))
            .await
            .expect("the encode ran")
            .expect("nice value");
        // Raising one's own nice value needs no privilege.
        assert_eq!(encoder, 19, "the encode thread's nice value");
    }
}
