//! Pandora `.mga` / `.m3d` 3D LUTs (Pandora's colour correctors; OpenColorIO reads them):
//!
//! ```text
//! channel 3d
//! in 35937            (entries: the lattice size cubed)
//! out 65536           (output codes: values are code / (out − 1))
//! format lut
//! values red green blue
//! 0 r g b             (entry number, then integer codes; blue fastest)
//! …
//! ```
//!
//! The domain is 0–1 and there is no shaper. Kiln writes 16-bit codes (`out 65536`), so a value
//! comes back within half a code (7.6e-6) of what was written, and refuses values outside 0–1.

use super::text::{bytes_after, content_lines, guard_entries, parse_usize};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, MAX_CUBE_SIZE};

/// Output codes Kiln writes: 16 bits.
const WRITE_CODES: u32 = 65536;

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text);
    let layout = validate(read_header(&mut lines)?, limits)?;
    // Shortest entry line: `0 0 0 0\n`.
    guard_entries(
        layout.count,
        8,
        bytes_after(text, layout.values_text),
        layout.in_line,
        "`in`",
    )?;
    let (values, last) = read_entries(&mut lines, &layout)?;
    let n = layout.size;
    let data = Cube::blue_fastest_to_red_fastest(n, &values);
    let cube =
        Cube::new(n, [0.0; 3], [1.0; 3], data).map_err(|e| ParseError::refused_at(last, e))?;
    Ok(Lut::new(cube))
}

/// The header lines up to `values red green blue`, each checked on its own.
struct Header<'a> {
    /// `in`'s line and entry count.
    entries: Option<(usize, usize)>,
    /// `out`'s line and code count.
    codes: Option<(usize, usize)>,
    values_line: usize,
    values_text: &'a str,
}

fn read_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<Header<'a>, ParseError> {
    let (mut entries, mut codes) = (None, None);
    let (values_line, values_text) = loop {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::whole(
                "the file ends before `values red green blue`",
            ));
        };
        let lower = content.to_ascii_lowercase();
        let tokens: Vec<&str> = lower.split_ascii_whitespace().collect();
        let one = |what: &str| match tokens[..] {
            [_, value] => parse_usize(value, line, what),
            _ => Err(ParseError::at(line, format!("`{what}` takes one integer"))),
        };
        match tokens[0] {
            "channel" if tokens[1..] == ["3d"] => {}
            "channel" => {
                return Err(ParseError::invalid_at(
                    line,
                    format!("`{content}`: Kiln reads only `channel 3d`"),
                ))
            }
            "format" if tokens[1..] == ["lut"] => {}
            "format" => {
                return Err(ParseError::invalid_at(
                    line,
                    format!("`{content}`: Kiln reads only `format lut`"),
                ))
            }
            "in" => entries = Some((line, one("in")?)),
            "out" => codes = Some((line, one("out")?)),
            "values" if tokens[1..] == ["red", "green", "blue"] => break (line, content),
            "values" => {
                return Err(ParseError::invalid_at(
                    line,
                    format!("`{content}`: Kiln reads only `values red green blue`"),
                ))
            }
            _ => {
                return Err(ParseError::at(
                    line,
                    format!("unknown header line `{content}`"),
                ))
            }
        }
    };
    Ok(Header {
        entries,
        codes,
        values_line,
        values_text,
    })
}

/// A header with both counts, and consistent.
struct Layout<'a> {
    /// The lattice size, whose cube is `count`.
    size: usize,
    count: usize,
    codes: usize,
    in_line: usize,
    values_line: usize,
    values_text: &'a str,
}

fn validate<'a>(header: Header<'a>, limits: &ReadLimits) -> Result<Layout<'a>, ParseError> {
    let Header {
        entries,
        codes,
        values_line,
        values_text,
    } = header;
    let Some((in_line, count)) = entries else {
        return Err(ParseError::at(
            values_line,
            "`values` before any `in` (the entry count)",
        ));
    };
    let Some((out_line, codes)) = codes else {
        return Err(ParseError::at(
            values_line,
            "`values` before any `out` (the number of output codes)",
        ));
    };
    let n = (1..=MAX_CUBE_SIZE)
        .find(|n| n * n * n >= count)
        .unwrap_or(MAX_CUBE_SIZE + 1);
    if n * n * n != count || n < 2 {
        return Err(ParseError::invalid_at(
            in_line,
            format!("`in {count}` is not the cube of a lattice size in 2..={MAX_CUBE_SIZE}"),
        ));
    }
    limits.check_cube_size(n, Some(in_line))?;
    if codes < 2 {
        return Err(ParseError::invalid_at(
            out_line,
            format!("`out {codes}`: a LUT needs at least 2 output codes"),
        ));
    }
    Ok(Layout {
        size: n,
        count,
        codes,
        in_line,
        values_line,
        values_text,
    })
}

