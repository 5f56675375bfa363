//! The render loop: one std thread owns the `Renderer` and renders frames at up to `--fps`. A
//! new LUT with the camera unmoved gets a frame of its own at once: only the LUT pass re-runs,
//! over the last complete HDR frame, also between the scene passes of a frame in progress, so a
//! LUT waits at most one pass. Requests hand it work through an inbox and wait on a oneshot
//! reply; nothing the HTTP side does can block a frame for longer than a mutex swap. With a
//! capture (`--image`), each frame's HDR image comes from the capture's files instead of the
//! scene passes.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use lut_tools::Lut;
use renderer::scene::Camera;
use renderer::{FeatureSet, Gpu, Grading, LutMode, RenderOptions, Renderer, Scene};

use tokio::sync::{oneshot, watch};

use crate::capture::{self, Capture};

mod error;
mod lut_meta;

pub use error::EngineError;
pub use lut_meta::{lut_id, Current, Domain, LutMeta, Source};

/// What the render loop tells the layer above as frames finish. The engine knows nothing of
/// who listens; the live state implements this.
pub trait Observer: Send + Sync + 'static {
    /// A frame was the first to show `current.lut`, `latency_ms` after the LUT's origin.
    fn lut_applied(&self, current: Current, latency_ms: f64);
    /// A frame finished: a scene frame, or one that re-ran only the LUT pass.
    fn frame_finished(&self, info: &FrameInfo, lut_only: bool, end: Instant);
    /// A frame failed to render.
    fn frame_failed(&self, message: &str);
    /// A LUT was replaced by a newer one before any frame showed it.
    fn lut_superseded(&self);
    /// A frame used a new camera or interpolation.
    fn camera_used(&self, camera: Camera);
    fn interpolation_used(&self, mode: LutMode);
}

/// A LUT waiting for the next frame.
pub struct PendingLut {
    pub lut: Arc<Lut>,
    pub meta: LutMeta,
    /// When the request arrived, or the watched file was modified.
    pub origin: Instant,
    pub reply: Option<oneshot::Sender<Outcome>>,
}

#[derive(Debug)]
pub enum Outcome {
    /// Shown first by frame `frame`, which finished `latency_ms` after the LUT's origin.
    Applied { frame: u64, latency_ms: f64 },
    /// A newer LUT arrived before any frame showed this one.
    Superseded { by: String },
    /// The GPU refused it.
    Failed(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    Final,
    Hdr,
}

#[derive(Debug)]
pub enum Pixels {
    /// Shared with the renderer where it grades on the CPU.
    Final(Arc<Vec<[u8; 4]>>),
    Hdr(Vec<[f32; 4]>),
}

/// A read-back frame.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub frame: u64,
    pub lut_id: String,
    pub width: u32,
    pub height: u32,
    pub pixels: Arc<Pixels>,
}

struct ReadRequest {
    stage: Stage,
    /// Served with the first frame numbered above this; with the latest frame if `None`.
    after: Option<u64>,
    reply: oneshot::Sender<Result<Snapshot, EngineError>>,
}

impl ReadRequest {
    fn ready(&self, published: u64) -> bool {
        published > 0 && self.after.is_none_or(|after| published > after)
    }
}

#[derive(Default)]
struct Inbox {
    lut: Option<PendingLut>,
    camera: Option<(Camera, oneshot::Sender<u64>)>,
    interpolation: Option<(LutMode, oneshot::Sender<u64>)>,
    reads: Vec<ReadRequest>,
    shutdown: bool,
}

/// What every frame publishes.
#[derive(Debug, Clone, Default)]
pub struct FrameInfo {
    pub frame: u64,
    pub ms: f64,
    pub lut_id: String,
}

type Shared = Arc<(Mutex<Inbox>, Condvar)>;

fn lock(inbox: &Shared) -> MutexGuard<'_, Inbox> {
    inbox.0.lock().unwrap_or_else(|e| e.into_inner())
}

pub struct Engine {
    inbox: Shared,
    frames: watch::Receiver<FrameInfo>,
    thread: Mutex<Option<JoinHandle<()>>>,
    observer: Arc<dyn Observer>,
    pub size: (u32, u32),
    /// Frames are graded on the CPU (see `renderer::Grading`).
    pub grades_on_cpu: bool,
}

