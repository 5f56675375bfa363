//! `--watch PATH`: reload the LUT when the file (or any LUT file in the folder) changes.
//!
//! The parent folder is watched rather than the file, so saves that write a temporary file and
//! rename it over the target, deletions and files that appear later are all seen. Bursts of
//! events are debounced; a file that does not parse yet (still being written) is retried until
//! it parses or `--watch-timeout-ms` passes, and only then reported as an error. A deleted file
//! keeps the last good LUT. A path whose folder does not exist yet is waited for.
//!
//! Only regular files are read, through symlinks too: the file is opened without blocking and
//! checked by `fstat` on the open descriptor, so a FIFO, a device (`/dev/zero`) or a folder is
//! refused without a read, and so is a file over `--max-watch-bytes`. Errors give the line,
//! never the file's content (the path may be a symlink to a file that is not a LUT).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use lut_tools::formats::Format;
use notify::{RecursiveMode, Watcher};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::engine::{LutMeta, PendingLut, Source};
use super::live::events::Event;
use super::live::ingest::{self, IngestError};
use super::live::Core;

const RETRY: Duration = Duration::from_millis(40);
const REATTACH: Duration = Duration::from_millis(250);

#[derive(Debug, Clone)]
pub struct WatchConfig {
    pub path: PathBuf,
    pub debounce: Duration,
    pub timeout: Duration,
}

#[derive(Debug, Clone)]
enum Target {
    /// One file; its folder is watched.
    File {
        dir: PathBuf,
        name: std::ffi::OsString,
    },
    /// Every LUT file directly in a folder.
    Folder(PathBuf),
}

impl Target {
    fn of(path: &Path) -> Target {
        let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        let is_folder =
            absolute.is_dir() || (!absolute.exists() && Format::from_path(&absolute).is_err());
        match (is_folder, absolute.file_name(), absolute.parent()) {
            (false, Some(name), Some(dir)) => Target::File {
                dir: dir.to_path_buf(),
                name: name.to_os_string(),
            },
            _ => Target::Folder(absolute),
        }
    }

    fn dir(&self) -> &Path {
        match self {
            Target::File { dir, .. } => dir,
            Target::Folder(dir) => dir,
        }
    }

    fn wants(&self, path: &Path) -> bool {
        let Some(name) = path.file_name() else {
            return false;
        };
        match self {
            Target::File { name: want, .. } => name == want.as_os_str(),
            Target::Folder(dir) => {
                let text = name.to_string_lossy();
                path.parent() == Some(dir.as_path())
                    && !text.starts_with('.')
                    && !text.ends_with('~')
                    && Format::from_path(path).is_ok()
            }
        }
    }
}

/// A change waiting to be read.
struct Due {
    at: Instant,
    /// When the file first failed to parse since its last change.
    failing_since: Option<Instant>,
}

/// Starts watching. When the folder exists it is watched before this returns, so no change
/// made after start-up is missed.
pub fn spawn(state: Arc<Core>, config: WatchConfig) -> JoinHandle<()> {
    let target = Target::of(&config.path);
    let (tx, rx) = mpsc::unbounded_channel::<PathBuf>();
    let watcher = target
        .dir()
        .is_dir()
        .then(|| attach(&target, tx.clone()).ok())
        .flatten();
    tokio::spawn(run(state, config, target, (tx, rx), watcher))
}

