//! `.clf`: the Academy Common LUT Format (ACES S-2014-006, CLF 3.0). Kiln writes a
//! `ProcessList` of `Range` (the input domain to 0–1), an optional `LUT1D` shaper, and a
//! `LUT3D` (blue fastest). It reads the same nodes, in that order, at any bit depth.

use roxmltree::{Document, Node};

use super::text::push_f32;
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_CUBE_SIZE, MAX_SHAPER_SIZE};
use crate::xml::{check_depth, line_of};

fn bit_depth_scale(depth: &str, line: usize) -> Result<f64, ParseError> {
    Ok(match depth {
        "8i" => 255.0,
        "10i" => 1023.0,
        "12i" => 4095.0,
        "16i" => 65535.0,
        "16f" | "32f" => 1.0,
        other => return Err(ParseError::at(line, format!("unknown bit depth `{other}`"))),
    })
}

fn child_f64(node: Node, name: &str, doc: &Document) -> Result<Option<f64>, ParseError> {
    match node.children().find(|c| c.has_tag_name(name)) {
        None => Ok(None),
        Some(c) => {
            let text = c.text().unwrap_or("").trim();
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Some)
                .ok_or_else(|| {
                    ParseError::at(
                        line_of(doc, c),
                        format!("<{name}> `{text}` is not a finite number"),
                    )
                })
        }
    }
}

/// The numbers of an `<Array dim="...">`, checked against the declared dimensions. For a
/// `LUT3D` (`lattice` given) the dimensions are checked as a lattice size, and against the
/// limits, before any number is read.
fn array_values(
    node: Node,
    doc: &Document,
    expect_dims: usize,
    lattice: Option<&ReadLimits>,
) -> Result<(Vec<usize>, Vec<f32>), ParseError> {
    let line = line_of(doc, node);
    let array = node
        .children()
        .find(|c| c.has_tag_name("Array"))
        .ok_or_else(|| {
            ParseError::at(line, format!("<{}> has no <Array>", node.tag_name().name()))
        })?;
    let aline = line_of(doc, array);
    let dim_text = array
        .attribute("dim")
        .ok_or_else(|| ParseError::at(aline, "<Array> has no dim attribute"))?;
    let dims: Vec<usize> = dim_text
        .split_ascii_whitespace()
        .map(|t| {
            t.parse::<usize>()
                .map_err(|_| ParseError::at(aline, format!("dim `{dim_text}` is not integers")))
        })
        .collect::<Result<_, _>>()?;
    let channels = dims.last().copied().unwrap_or(0);
    let one_channel_ok = expect_dims == 2 && channels == 1;
    if dims.len() != expect_dims || !(channels == 3 || one_channel_ok) {
        let ending = if expect_dims == 2 { "1 or 3" } else { "3" };
        return Err(ParseError::at(
            aline,
            format!("dim `{dim_text}` should have {expect_dims} values ending in {ending}"),
        ));
    }
    if let Some(limits) = lattice {
        let n = dims[0];
        if dims[1] != n || dims[2] != n || !(2..=MAX_CUBE_SIZE).contains(&n) {
            return Err(ParseError::at(
                line,
                format!(
                    "LUT3D dims {:?} must be equal and in 2..={MAX_CUBE_SIZE}",
                    &dims[..3]
                ),
            ));
        }
        limits.check_cube_size(n, Some(aline))?;
    }
    let entries = dims[..dims.len() - 1]
        .iter()
        .try_fold(1usize, |a, b| a.checked_mul(*b))
        .ok_or_else(|| ParseError::at(aline, format!("dim `{dim_text}` overflows")))?;
    let text = array.text().unwrap_or("");
    // Each number takes at least two bytes ("0 "): refuse a dim the text cannot hold.
    if entries.saturating_mul(2 * channels) > text.len() + 1 {
        return Err(ParseError::invalid_at(
            aline,
            format!(
                "dim `{dim_text}` declares {entries} entries but the array holds at most {}",
                text.len() / 6
            ),
        ));
    }
    // Errors name the line a bad number is on, counted from where the array's text starts.
    let first_line = array
        .first_child()
        .filter(|c| c.is_text())
        .map_or(aline, |t| line_of(doc, t));
    let mut values = Vec::with_capacity(entries * channels);
    for (i, row) in text.lines().enumerate() {
        let line = first_line + i;
        for token in row.split_ascii_whitespace() {
            let v: f32 = token.parse().map_err(|_| {
                ParseError::at(line, format!("`{token}` in <Array> is not a number"))
            })?;
            if !v.is_finite() {
                return Err(ParseError::invalid_at(
                    line,
                    format!("`{token}` in <Array> is not finite"),
                ));
            }
            values.push(v);
        }
    }
    if values.len() != entries * channels {
        return Err(ParseError::invalid_at(
            aline,
            format!(
                "<Array dim=\"{dim_text}\"> needs {} values, found {}",
                entries * channels,
                values.len()
            ),
        ));
    }
    if channels == 1 {
        values = values.iter().flat_map(|v| [*v; 3]).collect();
    }
    Ok((dims, values))
}

