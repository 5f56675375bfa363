//! `.csp` (Rising Sun Research Cinespace): `CSPLUTV100`, `3D`, an optional metadata block, a
//! pre-LUT per channel (point count, input values, output values), the size line, then
//! red-fastest entries. A two-point pre-LUT is a linear map and carries the LUT's domain
//! (`0 2` → `0 1` for the talk's 0–2 input); a longer one is read as a 1D shaper, interpolated
//! linearly as colour-science does (OpenColorIO fits a cubic spline instead: for Kiln's dense
//! 4096-point pre-LUTs the two agree within 1e-6, for sparse foreign ones they can differ).
//! Non-uniform pre-LUTs are resampled onto 65536 uniform points.

use super::text::{
    bytes_after, content_lines, guard_entries, parse_f32, parse_usize, push_f32, push_triple,
    read_triples,
};
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Shaper, MAX_CUBE_SIZE, MAX_SHAPER_SIZE};

/// Entries of the uniform table a non-uniform pre-LUT is resampled to.
const RESAMPLED_PRELUT: usize = 65536;

/// Linear interpolation through a pre-LUT's points (inputs increase; clamped at the ends).
fn polyline(p: &PreLut, x: f64) -> f64 {
    let i = p
        .inputs
        .partition_point(|v| f64::from(*v) <= x)
        .clamp(1, p.inputs.len() - 1);
    let (x0, x1) = (f64::from(p.inputs[i - 1]), f64::from(p.inputs[i]));
    let (y0, y1) = (f64::from(p.outputs[i - 1]), f64::from(p.outputs[i]));
    let t = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    y0 + t * (y1 - y0)
}

struct PreLut {
    inputs: Vec<f32>,
    outputs: Vec<f32>,
    line: usize,
}

pub fn read(text: &str) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text).peekable();
    let mut last = 0;
    let mut next = |what: &str| -> Result<(usize, &str), ParseError> {
        let item = lines
            .next()
            .ok_or_else(|| ParseError::at(last.max(1), format!("the file ends before {what}")))?;
        last = item.0;
        Ok(item)
    };
    let (l, magic) = next("the header")?;
    if magic != "CSPLUTV100" {
        return Err(ParseError::at(
            l,
            format!("expected `CSPLUTV100`, found `{magic}`"),
        ));
    }
    let (l, kind) = next("the LUT type")?;
    if kind != "3D" {
        return Err(ParseError::at(
            l,
            format!("only 3D .csp files are read, found `{kind}`"),
        ));
    }
    let mut title = None;
    let mut prelut_start = next("the pre-LUT")?;
    if prelut_start.1 == "BEGIN METADATA" {
        loop {
            let (_, l) = next("END METADATA")?;
            if l == "END METADATA" {
                break;
            }
            title.get_or_insert_with(|| l.to_string());
        }
        prelut_start = next("the pre-LUT")?;
    }
    let mut preluts = Vec::with_capacity(3);
    for channel in 0..3 {
        let (l, count_text) = if channel == 0 {
            prelut_start
        } else {
            next("the pre-LUT")?
        };
        let count = parse_usize(count_text, l, "pre-LUT point count")?;
        if !(2..=MAX_SHAPER_SIZE).contains(&count) {
            return Err(ParseError::at(
                l,
                format!("pre-LUT point count {count} is outside 2..={MAX_SHAPER_SIZE}"),
            ));
        }
        let mut row = |what: &str| -> Result<Vec<f32>, ParseError> {
            let (line, values) = next(what)?;
            let v: Vec<f32> = values
                .split_ascii_whitespace()
                .map(|t| parse_f32(t, line, what))
                .collect::<Result<_, _>>()?;
            if v.len() != count {
                return Err(ParseError::at(
                    line,
                    format!("{what}: expected {count} values, found {}", v.len()),
                ));
            }
            Ok(v)
        };
        let inputs = row("pre-LUT inputs")?;
        let outputs = row("pre-LUT outputs")?;
        if inputs.windows(2).any(|w| w[1] <= w[0]) {
            return Err(ParseError::at(l + 1, "pre-LUT inputs must increase"));
        }
        preluts.push(PreLut {
            inputs,
            outputs,
            line: l,
        });
    }
    let (l, size_line) = next("the size line")?;
    let sizes: Vec<usize> = size_line
        .split_ascii_whitespace()
        .map(|t| parse_usize(t, l, "size"))
        .collect::<Result<_, _>>()?;
    let n = match sizes[..] {
        [a, b, c] if a == b && b == c => a,
        _ => {
            return Err(ParseError::at(
                l,
                format!("expected three equal sizes, found `{size_line}`"),
            ))
        }
    };
    if !(2..=MAX_CUBE_SIZE).contains(&n) {
        return Err(ParseError::at(
            l,
            format!("size {n} is outside 2..={MAX_CUBE_SIZE}"),
        ));
    }
    guard_entries(
        n * n * n,
        6,
        bytes_after(text, size_line),
        l,
        "the size line",
    )?;
    let (data, end) = read_triples(&mut lines, n * n * n, "3D entry", l)?;
    if let Some((line, _)) = lines.next() {
        return Err(ParseError::at(
            line,
            "more entries than the size line declares",
        ));
    }
    let to_err = |line: usize| move |e: Error| ParseError::at(line, e.to_string());

    if preluts.iter().all(|p| p.inputs.len() == 2) {
        // Linear pre-LUTs: the cube's domain is where they reach 0 and 1.
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for (c, p) in preluts.iter().enumerate() {
            let (x0, x1, y0, y1) = (
                f64::from(p.inputs[0]),
                f64::from(p.inputs[1]),
                f64::from(p.outputs[0]),
                f64::from(p.outputs[1]),
            );
            if y1 <= y0 {
                return Err(ParseError::at(
                    p.line,
                    "a pre-LUT whose outputs do not increase is not supported",
                ));
            }
            let at = |t: f64| (x0 + (t - y0) * (x1 - x0) / (y1 - y0)) as f32;
            lo[c] = at(0.0);
            hi[c] = at(1.0);
        }
        let cube = Cube::new(n, lo, hi, data).map_err(to_err(end))?;
        return Ok(Lut {
            title,
            shaper: None,
            cube,
        });
    }
    let size = preluts[0].inputs.len();
    let uniform = preluts.iter().all(|p| {
        p.inputs.len() == size && {
            let (a, b) = (p.inputs[0], p.inputs[size - 1]);
            let step = (b - a) / (size - 1) as f32;
            p.inputs.iter().enumerate().all(|(i, x)| {
                (x - (a + step * i as f32)).abs() <= 1e-5 * step.abs().max(1e-30) * size as f32
            })
        }
    });
    let lo = [0, 1, 2].map(|c| preluts[c].inputs[0]);
    let hi = [0, 1, 2].map(|c| *preluts[c].inputs.last().unwrap_or(&1.0));
    let table = if uniform {
        (0..size)
            .map(|i| [0, 1, 2].map(|c| preluts[c].outputs[i]))
            .collect()
    } else {
        // Non-uniform pre-LUTs: resample each channel's polyline onto a dense uniform table.
        (0..RESAMPLED_PRELUT)
            .map(|i| {
                let t = i as f64 / (RESAMPLED_PRELUT - 1) as f64;
                [0, 1, 2].map(|c| {
                    let x = f64::from(lo[c]) + t * f64::from(hi[c] - lo[c]);
                    polyline(&preluts[c], x) as f32
                })
            })
            .collect()
    };
    let shaper = Shaper::new(lo, hi, table).map_err(to_err(preluts[0].line))?;
    let cube = Cube::new(n, [0.0; 3], [1.0; 3], data).map_err(to_err(end))?;
    Ok(Lut {
        title,
        shaper: Some(shaper),
        cube,
    })
}

