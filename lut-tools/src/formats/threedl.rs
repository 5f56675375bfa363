//! `.3dl` (Autodesk Lustre / Flame): an optional input mesh line (the lattice positions as
//! integer input codes), then one `r g b` line per entry, blue fastest. The input domain is 0–1.
//!
//! Integer files carry no bit depth: readers infer it from the largest value. Kiln infers it as
//! OpenColorIO does (largest value ≤ 511 → 8 bits, ≤ 2047 → 10, ≤ 8191 → 12, else 16) and refuses
//! to write a file that would be read back at another depth (a dark LUT as 16-bit, say).
//! Float files (values with a decimal point) are read too, and written on request, but
//! OpenColorIO does not read them.

use super::text::{content_lines, parse_f32};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut};

/// How `.3dl` output values are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThreeDlDepth {
    /// Floats, exact in f32 (OpenColorIO cannot read these).
    Float,
    /// Integer codes of this many bits (10, 12 or 16); quantises.
    Integer(u8),
}

impl Default for ThreeDlDepth {
    fn default() -> Self {
        ThreeDlDepth::Integer(16)
    }
}

/// The bit depth a reader infers from the largest integer code (OpenColorIO's rule).
fn inferred_bits(max_code: f32) -> u32 {
    match max_code {
        m if m <= 511.0 => 8,
        m if m <= 2047.0 => 10,
        m if m <= 8191.0 => 12,
        _ => 16,
    }
}

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut rows: Vec<(usize, &str)> = Vec::new();
    for (line, l) in content_lines(text) {
        if l.starts_with("3DMESH")
            || l.starts_with("Mesh")
            || l.starts_with("LUT8")
            || l.starts_with("gamma")
        {
            continue;
        }
        rows.push((line, l));
    }
    let Some(&(first_line, first)) = rows.first() else {
        return Err(ParseError::whole("no data"));
    };
    // The mesh line has one value per lattice step; entries have three.
    let has_mesh = first.split_ascii_whitespace().count() > 3 || !is_cube(rows.len());
    let entries = if has_mesh { &rows[1..] } else { &rows[..] };
    let n = cube_root(entries.len()).ok_or_else(|| {
        ParseError::at(
            first_line,
            format!("{} entry lines is not a cube number N³", entries.len()),
        )
    })?;
    limits.check_lattice("size", n, first_line)?;
    if has_mesh {
        let mesh = first.split_ascii_whitespace().count();
        if mesh != n {
            return Err(ParseError::at(
                first_line,
                format!("the mesh line has {mesh} values for a {n}³ lattice"),
            ));
        }
    }
    let mut values = Vec::with_capacity(entries.len());
    let mut is_float = false;
    let mut max = 0.0f32;
    for &(line, l) in entries {
        let mut v = [0.0f32; 3];
        let mut tokens = l.split_ascii_whitespace();
        for slot in &mut v {
            let t = tokens
                .next()
                .ok_or_else(|| ParseError::at(line, "expected 3 numbers"))?;
            is_float |= t.contains(['.', 'e', 'E']);
            *slot = parse_f32(t, line, "entry")?;
        }
        if tokens.next().is_some() {
            return Err(ParseError::at(line, "expected 3 numbers, found more"));
        }
        max = max.max(v[0]).max(v[1]).max(v[2]);
        values.push(v);
    }
    if !is_float {
        let bits = [8u32, 10, 12, 14, 16]
            .into_iter()
            .find(|b| max <= ((1u32 << b) - 1) as f32)
            .ok_or_else(|| {
                ParseError::at(
                    first_line,
                    format!("the largest value {max} is beyond 16-bit integer codes"),
                )
            })?;
        let scale = 1.0 / ((1u32 << bits) - 1) as f32;
        for v in &mut values {
            *v = v.map(|c| c * scale);
        }
    }
    let data = Cube::blue_fastest_to_red_fastest(n, &values);
    let cube = Cube::new(n, [0.0; 3], [1.0; 3], data)
        .map_err(|e| ParseError::refused_at(first_line, e))?;
    Ok(Lut::new(cube))
}

fn cube_root(count: usize) -> Option<usize> {
    let n = (count as f64).cbrt().round() as usize;
    (n * n * n == count).then_some(n)
}

fn is_cube(count: usize) -> bool {
    cube_root(count).is_some()
}

pub fn write(lut: &Lut, depth: ThreeDlDepth) -> Result<String> {
    super::require_unit_domain(lut, ".3dl")?;
    let n = lut.cube.size();
    let mut out = String::with_capacity(n * n * n * 30);
    // Input mesh in 10-bit codes. Readers take a line of three numbers for an entry, so lattices
    // of 2 or 3 go without one.
    if n > 3 {
        let mesh: Vec<String> = (0..n)
            .map(|i| ((i * 1023) as f64 / (n - 1) as f64).round().to_string())
            .collect();
        out.push_str(&mesh.join(" "));
        out.push('\n');
    }
    match depth {
        // `{:?}` keeps a decimal point (`1.0`), which marks the file as float.
        ThreeDlDepth::Float => {
            for (_, v) in lut.cube.blue_fastest() {
                out.push_str(&format!("{:?} {:?} {:?}\n", v[0], v[1], v[2]));
            }
        }
        ThreeDlDepth::Integer(bits) => {
            let top = ((1u32 << bits) - 1) as f32;
            let mut max_code = 0.0f32;
            for (_, v) in lut.cube.blue_fastest() {
                if let Some(c) = v.iter().find(|c| !(0.0..=1.0).contains(*c)) {
                    return Err(Error::Unsupported(format!(
                        "integer .3dl holds outputs in 0–1, and this LUT has {c}: write .cube or .clf instead"
                    )));
                }
                let q = v.map(|c| (c * top).round());
                max_code = max_code.max(q[0]).max(q[1]).max(q[2]);
                out.push_str(&format!(
                    "{} {} {}\n",
                    q[0] as u32, q[1] as u32, q[2] as u32
                ));
            }
            let read_as = inferred_bits(max_code);
            if read_as != u32::from(bits) {
                let largest = max_code / top;
                let workable: Vec<String> = [10u8, 12, 16]
                    .into_iter()
                    .filter(|&b| {
                        inferred_bits((largest * ((1u32 << b) - 1) as f32).round()) == u32::from(b)
                    })
                    .map(|b| format!("--3dl-bits {b}"))
                    .collect();
                let hint = if workable.is_empty() {
                    "no integer depth can hold it: write .cube, or --3dl-bits 32 for a float .3dl \
                     (which OpenColorIO cannot read)"
                        .to_string()
                } else {
                    format!("{} can hold it, or write .cube", workable.join(" or "))
                };
                return Err(Error::Unsupported(format!(
                    "a {bits}-bit .3dl of this LUT would be read back as {read_as}-bit: its largest \
                     output {largest:.4} is too dark for readers to infer the depth; {hint}"
                )));
            }
        }
    }
    Ok(out)
}
