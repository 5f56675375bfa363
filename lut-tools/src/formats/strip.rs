//! Image strips: the lattice laid out as an image of width N·N and height N, one N×N tile per
//! blue slice from left to right, red increasing across a tile and green increasing downwards
//! (the layout of the talk's LUT images, and of Unity's and Unreal's grading strips).
//!
//! EXR strips (half or float) hold values as they are and record the domain in a
//! `kilnDomainMin`/`kilnDomainMax` attribute (default 0–2 when absent). 16-bit PNG strips hold
//! 0–1 codes; the domain goes in a `kiln:domain` text chunk (default 0–2). TIFF strips (the
//! 16-bit files Photoshop saves) are written as 16-bit codes with `kiln:domain MIN MAX` as the
//! image description, and read from 8- or 16-bit codes or 32-bit floats.

use std::io::Cursor;

use exr::prelude::*;

use super::png_io::{
    code16, decode_png, encode_png16, PngPixels, DEFLATE_MAX_EXPANSION, PNG_DOMAIN_KEY,
};
use super::ReadLimits;
use crate::domain::DEFAULT_INPUT_MAX;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, MAX_CUBE_SIZE};

const DOMAIN_MIN_ATTR: &str = "kilnDomainMin";
const DOMAIN_MAX_ATTR: &str = "kilnDomainMax";

/// The lattice size of a `width`×`height` strip, checked against `limits` from the header.
fn strip_size(width: usize, height: usize, limits: &ReadLimits) -> Result<usize, ParseError> {
    if !(2..=MAX_CUBE_SIZE).contains(&height) || width != height * height {
        return Err(ParseError::whole(format!(
            "a LUT strip is N·N × N pixels with N in 2..={MAX_CUBE_SIZE}; this image is {width}×{height}"
        )));
    }
    limits.check_cube_size(height, None)?;
    Ok(height)
}

/// Strip pixel (x, y) holds lattice entry (r, g, b) = (x mod N, y, x div N).
fn strip_to_lattice(n: usize, pixels: &[Rgb]) -> Vec<Rgb> {
    let mut data = vec![[0.0; 3]; n * n * n];
    for (i, px) in pixels.iter().enumerate() {
        let (x, y) = (i % (n * n), i / (n * n));
        let (r, g, b) = (x % n, y, x / n);
        data[r + n * (g + n * b)] = *px;
    }
    data
}

fn lattice_pixel(cube: &Cube, x: usize, y: usize) -> Rgb {
    let n = cube.size();
    cube.at(x % n, y, x / n)
}

fn no_shaper(lut: &Lut, format: &str) -> Result<()> {
    if lut.shaper.is_some() {
        return Err(Error::Unsupported(format!(
            "{format} strips hold no 1D shaper; write .cube, .csp or .clf"
        )));
    }
    Ok(())
}

/// The most bytes per pixel an EXR strip may carry: eight 32-bit channels (RGB or RGBA, and
/// room for a few more that an editor may add).
const EXR_MAX_PIXEL_BYTES: usize = 32;

