//! What the engine carries beside a LUT: where it came from, its content hash, and the frame
//! that first showed it.

use std::sync::Arc;

use lut_tools::Lut;
use serde::Serialize;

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

/// The LUT in use and the first frame that showed it.
#[derive(Debug, Clone)]
pub struct Current {
    pub lut: Arc<Lut>,
    pub meta: LutMeta,
    pub frame: u64,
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
