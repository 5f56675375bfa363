//! Line-aware helpers shared by the text formats: numbered lines, strict numbers, and the
//! allocation guard that refuses a header whose size the rest of the file cannot hold.

use super::ReadLimits;
use crate::error::ParseError;
use crate::lut::Rgb;

/// Whether `text` starts with `prefix`, ignoring ASCII case. Compares bytes, so that a
/// multi-byte character across the prefix's end is no panic, just no match.
pub fn starts_with_ignore_case(text: &str, prefix: &str) -> bool {
    text.as_bytes()
        .get(..prefix.len())
        .is_some_and(|head| head.eq_ignore_ascii_case(prefix.as_bytes()))
}

/// Non-empty lines with their 1-based numbers, trimmed. `#` starts a comment line.
pub fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

pub fn parse_f32(token: &str, line: usize, what: &str) -> Result<f32, ParseError> {
    match token.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(ParseError::invalid_at(
            line,
            format!("{what} is not finite: `{token}` ({v})"),
        )),
        Err(_) => Err(ParseError::at(
            line,
            format!("{what}: `{token}` is not a number"),
        )),
    }
}

pub fn parse_usize(token: &str, line: usize, what: &str) -> Result<usize, ParseError> {
    token.parse::<usize>().map_err(|_| {
        ParseError::at(
            line,
            format!("{what}: `{token}` is not a non-negative integer"),
        )
    })
}

/// A size line of three equal lattice sizes (`.spi3d`, `.csp`), checked against the format's
/// range and `limits`.
pub fn parse_cube_size(
    line_text: &str,
    line: usize,
    limits: &ReadLimits,
) -> Result<usize, ParseError> {
    let sizes: Vec<usize> = line_text
        .split_ascii_whitespace()
        .map(|t| parse_usize(t, line, "size"))
        .collect::<Result<_, _>>()?;
    let n = match sizes[..] {
        [a, b, c] if a == b && b == c => a,
        _ => {
            return Err(ParseError::at(
                line,
                format!("expected three equal sizes, found `{line_text}`"),
            ))
        }
    };
    limits.check_lattice("size", n, line)?;
    Ok(n)
}

/// Exactly `N` numbers on a line.
pub fn parse_floats<const N: usize>(
    line_text: &str,
    line: usize,
    what: &str,
) -> Result<[f32; N], ParseError> {
    let mut out = [0.0; N];
    let mut tokens = line_text.split_ascii_whitespace();
    for (i, slot) in out.iter_mut().enumerate() {
        let token = tokens.next().ok_or_else(|| {
            ParseError::at(line, format!("{what}: expected {N} numbers, found {i}"))
        })?;
        *slot = parse_f32(token, line, what)?;
    }
    if tokens.next().is_some() {
        return Err(ParseError::at(
            line,
            format!("{what}: expected {N} numbers, found more"),
        ));
    }
    Ok(out)
}

/// Refuses to allocate for `entries` lines of `min_line_bytes` each when fewer bytes follow.
pub fn guard_entries(
    entries: usize,
    min_line_bytes: usize,
    bytes_left: usize,
    line: usize,
    what: &str,
) -> Result<(), ParseError> {
    let needed = entries.saturating_mul(min_line_bytes).saturating_sub(1);
    if needed > bytes_left {
        return Err(ParseError::invalid_at(
            line,
            format!("{what} declares {entries} entries but only {bytes_left} bytes follow (at least {needed} needed)"),
        ));
    }
    Ok(())
}

/// A data line of exactly three finite numbers separated by ASCII blanks, parsed without
/// tokenizing it first; `None` for anything else (comments, blank lines, errors, non-ASCII
/// space), which the strict path [`parse_floats`] then reads or rejects with its message.
/// Whatever this accepts, `parse_floats` accepts with the same bits (both round correctly).
pub fn fast_triple(line: &[u8]) -> Option<Rgb> {
    triple_prefix(line).and_then(|(v, rest)| rest.is_empty().then_some(v))
}

