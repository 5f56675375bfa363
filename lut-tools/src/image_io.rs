//! Reading and writing the images `lut apply` works on: float EXR (RGB or RGBA, half or float),
//! PNG (8- or 16-bit), TIFF (8- or 16-bit integers or 32-bit floats, grey or RGB, with or
//! without alpha) and JPEG. Alpha passes through untouched where the output format has it.

use std::io::Cursor;
use std::path::Path;

use exr::prelude::*;

use crate::error::{Error, Result};
use crate::formats::png_io::code16;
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
        "tif" | "tiff" => read_with_image(path, &bytes, image::ImageFormat::Tiff),
        "jpg" | "jpeg" => read_with_image(path, &bytes, image::ImageFormat::Jpeg),
        _ => Err(unknown_extension(path)),
    }
}

fn unknown_extension(path: &Path) -> Error {
    Error::Usage(format!(
        "{}: images must be .exr, .png, .tif/.tiff or .jpg/.jpeg",
        path.display()
    ))
}

/// TIFF and JPEG through the `image` crate. The declared size is checked before any pixel is
/// decoded, and the decoder's allocations are capped at what the largest allowed image needs.
fn read_with_image(path: &Path, bytes: &[u8], format: image::ImageFormat) -> Result<RgbImage> {
    use image::ImageDecoder;
    let name = format!("{format:?}").to_ascii_uppercase();
    let bad = |e: image::ImageError| parse_error(path, format!("not a readable {name}: {e}"));
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 16);
    limits.max_image_height = Some(1 << 16);
    // Four 32-bit channels of the largest image allowed, and room for the decoder's own rows.
    limits.max_alloc = Some((MAX_PIXELS as u64) * 16 + (64 << 20));
    reader.limits(limits.clone());
    let mut decoder = reader.into_decoder().map_err(bad)?;
    let (width, height) = decoder.dimensions();
    check_size(path, width as usize, height as usize)?;
    decoder.set_limits(limits).map_err(bad)?;
    let has_alpha = decoder.color_type().has_alpha();
    let image = image::DynamicImage::from_decoder(decoder).map_err(bad)?;
    let (width, height) = (width as usize, height as usize);
    if has_alpha {
        let rgba = image.into_rgba32f();
        let pixels = rgba.pixels().map(|p| [p[0], p[1], p[2]]).collect();
        let alpha = rgba.pixels().map(|p| p[3]).collect();
        Ok(RgbImage {
            width,
            height,
            pixels,
            alpha: Some(alpha),
        })
    } else {
        let pixels = image.into_rgb32f().pixels().map(|p| p.0).collect();
        Ok(RgbImage {
            width,
            height,
            pixels,
            alpha: None,
        })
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
        "tif" | "tiff" => encode_tiff(image)?,
        "jpg" | "jpeg" => encode_jpeg(image)?,
        _ => return Err(unknown_extension(path)),
    };
    crate::atomic::write(path, &bytes)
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

/// A 0–1 value as an 8-bit code (NaN and below 0 to 0).
fn code8(v: f32) -> u8 {
    if v > 0.0 {
        (v.min(1.0) * 255.0).round() as u8
    } else {
        0
    }
}

/// 16-bit RGB or RGBA TIFF of values clamped to 0–1, the depth that Photoshop, Nuke and
/// Resolve read and write for graded stills (floats beyond 0–1 belong in EXR).
pub fn encode_tiff(image: &RgbImage) -> Result<Vec<u8>> {
    let (w, h) = (image.width as u32, image.height as u32);
    let failed = |e: image::ImageError| Error::Unsupported(format!("TIFF encoding failed: {e}"));
    let mismatch = || Error::Unsupported(format!("{w}×{h} image with a different pixel count"));
    let dynamic = match &image.alpha {
        Some(alpha) => {
            let data = image
                .pixels
                .iter()
                .zip(alpha)
                .flat_map(|(p, a)| [p[0], p[1], p[2], *a].map(code16))
                .collect();
            image::DynamicImage::ImageRgba16(
                image::ImageBuffer::from_raw(w, h, data).ok_or_else(mismatch)?,
            )
        }
        None => {
            let data = image.pixels.iter().flat_map(|p| p.map(code16)).collect();
            image::DynamicImage::ImageRgb16(
                image::ImageBuffer::from_raw(w, h, data).ok_or_else(mismatch)?,
            )
        }
    };
    let mut out = Cursor::new(Vec::new());
    dynamic
        .write_to(&mut out, image::ImageFormat::Tiff)
        .map_err(failed)?;
    Ok(out.into_inner())
}

