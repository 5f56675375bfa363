//! `.spi3d` (Sony Pictures Imageworks): `SPILUT 1.0`, `3 3`, the size line, then one
//! `r_index g_index b_index r g b` line per entry (blue fastest by convention, any order read).
//! The domain is fixed at 0–1 and there is no shaper.

use super::text::{
    bytes_after, content_lines, guard_entries, parse_cube_size, parse_floats, push_triple,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut};

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = content_lines(text);
    let mut next = |what: &str, after: usize| {
        lines
            .next()
            .ok_or_else(|| ParseError::at(after.max(1), format!("the file ends before {what}")))
    };
    let (l1, magic) = next("the SPILUT header", 0)?;
    if !magic.starts_with("SPILUT") {
        return Err(ParseError::at(
            l1,
            format!("expected `SPILUT 1.0`, found `{magic}`"),
        ));
    }
    let (l2, dims) = next("the `3 3` line", l1)?;
    if dims.split_ascii_whitespace().collect::<Vec<_>>() != ["3", "3"] {
        return Err(ParseError::at(
            l2,
            format!("expected `3 3` (a 3D LUT), found `{dims}`"),
        ));
    }
    let (l3, size_line) = next("the size line", l2)?;
    let n = parse_cube_size(size_line, l3, limits)?;
    let count = n * n * n;
    // Shortest entry line: `0 0 0 0 0 0\n`.
    guard_entries(count, 12, bytes_after(text, size_line), l3, "the size line")?;
    let mut data = vec![[0.0f32; 3]; count];
    let mut seen = vec![false; count];
    let mut last = l3;
    for _ in 0..count {
        let (line, entry) = next("all entries", last).map_err(|_| {
            ParseError::invalid_at(
                last,
                format!("expected {count} entries, the file ends early"),
            )
        })?;
        last = line;
        let v = parse_floats::<6>(entry, line, "entry")?;
        let idx = [v[0], v[1], v[2]].map(|i| i as usize);
        if [v[0], v[1], v[2]]
            .iter()
            .any(|i| *i < 0.0 || i.fract() != 0.0)
            || idx.iter().any(|i| *i >= n)
        {
            return Err(ParseError::at(
                line,
                format!(
                    "indices {} {} {} are not integers in 0..{n}",
                    v[0], v[1], v[2]
                ),
            ));
        }
        let at = idx[0] + n * (idx[1] + n * idx[2]);
        if std::mem::replace(&mut seen[at], true) {
            return Err(ParseError::at(
                line,
                format!("entry {} {} {} appears twice", idx[0], idx[1], idx[2]),
            ));
        }
        data[at] = [v[3], v[4], v[5]];
    }
    if let Some((line, _)) = lines.next() {
        return Err(ParseError::invalid_at(
            line,
            "more entries than the size line declares",
        ));
    }
    let cube =
        Cube::new(n, [0.0; 3], [1.0; 3], data).map_err(|e| ParseError::refused_at(last, e))?;
    Ok(Lut::new(cube))
}

pub fn write(lut: &Lut) -> Result<String> {
    super::require_unit_domain(lut, ".spi3d")?;
    let n = lut.cube.size();
    let mut out = String::with_capacity(n * n * n * 40);
    out.push_str(&format!("SPILUT 1.0\n3 3\n{n} {n} {n}\n"));
    for ((r, g, b), v) in lut.cube.blue_fastest() {
        out.push_str(&format!("{r} {g} {b} "));
        push_triple(&mut out, v);
    }
    if out.is_empty() {
        return Err(Error::Unsupported("empty LUT".into()));
    }
    Ok(out)
}
