//! Iridas/SpeedGrade `.look` files (XML; OpenColorIO reads them):
//!
//! ```text
//! <?xml version="1.0" ?>
//! <look>
//!   <shaders> … </shaders>        (the grade's layers, which the LUT below already holds)
//!   <LUT>
//!     <size>"33"</size>
//!     <data>"0000008000000080…"</data>
//!   </LUT>
//! </look>
//! ```
//!
//! `data` is the cube as hexadecimal little-endian 32-bit floats, red fastest, quotes and
//! whitespace ignored, so a `.look` holds every bit. The domain is 0–1 and there is no shaper.
//! A look with a non-empty `<mask>` (a grade confined to part of the frame) is refused, as
//! OpenColorIO refuses it: no LUT can hold it.

use roxmltree::Document;

use super::ReadLimits;
use crate::error::{ParseError, Result};
use crate::lut::{Cube, Lut};
use crate::xml::{check_depth, line_of};

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    check_depth(text)?;
    let doc = Document::parse(text)
        .map_err(|e| ParseError::at(e.pos().row as usize, format!("not well-formed XML: {e}")))?;
    let look = doc.root_element();
    if !look.has_tag_name("look") {
        return Err(ParseError::at(
            line_of(&doc, look),
            format!(
                "the root element is <{}>, not <look>",
                look.tag_name().name()
            ),
        ));
    }
    if let Some(mask) = look
        .children()
        .find(|c| c.has_tag_name("mask") && c.children().any(|m| m.is_element()))
    {
        return Err(ParseError::invalid_at(
            line_of(&doc, mask),
            "the look has a <mask>: a grade confined to part of the frame, which no LUT holds",
        ));
    }
    let lut = look
        .children()
        .find(|c| c.has_tag_name("LUT"))
        .ok_or_else(|| ParseError::at(line_of(&doc, look), "<look> has no <LUT>"))?;
    let child = |name: &str| {
        lut.children()
            .find(|c| c.has_tag_name(name))
            .ok_or_else(|| ParseError::at(line_of(&doc, lut), format!("<LUT> has no <{name}>")))
    };
    let size = child("size")?;
    let size_line = line_of(&doc, size);
    let size_text = size.text().unwrap_or("");
    let n: usize = size_text
        .trim_matches(|c: char| c == '"' || c == '\'' || c.is_whitespace())
        .parse()
        .map_err(|_| {
            ParseError::at(
                size_line,
                format!("<size> `{size_text}` is not a quoted integer"),
            )
        })?;
    limits.check_lattice("size", n, size_line)?;
    let data = child("data")?;
    let data_line = line_of(&doc, data);
    let hex: Vec<u8> = data
        .text()
        .unwrap_or("")
        .bytes()
        .filter(|b| !(b.is_ascii_whitespace() || *b == b'"' || *b == b'\''))
        .collect();
    let count = n * n * n;
    // Checked before the entries are allocated: a size the data cannot fill is refused here.
    if hex.len() != count * 3 * 8 {
        return Err(ParseError::invalid_at(
            data_line,
            format!(
                "<data> holds {} hex digits; size {n} needs {} (8 per float, 3 floats per entry)",
                hex.len(),
                count * 3 * 8
            ),
        ));
    }
    let mut values = Vec::with_capacity(count);
    for (i, entry) in hex.chunks_exact(24).enumerate() {
        let mut rgb = [0.0f32; 3];
        for (c, digits) in entry.chunks_exact(8).enumerate() {
            let mut bytes = [0u8; 4];
            for (b, pair) in bytes.iter_mut().zip(digits.chunks_exact(2)) {
                *b = std::str::from_utf8(pair)
                    .ok()
                    .and_then(|p| u8::from_str_radix(p, 16).ok())
                    .ok_or_else(|| {
                        ParseError::at(
                            data_line,
                            format!(
                                "<data> entry {i}: `{}` is not hexadecimal",
                                String::from_utf8_lossy(digits)
                            ),
                        )
                    })?;
            }
            let v = f32::from_le_bytes(bytes);
            if !v.is_finite() {
                return Err(ParseError::invalid_at(
                    data_line,
                    format!("<data> entry {i} holds {v}"),
                ));
            }
            rgb[c] = v;
        }
        values.push(rgb);
    }
    let cube = Cube::new(n, [0.0; 3], [1.0; 3], values)
        .map_err(|e| ParseError::refused_at(data_line, e))?;
    Ok(Lut::new(cube))
}