/// 8-bit RGB JPEG at quality 95 of values clamped to 0–1 (alpha is dropped): for previews.
pub fn encode_jpeg(image: &RgbImage) -> Result<Vec<u8>> {
    let failed = |e: image::ImageError| Error::Unsupported(format!("JPEG encoding failed: {e}"));
    let data: Vec<u8> = image.pixels.iter().flat_map(|p| p.map(code8)).collect();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
        .encode(
            &data,
            image.width as u32,
            image.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(failed)?;
    Ok(out)
}

/// 16-bit RGB PNG of values clamped to 0–1 (alpha is dropped).
pub fn encode_png(image: &RgbImage) -> Result<Vec<u8>> {
    let mut data = Vec::with_capacity(image.pixels.len() * 6);
    for px in &image.pixels {
        for c in px {
            data.extend_from_slice(&code16(*c).to_be_bytes());
        }
    }
    crate::formats::png_io::encode_png16(&data, image.width as u32, image.height as u32, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiff_path() -> &'static Path {
        Path::new("still.tif")
    }

    fn ramp(width: usize, height: usize) -> Vec<Rgb> {
        (0..width * height)
            .map(|i| {
                let t = i as f32 / (width * height - 1) as f32;
                [t, 1.0 - t, (t * 7.0).fract()]
            })
            .collect()
    }

    #[test]
    fn tiff_keeps_sixteen_bit_codes_and_alpha() {
        let (width, height) = (7, 5);
        let image = RgbImage {
            width,
            height,
            pixels: ramp(width, height),
            alpha: Some((0..width * height).map(|i| i as f32 / 40.0).collect()),
        };
        let back = read_with_image(
            tiff_path(),
            &encode_tiff(&image).expect("encode"),
            image::ImageFormat::Tiff,
        )
        .expect("decode");
        assert_eq!((back.width, back.height), (width, height));
        let code = |v: f32| f32::from(code16(v)) / 65535.0;
        for (a, b) in back.pixels.iter().zip(&image.pixels) {
            assert_eq!(*a, b.map(code));
        }
        let alpha = back.alpha.expect("alpha kept");
        for (a, b) in alpha.iter().zip(image.alpha.as_ref().expect("alpha")) {
            assert_eq!(*a, code(*b));
        }
    }

    /// Float TIFFs (as Nuke and Resolve write them) keep every bit, out-of-range values
    /// included.
    #[test]
    fn float_tiff_reads_every_bit() {
        let values = [-0.5f32, 0.0, 0.1, 1.0, 3.75, 1e-7];
        let data: Vec<f32> = (0..4 * 3)
            .map(|i| values[i % values.len()] * (1.0 + i as f32))
            .collect();
        let buffer =
            image::ImageBuffer::<image::Rgb<f32>, _>::from_raw(4, 1, data.clone()).expect("buffer");
        let mut bytes = Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb32F(buffer)
            .write_to(&mut bytes, image::ImageFormat::Tiff)
            .expect("write");
        let back =
            read_with_image(tiff_path(), bytes.get_ref(), image::ImageFormat::Tiff).expect("read");
        assert_eq!(back.pixels.as_flattened(), &data[..]);
        assert!(back.alpha.is_none());
    }

    #[test]
    fn jpeg_comes_back_close() {
        let image = RgbImage {
            width: 16,
            height: 16,
            pixels: vec![[0.25, 0.5, 0.75]; 256],
            alpha: None,
        };
        let back = read_with_image(
            Path::new("a.jpg"),
            &encode_jpeg(&image).expect("encode"),
            image::ImageFormat::Jpeg,
        )
        .expect("decode");
        for p in &back.pixels {
            for c in 0..3 {
                assert!((p[c] - image.pixels[0][c]).abs() < 3.0 / 255.0, "{p:?}");
            }
        }
    }

    /// Rewrites the first IFD's width and height (tags 256 and 257) of a little-endian TIFF.
    fn with_declared_size(mut bytes: Vec<u8>, size: u32) -> Vec<u8> {
        assert_eq!(&bytes[..2], b"II");
        let ifd = u32::from_le_bytes(bytes[4..8].try_into().expect("offset")) as usize;
        let count = u16::from_le_bytes([bytes[ifd], bytes[ifd + 1]]) as usize;
        for e in 0..count {
            let at = ifd + 2 + 12 * e;
            let tag = u16::from_le_bytes([bytes[at], bytes[at + 1]]);
            if tag == 256 || tag == 257 {
                bytes[at + 2..at + 4].copy_from_slice(&4u16.to_le_bytes()); // LONG
                bytes[at + 4..at + 8].copy_from_slice(&1u32.to_le_bytes());
                bytes[at + 8..at + 12].copy_from_slice(&size.to_le_bytes());
            }
        }
        bytes
    }

    #[test]
    fn bad_tiffs_are_errors_not_panics_or_huge_allocations() {
        let image = RgbImage {
            width: 3,
            height: 2,
            pixels: ramp(3, 2),
            alpha: None,
        };
        let good = encode_tiff(&image).expect("encode");
        let read = |bytes: &[u8]| read_with_image(tiff_path(), bytes, image::ImageFormat::Tiff);
        // A lying header: 100 000² pixels declared, a few bytes present.
        let huge = read(&with_declared_size(good.clone(), 100_000)).expect_err("huge");
        // (The TIFF decoder finds the strips too short for the size before anything is
        // allocated; `check_size` stands behind it for consistent headers.)
        assert!(
            matches!(huge, Error::Parse { .. }) && huge.to_string().contains("still.tif"),
            "{huge}"
        );
        for cut in [0, 4, 8, 20, good.len() / 2, good.len() - 1] {
            let err = read(&good[..cut]).expect_err("truncated");
            assert!(err.to_string().contains("still.tif"), "{err}");
        }
        let not_tiff = read(b"P6 3 2 255 not a tiff").expect_err("garbage");
        assert!(
            not_tiff.to_string().contains("not a readable TIFF"),
            "{not_tiff}"
        );
    }
}