/// Three finite numbers and the blanks after them at the start of `text`, and what follows.
fn triple_prefix(text: &[u8]) -> Option<(Rgb, &[u8])> {
    fn blank(b: u8) -> bool {
        matches!(b, b' ' | b'\t' | b'\r' | b'\x0C')
    }
    fn skip_blanks(mut s: &[u8]) -> &[u8] {
        while let [b, tail @ ..] = s {
            if !blank(*b) {
                break;
            }
            s = tail;
        }
        s
    }
    let mut rest = text;
    let mut out = [0.0f32; 3];
    for slot in &mut out {
        rest = skip_blanks(rest);
        let (v, used) = fast_float2::parse_partial::<f32, _>(rest).ok()?;
        rest = &rest[used..];
        if !v.is_finite() || rest.first().is_some_and(|b| !blank(*b) && *b != b'\n') {
            return None;
        }
        *slot = v;
    }
    Some((out, skip_blanks(rest)))
}

/// Reads `count` lines of three numbers starting at `lines`; returns them and the last line seen.
pub fn read_triples<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    count: usize,
    what: &str,
    mut last_line: usize,
) -> Result<(Vec<Rgb>, usize), ParseError> {
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let Some((line, text)) = lines.next() else {
            return Err(ParseError::invalid_at(
                last_line,
                format!(
                    "{what}: expected {count} entries, the file ends after {}",
                    out.len()
                ),
            ));
        };
        out.push(match fast_triple(text.as_bytes()) {
            Some(v) => v,
            None => parse_floats::<3>(text, line, what)?,
        });
        last_line = line;
    }
    Ok((out, last_line))
}

/// Shortest text that reads back as the same f32.
pub fn push_f32(out: &mut String, v: f32) {
    use std::fmt::Write;
    let _ = write!(out, "{v}");
}

pub fn push_triple(out: &mut String, v: Rgb) {
    push_f32(out, v[0]);
    out.push(' ');
    push_f32(out, v[1]);
    out.push(' ');
    push_f32(out, v[2]);
    out.push('\n');
}

/// Bytes after the byte offset of `line_text` (a subslice of `text`) ends.
pub fn bytes_after(text: &str, line_text: &str) -> usize {
    let end = line_text.as_ptr() as usize - text.as_ptr() as usize + line_text.len();
    text.len().saturating_sub(end)
}