pub fn write(lut: &Lut) -> Result<String> {
    super::require_unit_domain(lut, ".look")?;
    let n = lut.cube.size();
    let mut out = String::with_capacity(n * n * n * 25 + 200);
    out.push_str(&format!(
        "<?xml version=\"1.0\" ?>\n<look>\n  <shaders>\n  </shaders>\n  <LUT>\n    <size>\"{n}\"</size>\n    <data>\""
    ));
    for (i, v) in lut.cube.data().iter().flatten().enumerate() {
        if i % 8 == 0 {
            out.push_str("\n      ");
        }
        for b in v.to_le_bytes() {
            out.push_str(&format!("{b:02X}"));
        }
    }
    out.push_str("\"\n    </data>\n  </LUT>\n</look>\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reader with no limit beyond the format's own. Every format's tests have this shim
    /// after the same test-module prologue; that repetition is what `duplicates` pairs here.
    fn read(text: &str) -> Result<Lut, ParseError> {
        super::read(text, &ReadLimits::default())
    }

    #[test]
    fn deep_nesting_is_refused_before_parsing() {
        let deep = format!(
            "<look>{}{}</look>",
            "<a>".repeat(200_000),
            "</a>".repeat(200_000)
        );
        let err = read(&deep).expect_err("too deep");
        assert!(err.message.contains("nested deeper"), "{err:?}");
    }

    #[test]
    fn hex_floats_are_little_endian_and_red_runs_fastest() {
        // OpenColorIO's example digits: 0.5, 1.0 and 0.9572857.
        let entry = "0000003F0000803FAD10753F";
        let text = format!(
            "<look><LUT><size>\"2\"</size><data>\"{}{}\"</data></LUT></look>",
            entry,
            "00000000".repeat(21)
        );
        let lut = read(&text).expect("read");
        assert_eq!(lut.cube.at(0, 0, 0), [0.5, 1.0, 0.957_285_7]);
        assert_eq!(lut.cube.at(1, 0, 0), [0.0; 3]);
    }

    #[test]
    fn reads_back_what_it_writes_bit_for_bit() {
        let data: Vec<_> = (0..27)
            .map(|i| {
                [
                    i as f32 / 26.0,
                    (i as f32).sqrt() * 0.1,
                    -0.25 + 1e-30 * i as f32,
                ]
            })
            .collect();
        let lut = Lut::new(Cube::new(3, [0.0; 3], [1.0; 3], data).expect("cube"));
        let back = read(&write(&lut).expect("write")).expect("read");
        assert_eq!(back.cube, lut.cube);
    }

    #[test]
    fn refuses_what_it_cannot_read_or_hold() {
        let zeros = "00000000".repeat(24);
        for (text, says) in [
            ("<look><LUT>".to_string(), "not well-formed"),
            ("<clf/>".to_string(), "not <look>"),
            ("<look/>".to_string(), "no <LUT>"),
            ("<look><LUT><data/></LUT></look>".to_string(), "no <size>"),
            (format!("<look><LUT><size>\"x\"</size><data>{zeros}</data></LUT></look>"), "quoted integer"),
            (format!("<look><LUT><size>\"3\"</size><data>{zeros}</data></LUT></look>"), "size 3 needs 648"),
            ("<look><LUT><size>\"1000\"</size><data/></LUT></look>".to_string(), "outside"),
            (format!("<look><LUT><size>\"2\"</size><data>{}</data></LUT></look>", "0000G000".repeat(24)), "not hexadecimal"),
            (format!("<look><LUT><size>\"2\"</size><data>0000807F{}</data></LUT></look>", "00000000".repeat(23)), "inf"),
            (format!("<look><mask><shape/></mask><LUT><size>\"2\"</size><data>{zeros}</data></LUT></look>"), "<mask>"),
        ] {
            let err = read(&text).expect_err(&text);
            assert!(err.message.contains(says), "{text:?}: {}", err.message);
        }
        let wide = Lut::new(Cube::identity(2, [0.0; 3], [2.0; 3]).expect("identity"));
        assert!(write(&wide).is_err());
    }
}
