//! LUT file formats: one module per format, and this registry that maps names, extensions and
//! content sniffing to them.

pub mod clf;
pub mod csp;
pub mod cube;
pub mod discreet;
pub mod hald;
pub mod houdini;
pub mod look;
pub mod pandora;
pub(crate) mod png_io;
pub mod spi1d;
pub mod spi3d;
pub mod strip;
pub(crate) mod text;
pub mod threedl;
pub mod truelight;
pub mod vf;

use std::path::Path;

pub use threedl::ThreeDlDepth;

use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, MAX_CUBE_SIZE};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    Cube,
    Itx,
    Spi3d,
    Spi1d,
    ThreeDl,
    Houdini,
    Discreet,
    Truelight,
    NukeVf,
    Pandora,
    Look,
    Csp,
    Clf,
    Exr,
    Png,
    Tiff,
    Hald,
}

#[derive(Debug, Clone, Copy, Default)]
pub struct WriteOptions {
    /// EXR strips as half floats instead of f32.
    pub exr_half: bool,
    pub threedl_depth: ThreeDlDepth,
}

/// Bounds a reader enforces from a file's header, before it decodes pixels or allocates the
/// lattice. They matter most for image strips and Hald CLUTs, whose files are far smaller than
/// their lattices (a 98 KB Hald PNG declares a 256³ LUT, over 200 MB decoded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// The largest lattice size N (an N³ cube) to accept. The default, [`MAX_CUBE_SIZE`], adds
    /// nothing to what every reader refuses anyway.
    pub max_cube_size: usize,
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            max_cube_size: MAX_CUBE_SIZE,
        }
    }
}

impl ReadLimits {
    /// Refuses a lattice size outside `2..=MAX_CUBE_SIZE` (named `what`, as the file names it)
    /// or over the limit, at `line` of a text format.
    pub(crate) fn check_lattice(
        &self,
        what: &str,
        size: usize,
        line: usize,
    ) -> Result<(), ParseError> {
        if !(2..=crate::lut::MAX_CUBE_SIZE).contains(&size) {
            return Err(ParseError::invalid_at(
                line,
                format!("{what} {size} is outside 2..={}", crate::lut::MAX_CUBE_SIZE),
            ));
        }
        self.check_cube_size(size, Some(line))
    }

    /// Refuses a declared lattice size over the limit, at `line` for a text format. The message
    /// names the field, not a CLI flag or a server setting: it reaches HTTP bodies.
    pub(crate) fn check_cube_size(
        &self,
        size: usize,
        line: Option<usize>,
    ) -> Result<(), ParseError> {
        if size <= self.max_cube_size {
            return Ok(());
        }
        let message = format!(
            "lattice size {size} is over the limit of {}",
            self.max_cube_size
        );
        Err(match line {
            Some(line) => ParseError::invalid_at(line, message),
            None => ParseError::invalid_whole(message),
        })
    }
}

