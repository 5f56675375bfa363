//! `.spi1d` (Sony Pictures Imageworks, the 1D LUTs of OpenColorIO configs):
//!
//! ```text
//! Version 1
//! From -0.125 1.125
//! Length 4096
//! Components 1
//! {
//!     0.0312
//!     …
//! }
//! ```
//!
//! `From` is the input range, `Length` the number of entries, `Components` 1 (one curve for all
//! channels) or 3 (a curve per channel). It reads as a 1D LUT: a shaper in front of an exact
//! identity cube ([`Lut::one_dimensional`]); only such LUTs can be written.

use super::text::{bytes_after, content_lines, guard_entries, parse_f32, parse_usize, push_f32};
use crate::error::{Error, ParseError, Result};
use crate::lut::{Lut, Rgb, Shaper, MAX_SHAPER_SIZE};

pub fn read(text: &str) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text);
    let layout = validate(read_header(&mut lines)?)?;
    // Shortest entry line: `0\n`, or `0 0 0\n`.
    guard_entries(
        layout.length,
        2 * layout.components,
        bytes_after(text, layout.length_text),
        layout.length_line,
        "Length",
    )?;
    let data = read_entries(&mut lines, &layout)?;
    let ((lo, hi), open) = (layout.range, layout.open);
    let shaper =
        Shaper::new([lo; 3], [hi; 3], data).map_err(|e| ParseError::refused_at(open, e))?;
    Lut::one_dimensional(shaper).map_err(|e| ParseError::refused_at(open, e))
}

/// The header lines, each checked on its own.
struct Header<'a> {
    from: Option<(f32, f32)>,
    /// `Length`'s value, line and text.
    length: Option<(usize, usize, &'a str)>,
    components: Option<usize>,
    version: Option<usize>,
    /// The line of the `{` that ends the header.
    open: usize,
}

/// The header, in any order, up to the `{` that opens the entries.
fn read_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<Header<'a>, ParseError> {
    let (mut from, mut length, mut components, mut version) = (None, None, None, None);
    let mut last = 0;
    let open = loop {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::at(last.max(1), "the file ends before `{`"));
        };
        last = line;
        let mut tokens = content.split_ascii_whitespace();
        let key = tokens.next().unwrap_or_default();
        let args: Vec<&str> = tokens.collect();
        let one = |what: &str| match args[..] {
            [v] => Ok(v),
            _ => Err(ParseError::at(
                line,
                format!("`{what}` takes one value, found `{content}`"),
            )),
        };
        match key {
            "{" if args.is_empty() => break line,
            "Version" => version = Some(parse_usize(one("Version")?, line, "Version")?),
            "From" => match args[..] {
                [lo, hi] => {
                    let (lo, hi) = (parse_f32(lo, line, "From")?, parse_f32(hi, line, "From")?);
                    if lo >= hi {
                        return Err(ParseError::invalid_at(
                            line,
                            format!("From {lo} {hi}: the range needs min < max"),
                        ));
                    }
                    from = Some((lo, hi));
                }
                _ => {
                    return Err(ParseError::at(
                        line,
                        format!("`From` takes min and max, found `{content}`"),
                    ))
                }
            },
            "Length" => {
                let n = parse_usize(one("Length")?, line, "Length")?;
                if !(2..=MAX_SHAPER_SIZE).contains(&n) {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("Length {n} is outside 2..={MAX_SHAPER_SIZE}"),
                    ));
                }
                length = Some((n, line, content));
            }
            "Components" => match parse_usize(one("Components")?, line, "Components")? {
                c @ (1 | 3) => components = Some(c),
                c => {
                    return Err(ParseError::invalid_at(
                        line,
                        format!(
                            "Components {c}: Kiln reads 1 (one curve) or 3 (a curve per channel)"
                        ),
                    ))
                }
            },
            _ => {
                return Err(ParseError::at(
                    line,
                    format!(
                        "expected Version, From, Length, Components or `{{`, found `{content}`"
                    ),
                ))
            }
        }
    };
    Ok(Header {
        from,
        length,
        components,
        version,
        open,
    })
}