/// Refuses an EXR whose chunks the file cannot hold: the exr crate allocates each chunk's
/// declared byte count before reading it (a 580-byte file from `cargo fuzz` asked for 1 GiB),
/// so every chunk that the offset table, just after the single-part header at `table`, points
/// to must lie inside `bytes` with its declared size. Also bounds the decoded pixel size.
fn check_exr_chunks(
    bytes: &[u8],
    header: &exr::meta::header::Header,
    table: usize,
) -> Result<(), ParseError> {
    if header.deep {
        return Err(ParseError::whole("a deep EXR is not a LUT strip"));
    }
    let pixel_bytes = header.channels.bytes_per_pixel;
    if pixel_bytes > EXR_MAX_PIXEL_BYTES {
        return Err(ParseError::whole(format!(
            "the EXR's channels take {pixel_bytes} bytes a pixel; a LUT strip takes at most \
             {EXR_MAX_PIXEL_BYTES} (RGB or RGBA, and a few more)"
        )));
    }
    let word = |at: usize, len: usize| bytes.get(at..at.checked_add(len)?);
    let truncated = |what: &str| ParseError::whole(format!("the EXR is truncated: {what}"));
    // A chunk starts with its coordinates: a scan line's y, or a tile's x, y and levels.
    let coordinates = if header.blocks.has_tiles() { 16 } else { 4 };
    for k in 0..header.chunk_count {
        let entry = word(table + 8 * k, 8).ok_or_else(|| truncated("its offset table"))?;
        let offset = u64::from_le_bytes(entry.try_into().expect("8 bytes"));
        let chunk = usize::try_from(offset)
            .ok()
            .and_then(|o| o.checked_add(coordinates))
            .and_then(|at| Some((at, word(at, 4)?)));
        let Some((at, size)) = chunk else {
            return Err(truncated(&format!("chunk {k} starts past the end")));
        };
        let size = i32::from_le_bytes(size.try_into().expect("4 bytes"));
        let fits = usize::try_from(size).is_ok_and(|size| word(at + 4, size).is_some());
        if !fits {
            return Err(truncated(&format!(
                "chunk {k} declares {size} bytes, more than the file holds"
            )));
        }
    }
    Ok(())
}

pub fn read_exr(bytes: &[u8], limits: &ReadLimits) -> Result<Lut, ParseError> {
    let bad = |e: exr::error::Error| ParseError::whole(format!("not a readable EXR: {e}"));
    // Check the size in the header before any pixel is allocated.
    let mut head = Cursor::new(bytes);
    let meta = exr::meta::MetaData::read_from_buffered(&mut head, false).map_err(bad)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| ParseError::whole("the EXR has no layers"))?;
    // One part only: the reader would take the first part with RGB channels, unchecked.
    if meta.headers.len() != 1 {
        return Err(ParseError::whole(format!(
            "a LUT strip is a single-part EXR; this one has {} parts",
            meta.headers.len()
        )));
    }
    let n = strip_size(
        header.layer_size.width(),
        header.layer_size.height(),
        limits,
    )?;
    check_exr_chunks(bytes, header, head.position() as usize)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |resolution, _| {
                (
                    resolution.width(),
                    vec![[0.0f32; 3]; resolution.width() * resolution.height()],
                )
            },
            |(width, pixels): &mut (usize, Vec<Rgb>), position, (r, g, b): (f32, f32, f32)| {
                pixels[position.y() * *width + position.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(bad)?;
    let layer = &image.layer_data;
    let pixels = &layer.channel_data.pixels.1;
    if let Some(i) = pixels.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(ParseError::invalid_whole(format!(
            "pixel ({}, {}) is not finite: {:?}",
            i % (n * n),
            i / (n * n),
            pixels[i]
        )));
    }
    let vec3 = |name: &str| match layer
        .attributes
        .other
        .get(&Text::from(name))
        .or_else(|| image.attributes.other.get(&Text::from(name)))
    {
        Some(AttributeValue::FloatVec3((a, b, c))) => Some([*a, *b, *c]),
        _ => None,
    };
    let lo = vec3(DOMAIN_MIN_ATTR).unwrap_or([0.0; 3]);
    let hi = vec3(DOMAIN_MAX_ATTR).unwrap_or([DEFAULT_INPUT_MAX as f32; 3]);
    let cube = Cube::new(n, lo, hi, strip_to_lattice(n, pixels))
        .map_err(|e| ParseError::invalid_whole(e.to_string()))?;
    Ok(Lut::new(cube))
}

pub fn write_exr(lut: &Lut, half: bool) -> Result<Vec<u8>> {
    no_shaper(lut, "EXR")?;
    let cube = &lut.cube;
    let mut attributes = LayerAttributes::named("lut");
    let (lo, hi) = (cube.domain_min, cube.domain_max);
    attributes.other.insert(
        Text::from(DOMAIN_MIN_ATTR),
        AttributeValue::FloatVec3((lo[0], lo[1], lo[2])),
    );
    attributes.other.insert(
        Text::from(DOMAIN_MAX_ATTR),
        AttributeValue::FloatVec3((hi[0], hi[1], hi[2])),
    );
    if half {
        encode_strip(cube, attributes, f16::from_f32)
    } else {
        encode_strip(cube, attributes, |v| v)
    }
}

