//! Discreet/Autodesk 1D `.lut` files (Flame, Smoke; OpenColorIO reads them), which share their
//! extension with Houdini's: a Houdini file starts with `Version`, a Discreet one with `LUT:` or
//! a number, and `Format::read` sends each `.lut` to its reader by that ([`looks_like`]).
//!
//! ```text
//! LUT: 3 4096          (tables: 1, 3, or 4 with alpha, which is ignored; entries per table;
//! 0                     optionally the output's code count, `65536f` for half floats)
//! 1
//! …                    (one integer code a line, each table after the other)
//! ```
//!
//! A file that starts with a number is the old form: one table of 256 entries. A table's
//! entries sit evenly over 0–1 of the input (256, 1024 and 4096 entries: 8-, 10- and 12-bit
//! input). The output is `code / (codes − 1)` where `codes` is the header's third value, or the
//! code count after `to` in the file name (`12to10log.lut` → 1024), or else the table length;
//! with `65536f` each code is a half float's bits. Kiln reads these as 1D LUTs. Tables of 65536
//! entries are indexed by the bits of a half-float input, which an evenly spaced 1D LUT cannot
//! hold, so they are refused; Kiln does not write this format.

use std::iter::Peekable;

use super::text::{bytes_after, content_lines, guard_entries, starts_with_ignore_case};
use crate::error::{Error, ParseError, Result};
use crate::lut::{Lut, Shaper};

/// Whether `text` looks like a Discreet 1D LUT: its first line that is not blank or a comment
/// starts with `LUT:` or a digit.
pub fn looks_like(text: &str) -> bool {
    content_lines(text).next().is_some_and(|(_, first)| {
        starts_with_ignore_case(first, "lut:") || first.starts_with(|c: char| c.is_ascii_digit())
    })
}

/// The output's code scale: `Some(codes - 1)` for integer codes, `None` for half floats.
fn output_scale(codes: usize, half: bool, line: usize) -> Result<Option<f64>, ParseError> {
    match (codes, half) {
        (65536, true) => Ok(None),
        (256 | 1024 | 4096 | 65536, false) => Ok(Some((codes - 1) as f64)),
        _ => Err(ParseError::invalid_at(
            line,
            format!(
                "output depth `{codes}{}` is not 256, 1024, 4096, 65536 or 65536f",
                if half { "f" } else { "" }
            ),
        )),
    }
}

/// The output depth a file name names after `to` (`12to10log` → 1024 codes), as Flame's own
/// resizing LUTs are named.
fn depth_from_name(source: &str) -> Option<(usize, bool)> {
    let name = std::path::Path::new(source)
        .file_stem()?
        .to_str()?
        .to_ascii_lowercase();
    let after = &name[name.find("to")? + 2..];
    [
        ("16f", (65536, true)),
        ("16", (65536, false)),
        ("12", (4096, false)),
        ("10", (1024, false)),
        ("8", (256, false)),
    ]
    .into_iter()
    .find(|(prefix, _)| after.starts_with(prefix))
    .map(|(_, depth)| depth)
}

pub fn read(text: &str, source: &str) -> Result<Lut, ParseError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty())
        .peekable();
    // Comments come only before the header.
    while lines.next_if(|(_, l)| l.starts_with('#')).is_some() {}
    let header = read_header(&mut lines)?;
    let scale = header.validate(source)?;
    let Header {
        tables,
        length,
        line: head_line,
        head,
        ..
    } = header;
    // Shortest line: `0\n` per entry. In the header-less form `head` is the first entry, which
    // the guard's one byte of slack covers.
    guard_entries(
        tables.saturating_mul(length),
        2,
        bytes_after(text, head),
        head_line,
        "the header",
    )?;
    let columns = read_tables(&mut lines, &header, scale)?;
    // One table serves all three channels; a fourth (alpha) is dropped.
    let table = (0..length)
        .map(|i| [0, 1, 2].map(|c| columns[c.min(tables - 1)][i]))
        .collect();
    let refuse = |e: Error| ParseError::refused_at(head_line, e);
    Lut::one_dimensional(Shaper::new([0.0; 3], [1.0; 3], table).map_err(refuse)?).map_err(refuse)
}

/// What the `LUT:` line declares, or the old form's one table of 256 entries.
struct Header<'a> {
    tables: usize,
    length: usize,
    /// The output's code count and whether the codes are half floats, when the header says.
    depth: Option<(usize, bool)>,
    /// The first line that is not a comment, and its text.
    line: usize,
    head: &'a str,
}

