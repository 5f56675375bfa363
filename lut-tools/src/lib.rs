//! Kiln's LUT core: recipes of grade ops and Hable tonemap curves, baked in f64 into 3D LUTs
//! whose input is the talk's 0–2 sRGB-encoded range; every common LUT format; fast CPU apply;
//! and accuracy checks.
//!
//! The layers, each in its own module:
//! - [`recipe`]: the JSON recipe, its ops and curves, validation over the whole domain.
//! - [`bake`]: recipe → [`lut::Lut`].
//! - [`apply`]: sampling a LUT on the CPU.
//! - [`formats`]: one module per file format and one extension registry.
//! - [`check`], [`report`], [`bench`]: accuracy and speed.
//! - [`atomic`]: every file the crate writes is replaced whole, never left half-written.

/// Returns `$fast` (a call into a `#[target_feature]` build of the same code) from the calling
/// function where the CPU has what `$detected` checks for, and evaluates to `$portable`
/// otherwise. Both builds run the same IEEE operations, so results do not depend on the CPU.
macro_rules! fast_path {
    ($detected:expr => $fast:expr; $portable:expr) => {{
        #[cfg(target_arch = "x86_64")]
        if $detected {
            // SAFETY: the fast build enables only the target features `$detected` found.
            #[allow(unsafe_code)]
            return unsafe { $fast };
        }
        $portable
    }};
}

pub mod apply;
pub mod atomic;
pub mod bake;
pub mod bench;
pub mod check;
pub mod color;
pub mod domain;
pub mod error;
pub mod formats;
pub mod image_io;
pub mod lut;
pub mod recipe;
pub mod report;
pub mod stats;
pub(crate) mod xml;

pub use apply::{ApplyOptions, Interpolation, Sampler};
pub use bake::{bake, Baked};
pub use error::{Error, ParseKind, Result};
pub use lut::{Cube, Lut, Shaper};
pub use recipe::Recipe;

/// The repository README's Rust example, compiled and run by `cargo test --doc`.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;