/// The strip as an EXR with samples of type `T` (`f32` or `f16`).
fn encode_strip<T: exr::image::IntoSample>(
    cube: &Cube,
    attributes: LayerAttributes,
    sample: impl Fn(f32) -> T + Sync,
) -> Result<Vec<u8>> {
    let n = cube.size();
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let v = lattice_pixel(cube, p.x(), p.y());
        (sample(v[0]), sample(v[1]), sample(v[2]))
    });
    let mut out = Cursor::new(Vec::new());
    Image::from_layer(Layer::new(
        (n * n, n),
        attributes,
        Encoding::FAST_LOSSLESS,
        channels,
    ))
    .write()
    .to_buffered(&mut out)
    .map_err(|e| Error::Unsupported(format!("EXR encoding failed: {e}")))?;
    Ok(out.into_inner())
}

/// Reads a PNG strip. A square PNG is a Hald CLUT (a strip never is): the registry sends those
/// to [`super::hald::read`].
pub fn read_png(bytes: &[u8], limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut size = 0;
    let PngPixels { pixels, domain } = decode_png(bytes, |width, height| {
        size = strip_size(width, height, limits)?;
        Ok(())
    })?;
    let (lo, hi) = parse_domain(domain.as_deref(), "text")?;
    let cube = Cube::new(size, [lo; 3], [hi; 3], strip_to_lattice(size, &pixels))
        .map_err(|e| ParseError::invalid_whole(e.to_string()))?;
    Ok(Lut::new(cube))
}

/// The `min max` after `kiln:domain` (0–2 when there is none). `place` names where it was.
fn parse_domain(text: Option<&str>, place: &str) -> Result<(f32, f32), ParseError> {
    let Some(text) = text else {
        return Ok((0.0, DEFAULT_INPUT_MAX as f32));
    };
    let v: Vec<f32> = text
        .split_ascii_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    match v[..] {
        [lo, hi] if lo.is_finite() && hi.is_finite() => Ok((lo, hi)),
        _ => Err(ParseError::whole(format!(
            "the {PNG_DOMAIN_KEY} {place} `{text}` is not `min max`"
        ))),
    }
}

