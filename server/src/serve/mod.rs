//! `kiln serve`: the live service. The render loop owns the renderer on its own thread; axum
//! routes parse and validate LUTs off that thread and hand them over for an atomic swap
//! between frames; `--watch` does the same for a file or folder.

mod args;
pub mod errors;
pub mod events;
pub mod frames;
mod guard;
pub mod ingest;
pub mod render_loop;
pub mod routes;
pub mod state;
pub mod static_files;
pub mod stats;
pub mod ui_routes;
pub mod watch;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::routing::get;
use axum::Router;
use lut_tools::formats::{self, Format};
use lut_tools::{bake, Recipe};
use renderer::Scene;
use tokio::task::JoinHandle;

pub use args::{RenderMode, ServeArgs};
use ingest::{LutMeta, Source};
use render_loop::{Engine, EngineConfig};
use state::{AppState, Config, Current, Inner, Live};

use crate::KilnError;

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
            (bake(&recipe, 33)?.lut, "recipe", Some(text))
        }
        (None, None) => {
            let recipe = Recipe::from_preset("uncharted2-blog");
            (bake(&recipe, 33)?.lut, "recipe", Some(recipe.to_json()))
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
    let scene = Scene::load(&args.scene).map_err(|e| KilnError::Input(e.to_string()))?;
    let current = startup_lut(args)?;
    let live = Arc::new(Live::new(current));
    let (engine, camera) = Engine::start(
        EngineConfig {
            scene,
            size: args.size,
            fps: args.fps,
            continuous: args.render == args::RenderMode::Continuous,
            grading: args.grading,
        },
        live.clone(),
    )?;
    live.set_camera(camera);
    let (shutdown, _) = tokio::sync::watch::channel(false);
    Ok(AppState(Arc::new(Inner {
        live,
        engine,
        config: Config {
            token: args.token.clone(),
            cors: args.cors.clone(),
            web_ui: args.web_ui_dir(),
            watch: args.watch.clone(),
        },
        frames: Default::default(),
        shutdown,
    })))
}

/// Every route, with the auth and CORS guards.
pub fn router(state: AppState) -> Router {
    let api = Router::new()
        .route("/healthz", get(routes::healthz))
        .route(
            "/api/lut",
            get(routes::get_lut)
                .put(routes::put_lut)
                .post(routes::put_lut),
        )
        .route(
            "/api/recipe",
            get(routes::get_recipe)
                .put(routes::put_recipe)
                .post(routes::put_recipe),
        )
        .route("/api/frame", get(routes::get_frame))
        .route("/api/frame/before", get(ui_routes::get_frame_before))
        .route("/api/frame/next", get(ui_routes::get_frame_next))
        .route("/api/identity", get(ui_routes::get_identity))
        .route("/api/events", get(events::sse))
        .route(
            "/api/camera",
            get(routes::get_camera).put(routes::put_camera),
        )
        .route(
            "/api/settings",
            get(routes::get_settings).put(routes::put_settings),
        )
        .route("/api/stats", get(routes::get_stats))
        .route("/metrics", get(routes::metrics))
        .route("/api/openapi.json", get(routes::openapi))
        .fallback(static_files::serve)
        .method_not_allowed_fallback(routes::method_not_allowed);
    api.layer(axum::middleware::from_fn_with_state(
        state.clone(),
        guard::auth,
    ))
    .layer(axum::middleware::from_fn_with_state(
        state.clone(),
        guard::cors,
    ))
    .with_state(state)
}

/// A running server.
pub struct Server {
    pub addr: SocketAddr,
    pub state: AppState,
    http: JoinHandle<std::io::Result<()>>,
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
            state.clone(),
            watch::WatchConfig {
                path,
                debounce: Duration::from_millis(args.debounce_ms),
                timeout: Duration::from_millis(args.watch_timeout_ms),
            },
        )
    });
    let mut shutdown = state.shutdown.subscribe();
    let app = router(state.clone());
    let http = tokio::spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = shutdown.wait_for(|stop| *stop).await;
            })
            .await
    });
    tracing::info!(%addr, "kiln serve listening on http://{addr}/");
    Ok(Server {
        addr,
        state,
        http,
        watch,
    })
}

impl Server {
    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Stops accepting, ends event streams, lets requests in flight finish, then stops the
    /// render loop.
    pub async fn shutdown(self) {
        self.state.shutdown.send_replace(true);
        if let Some(w) = self.watch {
            let _ = w.await;
        }
        match tokio::time::timeout(Duration::from_secs(10), self.http).await {
            Ok(Ok(Err(e))) => tracing::warn!(error = %e, "HTTP server ended with an error"),
            Err(_) => tracing::warn!("requests still open after 10 s; stopping anyway"),
            _ => {}
        }
        let state = self.state;
        let _ = tokio::task::spawn_blocking(move || state.engine.stop()).await;
        tracing::info!("stopped");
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
    runtime.block_on(async move {
        let server = start(args).await?;
        println!("kiln serve: http://{}/", server.addr);
        wait_for_signal().await;
        tracing::info!("shutting down");
        server.shutdown().await;
        Ok(())
    })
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