async fn run(
    state: Arc<Core>,
    config: WatchConfig,
    target: Target,
    (tx, mut rx): (
        mpsc::UnboundedSender<PathBuf>,
        mpsc::UnboundedReceiver<PathBuf>,
    ),
    mut watcher: Option<notify::RecommendedWatcher>,
) {
    let shown = config.path.display().to_string();
    let mut shutdown = state.shutdown.subscribe();
    let mut due: HashMap<PathBuf, Due> = HashMap::new();
    let mut last: HashMap<PathBuf, (String, Option<SystemTime>)> = HashMap::new();
    let mut announced_wait = false;
    if watcher.is_some() {
        tracing::info!(path = %shown, "watching");
        mark_present(&target, &mut due);
    }
    loop {
        if *shutdown.borrow() {
            return;
        }
        // (Re)attach to the folder once it exists.
        if watcher.is_none() || !target.dir().is_dir() {
            watcher = None;
            if target.dir().is_dir() {
                match attach(&target, tx.clone()) {
                    Ok(w) => {
                        tracing::info!(path = %shown, "watching");
                        watcher = Some(w);
                        announced_wait = false;
                        // Whatever is there now counts as a change (a file created while
                        // nothing watched, or the file present at start).
                        mark_present(&target, &mut due);
                    }
                    Err(e) => {
                        tracing::warn!(path = %shown, error = %e, "could not watch");
                        state.live.stats.watch_error(Some(format!("{shown}: {e}")));
                    }
                }
            } else if !announced_wait {
                tracing::info!(path = %shown, "waiting for the watched path to appear");
                state.live.events.send(Event::Watch {
                    path: shown.clone(),
                    change: "waiting",
                });
                announced_wait = true;
            }
        }
        let next_due = due.values().map(|d| d.at).min();
        let sleep_until = next_due
            .unwrap_or_else(|| Instant::now() + REATTACH)
            .min(Instant::now() + REATTACH);
        tokio::select! {
            changed = rx.recv() => {
                let Some(path) = changed else { return };
                if target.wants(&path) {
                    due.insert(path, Due { at: Instant::now() + config.debounce, failing_since: None });
                }
            }
            _ = tokio::time::sleep_until(sleep_until.into()) => {
                let now = Instant::now();
                let ready: Vec<PathBuf> = due.iter().filter(|(_, d)| d.at <= now).map(|(p, _)| p.clone()).collect();
                for path in ready {
                    let failing_since = due.get(&path).and_then(|d| d.failing_since);
                    match load(&state, &path, &mut last).await {
                        Loaded::Done => { due.remove(&path); }
                        Loaded::Refused(message) => {
                            due.remove(&path);
                            report(&state, &path, message);
                        }
                        Loaded::NotYet(message) => {
                            let since = failing_since.unwrap_or(now);
                            if now.duration_since(since) >= config.timeout {
                                due.remove(&path);
                                report(&state, &path, message);
                            } else {
                                due.insert(path, Due { at: now + RETRY, failing_since: Some(since) });
                            }
                        }
                    }
                }
            }
            _ = shutdown.changed() => return,
        }
    }
}

/// A watched file that will not load: logged, counted, and sent as an event; the last good
/// LUT stays.
fn report(state: &Core, path: &Path, message: String) {
    let path_text = path.display().to_string();
    tracing::warn!(path = %path_text, error = %message, "watched file not loaded; keeping the last good LUT");
    state.live.stats.watch_error(Some(message.clone()));
    state.live.events.send(Event::Error {
        source: "watch",
        message,
        path: Some(path_text),
    });
}

fn attach(
    target: &Target,
    tx: mpsc::UnboundedSender<PathBuf>,
) -> notify::Result<notify::RecommendedWatcher> {
    let mut watcher = notify::recommended_watcher(move |res: notify::Result<notify::Event>| {
        if let Ok(event) = res {
            if event.kind.is_access() {
                return;
            }
            for p in event.paths {
                let _ = tx.send(p);
            }
        }
    })?;
    watcher.watch(target.dir(), RecursiveMode::NonRecursive)?;
    Ok(watcher)
}

enum Loaded {
    Done,
    /// It did not parse; it may still be being written.
    NotYet(String),
    /// It can never be read as it is (not a regular file, too large): reported at once.
    Refused(String),
}

