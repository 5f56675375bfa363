//! Houdini `.lut` 3D LUTs (SideFX's text format, which OpenColorIO reads and its Baker writes):
//!
//! ```text
//! Version   3
//! Format    any
//! Type      3D+1D
//! From      0.0 2.0
//! To        0.0 1.0
//! Black     0.0
//! White     1.0
//! Length    33 1024
//! LUT:
//! Pre {
//!     0.0
//!     …
//! }
//! 3D {
//!     r g b      (red fastest)
//!     …
//! }
//! ```
//!
//! `Type 3D` has one `{ … }` section over the `From` range (which OpenColorIO ignores, reading
//! 0–1: Kiln writes Type 3D only for 0–1 LUTs). `Type 3D+1D` has a one-curve `Pre` section over
//! `From` and a 3D section over 0–1; `Length` then gives both sizes. The 1D types read as 1D LUTs
//! over `From`: `Type C` has one curve in an `RGB { … }` section (OpenColorIO reads that, and
//! Kiln writes it when the channels agree), `Type RGB` one curve each in `R`, `G` and `B`
//! sections (OpenColorIO's Baker writes that, though OpenColorIO 2.6 does not read it back).
//! `To`, `Black` and `White` values other than 0 1, 0 and 1 are refused, since Kiln would not
//! apply them.

use super::text::{
    bytes_after, content_lines, guard_entries, parse_f32, parse_floats, parse_usize, push_f32,
    push_triple,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_SHAPER_SIZE};

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text);
    let header = read_header(&mut lines)?;
    let lut_line = header.lut_line;
    let layout = validate(header)?;
    match layout.shape {
        Shape::OneCurve | Shape::ThreeCurves => read_curves(
            &mut lines,
            layout.shape,
            layout.range,
            (&layout.sizes, layout.length_line, layout.length_text),
            text,
        ),
        Shape::Cube | Shape::PreAndCube => read_cube(&mut lines, &layout, lut_line, text, limits),
    }
}

/// The header's keyword lines up to `LUT:`, each checked on its own.
struct Header<'a> {
    version: Option<usize>,
    /// `Type`'s words and line.
    kind: Option<(usize, String)>,
    /// `From`'s range and line.
    from: Option<(f32, f32, usize)>,
    /// `Length`'s sizes, line and text.
    length: Option<(Vec<usize>, usize, &'a str)>,
    /// The `LUT:` line, where a missing keyword is reported.
    lut_line: usize,
}

/// The keyword loop has the shape of `spi1d::read_header`'s; the keywords, their checks and
/// their messages are each format's own.
fn read_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<Header<'a>, ParseError> {
    let (mut version, mut kind, mut from, mut length) = (None, None, None, None);
    let mut last = 0;
    loop {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::at(last.max(1), "the file ends before `LUT:`"));
        };
        last = line;
        let mut tokens = content.split_ascii_whitespace();
        let key = tokens.next().unwrap_or_default();
        let args: Vec<&str> = tokens.collect();
        let number = |i: usize, what: &str| {
            args.get(i)
                .ok_or_else(|| ParseError::at(line, format!("`{what}` needs a value")))
                .and_then(|t| parse_f32(t, line, what))
        };
        match key {
            "LUT:" => break,
            "Version" => {
                version = Some(parse_usize(
                    args.first().copied().unwrap_or(""),
                    line,
                    "Version",
                )?)
            }
            "Format" => {}
            "Type" => kind = Some((line, args.join(" "))),
            "From" => from = Some((number(0, "From")?, number(1, "From")?, line)),
            "To" => {
                if (number(0, "To")?, number(1, "To")?) != (0.0, 1.0) {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("`{content}`: Kiln reads only `To 0 1`"),
                    ));
                }
            }
            "Black" | "White" => {
                let want = if key == "Black" { 0.0 } else { 1.0 };
                if number(0, key)? != want {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("`{content}`: Kiln reads only `{key} {want}`"),
                    ));
                }
            }
            "Length" => {
                let sizes: Vec<usize> = args
                    .iter()
                    .map(|t| parse_usize(t, line, "Length"))
                    .collect::<Result<_, _>>()?;
                length = Some((sizes, line, content));
            }
            _ => return Err(ParseError::at(line, format!("unknown keyword `{key}`"))),
        }
    }
    Ok(Header {
        version,
        kind,
        from,
        length,
        lut_line: last,
    })
}

