//! Nuke `.vf` vector fields (what Nuke's Vectorfield node reads; OpenColorIO reads them too):
//!
//! ```text
//! #Inventor V2.1 ascii
//! grid_size 33 33 33
//! global_transform 0.0151515 0 0 0  0 0.0151515 0 0  0 0 0.0151515 0  0 0 0 1
//! data
//! r g b      (blue fastest)
//! …
//! ```
//!
//! `global_transform` maps the input to the lattice, pre-divided by the grid size: OpenColorIO
//! multiplies its first three columns by the size and applies it, row-major, before the cube.
//! Kiln reads and writes only its diagonal form, a per-channel scale that gives a 0–max
//! domain, and refuses any other matrix: a translation's place differs between OpenColorIO's
//! reading and Open Inventor's convention, so a file with one would mean two things. Header
//! lines Kiln does not know (`element_size`, `world_origin`, …) are ignored, as OpenColorIO
//! ignores them.

use super::text::{
    bytes_after, content_lines, guard_entries, parse_cube_size, parse_f32, push_f32, push_triple,
    read_triples,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut};

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let first = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .find(|(_, l)| !l.is_empty());
    match first {
        Some((_, l)) if l.to_ascii_lowercase().starts_with("#inventor") => {}
        Some((line, l)) => {
            return Err(ParseError::at(
                line,
                format!("expected `#Inventor V2.1 ascii`, found `{l}`"),
            ))
        }
        None => {
            return Err(ParseError::whole(
                "empty file; expected `#Inventor V2.1 ascii`",
            ))
        }
    }
    // The magic line is a `#` comment too, so `content_lines` skips it with the others.
    let mut lines = content_lines(text);
    let (mut size, mut scale) = (None, None);
    let (data_line, data_text) = loop {
        let Some((line, content)) = lines.next() else {
            return Err(ParseError::whole("the file ends before `data`"));
        };
        let mut tokens = content.split_ascii_whitespace();
        let key = tokens.next().unwrap_or_default().to_ascii_lowercase();
        let rest = content[key.len()..].trim();
        match key.as_str() {
            "grid_size" => size = Some((line, parse_cube_size(rest, line, limits)?)),
            "global_transform" => scale = Some((line, parse_transform(rest, line)?)),
            "data" => break (line, content),
            _ => {}
        }
    };
    let Some((size_line, n)) = size else {
        return Err(ParseError::at(data_line, "`data` before any `grid_size`"));
    };
    // The matrix is pre-divided by the grid size; its diagonal times the size maps max to 1.
    let domain_max = match scale {
        None => [1.0; 3],
        Some((line, diagonal)) => {
            let max = diagonal.map(|d| 1.0 / (f64::from(d) * n as f64));
            if max.iter().any(|m| !(m.is_finite() && *m > 0.0)) {
                return Err(ParseError::invalid_at(
                    line,
                    format!("global_transform's diagonal {diagonal:?} gives no positive, finite domain for grid size {n}"),
                ));
            }
            max.map(|m| m as f32)
        }
    };
    let count = n * n * n;
    // Shortest entry line: `0 0 0\n`.
    guard_entries(
        count,
        6,
        bytes_after(text, data_text),
        size_line,
        "grid_size",
    )?;
    let (values, last) = read_triples(&mut lines, count, "entry", data_line)?;
    if let Some((line, _)) = lines.next() {
        return Err(ParseError::invalid_at(
            line,
            format!("more entries than grid_size {n} {n} {n} declares"),
        ));
    }
    let data = Cube::blue_fastest_to_red_fastest(n, &values);
    let cube =
        Cube::new(n, [0.0; 3], domain_max, data).map_err(|e| ParseError::refused_at(last, e))?;
    Ok(Lut::new(cube))
}

/// The diagonal of a scale-only `global_transform` (sixteen numbers, row-major).
fn parse_transform(rest: &str, line: usize) -> Result<[f32; 3], ParseError> {
    let tokens: Vec<&str> = rest.split_ascii_whitespace().collect();
    if tokens.len() != 16 {
        return Err(ParseError::at(
            line,
            format!("global_transform needs 16 numbers, found {}", tokens.len()),
        ));
    }
    let m: Vec<f32> = tokens
        .iter()
        .map(|t| parse_f32(t, line, "global_transform"))
        .collect::<Result<_, _>>()?;
    let scale_only = (0..16).all(|i| match i {
        0 | 5 | 10 => true,
        15 => m[i] == 1.0,
        _ => m[i] == 0.0,
    });
    if !scale_only {
        return Err(ParseError::invalid_at(
            line,
            "global_transform: Kiln reads only a per-channel scale (a diagonal matrix, last entry 1); rotations, shears and translations are refused",
        ));
    }
    Ok([m[0], m[5], m[10]])
}