/// A header with every line the entries need.
struct Layout<'a> {
    range: (f32, f32),
    length: usize,
    length_line: usize,
    length_text: &'a str,
    components: usize,
    open: usize,
}

fn validate(header: Header) -> Result<Layout, ParseError> {
    let Header {
        from,
        length,
        components,
        version,
        open,
    } = header;
    if version.is_some_and(|v| v != 1) {
        return Err(ParseError::invalid_at(
            open,
            format!("Version {} is not 1", version.unwrap_or(0)),
        ));
    }
    let missing = |what: &str| ParseError::at(open, format!("the header has no `{what}` line"));
    let (lo, hi) = from.ok_or_else(|| missing("From"))?;
    let (n, length_line, length_text) = length.ok_or_else(|| missing("Length"))?;
    let components = components.ok_or_else(|| missing("Components"))?;
    Ok(Layout {
        range: (lo, hi),
        length: n,
        length_line,
        length_text,
        components,
        open,
    })
}

/// The entries between `{` and `}`, exactly as many as `Length` declares, and nothing after.
fn read_entries<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    layout: &Layout,
) -> Result<Vec<Rgb>, ParseError> {
    let (n, components) = (layout.length, layout.components);
    let mut last = layout.open;
    let mut data: Vec<Rgb> = Vec::with_capacity(n);
    loop {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::invalid_at(last, "the file ends before `}`"));
        };
        last = line;
        if content == "}" {
            break;
        }
        if data.len() == n {
            return Err(ParseError::invalid_at(
                line,
                format!("more than the {n} entries `Length` declares"),
            ));
        }
        let values: Vec<f32> = content
            .split_ascii_whitespace()
            .map(|t| parse_f32(t, line, "entry"))
            .collect::<Result<_, _>>()?;
        data.push(match values[..] {
            [v] if components == 1 => [v; 3],
            [r, g, b] if components == 3 => [r, g, b],
            _ => {
                return Err(ParseError::at(
                    line,
                    format!(
                        "entry: expected {components} numbers, found {}",
                        values.len()
                    ),
                ))
            }
        });
    }
    if data.len() != n {
        return Err(ParseError::invalid_at(
            last,
            format!("{} entries, but `Length` declares {n}", data.len()),
        ));
    }
    if let Some((line, content)) = lines.next() {
        return Err(ParseError::at(
            line,
            format!("`{content}` after the closing `}}`"),
        ));
    }
    Ok(data)
}

pub fn write(lut: &Lut) -> Result<String> {
    let Some(shaper) = lut.as_one_dimensional() else {
        return Err(Error::Unsupported(format!(
            ".spi1d holds only 1D LUTs; this one has a {}³ cube: write .cube, .csp or .clf instead",
            lut.cube.size()
        )));
    };
    let (lo, hi) = shaper.uniform_domain().ok_or_else(|| {
        Error::Unsupported(
            ".spi1d holds one input range for all channels; write .cube or .clf".into(),
        )
    })?;
    let data = shaper.data();
    let components = if data.iter().all(|v| v[0] == v[1] && v[1] == v[2]) {
        1
    } else {
        3
    };
    let mut out = String::with_capacity(data.len() * 12 * components + 64);
    out.push_str("Version 1\nFrom ");
    push_f32(&mut out, lo);
    out.push(' ');
    push_f32(&mut out, hi);
    out.push_str(&format!(
        "\nLength {}\nComponents {components}\n{{\n",
        data.len()
    ));
    for v in data {
        for (c, value) in v.iter().take(components).enumerate() {
            if c > 0 {
                out.push(' ');
            }
            push_f32(&mut out, *value);
        }
        out.push('\n');
    }
    out.push_str("}\n");
    Ok(out)
}
