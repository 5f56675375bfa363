//! Hald CLUTs (Eskil Steenberg's layout, read by darktable, RawTherapee, G'MIC and ImageMagick's
//! `-hald-clut`): a square PNG of L³×L³ pixels holding a cube of size L², in scanline order with
//! red changing fastest, then green, then blue. That is the lattice's own order, so pixel i is
//! entry i. The input domain is 0–1 by definition; Kiln writes 16-bit and reads 8- or 16-bit.

use super::png_io::{decode_png, encode_png16, push_codes16};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, MAX_CUBE_SIZE};

/// The largest level whose cube (L²) Kiln reads: 16, a 256³ cube in a 4096×4096 image.
const MAX_LEVEL: usize = 16;

/// Whether `bytes` start like a PNG with a square image (its IHDR width equals its height).
/// Strips are N·N × N, never square, so this tells the two layouts apart.
pub fn is_square_png(bytes: &[u8]) -> bool {
    let be = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    bytes.starts_with(b"\x89PNG\r\n\x1a\n")
        && bytes.get(12..16) == Some(b"IHDR")
        && be(16).is_some_and(|w| w > 1 && Some(w) == be(20))
}

/// The cube size of a `width`×`height` Hald image.
fn cube_size(width: usize, height: usize) -> Result<usize, ParseError> {
    (2..=MAX_LEVEL)
        .find(|l| l * l * l == width && width == height)
        .map(|l| l * l)
        .filter(|n| *n <= MAX_CUBE_SIZE)
        .ok_or_else(|| {
            ParseError::whole(format!(
                "a Hald CLUT is L³×L³ pixels for a level L in 2..={MAX_LEVEL} (512×512 for \
                 level 8, a 64³ cube); this image is {width}×{height}"
            ))
        })
}

pub fn read(bytes: &[u8], limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut size = 0;
    let png = decode_png(bytes, |width, height| {
        size = cube_size(width, height)?;
        limits.check_cube_size(size, None)
    })?;
    let cube = Cube::new(size, [0.0; 3], [1.0; 3], png.pixels)
        .map_err(|e| ParseError::invalid_whole(e.to_string()))?;
    Ok(Lut::new(cube))
}

/// 16-bit codes of the entries, clamped to 0–1. The cube's size must be a square, L² for a level
/// L, and its domain 0–1.
pub fn write(lut: &Lut) -> Result<Vec<u8>> {
    super::require_unit_domain(lut, "a Hald CLUT")?;
    let n = lut.cube.size();
    let root = n.isqrt();
    if root * root != n || root < 2 {
        let mut sizes: Vec<String> = [root * root, (root + 1) * (root + 1)]
            .into_iter()
            .filter(|s| *s >= 4)
            .map(|s| s.to_string())
            .collect();
        sizes.dedup();
        return Err(Error::Unsupported(format!(
            "a Hald CLUT's cube size is a square, L² for level L (16, 25, 36, 49, 64, …); this LUT \
             is {n}³: bake or convert it to size {}",
            sizes.join(" or ")
        )));
    }
    let side = (root * root * root) as u32;
    let mut data = Vec::with_capacity(n * n * n * 6);
    for entry in lut.cube.data() {
        push_codes16(&mut data, *entry);
    }
    encode_png16(&data, side, side, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_2_is_an_8x8_image_of_a_4_cube_in_scanline_order() {
        let n = 4;
        let data = (0..n * n * n)
            .map(|i| {
                [
                    (i % n) as f32 / 3.0,
                    (i / n % n) as f32 / 3.0,
                    (i / (n * n)) as f32 / 3.0,
                ]
            })
            .collect();
        let lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"));
        let bytes = write(&lut).expect("write");
        assert!(is_square_png(&bytes));
        let png = decode_png(&bytes, |w, h| {
            assert_eq!((w, h), (8, 8));
            Ok(())
        })
        .expect("decode");
        // Pixel (x, y) = 5, 2 is entry 21: red 1, green 1, blue 1.
        assert_eq!(
            png.pixels[2 * 8 + 5],
            [1.0 / 3.0; 3].map(|v| (v * 65535.0f32).round() / 65535.0)
        );
        // The last pixel of the first row is entry 7: red 3, green 1, blue 0.
        assert_eq!(png.pixels[7], [1.0, (21845.0 / 65535.0), 0.0]);
        assert_eq!(
            read(&bytes, &ReadLimits::default())
                .expect("read")
                .cube
                .size(),
            4
        );
    }

    #[test]
    fn sizes_that_are_not_squares_name_the_nearest_that_are() {
        let lut = Lut::new(Cube::identity(33, [0.0; 3], [1.0; 3]).expect("identity"));
        let e = write(&lut).expect_err("33 is not a square").to_string();
        assert!(e.contains("33³") && e.contains("to size 25 or 36"), "{e}");
        let lut = Lut::new(Cube::identity(3, [0.0; 3], [1.0; 3]).expect("identity"));
        assert!(write(&lut)
            .expect_err("3")
            .to_string()
            .ends_with("to size 4"));
    }

    #[test]
    fn images_of_other_shapes_are_refused_by_size() {
        for (w, h) in [(500, 500), (1, 1), (8, 9), (1089, 33)] {
            let e = cube_size(w, h).expect_err("not a Hald").message;
            assert!(e.contains(&format!("{w}×{h}")), "{e}");
        }
        assert_eq!(cube_size(64, 64).expect("level 4"), 16);
        assert_eq!(cube_size(512, 512).expect("level 8"), 64);
        assert_eq!(cube_size(4096, 4096).expect("level 16"), 256);
        assert!(
            cube_size(4913, 4913).is_err(),
            "level 17 is past the largest cube"
        );
    }
}