/// Parses every non-comment line of `text[start..]` as three numbers, in parallel chunks split
/// at line ends. `first_line` is the line number at `start`. Errors carry the true line.
pub fn parse_triple_lines(
    text: &str,
    start: usize,
    first_line: usize,
    what: &str,
) -> Result<Vec<Rgb>, ParseError> {
    use rayon::prelude::*;
    let data = &text[start..];
    let pieces = (rayon::current_num_threads() * 4).max(1);
    let mut chunks = Vec::with_capacity(pieces);
    let mut from = 0;
    while from < data.len() {
        let mut to = (from + data.len() / pieces + 1).min(data.len());
        while to < data.len() && data.as_bytes()[to - 1] != b'\n' {
            to += 1;
        }
        chunks.push(from..to);
        from = to;
    }
    let parsed: Vec<Result<Vec<Rgb>, (usize, ParseError)>> = chunks
        .par_iter()
        .map(|range| {
            let chunk = &data[range.clone()];
            let mut out = Vec::with_capacity(chunk.len() / 16);
            // Line by line without splitting first: a line of three numbers is parsed where it
            // stands, and any other line goes through the strict path.
            let mut rest = chunk.as_bytes();
            let mut i = 0;
            while !rest.is_empty() {
                if let Some((v, after)) = triple_prefix(rest) {
                    if let Some(tail) = after
                        .strip_prefix(b"\n")
                        .or(after.is_empty().then_some(after))
                    {
                        out.push(v);
                        rest = tail;
                        i += 1;
                        continue;
                    }
                }
                let start = chunk.len() - rest.len();
                let end = rest
                    .iter()
                    .position(|b| *b == b'\n')
                    .map_or(chunk.len(), |n| start + n);
                rest = chunk.as_bytes().get(end + 1..).unwrap_or_default();
                let line = chunk[start..end].trim();
                i += 1;
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                out.push(parse_floats::<3>(line, i - 1, what).map_err(|e| (range.start, e))?);
            }
            Ok(out)
        })
        .collect();
    let mut out = Vec::with_capacity(parsed.iter().map(|p| p.as_ref().map_or(0, Vec::len)).sum());
    for piece in parsed {
        match piece {
            Ok(values) => out.extend_from_slice(&values),
            Err((chunk_start, mut e)) => {
                let before = data.as_bytes()[..chunk_start]
                    .iter()
                    .filter(|b| **b == b'\n')
                    .count();
                e.line = e.line.map(|local| first_line + before + local);
                return Err(e);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Tokens at the edges of what either parser accepts, as well as plain numbers.
    fn token() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f32>().prop_map(|v| v.to_string()),
            any::<f32>().prop_map(|v| format!("{v:e}")),
            "[-+]?[0-9]{0,12}(\\.[0-9]{0,12})?([eE][-+]?[0-9]{0,3})?",
            prop::sample::select(vec![
                "inf",
                "-infinity",
                "NaN",
                "1e39",
                "1e-46",
                ".",
                "-",
                "1e",
                "0x1",
                "1_0",
                "#",
                "1,5",
                "\u{a0}",
                "1.e5",
                "٣",
            ])
            .prop_map(String::from),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn the_fast_path_agrees_with_the_strict_one(
            tokens in prop::collection::vec(token(), 0..5),
            blanks in prop::collection::vec(prop::sample::select(vec![" ", "\t", "  ", "\r", "\u{b}", "\u{c}"]), 5),
        ) {
            let mut line = String::new();
            for (t, b) in tokens.iter().zip(&blanks) {
                line.push_str(b);
                line.push_str(t);
            }
            if let Some(fast) = fast_triple(line.as_bytes()) {
                let strict = parse_floats::<3>(line.trim(), 1, "entry");
                prop_assert!(strict.is_ok(), "{line:?}: {strict:?}");
                prop_assert_eq!(fast.map(f32::to_bits), strict.expect("ok").map(f32::to_bits));
            }
        }
    }

    #[test]
    fn the_fast_path_takes_plain_data_lines_and_nothing_else() {
        for line in [
            "0.13396248 0 0.10608233",
            "  1 -2.5e-3\t1e2\r",
            "+.5 5. 0.000001",
        ] {
            let strict = parse_floats::<3>(line.trim(), 1, "entry").expect("valid");
            assert_eq!(fast_triple(line.as_bytes()), Some(strict), "{line}");
        }
        for line in [
            "", "# 1 2 3", "1 2", "1 2 3 4", "1 2 nan", "1 2 1e39", "1 2 3 #",
        ] {
            assert_eq!(fast_triple(line.as_bytes()), None, "{line}");
        }
    }

    #[test]
    fn data_lines_parse_around_comments_blank_lines_and_crlf() {
        let text = "1 2 3\r\n# note\n\n  4\t5 6  \n\u{a0}7 8 9\n1e-3 .5 -0\n";
        let values = parse_triple_lines(text, 0, 1, "entry").expect("valid");
        assert_eq!(
            values,
            [
                [1.0, 2.0, 3.0],
                [4.0, 5.0, 6.0],
                [7.0, 8.0, 9.0],
                [1e-3, 0.5, -0.0]
            ]
        );
        let bad = "1 2 3\n# note\n4 5\n";
        let e = parse_triple_lines(bad, 0, 10, "entry").expect_err("two numbers");
        assert_eq!(e.line, Some(12), "{e:?}");
    }
}