/// Reads the `LUT:` line; leaves the first entry of a header-less file in `lines`.
fn read_header<'a>(
    lines: &mut Peekable<impl Iterator<Item = (usize, &'a str)>>,
) -> Result<Header<'a>, ParseError> {
    let Some(&(head_line, head)) = lines.peek() else {
        return Err(ParseError::whole(
            "empty file: expected `LUT: tables entries`",
        ));
    };
    let (tables, length, depth) = if head.starts_with(|c: char| c.is_ascii_digit()) {
        (1, 256, None)
    } else {
        lines.next();
        let tokens: Vec<&str> = head.split_ascii_whitespace().collect();
        if !tokens
            .first()
            .is_some_and(|t| t.eq_ignore_ascii_case("lut:"))
            || !(3..=4).contains(&tokens.len())
        {
            return Err(ParseError::at(
                head_line,
                format!("expected `LUT: tables entries [output depth]`, found `{head}`"),
            ));
        }
        let number = |t: &str, what: &str| {
            t.parse::<usize>()
                .map_err(|_| ParseError::at(head_line, format!("{what} `{t}` is not an integer")))
        };
        let tables = number(tokens[1], "the table count")?;
        let length = number(tokens[2], "the entry count")?;
        let depth = match tokens.get(3) {
            None => None,
            Some(t) => {
                let half = t.ends_with(['f', 'F']);
                Some((
                    number(t.trim_end_matches(['f', 'F']), "the output depth")?,
                    half,
                ))
            }
        };
        (tables, length, depth)
    };
    Ok(Header {
        tables,
        length,
        depth,
        line: head_line,
        head,
    })
}

impl Header<'_> {
    /// Checks the counts and returns the output's code scale ([`output_scale`]); `source` may
    /// name the output depth.
    fn validate(&self, source: &str) -> Result<Option<f64>, ParseError> {
        let (tables, length, head_line) = (self.tables, self.length, self.line);
        if ![1, 3, 4].contains(&tables) {
            return Err(ParseError::invalid_at(
                head_line,
                format!("{tables} tables: a Discreet LUT has 1, 3 or 4"),
            ));
        }
        if length == 65536 {
            return Err(ParseError::invalid_at(
                head_line,
                "65536-entry tables are indexed by half-float input bits, which Kiln's evenly spaced 1D LUTs cannot hold; resample it elsewhere (or use .spi1d / .cube)",
            ));
        }
        if !(2..65536).contains(&length) {
            return Err(ParseError::invalid_at(
                head_line,
                format!("{length} entries per table: expected 2..65536"),
            ));
        }
        let named = self.depth.or_else(|| depth_from_name(source));
        if named.is_none() && ![256, 1024, 4096].contains(&length) {
            return Err(ParseError::invalid_at(
                head_line,
                format!("{length} entries a table and no output depth: name it as the header's third value (`LUT: {tables} {length} 4096`)"),
            ));
        }
        let (codes, half) = named.unwrap_or((length, false));
        output_scale(codes, half, head_line)
    }
}