impl Format {
    pub const ALL: [Format; 17] = [
        Format::Cube,
        Format::Itx,
        Format::Spi3d,
        Format::Spi1d,
        Format::ThreeDl,
        Format::Houdini,
        Format::Discreet,
        Format::Truelight,
        Format::NukeVf,
        Format::Pandora,
        Format::Look,
        Format::Csp,
        Format::Clf,
        Format::Exr,
        Format::Png,
        Format::Tiff,
        Format::Hald,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Format::Cube => "cube",
            Format::Itx => "itx",
            Format::Spi3d => "spi3d",
            Format::Spi1d => "spi1d",
            Format::ThreeDl => "3dl",
            Format::Houdini => "houdini",
            Format::Discreet => "discreet",
            Format::Truelight => "truelight",
            Format::NukeVf => "vf",
            Format::Pandora => "pandora",
            Format::Look => "look",
            Format::Csp => "csp",
            Format::Clf => "clf",
            Format::Exr => "exr",
            Format::Png => "png",
            Format::Tiff => "tiff",
            Format::Hald => "hald",
        }
    }

    /// The file name ending that picks the format.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Hald => "hald.png",
            Format::Houdini | Format::Discreet => "lut",
            Format::Truelight => "cub",
            Format::Pandora => "mga",
            Format::Tiff => "tif",
            other => other.name(),
        }
    }

    /// What the format can hold, for error messages and `lut info`.
    pub fn description(self) -> &'static str {
        match self {
            Format::Cube => "Iridas/Resolve .cube: any domain, optional 1D shaper",
            Format::Itx => "Iridas .itx: 0–1 domain only, no shaper",
            Format::Spi3d => "Imageworks .spi3d: 0–1 domain only",
            Format::Houdini => "Houdini .lut: 3D, or 3D+1D with one pre-curve",
            Format::Discreet => {
                "Discreet/Autodesk 1D .lut (Flame, Smoke): read only, 1D, integer or half codes"
            }
            Format::Truelight => "Truelight .cub: 0–1 domain, optional input LUT",
            Format::NukeVf => "Nuke .vf vector field: a domain from 0, no shaper",
            Format::Pandora => "Pandora .mga/.m3d: 0–1 domain and values, integer codes",
            Format::Look => "Iridas/SpeedGrade .look: 0–1 domain, hex floats, no shaper",
            Format::Spi1d => "Imageworks .spi1d: 1D LUTs only (one curve, or one per channel)",
            Format::ThreeDl => "Lustre/Flame .3dl: 0–1 domain only, integer or float",
            Format::Csp => "Cinespace .csp: any domain through its pre-LUT, optional shaper",
            Format::Clf => "ACES CLF: Range + optional LUT1D + LUT3D",
            Format::Exr => "EXR image strip (half or float), domain in a header attribute",
            Format::Png => "16-bit PNG image strip, 0–1 values",
            Format::Tiff => "TIFF image strip: written 16-bit, 0–1 values; read 8/16-bit or float",
            Format::Hald => "Hald CLUT (square PNG, cube size L²): 0–1 domain only",
        }
    }

    pub fn from_name(name: &str) -> Option<Format> {
        let name = name.trim_start_matches('.').to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .or(match name.as_str() {
                // Autodesk's CTF is a superset of CLF, with the same elements for these ops.
                "xml" | "ctf" => Some(Format::Clf),
                "lut" => Some(Format::Houdini),
                "cub" => Some(Format::Truelight),
                "mga" | "m3d" => Some(Format::Pandora),
                "tif" => Some(Format::Tiff),
                _ => None,
            })
    }

    pub fn from_path(path: &Path) -> Result<Format> {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        if name.ends_with(".hald.png") {
            return Ok(Format::Hald);
        }
        // By extension only: `from_name` also takes names that are not extensions (`lut`,
        // `cub`, `mga`), so the two alias tables differ.
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| f.extension() == ext)
            .or(match ext.as_str() {
                "xml" | "ctf" => Some(Format::Clf),
                "m3d" => Some(Format::Pandora),
                "tiff" => Some(Format::Tiff),
                _ => None,
            })
            .ok_or_else(|| {
                let known: Vec<_> = Format::ALL
                    .iter()
                    .map(|f| format!(".{}", f.extension()))
                    .chain([".ctf", ".m3d", ".tiff"].map(String::from))
                    .collect();
                Error::Usage(format!(
                    "{}: unknown LUT extension `.{ext}`; known: {}",
                    path.display(),
                    known.join(", ")
                ))
            })
    }

    /// The identity lattice over [0, `max`]³ as this format should carry it to be graded in
    /// another tool (the talk's workflow): the integer image strips (PNG, TIFF, Hald) hold 0–1,
    /// so they store each coordinate as a fraction of the domain; every other format stores
    /// the coordinate itself.
    pub fn grading_identity(self, size: usize, max: f32) -> Result<Lut> {
        let cube = Cube::identity(size, [0.0; 3], [max; 3])?;
        if !matches!(self, Format::Png | Format::Tiff | Format::Hald) {
            return Ok(Lut::new(cube));
        }
        let data = cube.data().iter().map(|v| v.map(|c| c / max)).collect();
        Ok(Lut::new(Cube::new(size, [0.0; 3], [max; 3], data)?))
    }

    /// The format of `bytes` that were named as this one: a square PNG is a Hald CLUT whatever
    /// its name, and a `.lut` that does not start with `Version` is a Discreet 1D LUT.
    pub fn of_content(self, bytes: &[u8]) -> Format {
        match self {
            Format::Png if hald::is_square_png(bytes) => Format::Hald,
            Format::Houdini if std::str::from_utf8(bytes).is_ok_and(discreet::looks_like) => {
                Format::Discreet
            }
            other => other,
        }
    }

    /// Guesses the format from the first bytes.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            return Some(Format::Exr);
        }
        if hald::is_square_png(bytes) {
            return Some(Format::Hald);
        }
        if bytes.starts_with(b"\x89PNG") {
            return Some(Format::Png);
        }
        if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
            return Some(Format::Tiff);
        }
        // The first 4 KB, up to the first byte that is not UTF-8 (the cut may split a character).
        let head = &bytes[..bytes.len().min(4096)];
        let head = std::str::from_utf8(head)
            .or_else(|e| std::str::from_utf8(&head[..e.valid_up_to()]))
            .unwrap_or("")
            .trim_start();
        if head.starts_with("# Truelight Cube") {
            Some(Format::Truelight)
        } else if head.to_ascii_lowercase().starts_with("#inventor") {
            Some(Format::NukeVf)
        } else if head.to_ascii_lowercase().starts_with("channel 3d") {
            Some(Format::Pandora)
        } else if head.starts_with("SPILUT") {
            Some(Format::Spi3d)
        } else if head.starts_with("Version") && head.contains("Components") {
            Some(Format::Spi1d)
        } else if head.starts_with("Version") && head.contains("LUT:") {
            Some(Format::Houdini)
        } else if text::starts_with_ignore_case(head, "lut:") {
            Some(Format::Discreet)
        } else if head.starts_with("CSPLUTV100") {
            Some(Format::Csp)
        } else if head.starts_with("<look") || (head.starts_with("<?xml") && head.contains("<look"))
        {
            Some(Format::Look)
        } else if head.starts_with("<?xml") || head.starts_with("<ProcessList") {
            Some(Format::Clf)
        } else if head.contains("LUT_3D_SIZE") || head.contains("LUT_1D_SIZE") {
            Some(Format::Cube)
        } else if head
            .lines()
            .find(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .is_some_and(|l| l.split_ascii_whitespace().all(|t| t.parse::<f32>().is_ok()))
        {
            Some(Format::ThreeDl)
        } else {
            None
        }
    }

    /// Parses `bytes`; errors name `source` and, for text formats, the line.
    pub fn read(self, bytes: &[u8], source: &str) -> Result<Lut> {
        self.read_limited(bytes, source, &ReadLimits::default())
    }

    /// [`Format::read`] within `limits`: a lattice size over `limits.max_cube_size` is refused
    /// as [`ParseKind::Invalid`](crate::ParseKind::Invalid) from the header (its line, for
    /// text formats), before pixels are decoded or the lattice is allocated.
    pub fn read_limited(self, bytes: &[u8], source: &str, limits: &ReadLimits) -> Result<Lut> {
        // Text formats: UTF-8, with the byte-order mark some Windows tools write removed.
        let text = || {
            let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
            std::str::from_utf8(bytes).map_err(|e| {
                Error::malformed(
                    source,
                    format!("not UTF-8 text ({e}); is this a {} file?", self.name()),
                )
            })
        };
        let result = match self {
            Format::Cube | Format::Itx => cube::read(text()?, limits),
            Format::Spi3d => spi3d::read(text()?, limits),
            Format::Spi1d => spi1d::read(text()?),
            // `.lut` is Houdini's extension and Discreet's: the content tells them apart.
            Format::Houdini | Format::Discreet => {
                let text = text()?;
                if discreet::looks_like(text) {
                    discreet::read(text, source)
                } else {
                    houdini::read(text, limits)
                }
            }
            Format::Truelight => truelight::read(text()?, limits),
            Format::NukeVf => vf::read(text()?, limits),
            Format::Pandora => pandora::read(text()?, limits),
            Format::Look => look::read(text()?, limits),
            Format::ThreeDl => threedl::read(text()?, limits),
            Format::Csp => csp::read(text()?, limits),
            Format::Clf => clf::read(text()?, limits),
            Format::Exr => strip::read_exr(bytes, limits),
            Format::Png if hald::is_square_png(bytes) => hald::read(bytes, limits),
            Format::Png => strip::read_png(bytes, limits),
            Format::Tiff => strip::read_tiff(bytes, limits),
            Format::Hald => hald::read(bytes, limits),
        };
        // The readers refuse a size from the header; this also covers the 2³ cube a 1D-only
        // file becomes, for a limit below 2.
        result
            .and_then(|lut| limits.check_cube_size(lut.cube.size(), None).map(|()| lut))
            .map_err(|e| e.in_source(source))
    }

    pub fn write(self, lut: &Lut, options: WriteOptions) -> Result<Vec<u8>> {
        Ok(match self {
            Format::Cube => cube::write(lut)?.into_bytes(),
            Format::Itx => cube::write_itx(lut)?.into_bytes(),
            Format::Spi3d => spi3d::write(lut)?.into_bytes(),
            Format::Spi1d => spi1d::write(lut)?.into_bytes(),
            Format::Houdini => houdini::write(lut)?.into_bytes(),
            Format::Discreet => {
                return Err(Error::Unsupported(
                    "Kiln reads Discreet 1D .lut files but does not write them (nor does OpenColorIO); write Houdini .lut, .spi1d or .cube instead".into(),
                ))
            }
            Format::Truelight => truelight::write(lut)?.into_bytes(),
            Format::NukeVf => vf::write(lut)?.into_bytes(),
            Format::Pandora => pandora::write(lut)?.into_bytes(),
            Format::Look => look::write(lut)?.into_bytes(),
            Format::ThreeDl => threedl::write(lut, options.threedl_depth)?.into_bytes(),
            Format::Csp => csp::write(lut)?.into_bytes(),
            Format::Clf => clf::write(lut)?.into_bytes(),
            Format::Exr => strip::write_exr(lut, options.exr_half)?,
            Format::Png => strip::write_png(lut)?,
            Format::Tiff => strip::write_tiff(lut)?,
            Format::Hald => hald::write(lut)?,
        })
    }
}

