//! `.cube`: the Iridas/Adobe format (Adobe Cube LUT Specification 1.0: `LUT_3D_SIZE`,
//! `DOMAIN_MIN`, `DOMAIN_MAX`, red-fastest data) and DaVinci Resolve's variant (`LUT_1D_SIZE` +
//! `LUT_1D_INPUT_RANGE` shaper before `LUT_3D_SIZE` + `LUT_3D_INPUT_RANGE`; the 1D data comes
//! first). A 1D-only file becomes a shaper in front of a size-2 identity cube, which is exact.

use std::iter::Peekable;

use super::text::{
    bytes_after, content_lines, guard_entries, parse_floats, parse_triple_lines, parse_usize,
    push_f32, push_triple,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_SHAPER_SIZE};

/// Shortest possible data line: `0 0 0\n`.
const MIN_LINE: usize = 6;

#[derive(Default)]
struct Header {
    title: Option<String>,
    size_3d: Option<usize>,
    size_1d: Option<usize>,
    domain_min: Option<[f32; 3]>,
    domain_max: Option<[f32; 3]>,
    range_3d: Option<[f32; 2]>,
    range_1d: Option<[f32; 2]>,
    /// The last keyword line (0 when there is none).
    last_line: usize,
}

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text).peekable();
    let header = read_header(&mut lines, limits)?;
    header.validate()?;
    let (values, first_data_line) = read_entries(text, &mut lines, &header)?;
    assemble(header, values, first_data_line)
}

/// The keyword lines, up to the first line that starts with a number.
fn read_header<'a>(
    lines: &mut Peekable<impl Iterator<Item = (usize, &'a str)>>,
    limits: &ReadLimits,
) -> Result<Header, ParseError> {
    let mut header = Header::default();
    while let Some(&(line, l)) = lines.peek() {
        let first = l.as_bytes()[0];
        if first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.') {
            break;
        }
        lines.next();
        header.last_line = line;
        let (keyword, rest) = l.split_once(char::is_whitespace).unwrap_or((l, ""));
        let rest = rest.trim();
        match keyword {
            "TITLE" => header.title = Some(rest.trim_matches('"').to_string()),
            "LUT_3D_SIZE" => {
                let n = parse_usize(rest, line, "LUT_3D_SIZE")?;
                limits.check_lattice("LUT_3D_SIZE", n, line)?;
                header.size_3d = Some(n);
            }
            "LUT_1D_SIZE" => {
                let n = parse_usize(rest, line, "LUT_1D_SIZE")?;
                if !(2..=MAX_SHAPER_SIZE).contains(&n) {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("LUT_1D_SIZE {n} is outside 2..={MAX_SHAPER_SIZE}"),
                    ));
                }
                header.size_1d = Some(n);
            }
            "DOMAIN_MIN" => header.domain_min = Some(parse_floats::<3>(rest, line, "DOMAIN_MIN")?),
            "DOMAIN_MAX" => header.domain_max = Some(parse_floats::<3>(rest, line, "DOMAIN_MAX")?),
            "LUT_3D_INPUT_RANGE" => {
                header.range_3d = Some(parse_floats::<2>(rest, line, "LUT_3D_INPUT_RANGE")?)
            }
            "LUT_1D_INPUT_RANGE" => {
                header.range_1d = Some(parse_floats::<2>(rest, line, "LUT_1D_INPUT_RANGE")?)
            }
            "LUT_IN_VIDEO_RANGE" | "LUT_OUT_VIDEO_RANGE" => {
                return Err(ParseError::at(
                    line,
                    format!("{keyword} (video-range scaling) is not supported"),
                ));
            }
            other => return Err(ParseError::at(line, format!("unknown keyword `{other}`"))),
        }
    }
    Ok(header)
}

impl Header {
    /// The keywords that cannot go together, and at least one table size.
    fn validate(&self) -> Result<(), ParseError> {
        if self.size_3d.is_none() && self.size_1d.is_none() {
            return Err(ParseError::at(
                self.last_line.max(1),
                "no LUT_3D_SIZE or LUT_1D_SIZE before the data",
            ));
        }
        let iridas_domain = self.domain_min.is_some() || self.domain_max.is_some();
        if iridas_domain && (self.range_1d.is_some() || self.range_3d.is_some()) {
            return Err(ParseError::whole(
                "DOMAIN_MIN/MAX (Iridas) and LUT_*_INPUT_RANGE (Resolve) cannot be mixed",
            ));
        }
        if self.size_1d.is_some() && self.size_3d.is_some() && iridas_domain {
            return Err(ParseError::whole(
                "a file with both a 1D and a 3D table must use LUT_1D/3D_INPUT_RANGE",
            ));
        }
        Ok(())
    }

    /// The number of entries the data holds: the 1D table's, then the 3D table's.
    fn entries(&self) -> usize {
        self.size_1d.unwrap_or(0) + self.size_3d.map_or(0, |n| n * n * n)
    }
}

/// Every data line as three numbers, checked against the count the header declares, and the
/// line the data starts on.
fn read_entries<'a>(
    text: &str,
    lines: &mut Peekable<impl Iterator<Item = (usize, &'a str)>>,
    header: &Header,
) -> Result<(Vec<Rgb>, usize), ParseError> {
    let last_line = header.last_line;
    let bytes_left = lines
        .peek()
        .map(|(_, l)| l.len() + bytes_after(text, l))
        .unwrap_or(0);
    let entries = header.entries();
    guard_entries(
        entries,
        MIN_LINE,
        bytes_left,
        last_line.max(1),
        "the header",
    )?;

    // The data: parsed in parallel, then split into the 1D and 3D tables.
    let (start, first_data_line) = match lines.peek() {
        Some(&(line, l)) => (l.as_ptr() as usize - text.as_ptr() as usize, line),
        None => (text.len(), last_line + 1),
    };
    let values = parse_triple_lines(text, start, first_data_line, "entry")?;
    if values.len() != entries {
        let last_line_no = text.lines().count().max(1);
        let message = if values.len() < entries {
            format!(
                "expected {entries} entries, the file ends after {}",
                values.len()
            )
        } else {
            format!(
                "{} entries, more than the {entries} the header declares",
                values.len()
            )
        };
        return Err(ParseError::invalid_at(last_line_no, message));
    }
    Ok((values, first_data_line))
}