pub fn write(lut: &Lut) -> Result<String> {
    if lut.shaper.is_some() {
        return Err(Error::Unsupported(
            ".vf holds no 1D shaper; write .cube, .csp or .clf instead".into(),
        ));
    }
    if lut.cube.domain_min != [0.0; 3] {
        return Err(Error::Unsupported(format!(
            ".vf holds only a domain that starts at 0; this LUT's starts at {:?}: write .cube, .csp or .clf instead",
            lut.cube.domain_min
        )));
    }
    let n = lut.cube.size();
    let mut out = String::with_capacity(n * n * n * 30 + 200);
    out.push_str(&format!("#Inventor V2.1 ascii\ngrid_size {n} {n} {n}\n"));
    let max = lut.cube.domain_max;
    if max != [1.0; 3] {
        out.push_str("global_transform");
        for i in 0..16 {
            out.push(' ');
            match i {
                0 | 5 | 10 => push_f32(&mut out, (1.0 / (f64::from(max[i / 5]) * n as f64)) as f32),
                15 => out.push('1'),
                _ => out.push('0'),
            }
        }
        out.push('\n');
    }
    out.push_str("data\n");
    for (_, v) in lut.cube.blue_fastest() {
        push_triple(&mut out, v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reader with no limit beyond the format's own.
    fn read(text: &str) -> Result<Lut, ParseError> {
        super::read(text, &ReadLimits::default())
    }

    fn graded(n: usize, max: f32) -> Lut {
        let data = Cube::identity(n, [0.0; 3], [max; 3])
            .expect("identity")
            .data()
            .iter()
            .map(|v| [v[0] * 0.4 + 0.01, v[1].sqrt() * 0.7, 1.0 - v[2] * 0.3])
            .collect();
        Lut::new(Cube::new(n, [0.0; 3], [max; 3], data).expect("cube"))
    }

    #[test]
    fn reads_back_what_it_writes_bit_for_bit() {
        for (n, max) in [(2, 1.0), (5, 2.0), (33, 2.0), (17, 16.0)] {
            let lut = graded(n, max);
            let back = read(&write(&lut).expect("write")).expect("read");
            assert_eq!(back.cube, lut.cube, "size {n}, max {max}");
        }
    }

    #[test]
    fn blue_runs_fastest() {
        let lut = graded(3, 1.0);
        let text = write(&lut).expect("write");
        let second = text.lines().nth(4).expect("second entry");
        let want = lut.cube.at(0, 0, 1);
        let got: Vec<f32> = second
            .split(' ')
            .map(|t| t.parse().expect("number"))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn refuses_what_it_cannot_mean_or_hold() {
        let header = "#Inventor V2.1 ascii\ngrid_size 2 2 2\n";
        let entries = "data\n".to_string() + &"0 0 0\n".repeat(8);
        for (text, says) in [
            ("grid_size 2 2 2\ndata\n".to_string(), "#Inventor"),
            (
                format!(
                    "{header}global_transform 0.5 0 0 0 0 0.5 0 0 0 0 0.5 0 0.1 0 0 1\n{entries}"
                ),
                "translations",
            ),
            (
                format!("{header}global_transform 0.5 0 0 0 0 0.5 0 0 0 0 0.5\n{entries}"),
                "16 numbers",
            ),
            (
                format!("{header}global_transform 0 0 0 0 0 0.5 0 0 0 0 0.5 0 0 0 0 1\n{entries}"),
                "positive",
            ),
            (
                "#Inventor V2.1 ascii\ngrid_size 2 3 2\ndata\n".to_string(),
                "three equal sizes",
            ),
            (
                format!("{header}data\n{}", "0.0000000 0 0\n".repeat(7)),
                "expected 8 entries",
            ),
            (format!("{header}{entries}0 0 0\n"), "more entries"),
            (
                format!("{header}data\n{}", "0 0 x\n".repeat(8)),
                "not a number",
            ),
            (
                "#Inventor V2.1 ascii\ndata\n0 0 0\n".to_string(),
                "grid_size",
            ),
            (
                "#Inventor V2.1 ascii\ngrid_size 129 129 129\ndata\n0 0 0\n".to_string(),
                "bytes follow",
            ),
        ] {
            let err = read(&text).expect_err(&text);
            assert!(err.message.contains(says), "{text:?}: {}", err.message);
        }
        let shaped = Lut {
            shaper: Some(
                crate::lut::Shaper::new([0.0; 3], [1.0; 3], vec![[0.0; 3], [1.0; 3]])
                    .expect("shaper"),
            ),
            ..graded(2, 1.0)
        };
        assert!(write(&shaped).is_err());
        let offset = Lut::new(Cube::identity(2, [-0.5; 3], [1.0; 3]).expect("identity"));
        assert!(write(&offset).is_err());
    }
}