struct Range {
    lo: f64,
    hi: f64,
    line: usize,
}

fn read_range(node: Node, doc: &Document) -> Result<Range, ParseError> {
    let line = line_of(doc, node);
    let in_scale = bit_depth_scale(node.attribute("inBitDepth").unwrap_or("32f"), line)?;
    let out_scale = bit_depth_scale(node.attribute("outBitDepth").unwrap_or("32f"), line)?;
    let get = |name: &str| child_f64(node, name, doc);
    let (Some(min_in), Some(max_in), Some(min_out), Some(max_out)) = (
        get("minInValue")?,
        get("maxInValue")?,
        get("minOutValue")?,
        get("maxOutValue")?,
    ) else {
        return Err(ParseError::invalid_at(
            line,
            "<Range> needs minInValue, maxInValue, minOutValue and maxOutValue",
        ));
    };
    let (min_in, max_in, min_out, max_out) = (
        min_in / in_scale,
        max_in / in_scale,
        min_out / out_scale,
        max_out / out_scale,
    );
    if !(max_in > min_in && max_out > min_out) {
        return Err(ParseError::at(line, "<Range> must increase"));
    }
    // Inputs that land on 0 and 1 after the range.
    let at = |t: f64| min_in + (t - min_out) * (max_in - min_in) / (max_out - min_out);
    Ok(Range {
        lo: at(0.0),
        hi: at(1.0),
        line,
    })
}

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    check_depth(text)?;
    let doc = Document::parse(text)
        .map_err(|e| ParseError::at(e.pos().row as usize, format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    if !root.has_tag_name("ProcessList") {
        return Err(ParseError::at(
            line_of(&doc, root),
            format!(
                "the root element is <{}>, not <ProcessList>",
                root.tag_name().name()
            ),
        ));
    }
    let mut ranges: Vec<Range> = Vec::new();
    let mut shaper: Option<(Vec<Rgb>, usize, Option<Range>)> = None;
    let mut cube: Option<Cube> = None;
    for node in root.children().filter(Node::is_element) {
        let line = line_of(&doc, node);
        if cube.is_some() {
            return Err(ParseError::at(
                line,
                format!(
                    "<{}> after <LUT3D> is not supported",
                    node.tag_name().name()
                ),
            ));
        }
        match node.tag_name().name() {
            "Description" | "Info" | "InputDescriptor" | "OutputDescriptor" => {}
            "Range" => ranges.push(read_range(node, &doc)?),
            "LUT1D" => {
                if shaper.is_some() {
                    return Err(ParseError::at(line, "only one <LUT1D> is supported"));
                }
                if node.attribute("halfDomain").is_some() || node.attribute("rawHalfs").is_some() {
                    return Err(ParseError::at(
                        line,
                        "<LUT1D> with halfDomain or rawHalfs is not supported",
                    ));
                }
                let out_scale =
                    bit_depth_scale(node.attribute("outBitDepth").unwrap_or("32f"), line)?;
                let (dims, values) = array_values(node, &doc, 2, None)?;
                if !(2..=MAX_SHAPER_SIZE).contains(&dims[0]) {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("LUT1D size {} is outside 2..={MAX_SHAPER_SIZE}", dims[0]),
                    ));
                }
                let table = values
                    .chunks_exact(3)
                    .map(|v| [v[0], v[1], v[2]].map(|c| (f64::from(c) / out_scale) as f32))
                    .collect();
                shaper = Some((table, line, ranges.pop()));
                if !ranges.is_empty() {
                    return Err(ParseError::at(
                        line,
                        "more than one <Range> before <LUT1D> is not supported",
                    ));
                }
            }
            "LUT3D" => {
                let out_scale =
                    bit_depth_scale(node.attribute("outBitDepth").unwrap_or("32f"), line)?;
                let (dims, values) = array_values(node, &doc, 4, Some(limits))?;
                let n = dims[0];
                let blue_fastest: Vec<Rgb> = values
                    .chunks_exact(3)
                    .map(|v| [v[0], v[1], v[2]].map(|c| (f64::from(c) / out_scale) as f32))
                    .collect();
                let (lo, hi) = match ranges.pop() {
                    Some(r) => (r.lo as f32, r.hi as f32),
                    None => (0.0, 1.0),
                };
                if let Some(extra) = ranges.first() {
                    return Err(ParseError::at(
                        extra.line,
                        "more than one <Range> before <LUT3D> is not supported",
                    ));
                }
                let data = Cube::blue_fastest_to_red_fastest(n, &blue_fastest);
                cube = Some(
                    Cube::new(n, [lo; 3], [hi; 3], data)
                        .map_err(|e| ParseError::refused_at(line, e))?,
                );
            }
            other => {
                return Err(ParseError::at(
                    line,
                    format!(
                        "CLF node <{other}> is not supported (Kiln reads Range, LUT1D and LUT3D)"
                    ),
                ));
            }
        }
    }
    let cube = cube.ok_or_else(|| ParseError::whole("the ProcessList has no <LUT3D>"))?;
    let shaper = match shaper {
        None => None,
        Some((table, line, range)) => {
            let (lo, hi) = range.map_or((0.0, 1.0), |r| (r.lo as f32, r.hi as f32));
            Some(
                Shaper::new([lo; 3], [hi; 3], table)
                    .map_err(|e| ParseError::refused_at(line, e))?,
            )
        }
    };
    let title = root
        .children()
        .find(|c| c.has_tag_name("Description"))
        .and_then(|d| d.text())
        .map(|t| t.trim().to_string());
    Ok(Lut {
        title,
        shaper,
        cube,
    })
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn push_range(out: &mut String, lo: f32, hi: f32) {
    out.push_str("  <Range inBitDepth=\"32f\" outBitDepth=\"32f\">\n    <minInValue>");
    push_f32(out, lo);
    out.push_str("</minInValue>\n    <maxInValue>");
    push_f32(out, hi);
    out.push_str("</maxInValue>\n    <minOutValue>0</minOutValue>\n    <maxOutValue>1</maxOutValue>\n  </Range>\n");
}