/// A header with every keyword the body needs, and consistent.
struct Layout<'a> {
    shape: Shape,
    /// `Type` as written, for messages.
    kind: String,
    range: (f32, f32),
    sizes: Vec<usize>,
    length_line: usize,
    length_text: &'a str,
}

fn validate(header: Header) -> Result<Layout, ParseError> {
    let last = header.lut_line;
    let missing = |what: &str| ParseError::at(last, format!("the header has no `{what}` line"));
    let version = header.version;
    if version.is_some_and(|v| !(1..=3).contains(&v)) {
        return Err(ParseError::invalid_at(
            last,
            format!("Version {} is not 1, 2 or 3", version.unwrap_or(0)),
        ));
    }
    let (kind_line, kind) = header.kind.ok_or_else(|| missing("Type"))?;
    let shape = match kind.to_ascii_uppercase().as_str() {
        "3D" => Shape::Cube,
        "3D+1D" => Shape::PreAndCube,
        "C" => Shape::OneCurve,
        "RGB" => Shape::ThreeCurves,
        other => {
            return Err(ParseError::invalid_at(
                kind_line,
                format!("Type {other}: Kiln reads Houdini's `3D`, `3D+1D`, `C` and `RGB` LUTs"),
            ))
        }
    };
    let (lo, hi, from_line) = header.from.ok_or_else(|| missing("From"))?;
    if lo >= hi {
        return Err(ParseError::invalid_at(
            from_line,
            format!("From {lo} {hi}: the range needs min < max"),
        ));
    }
    let (sizes, length_line, length_text) = header.length.ok_or_else(|| missing("Length"))?;
    Ok(Layout {
        shape,
        kind,
        range: (lo, hi),
        sizes,
        length_line,
        length_text,
    })
}

/// The sections of a 3D LUT (`Type 3D` or `3D+1D`) after `LUT:`; `last` is the `LUT:` line.
fn read_cube<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    layout: &Layout,
    mut last: usize,
    text: &str,
    limits: &ReadLimits,
) -> Result<Lut, ParseError> {
    let with_pre = layout.shape == Shape::PreAndCube;
    let (length_line, length_text) = (layout.length_line, layout.length_text);
    let (n, pre_len) = match (with_pre, &layout.sizes[..]) {
        (false, [n]) => (*n, 0),
        (true, [n, m]) => (*n, *m),
        _ => {
            let want = if with_pre {
                "the 3D size and the 1D size"
            } else {
                "one size"
            };
            return Err(ParseError::at(
                length_line,
                format!("`{length_text}`: Type {} needs {want}", layout.kind),
            ));
        }
    };
    limits.check_lattice("3D size", n, length_line)?;
    if with_pre && !(2..=MAX_SHAPER_SIZE).contains(&pre_len) {
        return Err(ParseError::invalid_at(
            length_line,
            format!("1D size {pre_len} is outside 2..={MAX_SHAPER_SIZE}"),
        ));
    }
    // Shortest lines: `0 0 0\n` per 3D entry, `0\n` per 1D entry.
    let bytes_left = bytes_after(text, length_text);
    guard_entries(n * n * n, 6, bytes_left, length_line, "Length")?;
    guard_entries(pre_len, 2, bytes_left, length_line, "Length")?;
    let mut pre: Vec<Rgb> = Vec::with_capacity(pre_len);
    if with_pre {
        read_section(
            lines,
            &mut last,
            &["Pre"],
            true,
            pre_len,
            &mut |content, line| {
                pre.push([parse_floats::<1>(content, line, "1D entry")?[0]; 3]);
                Ok(())
            },
        )?;
    }
    let mut data: Vec<Rgb> = Vec::with_capacity(n * n * n);
    read_section(
        lines,
        &mut last,
        &["3D"],
        true,
        n * n * n,
        &mut |content, line| {
            data.push(parse_floats::<3>(content, line, "3D entry")?);
            Ok(())
        },
    )?;
    if let Some((line, content)) = lines.next() {
        return Err(ParseError::at(
            line,
            format!("`{content}` after the 3D section"),
        ));
    }
    let (lo, hi) = layout.range;
    let refuse = |e: Error| ParseError::refused_at(length_line, e);
    if with_pre {
        let mut lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).map_err(refuse)?);
        lut.shaper = Some(Shaper::new([lo; 3], [hi; 3], pre).map_err(refuse)?);
        Ok(lut)
    } else {
        Ok(Lut::new(
            Cube::new(n, [lo; 3], [hi; 3], data).map_err(refuse)?,
        ))
    }
}