pub fn write(lut: &Lut) -> Result<String> {
    let cube = &lut.cube;
    let n = cube.size();
    let mut out = String::with_capacity(n * n * n * 30 + 65536);
    // Always a metadata block, even an empty one: colour-science cannot read a file without it.
    out.push_str("CSPLUTV100\n3D\n\nBEGIN METADATA\n");
    if let Some(title) = &lut.title {
        out.push_str(&title.replace('\n', " "));
        out.push('\n');
    }
    out.push_str("END METADATA\n\n");
    let push_row = |out: &mut String, values: &mut dyn Iterator<Item = f32>| {
        let mut first = true;
        for v in values {
            if !first {
                out.push(' ');
            }
            first = false;
            push_f32(out, v);
        }
        out.push('\n');
    };
    for c in 0..3 {
        let (lo, hi) = (cube.domain_min[c], cube.domain_max[c]);
        match &lut.shaper {
            None => {
                out.push_str("2\n");
                push_row(&mut out, &mut [lo, hi].into_iter());
                out.push_str("0 1\n");
            }
            Some(shaper) => {
                let m = shaper.size();
                let (s_lo, s_hi) = (
                    f64::from(shaper.domain_min[c]),
                    f64::from(shaper.domain_max[c]),
                );
                out.push_str(&format!("{m}\n"));
                push_row(
                    &mut out,
                    &mut (0..m).map(|i| (s_lo + (s_hi - s_lo) * i as f64 / (m - 1) as f64) as f32),
                );
                // Pre-LUT outputs address the cube in 0–1.
                let normalise = |v: f32| {
                    if lo == 0.0 && hi == 1.0 {
                        v
                    } else {
                        ((f64::from(v) - f64::from(lo)) / f64::from(hi - lo)) as f32
                    }
                };
                push_row(&mut out, &mut shaper.data().iter().map(|v| normalise(v[c])));
            }
        }
    }
    out.push_str(&format!("\n{n} {n} {n}\n"));
    for v in cube.data() {
        push_triple(&mut out, *v);
    }
    Ok(out)
}