/// The tables' codes as 0–1 values, one column per table, and nothing but comments after.
fn read_tables<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    header: &Header,
    scale: Option<f64>,
) -> Result<Vec<Vec<f32>>, ParseError> {
    // The loop has the shape of `text::read_triples`, but reads integer codes into one column
    // per table where that reads float triples: the two share no code beyond the shape.
    let (tables, length) = (header.tables, header.length);
    let mut columns: Vec<Vec<f32>> = Vec::with_capacity(tables);
    let mut last = header.line;
    for table in 0..tables {
        let mut column = Vec::with_capacity(length);
        while column.len() < length {
            let Some((line, token)) = lines.next() else {
                return Err(ParseError::invalid_at(
                    last,
                    format!(
                        "table {} ends after {} of its {length} entries",
                        table + 1,
                        column.len()
                    ),
                ));
            };
            last = line;
            let code: u16 = token.parse().map_err(|_| {
                ParseError::at(
                    line,
                    format!("`{token}` is not an integer code in 0..=65535"),
                )
            })?;
            let value = match scale {
                Some(top) => (f64::from(code) / top) as f32,
                None => half::f16::from_bits(code).to_f32(),
            };
            if !value.is_finite() {
                return Err(ParseError::invalid_at(
                    line,
                    format!("half-float code {code} is {value}"),
                ));
            }
            column.push(value);
        }
        columns.push(column);
    }
    if let Some((line, extra)) = lines.find(|(_, l)| !l.starts_with('#')) {
        return Err(ParseError::invalid_at(
            line,
            format!("`{extra}` after the {tables} tables of {length} entries"),
        ));
    }
    Ok(columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(n: usize, f: impl Fn(usize) -> usize) -> String {
        (0..n).map(|i| format!("{}\n", f(i))).collect()
    }

    #[test]
    fn reads_codes_over_the_output_depth() {
        // 12-bit in, 10-bit out from the header; 3 tables.
        let text = format!(
            "# from Flame\nLUT: 3 4096 1024\n{}{}{}",
            table(4096, |i| i / 4),
            table(4096, |_| 1023),
            table(4096, |_| 0)
        );
        let lut = read(&text, "x.lut").expect("read");
        let shaper = lut.as_one_dimensional().expect("1D");
        assert_eq!(shaper.size(), 4096);
        assert_eq!(shaper.data()[4095], [1023.0 / 1023.0, 1.0, 0.0]);
        assert_eq!(shaper.data()[2048], [512.0 / 1023.0, 1.0, 0.0]);
        assert_eq!((shaper.domain_min, shaper.domain_max), ([0.0; 3], [1.0; 3]));
    }

    #[test]
    fn the_depth_comes_from_the_header_then_the_name_then_the_length() {
        let body = table(1024, |i| i);
        let at_top = |text: &str, name: &str| {
            read(text, name)
                .expect("read")
                .as_one_dimensional()
                .expect("1D")
                .data()[1023][0]
        };
        let plain = format!("LUT: 1 1024\n{body}");
        assert_eq!(at_top(&plain, "plain.lut"), 1.0);
        assert_eq!(at_top(&plain, "/x/10to12log.lut"), (1023.0 / 4095.0) as f32);
        assert_eq!(
            at_top(&format!("LUT: 1 1024 65536\n{body}"), "10to12.lut"),
            (1023.0 / 65535.0) as f32
        );
        // Half-float output: 0x3C00 is 1.0.
        let half = format!("LUT: 1 256 65536f\n{}", table(256, |_| 0x3C00));
        assert_eq!(
            read(&half, "h.lut")
                .expect("half")
                .as_one_dimensional()
                .expect("1D")
                .data()[7],
            [1.0; 3]
        );
        // The old form: 256 numbers and no header.
        let old = table(256, |i| 255 - i);
        let lut = read(&old, "old.lut").expect("old");
        assert_eq!(lut.as_one_dimensional().expect("1D").data()[0], [1.0; 3]);
        assert!(looks_like(&old) && looks_like(&plain) && !looks_like("Version 3\nType 3D\n"));
    }

    #[test]
    fn refuses_what_it_cannot_read_or_hold() {
        let body = table(4, |i| i);
        for (text, says) in [
            ("LUT: 2 4\n".to_string() + &body, "1, 3 or 4"),
            ("LUT: 1 65536\n0\n".to_string(), "half-float input"),
            ("LUT: 1 4 512\n".to_string() + &body, "output depth `512`"),
            ("LUT: 1 4\n".to_string() + &body, "no output depth"),
            ("LUT: 1 4096 4096\n0\n".to_string(), "bytes follow"),
            (
                "LUT: 1 4 4096\n0\n1\n\n\n\n\n".to_string(),
                "ends after 2 of its 4",
            ),
            (
                "LUT: 1 4 4096\n0\n1\n# a comment as long as the two entries that are missing\n"
                    .to_string(),
                "not an integer code",
            ),
            (
                "LUT: 1 4 4096\n".to_string() + &body + "5\n",
                "after the 1 tables",
            ),
            ("LUT: 1 4 4096\n0\n1\n70000\n3\n".to_string(), "0..=65535"),
            ("LUT 1 4\n".to_string() + &body, "expected `LUT:"),
            ("LUT: x 4\n".to_string() + &body, "not an integer"),
            ("LUT: 1 4 65536f\n0\n31744\n0\n0\n".to_string(), "is inf"),
            ("# only a comment\n".to_string(), "empty file"),
        ] {
            let err = read(&text, "t.lut").expect_err(&text);
            assert!(err.message.contains(says), "{text:?}: {}", err.message);
        }
    }
}
