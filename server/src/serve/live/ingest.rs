//! Turning bytes into a LUT the GPU pass can take: the format (a `?format=`, the Content-Type,
//! or sniffing), the parse or the bake within the limits, and the one slot they run in. Shared
//! by the HTTP routes and the file watcher; always run off the render loop.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use lut_tools::formats::{Format, ReadLimits};
use lut_tools::{bake, Lut, Recipe};

use crate::serve::limits::Limits;

/// Why bytes did not become a LUT.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// lut-tools refused it: malformed, invalid, or a recipe that cannot be baked.
    #[error(transparent)]
    Lut(#[from] lut_tools::Error),
    #[error("the body is empty")]
    Empty,
    #[error("{0}")]
    UnknownFormat(String),
    /// Well-formed, but over one of the server's limits.
    #[error("{0}")]
    OverLimit(String),
    /// Its requester went away, so the work was dropped.
    #[error("the request was cancelled")]
    Cancelled,
    #[error("{0}")]
    Internal(String),
}

/// The format a request names: `?format=` first, then a Content-Type that names one; `None`
/// means sniff the body.
pub fn format_hint(
    query: Option<&str>,
    content_type: Option<&str>,
) -> Result<Option<Format>, IngestError> {
    if let Some(name) = query {
        return Format::from_name(name).map(Some).ok_or_else(|| {
            IngestError::UnknownFormat(format!("unknown format `{name}`; {}", known()))
        });
    }
    let Some(ct) = content_type else {
        return Ok(None);
    };
    let essence = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    let subtype = essence.rsplit('/').next().unwrap_or("");
    let subtype = subtype.trim_start_matches("x-").trim_start_matches("vnd.");
    let subtype = subtype.strip_suffix("+xml").unwrap_or(subtype);
    Ok(match subtype {
        "clf" | "xml" => Some(Format::Clf),
        "exr" => Some(Format::Exr),
        other => Format::from_name(other).filter(|f| *f != Format::Clf),
    })
}

pub fn known() -> String {
    let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
    format!("known: {}", names.join(", "))
}

/// Parses `bytes` as a LUT for the GPU pass, refusing a lattice over the size limit.
pub fn parse(
    bytes: &[u8],
    hint: Option<Format>,
    source_name: &str,
    limits: &Limits,
) -> Result<(Lut, Format), IngestError> {
    if bytes.is_empty() {
        return Err(IngestError::Empty);
    }
    let format = match hint {
        Some(f) => f.of_content(bytes),
        None => Format::sniff(bytes).ok_or_else(|| {
            IngestError::UnknownFormat(format!(
                "could not tell the LUT format from the content; name it with ?format= or Content-Type ({})",
                known()
            ))
        })?,
    };
    // Checked from the header, before a compressed format decodes its pixels.
    let read_limits = ReadLimits {
        max_cube_size: limits.max_lut_size,
    };
    let lut = format.read_limited(bytes, source_name, &read_limits)?;
    Ok((lut, format))
}

/// A bake's size against the same limit as an upload's.
fn check_size(size: usize, limits: &Limits) -> Result<(), IngestError> {
    if size > limits.max_lut_size {
        return Err(IngestError::OverLimit(format!(
            "the LUT is {size}³; this server takes at most {}³ (--max-lut-size)",
            limits.max_lut_size
        )));
    }
    Ok(())
}

/// A recipe baked for the GPU pass.
pub struct BakedRecipe {
    pub lut: Lut,
    pub warnings: Vec<String>,
    pub bake_ms: f64,
}

/// Parses recipe JSON and bakes it at `size`, within the op and size limits; stops early
/// once `cancel` is set.
pub fn bake_recipe(
    text: &str,
    size: usize,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<BakedRecipe, IngestError> {
    let recipe = Recipe::from_json(text, "<body>")?;
    if recipe.ops.len() > limits.max_recipe_ops {
        return Err(IngestError::OverLimit(format!(
            "the recipe has {} ops; this server takes at most {} (--max-recipe-ops)",
            recipe.ops.len(),
            limits.max_recipe_ops
        )));
    }
    check_size(size, limits)?;
    let start = Instant::now();
    let compiled = recipe.compile()?;
    let baked =
        bake::bake_compiled_until(&compiled, size, &|| cancel.is_set()).map_err(|e| match e {
            lut_tools::Error::Cancelled => IngestError::Cancelled,
            other => IngestError::Lut(other),
        })?;
    Ok(BakedRecipe {
        lut: baked.lut,
        warnings: baked.warnings,
        bake_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// Set when the work's requester has gone; the work checks it between slices.
#[derive(Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Sets its [`Cancel`] when dropped: held by the future that awaits the work, so a request
/// dropped mid-bake (its client gone, or its time up) stops the bake at its next slice.
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0 .0.store(true, Ordering::Relaxed);
    }
}

/// One parse or bake at a time: on a small machine a burst of uploads must queue here rather
/// than take the cores from the render loop (newer uploads supersede queued ones anyway).
pub struct Slot {
    permit: Arc<tokio::sync::Semaphore>,
    cancelled: Arc<AtomicU64>,
}

impl Default for Slot {
    fn default() -> Self {
        Self {
            permit: Arc::new(tokio::sync::Semaphore::new(1)),
            cancelled: Arc::default(),
        }
    }
}

impl Slot {
    /// How many bakes stopped early because their requester had gone.
    pub fn cancelled(&self) -> u64 {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// Runs `work` on a blocking thread once the slot is free. Dropping the returned future
    /// cancels the work (see [`Cancel`]); the slot stays taken until the work has returned.
    pub async fn run<T: Send + 'static>(
        &self,
        work: impl FnOnce(&Cancel) -> Result<T, IngestError> + Send + 'static,
    ) -> Result<T, IngestError> {
        let permit = self
            .permit
            .clone()
            .acquire_owned()
            .await
            .map_err(|e| IngestError::Internal(e.to_string()))?;
        let cancel = Cancel::default();
        let _on_drop = CancelOnDrop(cancel.clone());
        let cancelled = self.cancelled.clone();
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let result = work(&cancel);
            if matches!(result, Err(IngestError::Cancelled)) {
                cancelled.fetch_add(1, Ordering::Relaxed);
            }
            result
        })
        .await
        .map_err(|e| IngestError::Internal(e.to_string()))?
    }
}