/// Refuses LUTs that a 0–1-only format cannot hold, naming the formats that can.
fn require_unit_domain(lut: &Lut, format: &str) -> Result<()> {
    if lut.shaper.is_some() {
        return Err(Error::Unsupported(format!(
            "{format} holds no 1D shaper; write .cube, .csp or .clf instead"
        )));
    }
    if lut.cube.domain_min != [0.0; 3] || lut.cube.domain_max != [1.0; 3] {
        return Err(Error::Unsupported(format!(
            "{format} holds only a 0–1 input domain; this LUT's is {:?}–{:?}: write .cube, .csp, .clf or .exr instead (or bake with domain.max 1)",
            lut.cube.domain_min, lut.cube.domain_max
        )));
    }
    Ok(())
}

/// The format of a file's `bytes`: the one its name ends with, as the content refines it
/// ([`Format::of_content`]), or for a name with no known ending, the one the content shows.
pub fn format_of(path: &Path, bytes: &[u8]) -> Result<Format> {
    match Format::from_path(path) {
        Ok(format) => Ok(format.of_content(bytes)),
        Err(unknown) => Format::sniff(bytes).ok_or(unknown),
    }
}

pub fn read_file(path: &Path) -> Result<Lut> {
    read_file_limited(path, &ReadLimits::default())
}

/// [`read_file`] within `limits` (see [`Format::read_limited`]).
pub fn read_file_limited(path: &Path, limits: &ReadLimits) -> Result<Lut> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    format_of(path, &bytes)?.read_limited(&bytes, &path.display().to_string(), limits)
}

pub fn write_file(lut: &Lut, path: &Path, options: WriteOptions) -> Result<()> {
    let bytes = Format::from_path(path)?.write(lut, options)?;
    crate::atomic::write(path, &bytes)
}
