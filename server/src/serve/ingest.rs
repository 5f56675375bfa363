//! Turning bytes into a LUT the GPU pass can take: the format (a `?format=`, the Content-Type,
//! or sniffing), the parse, the GPU's own limits, and the content hash that names it. Shared by
//! the HTTP routes and the file watcher; always run off the render loop.

use std::sync::Arc;

use lut_tools::formats::Format;
use lut_tools::Lut;
use serde::Serialize;

use super::errors::ApiError;

/// Where a LUT came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    Http,
    Watch,
    Startup,
}

impl Source {
    pub const ALL: [Source; 3] = [Source::Http, Source::Watch, Source::Startup];

    pub fn name(self) -> &'static str {
        match self {
            Source::Http => "http",
            Source::Watch => "watch",
            Source::Startup => "startup",
        }
    }
}

/// What the API says about a LUT.
#[derive(Debug, Clone, Serialize)]
pub struct LutMeta {
    /// Content hash of the parsed LUT (domain, shaper and lattice), 16 hex digits.
    pub id: String,
    pub size: usize,
    pub domain: Domain,
    /// The format it was read from (`recipe` when baked from one).
    pub format: &'static str,
    pub source: Source,
    /// The watched file it came from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// The recipe JSON it was baked from.
    #[serde(skip)]
    pub recipe: Option<Arc<String>>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Domain {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl LutMeta {
    pub fn of(lut: &Lut, format: &'static str, source: Source) -> Self {
        let (min, max) = lut.input_domain();
        Self {
            id: lut_id(lut),
            size: lut.cube.size(),
            domain: Domain { min, max },
            format,
            source,
            path: None,
            recipe: None,
        }
    }
}

/// FNV-1a over the LUT's float bits, a word at a time: the same LUT read from any format gets
/// the same id.
pub fn lut_id(lut: &Lut) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: f32| {
        h ^= u64::from(v.to_bits());
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    let cube = &lut.cube;
    eat(cube.size() as f32);
    cube.domain_min
        .iter()
        .chain(&cube.domain_max)
        .for_each(|v| eat(*v));
    if let Some(s) = &lut.shaper {
        eat(s.size() as f32);
        s.domain_min
            .iter()
            .chain(&s.domain_max)
            .for_each(|v| eat(*v));
        s.data().iter().flatten().for_each(|v| eat(*v));
    }
    cube.data().iter().flatten().for_each(|v| eat(*v));
    format!("{h:016x}")
}

/// The format a request names: `?format=` first, then a Content-Type that names one; `None`
/// means sniff the body.
pub fn format_hint(
    query: Option<&str>,
    content_type: Option<&str>,
) -> Result<Option<Format>, ApiError> {
    if let Some(name) = query {
        return Format::from_name(name).map(Some).ok_or_else(|| {
            ApiError::unknown_format(format!("unknown format `{name}`; {}", known()))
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

/// One parse or bake at a time: on a small machine a burst of uploads must queue here rather
/// than take the cores from the render loop (newer uploads supersede queued ones anyway).
static PARSING: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(1);

/// Runs `work` (a parse or a bake) on a blocking thread, one at a time.
pub async fn off_loop<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let _permit = PARSING
        .acquire()
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    tokio::task::spawn_blocking(work)
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
}

/// Parses `bytes` as a LUT for the GPU pass.
pub fn parse(
    bytes: &[u8],
    hint: Option<Format>,
    source_name: &str,
) -> Result<(Lut, Format), ApiError> {
    if bytes.is_empty() {
        return Err(ApiError::malformed("the body is empty"));
    }
    let format = match hint {
        Some(f) => f.of_content(bytes),
        None => Format::sniff(bytes).ok_or_else(|| {
            ApiError::unknown_format(format!(
                "could not tell the LUT format from the content; name it with ?format= or Content-Type ({})",
                known()
            ))
        })?,
    };
    let lut = format
        .read(bytes, source_name)
        .map_err(|e| ApiError::from_lut(&e))?;
    Ok((lut, format))
}