/// Reads one `NAME { … }` section of exactly `count` entries, handing each entry line to
/// `parse`; `names` are the names it may have (the first one in messages), and `bare` lets a
/// lone `{` open it too. `last` follows the last line read, for errors at the end of the file.
fn read_section<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    last: &mut usize,
    names: &[&str],
    bare: bool,
    count: usize,
    parse: &mut dyn FnMut(&str, usize) -> Result<(), ParseError>,
) -> Result<(), ParseError> {
    let name = names[0];
    let (line, open) = lines
        .next()
        .ok_or_else(|| ParseError::at(*last, format!("the file ends before the {name} section")))?;
    let tokens: Vec<&str> = open.split_ascii_whitespace().collect();
    let named = matches!(tokens[..], [n, "{"] if names.contains(&n));
    if !(named || bare && open == "{") {
        return Err(ParseError::at(
            line,
            format!("expected `{name} {{`, found `{open}`"),
        ));
    }
    *last = line;
    for seen in 0..=count {
        let (line, content) = lines.next().ok_or_else(|| {
            ParseError::invalid_at(
                *last,
                if seen == count {
                    format!("the file ends before the {name} section's closing `}}`")
                } else {
                    format!("the file ends after {seen} of the {name} section's {count} entries")
                },
            )
        })?;
        *last = line;
        if content == "}" {
            if seen < count {
                return Err(ParseError::invalid_at(
                    line,
                    format!("the {name} section holds {seen} entries, `Length` declares {count}"),
                ));
            }
            return Ok(());
        }
        if seen == count {
            return Err(ParseError::invalid_at(
                line,
                format!("the {name} section holds more than the {count} entries `Length` declares"),
            ));
        }
        parse(content, line)?;
    }
    Ok(())
}

/// The kinds of Houdini LUT (`Type`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// `3D`: the cube alone.
    Cube,
    /// `3D+1D`: one pre-curve, then the cube over 0–1.
    PreAndCube,
    /// `C`: one curve for every channel, in an `RGB { … }` section (as OpenColorIO reads it).
    OneCurve,
    /// `RGB`: a curve per channel, in `R`, `G` and `B` sections (as OpenColorIO's Baker writes).
    ThreeCurves,
}

/// The sections of a 1D LUT (`Type C` or `RGB`) after `LUT:`, read as a 1D LUT over `From`.
fn read_curves<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    shape: Shape,
    (lo, hi): (f32, f32),
    (sizes, length_line, length_text): (&[usize], usize, &str),
    text: &str,
) -> Result<Lut, ParseError> {
    let [m] = sizes[..] else {
        return Err(ParseError::at(
            length_line,
            format!("`{length_text}`: a 1D LUT needs one size"),
        ));
    };
    if !(2..=MAX_SHAPER_SIZE).contains(&m) {
        return Err(ParseError::invalid_at(
            length_line,
            format!("1D size {m} is outside 2..={MAX_SHAPER_SIZE}"),
        ));
    }
    let sections: &[&[&str]] = match shape {
        Shape::OneCurve => &[&["RGB", "C"]],
        _ => &[&["R"], &["G"], &["B"]],
    };
    // Shortest line: `0\n` per entry, in every section.
    guard_entries(
        m.saturating_mul(sections.len()),
        2,
        bytes_after(text, length_text),
        length_line,
        "Length",
    )?;
    let mut last = length_line;
    let mut curves: Vec<Vec<f32>> = Vec::with_capacity(sections.len());
    for names in sections {
        let mut curve = Vec::with_capacity(m);
        read_section(lines, &mut last, names, false, m, &mut |content, line| {
            curve.push(parse_floats::<1>(content, line, "1D entry")?[0]);
            Ok(())
        })?;
        curves.push(curve);
    }
    if let Some((line, content)) = lines.next() {
        return Err(ParseError::at(
            line,
            format!("`{content}` after the last section"),
        ));
    }
    let table = (0..m)
        .map(|i| [0, 1, 2].map(|c| curves[c.min(curves.len() - 1)][i]))
        .collect();
    let refuse = |e: Error| ParseError::refused_at(length_line, e);
    Lut::one_dimensional(Shaper::new([lo; 3], [hi; 3], table).map_err(refuse)?).map_err(refuse)
}