fn push_rows<'a>(out: &mut String, rows: impl Iterator<Item = Rgb> + 'a) {
    for v in rows {
        out.push_str("      ");
        super::text::push_triple(out, v);
    }
}

pub fn write(lut: &Lut) -> Result<String> {
    let cube = &lut.cube;
    let n = cube.size();
    let uniform = |d: Option<(f32, f32)>, what: &str| {
        d.ok_or_else(|| Error::Unsupported(format!("CLF's Range holds one {what} domain for all channels; this LUT's differs per channel (use .cube or .csp)")))
    };
    let (c_lo, c_hi) = uniform(cube.uniform_domain(), "3D")?;
    let mut out = String::with_capacity(n * n * n * 36 + 4096);
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ProcessList id=\"kiln-lut\" compCLFversion=\"3.0\">\n");
    // The title, when there is one, is the Description (which the reader takes as the title).
    if let Some(title) = &lut.title {
        out.push_str(&format!("  <Description>{}</Description>\n", escape(title)));
    }
    out.push_str("  <!-- Written by Kiln lut-tools -->\n");
    match &lut.shaper {
        None => push_range(&mut out, c_lo, c_hi),
        Some(shaper) => {
            let (s_lo, s_hi) = uniform(shaper.uniform_domain(), "1D")?;
            push_range(&mut out, s_lo, s_hi);
            out.push_str(&format!("  <LUT1D interpolation=\"linear\" inBitDepth=\"32f\" outBitDepth=\"32f\">\n    <Array dim=\"{} 3\">\n", shaper.size()));
            // The 1D outputs address the cube in 0–1.
            let normalise = |v: f32| {
                if c_lo == 0.0 && c_hi == 1.0 {
                    v
                } else {
                    ((f64::from(v) - f64::from(c_lo)) / f64::from(c_hi - c_lo)) as f32
                }
            };
            push_rows(&mut out, shaper.data().iter().map(|v| v.map(normalise)));
            out.push_str("    </Array>\n  </LUT1D>\n");
        }
    }
    out.push_str(&format!(
        "  <LUT3D inBitDepth=\"32f\" outBitDepth=\"32f\">\n    <Array dim=\"{n} {n} {n} 3\">\n"
    ));
    push_rows(&mut out, cube.blue_fastest().map(|(_, v)| v));
    out.push_str("    </Array>\n  </LUT3D>\n</ProcessList>\n");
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
            "<ProcessList>{}{}</ProcessList>",
            "<Info>".repeat(100_000),
            "</Info>".repeat(100_000)
        );
        let err = read(&deep).expect_err("too deep");
        assert!(err.message.contains("nested deeper"), "{err:?}");
    }
}