/// The numbered entries as 0–1 values in file order (blue fastest), nothing after them, and
/// the last line read.
fn read_entries<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    layout: &Layout,
) -> Result<(Vec<[f32; 3]>, usize), ParseError> {
    let (count, codes) = (layout.count, layout.codes);
    let top = (codes - 1) as f64;
    let mut values = Vec::with_capacity(count);
    let mut last = layout.values_line;
    for index in 0..count {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::invalid_at(
                last,
                format!("expected {count} entries, the file ends after {index}"),
            ));
        };
        last = line;
        let numbers: Vec<usize> = content
            .split_ascii_whitespace()
            .map(|t| parse_usize(t, line, "entry"))
            .collect::<Result<_, _>>()?;
        let [at, r, g, b] = numbers[..] else {
            return Err(ParseError::at(
                line,
                format!(
                    "an entry is four integers (number, red, green, blue), found {}",
                    numbers.len()
                ),
            ));
        };
        if at != index {
            return Err(ParseError::invalid_at(
                line,
                format!("entry {index} is numbered {at}"),
            ));
        }
        if let Some(code) = [r, g, b].into_iter().find(|c| *c >= codes) {
            return Err(ParseError::invalid_at(
                line,
                format!("code {code} is past `out {codes}` (0..={})", codes - 1),
            ));
        }
        values.push([r, g, b].map(|c| (c as f64 / top) as f32));
    }
    if let Some((line, _)) = lines.next() {
        return Err(ParseError::invalid_at(
            line,
            format!("more entries than `in {count}` declares"),
        ));
    }
    Ok((values, last))
}

pub fn write(lut: &Lut) -> Result<String> {
    super::require_unit_domain(lut, "Pandora .mga/.m3d")?;
    if let Some(v) = lut
        .cube
        .data()
        .iter()
        .flatten()
        .find(|v| !(0.0..=1.0).contains(*v))
    {
        return Err(Error::Unsupported(format!(
            "Pandora .mga/.m3d holds only values in 0–1 (integer codes); this LUT has {v}: write .cube or .spi3d instead"
        )));
    }
    let n = lut.cube.size();
    let top = f64::from(WRITE_CODES - 1);
    let mut out = String::with_capacity(n * n * n * 24 + 100);
    out.push_str(&format!(
        "channel 3d\nin {}\nout {WRITE_CODES}\nformat lut\nvalues red green blue\n",
        n * n * n
    ));
    for (i, (_, v)) in lut.cube.blue_fastest().enumerate() {
        let [r, g, b] = v.map(|c| (f64::from(c) * top).round() as u32);
        out.push_str(&format!("{i} {r} {g} {b}\n"));
    }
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
    fn reads_back_what_it_writes_within_half_a_code() {
        let n = 9;
        let data: Vec<_> = Cube::identity(n, [0.0; 3], [1.0; 3])
            .expect("identity")
            .data()
            .iter()
            .map(|v| [v[0].powf(0.8), v[1] * 0.5 + 0.25, 1.0 - v[2]])
            .collect();
        let lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"));
        let back = read(&write(&lut).expect("write")).expect("read");
        let half = 0.5 / f32::from(u16::MAX) + 1e-7;
        for (a, b) in back.cube.data().iter().zip(lut.cube.data()) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= half, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn twelve_bit_codes_scale_by_4095() {
        let mut text =
            "channel 3d\nin 8\nout 4096\nformat lut\nvalues red green blue\n".to_string();
        for i in 0..8 {
            text += &format!("{i} {} 0 4095\n", i * 500);
        }
        let lut = read(&text).expect("read");
        // Blue fastest: entry 1 is red 0, green 0, blue 1.
        assert_eq!(lut.cube.at(0, 0, 1), [500.0 / 4095.0, 0.0, 1.0]);
        assert_eq!(lut.cube.at(1, 0, 0), [2000.0 / 4095.0, 0.0, 1.0]);
    }

    #[test]
    fn refuses_bad_headers_and_entries() {
        let head = "channel 3d\nin 8\nout 4096\nformat lut\nvalues red green blue\n";
        let good: String = (0..8).map(|i| format!("{i} 0 0 0\n")).collect();
        // Comment lines, so that the allocation guard passes and the entry itself is read.
        let pad = "#\n".repeat(40);
        for (text, says) in [
            ("channel 1d\n".to_string(), "channel 3d"),
            (
                "in 9\nout 4096\nvalues red green blue\n".to_string(),
                "cube of a lattice size",
            ),
            ("in 8\nvalues red green blue\n".to_string(), "`out`"),
            ("out 4096\nvalues red green blue\n".to_string(), "`in`"),
            (
                "in 8\nout 1\nvalues red green blue\n".to_string(),
                "at least 2",
            ),
            (
                "in 8\nout 4096\nvalues blue green red\n".to_string(),
                "values red green blue",
            ),
            ("in 8 9\n".to_string(), "one integer"),
            ("tint 3\n".to_string(), "unknown header"),
            (
                format!(
                    "{head}{}",
                    (0..7)
                        .map(|i| format!("{i} 0000000 0 0\n"))
                        .collect::<String>()
                ),
                "expected 8 entries",
            ),
            (format!("{head}{good}8 0 0 0\n"), "more entries"),
            (format!("{head}0 0 0 0\n2 0 0 0\n{pad}"), "numbered 2"),
            (format!("{head}0 0 0 4096\n{pad}"), "past `out 4096`"),
            (format!("{head}0 0 0\n{pad}"), "four integers"),
            (format!("{head}0 0 -1 0\n{pad}"), "non-negative integer"),
            (
                "in 2146689\nout 4096\nvalues red green blue\n0 0 0 0\n".to_string(),
                "bytes follow",
            ),
        ] {
            let err = read(&text).expect_err(&text);
            assert!(err.message.contains(says), "{text:?}: {}", err.message);
        }
        let two = Lut::new(Cube::identity(2, [0.0; 3], [2.0; 3]).expect("identity"));
        assert!(write(&two).is_err());
        let hot =
            Lut::new(Cube::new(2, [0.0; 3], [1.0; 3], vec![[1.5, 0.0, 0.0]; 8]).expect("cube"));
        assert!(write(&hot).expect_err("hot").to_string().contains("0–1"));
    }
}
