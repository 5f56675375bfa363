//! FilmLight Truelight `.cub` (read by OpenColorIO, written by its Baker):
//!
//! ```text
//! # Truelight Cube v2.0
//! # lutLength 1024
//! # iDims     3
//! # oDims     3
//! # width     33 33 33
//!
//! # InputLUT
//! 0 0 0          (lutLength rows: the 0–1 input's lattice coordinate, 0..width-1, per channel)
//! …
//!
//! # Cube
//! r g b          (red fastest)
//! …
//! # end
//! ```
//!
//! The input domain is 0–1. The input LUT becomes a shaper in front of a cube over
//! `0..width-1`; a two-point one from 0 to `width-1` is the identity and reads as no shaper.

use super::text::{
    bytes_after, guard_entries, parse_cube_size, parse_floats, parse_usize, push_triple,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_SHAPER_SIZE};

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let (mut input_len, mut width, mut dims_line, mut last) = (None, None, 0, 0);
    let mut input: Vec<Rgb> = Vec::new();
    let mut data: Vec<Rgb> = Vec::new();
    let mut section = None;
    for (line, content) in lines.by_ref() {
        last = line;
        let Some(keyword) = content.strip_prefix('#') else {
            let (target, count) = match section {
                Some("InputLUT") => (&mut input, input_len.unwrap_or(0)),
                Some("Cube") => (&mut data, width.map_or(0, |n: usize| n * n * n)),
                _ => {
                    return Err(ParseError::at(
                        line,
                        format!("`{content}` outside the InputLUT and Cube sections"),
                    ))
                }
            };
            if target.len() == count {
                return Err(ParseError::invalid_at(
                    line,
                    format!("more than the {count} rows the header declares"),
                ));
            }
            target.push(parse_floats::<3>(content, line, "row")?);
            continue;
        };
        let mut tokens = keyword.split_ascii_whitespace();
        let key = tokens.next().unwrap_or_default();
        let args: Vec<&str> = tokens.collect();
        match key {
            "lutLength" => {
                let n = parse_usize(args.first().copied().unwrap_or(""), line, "lutLength")?;
                if !(2..=MAX_SHAPER_SIZE).contains(&n) {
                    return Err(ParseError::invalid_at(
                        line,
                        format!("lutLength {n} is outside 2..={MAX_SHAPER_SIZE}"),
                    ));
                }
                guard_entries(n, 6, bytes_after(text, content), line, "lutLength")?;
                input_len = Some(n);
            }
            "iDims" | "oDims" if args != ["3"] => {
                return Err(ParseError::invalid_at(
                    line,
                    format!("`{content}`: Kiln reads 3 input and 3 output dimensions"),
                ));
            }
            "width" => {
                let n = parse_cube_size(&args.join(" "), line, limits)?;
                guard_entries(n * n * n, 6, bytes_after(text, content), line, "width")?;
                (width, dims_line) = (Some(n), line);
            }
            "InputLUT" if input_len.is_none() => {
                return Err(ParseError::at(
                    line,
                    "an InputLUT without a `lutLength` line before it",
                ));
            }
            "InputLUT" | "Cube" => {
                if key == "Cube" && width.is_none() {
                    return Err(ParseError::at(
                        line,
                        "a Cube without a `width` line before it",
                    ));
                }
                section = Some(if key == "Cube" { "Cube" } else { "InputLUT" });
            }
            "end" => break,
            // The title line and comments.
            _ => {}
        }
    }
    if let Some((line, content)) = lines.next() {
        return Err(ParseError::at(line, format!("`{content}` after `# end`")));
    }
    let n = width.ok_or_else(|| ParseError::at(last.max(1), "no `# width` line"))?;
    let short = |what: &str, got: usize, want: usize| {
        ParseError::invalid_at(
            last,
            format!("{got} {what} rows, but the header declares {want}"),
        )
    };
    if data.len() != n * n * n {
        return Err(short("Cube", data.len(), n * n * n));
    }
    if let Some(len) = input_len.filter(|len| *len != input.len()) {
        return Err(short("InputLUT", input.len(), len));
    }
    let refuse = |e: Error| ParseError::refused_at(dims_line, e);
    let top = (n - 1) as f32;
    let identity_input = input.is_empty() || input == [[0.0; 3], [top; 3]];
    if identity_input {
        return Ok(Lut::new(
            Cube::new(n, [0.0; 3], [1.0; 3], data).map_err(refuse)?,
        ));
    }
    let mut lut = Lut::new(Cube::new(n, [0.0; 3], [top; 3], data).map_err(refuse)?);
    lut.shaper = Some(Shaper::new([0.0; 3], [1.0; 3], input).map_err(refuse)?);
    Ok(lut)
}

pub fn write(lut: &Lut) -> Result<String> {
    let cube = &lut.cube;
    let n = cube.size();
    let top = (n - 1) as f64;
    // The input LUT in lattice coordinates: the shaper's outputs placed on the cube's lattice.
    let input: Vec<Rgb> = match &lut.shaper {
        None => {
            super::require_unit_domain(lut, "Truelight .cub")?;
            vec![[0.0; 3], [top as f32; 3]]
        }
        Some(shaper) => {
            if shaper.domain_min != [0.0; 3] || shaper.domain_max != [1.0; 3] {
                return Err(Error::Unsupported(
                    "Truelight .cub holds only a 0–1 input domain; write .cube, .csp or .clf instead".into(),
                ));
            }
            let (lo, hi) = (cube.domain_min, cube.domain_max);
            shaper
                .data()
                .iter()
                .map(|v| {
                    [0, 1, 2].map(|c| {
                        let t = (f64::from(v[c]) - f64::from(lo[c]))
                            / (f64::from(hi[c]) - f64::from(lo[c]));
                        (t * top) as f32
                    })
                })
                .collect()
        }
    };
    let mut out = String::with_capacity((n * n * n + input.len() + 16) * 30);
    out.push_str(&format!(
        "# Truelight Cube v2.0\n# lutLength {}\n# iDims 3\n# oDims 3\n# width {n} {n} {n}\n\n# InputLUT\n",
        input.len()
    ));
    for v in &input {
        push_triple(&mut out, *v);
    }
    out.push_str("\n# Cube\n");
    for v in cube.data() {
        push_triple(&mut out, *v);
    }
    out.push_str("# end\n");
    Ok(out)
}
