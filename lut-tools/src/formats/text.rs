//! Line-aware helpers shared by the text formats: numbered lines, strict numbers, and the
//! allocation guard that refuses a header whose size the rest of the file cannot hold.

use crate::error::ParseError;
use crate::lut::Rgb;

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

/// A size line of three equal lattice sizes (`.spi3d`, `.csp`), checked against the limit.
pub fn parse_cube_size(line_text: &str, line: usize) -> Result<usize, ParseError> {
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
    if !(2..=crate::lut::MAX_CUBE_SIZE).contains(&n) {
        return Err(ParseError::invalid_at(
            line,
            format!("size {n} is outside 2..={}", crate::lut::MAX_CUBE_SIZE),
        ));
    }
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
        out.push(parse_floats::<3>(text, line, what)?);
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
            for (i, line) in chunk.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                out.push(parse_floats::<3>(line, i, what).map_err(|e| (range.start, e))?);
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