/// Reads an RGB or RGBA TIFF strip of 8- or 16-bit codes (0–1) or 32-bit floats (as they are).
/// The header's size is checked, and the decoder limited to what that size needs, before any
/// pixel is read.
pub fn read_tiff(bytes: &[u8], limits: &ReadLimits) -> Result<Lut, ParseError> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let bad = |e: tiff::TiffError| ParseError::whole(format!("not a readable TIFF: {e}"));
    let mut decoder = Decoder::new(Cursor::new(bytes)).map_err(bad)?;
    let (width, height) = decoder.dimensions().map_err(bad)?;
    let (width, height) = (width as usize, height as usize);
    let n = strip_size(width, height, limits)?;
    let (channels, bits) = match decoder.colortype().map_err(bad)? {
        tiff::ColorType::RGB(bits) => (3, bits),
        tiff::ColorType::RGBA(bits) => (4, bits),
        other => {
            return Err(ParseError::whole(format!(
                "a LUT image must be RGB or RGBA; this TIFF is {other:?}"
            )))
        }
    };
    // The most bytes one byte of each compression can decode to, so that a file too short for
    // the pixels its header declares is refused before they are allocated: none; PackBits
    // (2 bytes to 128); LZW (9-bit codes of up to 4096 bytes); Deflate, as for PNG.
    let compression = decoder
        .find_tag_unsigned::<u16>(tiff::tags::Tag::Compression)
        .map_err(bad)?
        .unwrap_or(1);
    let expansion = match compression {
        1 => 1,
        32773 => 64,
        5 => 3641,
        8 | 32946 => DEFLATE_MAX_EXPANSION,
        other => {
            return Err(ParseError::whole(format!(
            "TIFF compression {other} is not one a LUT strip uses (none, LZW, Deflate or PackBits)"
        )))
        }
    };
    let raw = (width * height * channels).saturating_mul(usize::from(bits).div_ceil(8));
    if raw / expansion > bytes.len() {
        return Err(ParseError::whole(format!(
            "the header declares {width}×{height} pixels ({raw} bytes), more than a {}-byte TIFF \
             can hold",
            bytes.len()
        )));
    }
    let mut limits = Limits::default();
    limits.decoding_buffer_size = width * height * channels * 4;
    let mut decoder = decoder.with_limits(limits);
    let description = decoder
        .get_tag_ascii_string(tiff::tags::Tag::ImageDescription)
        .ok();
    let domain = description
        .as_deref()
        .and_then(|d| d.strip_prefix(PNG_DOMAIN_KEY));
    let samples: Vec<f32> = match decoder.read_image().map_err(bad)? {
        DecodingResult::U8(v) => v.iter().map(|&c| f32::from(c) / 255.0).collect(),
        DecodingResult::U16(v) => v.iter().map(|&c| f32::from(c) / 65535.0).collect(),
        DecodingResult::F32(v) => v,
        _ => {
            return Err(ParseError::whole(
                "a LUT TIFF holds 8- or 16-bit integers or 32-bit floats",
            ))
        }
    };
    if samples.len() != width * height * channels {
        return Err(ParseError::whole(format!(
            "the TIFF decoded to {} samples, not the {width}×{height}×{channels} its header declares",
            samples.len()
        )));
    }
    let pixels: Vec<Rgb> = samples
        .chunks_exact(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    if let Some(i) = pixels.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(ParseError::invalid_whole(format!(
            "pixel ({}, {}) is not finite: {:?}",
            i % width,
            i / width,
            pixels[i]
        )));
    }
    let (lo, hi) = parse_domain(domain, "image description")?;
    let cube = Cube::new(n, [lo; 3], [hi; 3], strip_to_lattice(n, &pixels))
        .map_err(|e| ParseError::invalid_whole(e.to_string()))?;
    Ok(Lut::new(cube))
}

/// A 16-bit strip's one domain and its codes in scanline order (PNG and TIFF strips).
fn strip_codes16(lut: &Lut, format: &str) -> Result<((f32, f32), Vec<u16>)> {
    no_shaper(lut, format)?;
    let cube = &lut.cube;
    let domain = cube.uniform_domain().ok_or_else(|| {
        Error::Unsupported(format!("{format} strips hold one domain for all channels"))
    })?;
    let n = cube.size();
    let mut codes = Vec::with_capacity(n * n * n * 3);
    for y in 0..n {
        for x in 0..n * n {
            codes.extend(lattice_pixel(cube, x, y).map(code16));
        }
    }
    Ok((domain, codes))
}

/// Writes 16-bit codes (0–1, clamped) as an RGB TIFF strip, the domain in its description.
pub fn write_tiff(lut: &Lut) -> Result<Vec<u8>> {
    let ((lo, hi), codes) = strip_codes16(lut, "TIFF")?;
    let n = lut.cube.size();
    let failed = |e: tiff::TiffError| Error::Unsupported(format!("TIFF encoding failed: {e}"));
    let mut out = Cursor::new(Vec::new());
    let mut encoder = tiff::encoder::TiffEncoder::new(&mut out).map_err(failed)?;
    let mut image = encoder
        .new_image::<tiff::encoder::colortype::RGB16>((n * n) as u32, n as u32)
        .map_err(failed)?;
    image
        .encoder()
        .write_tag(
            tiff::tags::Tag::ImageDescription,
            format!("{PNG_DOMAIN_KEY} {lo} {hi}").as_str(),
        )
        .map_err(failed)?;
    image.write_data(&codes).map_err(failed)?;
    Ok(out.into_inner())
}

/// Writes 16-bit codes of `values` (0–1, clamped) as a strip.
pub fn write_png(lut: &Lut) -> Result<Vec<u8>> {
    let ((lo, hi), codes) = strip_codes16(lut, "PNG")?;
    let n = lut.cube.size();
    let data: Vec<u8> = codes.iter().flat_map(|c| c.to_be_bytes()).collect();
    encode_png16(&data, (n * n) as u32, n as u32, Some(format!("{lo} {hi}")))
}