pub struct EngineConfig {
    /// The scene; with a capture, the frames come from it instead and the scene only sizes
    /// the renderer.
    pub scene: Scene,
    pub capture: Option<Capture>,
    /// The LUT the first frame shows.
    pub initial: Current,
    pub size: (u32, u32),
    pub fps: u32,
    /// Render the scene at `fps` all the time; otherwise only when the camera moves.
    pub continuous: bool,
    pub grading: Grading,
}

impl Engine {
    /// Starts the render thread and waits until its GPU, renderer and first LUT are ready.
    pub fn start(
        config: EngineConfig,
        observer: Arc<dyn Observer>,
    ) -> Result<(Engine, Camera), EngineError> {
        let inbox: Shared = Arc::default();
        let (frames_tx, frames) = watch::channel(FrameInfo::default());
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let size = config.size;
        let thread_inbox = inbox.clone();
        let thread_observer = observer.clone();
        let thread = std::thread::Builder::new()
            .name("kiln-render".into())
            .spawn(move || {
                let observer = thread_observer;
                let mut renderer = match make_renderer(&config) {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                let _ = ready_tx.send(Ok((renderer.camera(), renderer.grades_on_cpu())));
                run(&mut renderer, &thread_inbox, &*observer, &frames_tx, config);
            })
            .map_err(|e| EngineError::Start(format!("could not start the render thread: {e}")))?;
        let (camera, grades_on_cpu) = ready_rx
            .recv()
            .map_err(|_| EngineError::Start("the render thread died while starting".into()))??;
        Ok((
            Engine {
                inbox,
                frames,
                thread: Mutex::new(Some(thread)),
                observer,
                size,
                grades_on_cpu,
            },
            camera,
        ))
    }

    /// Queues `pending` for the next frame. A LUT still waiting is superseded by it.
    pub fn submit_lut(&self, pending: PendingLut) -> Result<(), EngineError> {
        let mut inbox = lock(&self.inbox);
        if inbox.shutdown {
            return Err(EngineError::ShuttingDown);
        }
        let by = pending.meta.id.clone();
        if let Some(old) = inbox.lut.replace(pending) {
            self.observer.lut_superseded();
            if let Some(reply) = old.reply {
                let _ = reply.send(Outcome::Superseded { by });
            }
        }
        drop(inbox);
        self.inbox.1.notify_all();
        Ok(())
    }

    /// Queues a camera for the next frame; the reply is the frame that used it.
    pub fn submit_camera(&self, camera: Camera) -> oneshot::Receiver<u64> {
        let (tx, rx) = oneshot::channel();
        let mut inbox = lock(&self.inbox);
        // A camera still waiting is simply replaced: its sender drops, its request sees it.
        inbox.camera = Some((camera, tx));
        drop(inbox);
        self.inbox.1.notify_all();
        rx
    }

    /// Queues a LUT interpolation mode for the next frame; the reply is the frame that used it.
    pub fn submit_interpolation(&self, mode: LutMode) -> oneshot::Receiver<u64> {
        let (tx, rx) = oneshot::channel();
        lock(&self.inbox).interpolation = Some((mode, tx));
        self.inbox.1.notify_all();
        rx
    }

    /// Reads back the latest finished frame.
    pub async fn read(&self, stage: Stage) -> Result<Snapshot, EngineError> {
        self.queue_read(stage, None)
            .await
            .map_err(|_| EngineError::Stopped)?
    }

    /// Reads back the first frame numbered above `after`, as soon as the render loop finishes
    /// it (before it starts another), or the latest if that is newer already. The caller may
    /// drop the future to give up waiting.
    pub async fn read_after(&self, stage: Stage, after: u64) -> Result<Snapshot, EngineError> {
        self.queue_read(stage, Some(after))
            .await
            .map_err(|_| EngineError::Stopped)?
    }

    fn queue_read(
        &self,
        stage: Stage,
        after: Option<u64>,
    ) -> oneshot::Receiver<Result<Snapshot, EngineError>> {
        let (reply, rx) = oneshot::channel();
        {
            let mut inbox = lock(&self.inbox);
            if inbox.shutdown {
                let _ = reply.send(Err(EngineError::ShuttingDown));
                return rx;
            }
            // Waiters that gave up (a long poll that timed out) leave their requests here.
            inbox.reads.retain(|r| !r.reply.is_closed());
            inbox.reads.push(ReadRequest {
                stage,
                after,
                reply,
            });
        }
        self.inbox.1.notify_all();
        rx
    }

    pub fn latest(&self) -> FrameInfo {
        self.frames.borrow().clone()
    }

    /// Stops the render thread after its current frame and waits for it, at most `within`.
    /// Returns false where the thread was still busy then (a stuck GPU call): it is left to
    /// end with the process.
    pub fn stop(&self, within: Duration) -> bool {
        lock(&self.inbox).shutdown = true;
        self.inbox.1.notify_all();
        let mut slot = self.thread.lock().unwrap_or_else(|e| e.into_inner());
        let Some(thread) = slot.take() else {
            return true;
        };
        let deadline = Instant::now() + within;
        while !thread.is_finished() {
            if Instant::now() >= deadline {
                // Detached: it ends with the process, and a later stop does not wait again.
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = thread.join();
        true
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(2));
    }
}

fn make_renderer(config: &EngineConfig) -> Result<Renderer, EngineError> {
    let gpu = Gpu::new()?;
    tracing::info!(adapter = %gpu.info.name, backend = ?gpu.info.backend, "GPU ready");
    let options = RenderOptions {
        width: config.size.0,
        height: config.size.1,
        lut_mode: LutMode::Tetrahedral,
        disabled: FeatureSet::default(),
        grading: config.grading,
    };
    let mut renderer = Renderer::new(gpu, &config.scene, options)?;
    renderer.set_lut(&config.initial.lut)?;
    Ok(renderer)
}

struct ReadCache {
    final_: Option<Snapshot>,
    hdr: Option<Snapshot>,
}

type Waiting<T> = Option<(T, oneshot::Sender<u64>)>;

/// What the render loop keeps between frames.
struct RenderLoop<'a> {
    renderer: &'a mut Renderer,
    inbox: &'a Shared,
    observer: &'a dyn Observer,
    frames_tx: &'a watch::Sender<FrameInfo>,
    published: Published,
    cache: ReadCache,
    interval: Duration,
    continuous: bool,
    /// When the next scheduled scene frame is due.
    next: Instant,
    /// Where the HDR frames come from instead of the scene, and the next one to show.
    capture: Option<(Capture, usize)>,
}

fn run(
    renderer: &mut Renderer,
    inbox: &Shared,
    observer: &dyn Observer,
    frames_tx: &watch::Sender<FrameInfo>,
    config: EngineConfig,
) {
    let interval = if config.fps == 0 {
        Duration::ZERO
    } else {
        Duration::from_secs_f64(1.0 / f64::from(config.fps))
    };
    // A single capture frame never changes: after the first frame, only LUTs make frames.
    let steps = config.capture.as_ref().is_none_or(|c| c.files.len() > 1);
    let mut state = RenderLoop {
        renderer,
        inbox,
        observer,
        frames_tx,
        published: Published {
            frame: 0,
            lut_id: config.initial.meta.id,
        },
        cache: ReadCache {
            final_: None,
            hdr: None,
        },
        interval,
        continuous: config.continuous && steps,
        next: Instant::now(),
        capture: config.capture.map(|c| (c, 0)),
    };
    while let Some((camera, interpolation)) = state.wait_for_work() {
        state.frame(camera, interpolation);
    }
}

impl RenderLoop<'_> {
    /// Waits for the next frame's slot, a new LUT, camera or interpolation, serving read-backs
    /// meanwhile. `None` once the engine is stopping.
    fn wait_for_work(&mut self) -> Option<(Waiting<Camera>, Waiting<LutMode>)> {
        let mut guard = lock(self.inbox);
        loop {
            if guard.shutdown {
                for r in guard.reads.drain(..) {
                    let _ = r.reply.send(Err(EngineError::ShuttingDown));
                }
                return None;
            }
            let frame = self.published.frame;
            if guard.reads.iter().any(|r| r.ready(frame)) {
                let (reads, waiting) = std::mem::take(&mut guard.reads)
                    .into_iter()
                    .partition(|r| r.ready(frame));
                guard.reads = waiting;
                drop(guard);
                serve_reads(
                    self.renderer,
                    reads,
                    frame,
                    &self.published.lut_id,
                    &mut self.cache,
                );
                guard = lock(self.inbox);
                continue;
            }
            let now = Instant::now();
            let scheduled = self.continuous || frame == 0;
            if (scheduled && now >= self.next)
                || guard.lut.is_some()
                || guard.camera.is_some()
                || guard.interpolation.is_some()
            {
                return Some((guard.camera.take(), guard.interpolation.take()));
            }
            let wait = if scheduled {
                self.next - now
            } else {
                Duration::from_secs(1)
            };
            guard = self
                .inbox
                .1
                .wait_timeout(guard, wait)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
    }

    /// Renders one frame (a scene frame, or only the LUT pass) and publishes it.
    fn frame(&mut self, camera: Waiting<Camera>, interpolation: Waiting<LutMode>) {
        let start = Instant::now();
        // A new LUT with the camera where it was: the HDR frame is still valid, so only the LUT
        // pass runs again (a tenth of a frame on lavapipe), ahead of a scene frame that is due,
        // and every LUT gets a frame of its own.
        let lut_only = camera.is_none()
            && self.published.frame > 0
            && (interpolation.is_some() || lock(self.inbox).lut.is_some());
        if let Some((mode, _)) = &interpolation {
            self.renderer.set_lut_mode(*mode);
        }
        if let Some((c, _)) = &camera {
            self.renderer.set_camera(*c);
        }
        let mut applied: Option<PendingLut> = None;
        let result = if lut_only {
            take_lut(self.renderer, self.inbox, &mut applied);
            self.renderer.render_lut_only()
        } else if self.capture.is_some() {
            self.capture_frame(&mut applied)
        } else {
            self.scene_frame(&mut applied)
        };
        let end = Instant::now();
        let ms = end.duration_since(start).as_secs_f64() * 1e3;
        if !lut_only {
            self.next = start + self.interval;
        }
        if let Err(e) = result {
            tracing::error!(error = %e, "frame failed");
            self.observer.frame_failed(&e.to_string());
            if let Some(mut p) = applied {
                fail(&mut p, &e);
            }
            std::thread::sleep(Duration::from_millis(100));
            return;
        }
        if let Some((c, _)) = &camera {
            self.observer.camera_used(*c);
        }
        if let Some((mode, _)) = &interpolation {
            self.observer.interpolation_used(*mode);
        }
        let frame = publish(
            self.observer,
            self.frames_tx,
            &mut self.published,
            applied,
            ms,
            end,
            lut_only,
        );
        if let Some((_, reply)) = camera {
            let _ = reply.send(frame);
        }
        if let Some((_, reply)) = interpolation {
            let _ = reply.send(frame);
        }
    }

    /// The capture's next frame in place of a scene frame, graded with the newest LUT.
    fn capture_frame(
        &mut self,
        applied: &mut Option<PendingLut>,
    ) -> Result<(), renderer::RenderError> {
        let Some((capture, next)) = &mut self.capture else {
            return Ok(());
        };
        let path = &capture.files[*next % capture.files.len()];
        *next = (*next + 1) % capture.files.len();
        let frame =
            capture::load(path).map_err(|e| renderer::RenderError::Unsupported(e.to_string()))?;
        self.renderer
            .show_capture(&frame.pixels)
            .map_err(|e| renderer::RenderError::Unsupported(format!("{}: {e}", path.display())))?;
        take_lut(self.renderer, self.inbox, applied);
        self.renderer.render_lut_only()
    }

    /// A scene frame. Between its passes, a LUT that has arrived re-grades the last complete
    /// frame at once instead of waiting for this one. After the last scene pass this frame's
    /// own LUT pass shows it as soon, for one LUT pass less: `applied` gets that one.
    fn scene_frame(
        &mut self,
        applied: &mut Option<PendingLut>,
    ) -> Result<(), renderer::RenderError> {
        let (inbox, observer, frames_tx) = (self.inbox, self.observer, self.frames_tx);
        let published = &mut self.published;
        self.renderer.render_interleaved(|r, scene_passes_left| {
            if published.frame == 0 {
                return;
            }
            if scene_passes_left == 0 {
                take_lut(r, inbox, applied);
                return;
            }
            let mut mid = None;
            take_lut(r, inbox, &mut mid);
            let Some(mut pending) = mid else {
                return;
            };
            let lut_start = Instant::now();
            match r.render_lut_only() {
                Ok(()) => {
                    let end = Instant::now();
                    let ms = end.duration_since(lut_start).as_secs_f64() * 1e3;
                    publish(observer, frames_tx, published, Some(pending), ms, end, true);
                }
                Err(e) => fail(&mut pending, &e),
            }
        })
    }
}

/// Tells a LUT's requester that the frame meant to show it failed.
fn fail(pending: &mut PendingLut, e: &renderer::RenderError) {
    if let Some(reply) = pending.reply.take() {
        let _ = reply.send(Outcome::Failed(format!("the frame failed: {e}")));
    }
}

/// The last frame published and the LUT it showed.
struct Published {
    frame: u64,
    lut_id: String,
}

/// Publishes a finished frame: the LUT it was the first to show (if any), then the frame, and
/// only then the LUT's reply, so that a reply's frame is already the latest frame and its LUT
/// the LUT in use. Returns the frame's number.
fn publish(
    observer: &dyn Observer,
    frames_tx: &watch::Sender<FrameInfo>,
    published: &mut Published,
    applied: Option<PendingLut>,
    ms: f64,
    end: Instant,
    lut_only: bool,
) -> u64 {
    published.frame += 1;
    let frame = published.frame;
    let mut lut_reply = None;
    if let Some(mut pending) = applied {
        let latency_ms = end.saturating_duration_since(pending.origin).as_secs_f64() * 1e3;
        published.lut_id = pending.meta.id.clone();
        let source = pending.meta.source;
        lut_reply = pending.reply.take().map(|r| (r, latency_ms));
        observer.lut_applied(
            Current {
                lut: pending.lut,
                meta: pending.meta,
                frame,
            },
            latency_ms,
        );
        tracing::info!(id = %published.lut_id, source = source.name(), frame, latency_ms, "LUT applied");
    }
    let info = FrameInfo {
        frame,
        ms,
        lut_id: published.lut_id.clone(),
    };
    observer.frame_finished(&info, lut_only, end);
    frames_tx.send_replace(info);
    if let Some((reply, latency_ms)) = lut_reply {
        let _ = reply.send(Outcome::Applied { frame, latency_ms });
    }
    frame
}

/// Swaps in the newest pending LUT, if any; `applied` gets it when the GPU took it.
fn take_lut(renderer: &mut Renderer, inbox: &Shared, applied: &mut Option<PendingLut>) {
    let Some(mut pending) = lock(inbox).lut.take() else {
        return;
    };
    match renderer.set_lut(&pending.lut) {
        Ok(()) => *applied = Some(pending),
        Err(e) => {
            tracing::warn!(id = %pending.meta.id, error = %e, "the GPU refused a LUT");
            if let Some(reply) = pending.reply.take() {
                let _ = reply.send(Outcome::Failed(e.to_string()));
            }
        }
    }
}

fn serve_reads(
    renderer: &Renderer,
    reads: Vec<ReadRequest>,
    frame: u64,
    lut_id: &str,
    cache: &mut ReadCache,
) {
    let (width, height) = renderer.size();
    for stage in [Stage::Final, Stage::Hdr] {
        if !reads.iter().any(|r| r.stage == stage) {
            continue;
        }
        let slot = match stage {
            Stage::Final => &mut cache.final_,
            Stage::Hdr => &mut cache.hdr,
        };
        if slot.as_ref().is_none_or(|s| s.frame != frame) {
            let pixels = match stage {
                Stage::Final => renderer.read_final().map(Pixels::Final),
                Stage::Hdr => renderer.read_hdr().map(Pixels::Hdr),
            };
            *slot = match pixels {
                Ok(p) => Some(Snapshot {
                    frame,
                    lut_id: lut_id.to_string(),
                    width,
                    height,
                    pixels: Arc::new(p),
                }),
                Err(e) => {
                    tracing::error!(error = %e, "read-back failed");
                    None
                }
            };
        }
    }
    for r in reads {
        let slot = match r.stage {
            Stage::Final => &cache.final_,
            Stage::Hdr => &cache.hdr,
        };
        let answer = slot
            .clone()
            .filter(|s| s.frame == frame)
            .ok_or_else(|| EngineError::Frame("the frame read-back failed".into()));
        let _ = r.reply.send(answer);
    }
}
