//! Reading and writing the images `lut apply` works on: float EXR (RGB or RGBA, half or float)
//! and PNG (8- or 16-bit). Alpha passes through untouched.

use std::io::Cursor;
use std::path::Path;

use exr::prelude::*;

use crate::error::{Error, Result};
use crate::lut::Rgb;

/// The most pixels an input image may declare (8K × 8K); checked before allocating.
pub const MAX_PIXELS: usize = 1 << 26;

#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Rgb>,
    pub alpha: Option<Vec<f32>>,
}

fn check_size(path: &Path, width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 || width.saturating_mul(height) > MAX_PIXELS {
        return Err(Error::malformed(
            path.display().to_string(),
            format!("image size {width}×{height} is empty or over the {MAX_PIXELS}-pixel limit"),
        ));
    }
    Ok(())
}

fn parse_error(path: &Path, message: String) -> Error {
    Error::malformed(path.display().to_string(), message)
}

type Planes = (usize, Vec<Rgb>, Vec<f32>);

pub fn read_image(path: &Path) -> Result<RgbImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "exr" => read_exr(path, &bytes),
        "png" => read_png(path, &bytes),
        _ => Err(Error::Usage(format!(
            "{}: images must be .exr or .png",
            path.display()
        ))),
    }
}

fn read_exr(path: &Path, bytes: &[u8]) -> Result<RgbImage> {
    let bad = |e: exr::error::Error| parse_error(path, format!("not a readable EXR: {e}"));
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(bad)?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| parse_error(path, "no layers".into()))?;
    // The reader may take any part, so every part's size is checked before pixels are read.
    for part in &meta.headers {
        check_size(path, part.layer_size.width(), part.layer_size.height())?;
    }
    let has_alpha = header.channels.list.iter().any(|c| c.name.eq("A"));
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| {
                let n = resolution.width() * resolution.height();
                (resolution.width(), vec![[0.0f32; 3]; n], vec![1.0f32; n])
            },
            |(width, rgb, alpha): &mut Planes, p, (r, g, b, a): (f32, f32, f32, f32)| {
                let i = p.y() * *width + p.x();
                rgb[i] = [r, g, b];
                alpha[i] = a;
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(bad)?;
    let size = image.layer_data.size;
    let (_, pixels, alpha) = image.layer_data.channel_data.pixels;
    Ok(RgbImage {
        width: size.width(),
        height: size.height(),
        pixels,
        alpha: has_alpha.then_some(alpha),
    })
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<RgbImage> {
    let bad = |e: png::DecodingError| parse_error(path, format!("not a readable PNG: {e}"));
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(bad)?;
    let (width, height) = (reader.info().width as usize, reader.info().height as usize);
    check_size(path, width, height)?;
    let mut buffer = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buffer).map_err(bad)?;
    let channels = frame.color_type.samples();
    let wide = frame.bit_depth == png::BitDepth::Sixteen;
    let sample = |i: usize| -> f32 {
        if wide {
            f32::from(u16::from_be_bytes([buffer[2 * i], buffer[2 * i + 1]])) / 65535.0
        } else {
            f32::from(buffer[i]) / 255.0
        }
    };
    let n = width * height;
    let mut pixels = Vec::with_capacity(n);
    let mut alpha = (channels == 4 || channels == 2).then(|| Vec::with_capacity(n));
    for p in 0..n {
        let base = p * channels;
        let rgb = if channels >= 3 {
            [sample(base), sample(base + 1), sample(base + 2)]
        } else {
            [sample(base); 3]
        };
        pixels.push(rgb);
        if let Some(a) = alpha.as_mut() {
            a.push(sample(base + channels - 1));
        }
    }
    Ok(RgbImage {
        width,
        height,
        pixels,
        alpha,
    })
}

pub fn write_image(path: &Path, image: &RgbImage) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let bytes = match ext.as_str() {
        "exr" => encode_exr(image)?,
        "png" => encode_png(image)?,
        _ => {
            return Err(Error::Usage(format!(
                "{}: images must be .exr or .png",
                path.display()
            )))
        }
    };
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Float RGB(A) EXR, ZIP-compressed.
pub fn encode_exr(image: &RgbImage) -> Result<Vec<u8>> {
    let failed = |e: exr::error::Error| Error::Unsupported(format!("EXR encoding failed: {e}"));
    let mut out = Cursor::new(Vec::new());
    let w = image.width;
    let size = (image.width, image.height);
    match &image.alpha {
        Some(alpha) => {
            let channels = SpecificChannels::rgba(|p: Vec2<usize>| {
                let i = p.y() * w + p.x();
                let v = image.pixels[i];
                (v[0], v[1], v[2], alpha[i])
            });
            Image::from_channels(size, channels)
                .write()
                .to_buffered(&mut out)
                .map_err(failed)?;
        }
        None => {
            let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
                let v = image.pixels[p.y() * w + p.x()];
                (v[0], v[1], v[2])
            });
            Image::from_channels(size, channels)
                .write()
                .to_buffered(&mut out)
                .map_err(failed)?;
        }
    }
    Ok(out.into_inner())
}

/// 16-bit RGB PNG of values clamped to 0–1 (alpha is dropped).
pub fn encode_png(image: &RgbImage) -> Result<Vec<u8>> {
    let mut data = Vec::with_capacity(image.pixels.len() * 6);
    for px in &image.pixels {
        for c in px {
            let code = if *c > 0.0 {
                (c.min(1.0) * 65535.0).round() as u16
            } else {
                0
            };
            data.extend_from_slice(&code.to_be_bytes());
        }
    }
    crate::formats::strip::encode_png16(&data, image.width as u32, image.height as u32, None)
}