/// Reads, parses and submits one changed file.
async fn load(
    state: &Core,
    path: &Path,
    last: &mut HashMap<PathBuf, (String, Option<SystemTime>)>,
) -> Loaded {
    let shown = path.display().to_string();
    let owned = path.to_path_buf();
    let most = state.limits.max_watch_bytes;
    // Read before taking the parse slot: the read is bounded and never blocks, and a slow
    // disk must not hold up uploads.
    let read = tokio::task::spawn_blocking(move || read_regular_file(&owned, most)).await;
    let (bytes, mtime) = match read {
        Ok(Ok(Some(v))) => v,
        Ok(Ok(None)) => {
            tracing::info!(path = %shown, "watched file removed; keeping the last good LUT");
            state.live.events.send(Event::Watch {
                path: shown,
                change: "removed",
            });
            last.remove(path);
            return Loaded::Done;
        }
        Ok(Err(refusal)) => return Loaded::Refused(format!("{shown}: {refusal}")),
        Err(e) => return Loaded::NotYet(format!("{shown}: {e}")),
    };
    let owned = path.to_path_buf();
    let limits = state.limits.clone();
    let parsed = state
        .ingest
        .run(move |_| {
            let hint = Format::from_path(&owned).ok();
            ingest::parse(&bytes, hint, &owned.display().to_string(), &limits)
        })
        .await;
    let (lut, format) = match parsed {
        Ok(v) => v,
        Err(e) => return Loaded::NotYet(without_content(&e)),
    };
    let mut meta = LutMeta::of(&lut, format.name(), Source::Watch);
    meta.path = Some(shown.clone());
    state.live.stats.watch_error(None);
    let key = (meta.id.clone(), mtime);
    if last.get(path) == Some(&key) {
        return Loaded::Done;
    }
    last.insert(path.to_path_buf(), key);
    // Latency runs from the file's modification time.
    let origin = mtime
        .and_then(|m| SystemTime::now().duration_since(m).ok())
        .and_then(|age| Instant::now().checked_sub(age))
        .unwrap_or_else(Instant::now);
    tracing::info!(path = %shown, id = %meta.id, "watched file changed");
    if let Err(e) = state.engine.submit_lut(PendingLut {
        lut: Arc::new(lut),
        meta,
        origin,
        reply: None,
    }) {
        tracing::warn!(error = %e, "could not submit the watched LUT");
    }
    Loaded::Done
}

/// Why a watched path was not read.
#[derive(Debug, thiserror::Error)]
enum Refusal {
    #[error("not a regular file ({0}); only regular files are read")]
    NotRegular(&'static str),
    #[error("{size} bytes is over the {most}-byte limit (--max-watch-bytes)")]
    TooLarge { size: u64, most: u64 },
    #[error("{0}")]
    Io(std::io::Error),
}

/// A file's bytes and its modification time.
type FileRead = (Vec<u8>, Option<SystemTime>);

/// The file's bytes and modification time; `None` where it does not exist. Opened with
/// `O_NONBLOCK` so that a FIFO with no writer cannot block the open, then checked on the
/// descriptor itself, so a swap between the check and the read cannot fool it.
fn read_regular_file(path: &Path, most: u64) -> Result<Option<FileRead>, Refusal> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32);
    }
    let file = match options.open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Refusal::Io(e)),
    };
    let meta = file.metadata().map_err(Refusal::Io)?;
    if !meta.is_file() {
        return Err(Refusal::NotRegular(kind_of(&meta.file_type())));
    }
    if meta.len() > most {
        return Err(Refusal::TooLarge {
            size: meta.len(),
            most,
        });
    }
    // The file may grow after the fstat: read at most one byte past the limit to see that.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(most + 1)
        .read_to_end(&mut bytes)
        .map_err(Refusal::Io)?;
    if bytes.len() as u64 > most {
        return Err(Refusal::TooLarge {
            size: bytes.len() as u64,
            most,
        });
    }
    Ok(Some((bytes, meta.modified().ok())))
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else {
        "not a file"
    }
}

/// The error without any text quoted from the file (lut-tools quotes offending tokens in
/// backticks): the path, the line and what is wrong are enough, and the path may be a
/// symlink to a file that was never meant to be shown.
fn without_content(e: &IngestError) -> String {
    let text = e.to_string();
    let mut out = String::with_capacity(text.len());
    let mut quoted = false;
    for c in text.chars() {
        if c == '`' {
            if !quoted {
                out.push_str("`…`");
            }
            quoted = !quoted;
        } else if !quoted {
            out.push(c);
        }
    }
    out
}

/// A watched file that exists now is due for loading (the file present at start, or one
/// created while nothing watched).
fn mark_present(target: &Target, due: &mut HashMap<PathBuf, Due>) {
    if let Target::File { dir, name } = target {
        let file = dir.join(name);
        if file.exists() {
            due.insert(
                file,
                Due {
                    at: Instant::now(),
                    failing_since: None,
                },
            );
        }
    }
}
