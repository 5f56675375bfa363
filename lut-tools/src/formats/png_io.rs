//! PNG encoding and decoding shared by image strips, Hald CLUTs and 16-bit image output: RGB
//! pixels as 0–1 values, 16-bit codes, and the `kiln:domain` text chunk.

use std::io::Cursor;

use crate::error::{Error, ParseError, Result};
use crate::lut::Rgb;

/// The text chunk keyword (and TIFF description prefix) that records a strip's domain.
pub(crate) const PNG_DOMAIN_KEY: &str = "kiln:domain";
/// The most bytes that one byte of deflate data can decode to.
pub(crate) const DEFLATE_MAX_EXPANSION: usize = 1032;

/// A decoded RGB(A) PNG: its pixels as 0–1 values in scanline order, and the `kiln:domain`
/// text, if any.
pub(crate) struct PngPixels {
    pub(crate) pixels: Vec<Rgb>,
    pub(crate) domain: Option<String>,
}

/// Decodes an 8- or 16-bit RGB or RGBA PNG (palettes and low bit depths expanded). `layout`
/// checks the header's width and height before any pixel is allocated.
pub(crate) fn decode_png(
    bytes: &[u8],
    layout: impl FnOnce(usize, usize) -> Result<(), ParseError>,
) -> Result<PngPixels, ParseError> {
    let bad = |e: png::DecodingError| ParseError::whole(format!("not a readable PNG: {e}"));
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(bad)?;
    let info = reader.info();
    let (width, height) = (info.width as usize, info.height as usize);
    layout(width, height)?;
    // Deflate expands at most 1032-fold (zlib's technical notes), so a file this short cannot
    // hold the rows its header declares: refuse before allocating them.
    let rows = info.raw_row_length().saturating_mul(height);
    if rows / DEFLATE_MAX_EXPANSION > bytes.len() {
        return Err(ParseError::whole(format!(
            "the header declares {width}×{height} pixels ({rows} bytes of rows), more than a \
             {}-byte PNG can hold",
            bytes.len()
        )));
    }
    let domain = info
        .uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == PNG_DOMAIN_KEY)
        .map(|t| t.text.clone());
    let mut buffer = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buffer).map_err(bad)?;
    let channels = frame.color_type.samples();
    if channels < 3 {
        return Err(ParseError::whole(
            "a LUT image must be RGB or RGBA, not greyscale",
        ));
    }
    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let sample = |i: usize| -> f32 {
        if sixteen {
            u16::from_be_bytes([buffer[2 * i], buffer[2 * i + 1]]) as f32 / 65535.0
        } else {
            buffer[i] as f32 / 255.0
        }
    };
    let pixels = (0..width * height)
        .map(|p| {
            [
                sample(p * channels),
                sample(p * channels + 1),
                sample(p * channels + 2),
            ]
        })
        .collect();
    Ok(PngPixels { pixels, domain })
}

/// A 0–1 value as a 16-bit code, clamped (NaN to 0).
pub(crate) fn code16(c: f32) -> u16 {
    (c.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// The entry's channels as big-endian 16-bit codes, clamped to 0–1, as PNG stores them.
pub(crate) fn push_codes16(data: &mut Vec<u8>, entry: Rgb) {
    for c in entry {
        data.extend_from_slice(&code16(c).to_be_bytes());
    }
}

/// A 16-bit RGB PNG of big-endian `data`, with the domain as a `kiln:domain` text chunk.
pub(crate) fn encode_png16(
    data: &[u8],
    width: u32,
    height: u32,
    domain: Option<String>,
) -> Result<Vec<u8>> {
    let failed = |e: png::EncodingError| Error::Unsupported(format!("PNG encoding failed: {e}"));
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Sixteen);
        if let Some(domain) = domain {
            encoder
                .add_text_chunk(PNG_DOMAIN_KEY.to_string(), domain)
                .map_err(failed)?;
        }
        let mut writer = encoder.write_header().map_err(failed)?;
        writer.write_image_data(data).map_err(failed)?;
    }
    Ok(out)
}