pub fn write(lut: &Lut) -> Result<String> {
    let cube = &lut.cube;
    let n = cube.size();
    let unsupported =
        |why: &str| Error::Unsupported(format!("Houdini .lut {why}; write .cube or .clf instead"));
    let mut out = String::with_capacity((n * n * n + 64) * 30);
    let header = |out: &mut String, version: u8, kind: &str, lo: f32, hi: f32, length: String| {
        out.push_str(&format!(
            "Version\t\t{version}\nFormat\t\tany\nType\t\t{kind}\nFrom\t\t"
        ));
        push_f32(out, lo);
        out.push(' ');
        push_f32(out, hi);
        out.push_str(&format!(
            "\nTo\t\t0 1\nBlack\t\t0\nWhite\t\t1\nLength\t\t{length}\nLUT:\n"
        ));
    };
    if let Some(shaper) = lut.as_one_dimensional() {
        let (lo, hi) = shaper
            .uniform_domain()
            .ok_or_else(|| unsupported("holds one input range for all channels"))?;
        let data = shaper.data();
        let one = data.iter().all(|v| v[0] == v[1] && v[1] == v[2]);
        let m = shaper.size();
        header(
            &mut out,
            1,
            if one { "C" } else { "RGB" },
            lo,
            hi,
            m.to_string(),
        );
        let channels: &[(&str, usize)] = if one {
            &[("RGB", 0)]
        } else {
            &[("R", 0), ("G", 1), ("B", 2)]
        };
        for (name, c) in channels {
            out.push_str(&format!("{name} {{\n"));
            for v in data {
                push_f32(&mut out, v[*c]);
                out.push('\n');
            }
            out.push_str("}\n");
        }
        return Ok(out);
    }
    match &lut.shaper {
        None => {
            let (lo, hi) = cube
                .uniform_domain()
                .ok_or_else(|| unsupported("holds one input range for all channels"))?;
            if (lo, hi) == (0.0, 1.0) {
                header(&mut out, 2, "3D", lo, hi, n.to_string());
                out.push_str("{\n");
            } else {
                // OpenColorIO ignores `From` in a Type 3D file (Houdini clamps to it and maps it
                // onto the cube), so another range goes in as a two-point, linear pre-curve.
                header(&mut out, 3, "3D+1D", lo, hi, format!("{n} 2"));
                out.push_str("Pre {\n0\n1\n}\n3D {\n");
            }
        }
        Some(shaper) => {
            let (lo, hi) = shaper
                .uniform_domain()
                .ok_or_else(|| unsupported("holds one input range for all channels"))?;
            if shaper.data().iter().any(|v| v[0] != v[1] || v[1] != v[2]) {
                return Err(unsupported(
                    "holds one 1D curve for all channels, and this shaper has three",
                ));
            }
            if cube.domain_min != [0.0; 3] || cube.domain_max != [1.0; 3] {
                return Err(unsupported(
                    "holds the 3D part of a 3D+1D LUT over 0–1 only",
                ));
            }
            header(
                &mut out,
                3,
                "3D+1D",
                lo,
                hi,
                format!("{n} {}", shaper.size()),
            );
            out.push_str("Pre {\n");
            for v in shaper.data() {
                push_f32(&mut out, v[0]);
                out.push('\n');
            }
            out.push_str("}\n3D {\n");
        }
    }
    for v in cube.data() {
        push_triple(&mut out, *v);
    }
    out.push_str("}\n");
    Ok(out)
}