/// The shaper (Resolve's 1D table) and the cube, over the header's domains.
fn assemble(
    header: Header,
    mut values: Vec<Rgb>,
    first_data_line: usize,
) -> Result<Lut, ParseError> {
    let domain = |range: Option<[f32; 2]>| -> ([f32; 3], [f32; 3]) {
        match range {
            Some([lo, hi]) => ([lo; 3], [hi; 3]),
            None => (
                header.domain_min.unwrap_or([0.0; 3]),
                header.domain_max.unwrap_or([1.0; 3]),
            ),
        }
    };
    let at_line = |line: usize| move |e: Error| ParseError::refused_at(line, e);

    let cube_data = values.split_off(header.size_1d.unwrap_or(0));
    let shaper = match header.size_1d {
        Some(_) => {
            let (lo, hi) = domain(header.range_1d);
            Some(Shaper::new(lo, hi, values).map_err(at_line(first_data_line))?)
        }
        None => None,
    };
    let Some(n) = header.size_3d else {
        // 1D only: the shaper's outputs go through an identity cube spanning them.
        let shaper = shaper.ok_or_else(|| ParseError::whole("no LUT_1D_SIZE or LUT_3D_SIZE"))?;
        let mut lut = Lut::one_dimensional(shaper).map_err(at_line(first_data_line))?;
        lut.title = header.title;
        return Ok(lut);
    };
    let (lo, hi) = domain(header.range_3d);
    let cube = Cube::new(n, lo, hi, cube_data).map_err(at_line(first_data_line))?;
    Ok(Lut {
        title: header.title,
        shaper,
        cube,
    })
}

pub fn write(lut: &Lut) -> Result<String> {
    let cube = &lut.cube;
    let n = cube.size();
    let mut out = String::with_capacity((n * n * n + 4096) * 30);
    out.push_str("# Written by Kiln lut-tools\n");
    if let Some(title) = &lut.title {
        let title = title.replace(['"', '\n', '\r'], " ");
        if lut.shaper.is_some() {
            // Resolve-style readers (OpenColorIO's among them) refuse TITLE next to LUT_1D_SIZE.
            out.push_str(&format!("# TITLE \"{title}\"\n"));
        } else {
            out.push_str(&format!("TITLE \"{title}\"\n"));
        }
    }
    match &lut.shaper {
        None => {
            out.push_str(&format!("LUT_3D_SIZE {n}\n"));
            for (keyword, v) in [
                ("DOMAIN_MIN", cube.domain_min),
                ("DOMAIN_MAX", cube.domain_max),
            ] {
                out.push_str(keyword);
                out.push(' ');
                push_triple(&mut out, v);
            }
        }
        Some(shaper) => {
            let range = |r: Option<(f32, f32)>, what: &str| {
                r.ok_or_else(|| Error::Unsupported(format!("Resolve .cube holds one {what} input range for all channels; this LUT's differs per channel (use .clf or .csp)")))
            };
            let (s_lo, s_hi) = range(shaper.uniform_domain(), "1D")?;
            if lut.as_one_dimensional().is_some() {
                // A 1D LUT: the curves alone, as Resolve writes them.
                out.push_str(&format!(
                    "LUT_1D_SIZE {}\nLUT_1D_INPUT_RANGE ",
                    shaper.size()
                ));
                push_pair(&mut out, s_lo, s_hi);
                for v in shaper.data() {
                    push_triple(&mut out, *v);
                }
                return Ok(out);
            }
            let (c_lo, c_hi) = range(cube.uniform_domain(), "3D")?;
            out.push_str(&format!(
                "LUT_1D_SIZE {}\nLUT_1D_INPUT_RANGE ",
                shaper.size()
            ));
            push_pair(&mut out, s_lo, s_hi);
            out.push_str(&format!("LUT_3D_SIZE {n}\nLUT_3D_INPUT_RANGE "));
            push_pair(&mut out, c_lo, c_hi);
            for v in shaper.data() {
                push_triple(&mut out, *v);
            }
        }
    }
    for v in cube.data() {
        push_triple(&mut out, *v);
    }
    Ok(out)
}

fn push_pair(out: &mut String, a: f32, b: f32) {
    push_f32(out, a);
    out.push(' ');
    push_f32(out, b);
    out.push('\n');
}

/// Iridas `.itx`: `LUT_3D_SIZE` and the entries, red fastest, over 0–1 (what OpenColorIO reads
/// and its Baker writes). It reads through [`read`], whose grammar it is a subset of.
pub fn write_itx(lut: &Lut) -> Result<String> {
    super::require_unit_domain(lut, ".itx")?;
    let cube = &lut.cube;
    let n = cube.size();
    let mut out = String::with_capacity((n * n * n + 64) * 30);
    out.push_str(&format!("# Written by Kiln lut-tools\nLUT_3D_SIZE {n}\n"));
    for v in cube.data() {
        push_triple(&mut out, *v);
    }
    Ok(out)
}
