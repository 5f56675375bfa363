//! `kiln serve`: the live service, in three layers, each using only the ones below it:
//!
//! 1. [`engine`]: the render thread, which owns the renderer, its inbox, and its typed errors;
//! 2. [`live`]: the live state the engine publishes, the event bus, the stats, and the ingest
//!    that turns bytes into LUTs within the [`limits`];
//! 3. the front ends: [`http`] (routes, guards, the connection loop) and [`watch`] (the
//!    watched file or folder).
//!
//! This module builds them and stops them.

mod args;
pub mod engine;
pub mod http;
pub mod limits;
pub mod live;
pub mod watch;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use lut_tools::formats::{self, Format};
use lut_tools::{bake, Recipe};
use renderer::Scene;
use tokio::task::JoinHandle;

pub use args::{RenderMode, ServeArgs};
use engine::{Current, Engine, EngineConfig, EngineError, LutMeta, Source};
pub use http::{router, AppState};
use live::{Core, Live};

use crate::capture::Capture;
use crate::KilnError;

impl From<EngineError> for KilnError {
    fn from(e: EngineError) -> Self {
        match e {
            EngineError::Scene(m) => KilnError::Input(m),
            other => KilnError::Gpu(other.to_string()),
        }
    }
}

/// The starting LUT: `--lut`, `--recipe`, or the uncharted2-blog preset.
fn startup_lut(args: &ServeArgs) -> Result<Current, KilnError> {
    let (lut, format, recipe) = match (&args.lut, &args.recipe) {
        (Some(path), _) => {
            let format = Format::from_path(path)?;
            (formats::read_file(path)?, format.name(), None)
        }
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| KilnError::Input(format!("{}: {e}", path.display())))?;
            let recipe = Recipe::from_json(&text, &path.display().to_string())?;
            (bake(&recipe, bake::DEFAULT_SIZE)?.lut, "recipe", Some(text))
        }
        (None, None) => {
            let recipe = Recipe::from_preset("uncharted2-blog");
            let lut = bake(&recipe, bake::DEFAULT_SIZE)?.lut;
            (lut, "recipe", Some(recipe.to_json()))
        }
    };
    let mut meta = LutMeta::of(&lut, format, Source::Startup);
    meta.recipe = recipe.map(Arc::new);
    Ok(Current {
        lut: Arc::new(lut),
        meta,
        frame: 0,
    })
}

/// Checks the flags, loads the scene and the starting LUT, and starts the render loop (this
/// blocks until the GPU is ready). No socket is opened.
pub fn build_state(args: &ServeArgs) -> Result<AppState, KilnError> {
    args.check()?;
    let capture = args.image.as_deref().map(Capture::open).transpose()?;
    let (scene, size) = match &capture {
        // The scene only sizes the renderer; the smallest one costs the least to build.
        Some(c) => (Scene::load("minimal"), c.size()?),
        None => (Scene::load(&args.scene), args.size),
    };
    let scene = scene.map_err(|e| KilnError::Input(e.to_string()))?;
    let current = startup_lut(args)?;
    let live = Arc::new(Live::new(current.clone()));
    let (engine, camera) = Engine::start(
        EngineConfig {
            scene,
            capture,
            initial: current,
            size,
            fps: args.fps,
            continuous: args.render == args::RenderMode::Continuous,
            grading: args.grading,
        },
        live.clone(),
    )?;
    live.set_camera(camera);
    let core = Arc::new(Core::new(live, engine, args.limits.clone()));
    Ok(AppState::new(
        core,
        http::Config {
            token: args.token.clone(),
            cors: args.cors.clone(),
            allow_hosts: args.allow_hosts.clone(),
            web_ui: args.web_ui_dir(),
            watch: args.watch.clone(),
            capture: args.image.clone(),
        },
    ))
}

/// A running server.
pub struct Server {
    pub addr: SocketAddr,
    pub state: AppState,
    http: JoinHandle<usize>,
    watch: Option<JoinHandle<()>>,
}

/// Starts everything: render loop, watcher, HTTP on `args.addr` (port 0: any free port).
pub async fn start(args: ServeArgs) -> Result<Server, KilnError> {
    let state = {
        let args = args.clone();
        tokio::task::spawn_blocking(move || build_state(&args))
            .await
            .map_err(|e| KilnError::Gpu(e.to_string()))??
    };
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .map_err(|e| KilnError::Input(format!("cannot listen on {}: {e}", args.addr)))?;
    let addr = listener
        .local_addr()
        .map_err(|e| KilnError::Input(e.to_string()))?;
    let watch = args.watch.clone().map(|path| {
        watch::spawn(
            state.core.clone(),
            watch::WatchConfig {
                path,
                debounce: Duration::from_millis(args.debounce_ms),
                timeout: Duration::from_millis(args.watch_timeout_ms),
            },
        )
    });
    let limits = &state.limits;
    let http = tokio::spawn(http::serve(
        listener,
        router(state.clone()),
        limits.header_timeout(),
        state.shutdown.subscribe(),
        limits.shutdown(),
    ));
    tracing::info!(%addr, "kiln serve listening on http://{addr}/");
    Ok(Server {
        addr,
        state,
        http,
        watch,
    })
}

impl Server {
    /// Stops accepting, ends event streams, gives requests in flight, the watcher and the
    /// render loop `--shutdown-ms` in all, and abandons (and names) whatever is still busy.
    pub async fn shutdown(self) {
        let deadline = Instant::now() + self.state.limits.shutdown();
        let left = || deadline.saturating_duration_since(Instant::now());
        self.state.shutdown.send_replace(true);
        let mut abandoned = Vec::new();
        match tokio::time::timeout(left(), self.http).await {
            Ok(Ok(0)) => {}
            Ok(Ok(open)) => abandoned.push(format!("{open} open connection(s)")),
            Ok(Err(e)) => tracing::warn!(error = %e, "the HTTP task failed"),
            Err(_) => abandoned.push("the HTTP listener".into()),
        }
        if let Some(w) = self.watch {
            let abort = w.abort_handle();
            if tokio::time::timeout(left(), w).await.is_err() {
                abort.abort();
                abandoned.push("the watcher (a read or parse in progress)".into());
            }
        }
        let state = self.state;
        let budget = left().max(Duration::from_millis(50));
        let stopped = tokio::task::spawn_blocking(move || state.engine.stop(budget))
            .await
            .unwrap_or(false);
        if !stopped {
            abandoned.push("the render thread (a frame in progress)".into());
        }
        if abandoned.is_empty() {
            tracing::info!("stopped");
        } else {
            tracing::warn!(abandoned = %abandoned.join(", "), "stopped, abandoning what was still busy");
        }
    }
}

/// `kiln serve`: runs until Ctrl-C (or SIGTERM).
pub fn run(args: ServeArgs) -> Result<(), KilnError> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    args.check()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| KilnError::Gpu(format!("could not start the runtime: {e}")))?;
    let result = runtime.block_on(async move {
        let server = start(args).await?;
        println!("kiln serve: http://{}/", server.addr);
        wait_for_signal().await;
        tracing::info!("shutting down");
        server.shutdown().await;
        Ok(())
    });
    // A blocking read or parse that is still running must not hold the process open.
    runtime.shutdown_timeout(Duration::from_millis(100));
    result
}

async fn wait_for_signal() {
    #[cfg(unix)]
    {
        let mut term =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async {
                match term.as_mut() {
                    Some(t) => { t.recv().await; }
                    None => std::future::pending::<()>().await,
                }
            } => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
