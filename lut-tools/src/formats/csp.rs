//! `.csp` (Rising Sun Research Cinespace): `CSPLUTV100`, `3D`, an optional metadata block, a
//! pre-LUT per channel (point count, input values, output values), the size line, then
//! red-fastest entries.
//!
//! Pre-LUTs are read as OpenColorIO reads them. When every channel's outputs equal its inputs
//! (within 1e-6 relative) there is no pre-LUT at all. When every channel has two points and its
//! outputs span 0–1 (first ≤ 0, last ≥ 1), the linear map is folded into the cube's domain
//! (`0 2` → `0 1` is the talk's 0–2 input). Otherwise each channel is fitted with Cinespace's
//! cubic spline (`Spline`) and sampled at 65536 uniform points over [first input, last input]
//! into a `Shaper`, which interpolates linearly and clamps outside that range. colour-science
//! interpolates pre-LUTs linearly instead, so for a sparse pre-LUT its reading differs from
//! OCIO's (and ours).

use super::text::{
    bytes_after, content_lines, guard_entries, parse_cube_size, parse_f32, parse_usize, push_f32,
    push_triple, read_triples,
};
use super::ReadLimits;
use crate::error::{Error, ParseError, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_SHAPER_SIZE};

/// Entries of the uniform table a pre-LUT of more than two points is resampled to (OCIO's).
const RESAMPLED_PRELUT: usize = 65536;

/// Pre-LUT curves: the Cinespace interpolator as used by OpenColorIO's FileFormatCSP.
///
/// A piecewise cubic through the points `(xᵢ, yᵢ)`, continuous with a continuous slope. Each
/// point with a neighbour on both sides gets the slope of the chord through those neighbours,
/// `(yᵢ₊₁ − yᵢ₋₁) / (xᵢ₊₁ − xᵢ₋₁)`. An interval between two such points is the cubic Hermite
/// segment with the values and slopes of its ends; the first and last intervals have one end
/// without a slope and are the quadratic through both values with the inner end's slope. Two
/// points give the straight line. Below the first input the curve holds the first output, above
/// the last input the last output. The curve is not monotone-preserving: near a sharp bend the
/// segments can overshoot the data, and that overshoot is part of what Cinespace and OCIO apply.
#[derive(Debug, Clone)]
struct Spline {
    xs: Vec<f64>,
    /// Per interval `i`: `[a, b, c, d]` of `a + b·z + c·z² + d·z³` with
    /// `z = (x − xᵢ) / (xᵢ₊₁ − xᵢ)` in `[0, 1]`.
    coefficients: Vec<[f64; 4]>,
    first: f64,
    last: f64,
}

impl Spline {
    /// `xs` must increase strictly and hold at least two points; `ys` is as long as `xs`.
    fn new(xs: &[f32], ys: &[f32]) -> Self {
        debug_assert!(xs.len() >= 2 && xs.len() == ys.len());
        let x: Vec<f64> = xs.iter().map(|&v| f64::from(v)).collect();
        let y: Vec<f64> = ys.iter().map(|&v| f64::from(v)).collect();
        let n = x.len();
        let chord_slope = |k: usize| (y[k + 1] - y[k - 1]) / (x[k + 1] - x[k - 1]);
        let coefficients = (0..n - 1)
            .map(|i| {
                let width = x[i + 1] - x[i];
                let rise = y[i + 1] - y[i];
                // End slopes in units of z (per interval width), where the end has them.
                let left = (i > 0).then(|| width * chord_slope(i));
                let right = (i + 2 < n).then(|| width * chord_slope(i + 1));
                match (left, right) {
                    (None, None) => [y[i], rise, 0.0, 0.0],
                    (None, Some(s1)) => [y[i], 2.0 * rise - s1, s1 - rise, 0.0],
                    (Some(s0), None) => [y[i], s0, rise - s0, 0.0],
                    (Some(s0), Some(s1)) => {
                        [y[i], s0, 3.0 * rise - 2.0 * s0 - s1, s0 + s1 - 2.0 * rise]
                    }
                }
            })
            .collect();
        Self {
            first: y[0],
            last: y[n - 1],
            xs: x,
            coefficients,
        }
    }

    fn eval(&self, x: f64) -> f64 {
        if x.is_nan() {
            return x;
        }
        let top = self.xs.len() - 1;
        if x <= self.xs[0] {
            return self.first;
        }
        if x >= self.xs[top] {
            return self.last;
        }
        // The interval whose left end is the last input at or below x.
        let i = (self.xs.partition_point(|&v| v <= x) - 1).min(top - 1);
        let z = (x - self.xs[i]) / (self.xs[i + 1] - self.xs[i]);
        let [a, b, c, d] = self.coefficients[i];
        a + z * (b + z * (c + z * d))
    }

    /// The curve at `count` uniform points from `lo` to `hi` inclusive.
    fn sample(&self, lo: f64, hi: f64, count: usize) -> impl Iterator<Item = f64> + '_ {
        let step = (hi - lo) / (count - 1) as f64;
        (0..count).map(move |i| {
            let x = if i + 1 == count {
                hi
            } else {
                lo + step * i as f64
            };
            self.eval(x)
        })
    }
}

struct PreLut {
    inputs: Vec<f32>,
    outputs: Vec<f32>,
    line: usize,
}

impl PreLut {
    /// OCIO's identity test: every output within 1e-6 (relative) of its input. OCIO drops the
    /// pre-LUT when every channel passes it.
    fn is_identity(&self) -> bool {
        self.inputs
            .iter()
            .zip(&self.outputs)
            .all(|(i, o)| (i - o).abs() <= 1e-6 * i.abs())
    }

    /// A two-point map whose clamp to [first, last input] never binds before the cube's own
    /// clamp to 0–1, so folding it into the cube's domain changes nothing.
    fn folds_into_domain(&self) -> bool {
        self.inputs.len() == 2 && self.outputs[0] <= 0.0 && self.outputs[1] >= 1.0
    }
}

/// Content lines that remember the last one read, where an early end of file is reported.
struct Lines<I> {
    lines: I,
    last: usize,
}

impl<'a, I: Iterator<Item = (usize, &'a str)>> Lines<I> {
    /// The next line; `what` names what was expected there.
    fn next(&mut self, what: &str) -> Result<(usize, &'a str), ParseError> {
        let item = self.lines.next().ok_or_else(|| {
            ParseError::at(self.last.max(1), format!("the file ends before {what}"))
        })?;
        self.last = item.0;
        Ok(item)
    }
}

pub fn read(text: &str, limits: &ReadLimits) -> Result<Lut, ParseError> {
    let mut lines = Lines {
        lines: content_lines(text),
        last: 0,
    };
    let (title, prelut_start) = read_header(&mut lines)?;
    let preluts = read_preluts(&mut lines, prelut_start)?;
    let (l, size_line) = lines.next("the size line")?;
    let n = parse_cube_size(size_line, l, limits)?;
    guard_entries(
        n * n * n,
        6,
        bytes_after(text, size_line),
        l,
        "the size line",
    )?;
    let (data, end) = read_triples(&mut lines.lines, n * n * n, "3D entry", l)?;
    if let Some((line, _)) = lines.lines.next() {
        return Err(ParseError::invalid_at(
            line,
            "more entries than the size line declares",
        ));
    }
    let cube = |lo: Rgb, hi: Rgb| Cube::new(n, lo, hi, data).map_err(refused_at(end));
    let (shaper, cube) = with_preluts(&preluts, cube)?;
    Ok(Lut {
        title,
        shaper,
        cube,
    })
}

fn refused_at(line: usize) -> impl Fn(Error) -> ParseError {
    move |e| ParseError::refused_at(line, e)
}

/// The magic and type lines and the metadata block: the title (the first metadata line, if
/// any) and the first pre-LUT line.
fn read_header<'a>(
    lines: &mut Lines<impl Iterator<Item = (usize, &'a str)>>,
) -> Result<(Option<String>, (usize, &'a str)), ParseError> {
    let (l, magic) = lines.next("the header")?;
    if magic != "CSPLUTV100" {
        return Err(ParseError::at(
            l,
            format!("expected `CSPLUTV100`, found `{magic}`"),
        ));
    }
    let (l, kind) = lines.next("the LUT type")?;
    if kind != "3D" {
        return Err(ParseError::at(
            l,
            format!("only 3D .csp files are read, found `{kind}`"),
        ));
    }
    let mut title = None;
    let mut prelut_start = lines.next("the pre-LUT")?;
    if prelut_start.1 == "BEGIN METADATA" {
        loop {
            let (_, l) = lines.next("END METADATA")?;
            if l == "END METADATA" {
                break;
            }
            title.get_or_insert_with(|| l.to_string());
        }
        prelut_start = lines.next("the pre-LUT")?;
    }
    Ok((title, prelut_start))
}

/// The three channels' pre-LUTs, the first starting at `first`, its point count line.
fn read_preluts<'a>(
    lines: &mut Lines<impl Iterator<Item = (usize, &'a str)>>,
    first: (usize, &'a str),
) -> Result<Vec<PreLut>, ParseError> {
    let mut preluts = Vec::with_capacity(3);
    for channel in 0..3 {
        let (l, count_text) = if channel == 0 {
            first
        } else {
            lines.next("the pre-LUT")?
        };
        let count = parse_usize(count_text, l, "pre-LUT point count")?;
        if !(2..=MAX_SHAPER_SIZE).contains(&count) {
            return Err(ParseError::invalid_at(
                l,
                format!("pre-LUT point count {count} is outside 2..={MAX_SHAPER_SIZE}"),
            ));
        }
        let mut row = |what: &str| -> Result<Vec<f32>, ParseError> {
            let (line, values) = lines.next(what)?;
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
    Ok(preluts)
}

/// The shaper and the cube (made by `cube` over a domain) that the pre-LUTs come to, as OCIO
/// reads them: none, folded into the cube's domain, or a resampled spline.
fn with_preluts(
    preluts: &[PreLut],
    cube: impl FnOnce(Rgb, Rgb) -> Result<Cube, ParseError>,
) -> Result<(Option<Shaper>, Cube), ParseError> {
    if preluts.iter().all(PreLut::is_identity) {
        // OCIO drops the pre-LUT altogether.
        return Ok((None, cube([0.0; 3], [1.0; 3])?));
    }
    if preluts.iter().all(PreLut::folds_into_domain) {
        // Linear pre-LUTs: the cube's domain is where they reach 0 and 1.
        let ends = |c: usize, t: f64| {
            let p = &preluts[c];
            let (x0, x1) = (f64::from(p.inputs[0]), f64::from(p.inputs[1]));
            let (y0, y1) = (f64::from(p.outputs[0]), f64::from(p.outputs[1]));
            (x0 + (t - y0) * (x1 - x0) / (y1 - y0)) as f32
        };
        let cube = cube(
            [0, 1, 2].map(|c| ends(c, 0.0)),
            [0, 1, 2].map(|c| ends(c, 1.0)),
        )?;
        return Ok((None, cube));
    }
    // Every channel (identity ones too, as OCIO does) through the spline, sampled uniformly.
    let lo = [0, 1, 2].map(|c| preluts[c].inputs[0]);
    let hi = [0, 1, 2].map(|c| preluts[c].inputs[preluts[c].inputs.len() - 1]);
    let mut table = vec![[0.0f32; 3]; RESAMPLED_PRELUT];
    for (c, p) in preluts.iter().enumerate() {
        let spline = Spline::new(&p.inputs, &p.outputs);
        let samples = spline.sample(f64::from(lo[c]), f64::from(hi[c]), RESAMPLED_PRELUT);
        for (entry, v) in table.iter_mut().zip(samples) {
            entry[c] = v as f32;
            if !entry[c].is_finite() {
                return Err(ParseError::at(
                    p.line,
                    format!("the pre-LUT's spline reaches {v:e}, beyond 32-bit float range"),
                ));
            }
        }
    }
    let shaper = Shaper::new(lo, hi, table).map_err(refused_at(preluts[0].line))?;
    Ok((Some(shaper), cube([0.0; 3], [1.0; 3])?))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The reader with no limit beyond the format's own.
    fn read(text: &str) -> Result<Lut, ParseError> {
        super::read(text, &ReadLimits::default())
    }

    fn spline(xs: &[f64], f: impl Fn(f64) -> f64) -> Spline {
        let x: Vec<f32> = xs.iter().map(|&v| v as f32).collect();
        let y: Vec<f32> = x.iter().map(|&v| f(f64::from(v)) as f32).collect();
        Spline::new(&x, &y)
    }

    fn uniform(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect()
    }

    fn max_error(s: &Spline, f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
        uniform(lo, hi, 10_001)
            .into_iter()
            .map(|x| (s.eval(x) - f(x)).abs())
            .fold(0.0, f64::max)
    }

    /// A `.csp` with the given pre-LUT lines (count, inputs, outputs per channel) and an
    /// identity 2³ cube.
    fn csp(preluts: [&str; 3]) -> String {
        let mut text = String::from("CSPLUTV100\n3D\n\nBEGIN METADATA\ntest\nEND METADATA\n\n");
        for p in preluts {
            text.push_str(p);
            text.push('\n');
        }
        text.push_str("\n2 2 2\n");
        for i in 0..8 {
            text.push_str(&format!("{} {} {}\n", i & 1, (i >> 1) & 1, (i >> 2) & 1));
        }
        text
    }

    #[test]
    fn passes_through_its_points_with_a_continuous_slope() {
        let xs = [0.0, 0.1, 0.35, 0.4, 0.7, 1.0, 1.6];
        let s = spline(&xs, |x| x.sin() + 0.3 * x * x);
        for (&x, &y) in s.xs.iter().zip(&s.coefficients) {
            let want = f64::from((x.sin() + 0.3 * x * x) as f32);
            assert!((s.eval(x) - want).abs() < 1e-12 && (y[0] - want).abs() < 1e-12);
        }
        let h = 1e-7;
        for &x in &s.xs[1..s.xs.len() - 1] {
            let left = (s.eval(x) - s.eval(x - h)) / h;
            let right = (s.eval(x + h) - s.eval(x)) / h;
            assert!(
                (left - right).abs() < 1e-5,
                "slope jumps at {x}: {left} vs {right}"
            );
        }
    }

    #[test]
    fn node_slopes_are_the_neighbours_chords_and_the_ends_are_quadratics() {
        // 0, 1, 4, 9 at x = 0, 1, 2, 3: slope 2 at x = 1 (chord 0→4), 4 at x = 2 (chord 1→9).
        let s = Spline::new(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 4.0, 9.0]);
        assert_eq!(s.coefficients[0], [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(s.coefficients[1], [1.0, 2.0, 1.0, 0.0]);
        assert_eq!(s.coefficients[2], [4.0, 4.0, 1.0, 0.0]);
        // Non-uniform: chord slope through the neighbours, scaled to the interval's width.
        let s = Spline::new(&[0.0, 1.0, 3.0], &[0.0, 2.0, 3.0]);
        let slope = 3.0 / 3.0;
        assert_eq!(s.coefficients[0], [0.0, 4.0 - slope, slope - 2.0, 0.0]);
        assert_eq!(
            s.coefficients[1],
            [2.0, 2.0 * slope, 1.0 - 2.0 * slope, 0.0]
        );
    }

    #[test]
    fn lines_and_uniformly_sampled_quadratics_are_exact() {
        let line = |x: f64| 0.25 - 1.5 * x;
        let s = spline(&[-1.0, -0.5, 0.0, 0.125, 1.0, 2.0], line);
        assert!(max_error(&s, line, -1.0, 2.0) < 1e-6);
        let quadratic = |x: f64| 0.5 * x * x - x + 0.25;
        let s = spline(&uniform(0.0, 2.0, 9), quadratic);
        assert!(max_error(&s, quadratic, 0.0, 2.0) < 1e-6);
        let s = Spline::new(&[0.0, 2.0], &[1.0, 0.0]);
        assert_eq!(s.eval(0.5), 0.75);
    }

    #[test]
    fn reproduces_smooth_functions_closely() {
        let s = spline(&uniform(0.0, 1.0, 65), f64::exp);
        assert!(max_error(&s, f64::exp, 0.0, 1.0) < 2e-6);
        let s = spline(&uniform(0.0, 3.0, 17), f64::sin);
        assert!(max_error(&s, f64::sin, 0.0, 3.0) < 1e-3);
        let xs: Vec<f64> = uniform(0.0, 1.0, 33).iter().map(|t| t * t * 2.0).collect();
        let s = spline(&xs, |x| (1.0 + x).ln());
        assert!(max_error(&s, |x| (1.0 + x).ln(), 0.0, 2.0) < 1e-4);
    }

    #[test]
    fn holds_the_end_values_outside_and_keeps_nan() {
        let s = spline(&[0.5, 1.0, 2.0], |x| x * x);
        assert_eq!(s.eval(-10.0), 0.25);
        assert_eq!(s.eval(0.5), 0.25);
        assert_eq!(s.eval(2.0), 4.0);
        assert_eq!(s.eval(1e30), 4.0);
        assert!(s.eval(f64::NAN).is_nan());
    }

    #[test]
    fn shaper_curves_stay_monotone_and_in_range() {
        type Curve = fn(f64) -> f64;
        let curves: [(Curve, f64, f64); 3] = [
            (f64::sqrt, 0.0, 2.0),
            (|x| (x.log2() + 6.0) / 10.0, 1.0 / 64.0, 16.0),
            (|x| x / (1.0 + x), 0.0, 8.0),
        ];
        for (f, lo, hi) in curves {
            for n in [17, 33, 4096] {
                let s = spline(&uniform(lo, hi, n), f);
                let v: Vec<f64> = s.sample(lo, hi, 20_001).collect();
                assert!(v.windows(2).all(|w| w[1] >= w[0]), "{n} points");
                assert!(v.iter().all(|&y| y >= s.first && y <= s.last), "{n} points");
            }
        }
    }

    #[test]
    fn sharp_bends_overshoot_as_cinespace_does() {
        // A step: the end quadratics dip below 0 and rise above 1 between the points.
        let s = Spline::new(&[0.0, 1.0, 2.0, 3.0], &[0.0, 0.0, 1.0, 1.0]);
        assert_eq!(s.eval(0.5), -0.125);
        assert_eq!(s.eval(1.5), 0.5);
        assert_eq!(s.eval(2.5), 1.125);
        // A curve that starts flat (gamma 2.2) dips just below its first value too.
        let s = spline(&uniform(0.0, 1.0, 17), |x| x.powf(2.2));
        assert!(s.eval(0.1 / 16.0) < 0.0);
        // Five points of a log curve: the segment after the steep start turns back down.
        let s = spline(&uniform(1.0 / 64.0, 16.0, 5), |x| (x.log2() + 6.0) / 10.0);
        let v: Vec<f64> = s.sample(1.0 / 64.0, 16.0, 1001).collect();
        assert!(v.windows(2).any(|w| w[1] < w[0]));
    }

    #[test]
    fn a_long_pre_lut_becomes_the_resampled_spline() {
        let text = csp([
            "3\n0 0.25 1\n0 0.5 1",
            "4\n-0.5 0 1 2\n0 0.1 0.6 1",
            "2\n0 1\n0.2 0.8",
        ]);
        let lut = read(&text).expect("csp");
        let shaper = lut.shaper.expect("shaper");
        assert_eq!(shaper.size(), RESAMPLED_PRELUT);
        assert_eq!(
            (shaper.domain_min, shaper.domain_max),
            ([0.0, -0.5, 0.0], [1.0, 2.0, 1.0])
        );
        assert_eq!(
            (lut.cube.domain_min, lut.cube.domain_max),
            ([0.0; 3], [1.0; 3])
        );
        let red = Spline::new(&[0.0, 0.25, 1.0], &[0.0, 0.5, 1.0]);
        let green = Spline::new(&[-0.5, 0.0, 1.0, 2.0], &[0.0, 0.1, 0.6, 1.0]);
        let last = (RESAMPLED_PRELUT - 1) as f64;
        for i in [0, 1, 4095, 8191, 30000, 65534, 65535] {
            let t = i as f64 / last;
            let v = shaper.data()[i];
            assert!((f64::from(v[0]) - red.eval(t)).abs() < 1e-7, "{i}");
            assert!(
                (f64::from(v[1]) - green.eval(-0.5 + 2.5 * t)).abs() < 1e-7,
                "{i}"
            );
            assert!((f64::from(v[2]) - (0.2 + 0.6 * t)).abs() < 1e-6, "{i}");
        }
        // The spline, not the polyline: 0.3125 at x = 0.125 where the points' line gives 0.25.
        assert!((red.eval(0.125) - 0.3125).abs() < 1e-12);
    }

    #[test]
    fn identity_pre_luts_are_dropped() {
        let identity = "5\n0 0.1 0.2 0.5 1\n0 0.1 0.2 0.5 1";
        let lut = read(&csp([identity; 3])).expect("csp");
        assert!(lut.shaper.is_none());
        assert_eq!(
            (lut.cube.domain_min, lut.cube.domain_max),
            ([0.0; 3], [1.0; 3])
        );
        // One channel that is not identity: every channel goes through the spline, the
        // identity ones come out as themselves over their own range.
        let lut = read(&csp([identity, identity, "3\n0 0.5 1\n0 0.25 1"])).expect("csp");
        let shaper = lut.shaper.expect("shaper");
        for (i, v) in shaper.data().iter().enumerate().step_by(997) {
            let t = i as f32 / (RESAMPLED_PRELUT - 1) as f32;
            assert!(
                (v[0] - t).abs() < 1e-6 && (v[1] - t).abs() < 1e-6,
                "{i}: {v:?}"
            );
        }
    }

    #[test]
    fn two_point_pre_luts_fold_into_the_domain_when_exact() {
        let lut = read(&csp(["2\n0 2\n0 1", "2\n-1 1\n0 1", "2\n0 4\n-0.5 1.5"])).expect("csp");
        assert!(lut.shaper.is_none());
        assert_eq!(lut.cube.domain_min, [0.0, -1.0, 1.0]);
        assert_eq!(lut.cube.domain_max, [2.0, 1.0, 3.0]);
        // Outputs inside 0–1 clamp before the cube does, and a falling line cannot be a
        // domain: both become a shaper.
        for (prelut, want) in [
            ("2\n0 1\n0.25 0.75", [0.25, 0.75]),
            ("2\n0 1\n1 0", [1.0, 0.0]),
        ] {
            let lut = read(&csp(["2\n0 1\n0 1", "2\n0 1\n0 1", prelut])).expect("csp");
            let shaper = lut.shaper.expect("shaper");
            assert_eq!(shaper.size(), RESAMPLED_PRELUT);
            let ends = [shaper.data()[0][2], shaper.data()[RESAMPLED_PRELUT - 1][2]];
            assert_eq!(ends, want);
        }
    }

    #[test]
    fn written_shapers_read_back_as_their_spline() {
        // A log-like shaper over 0–2, written as the usual 4096-point pre-LUT.
        let curve = |x: f64| (1.0 + x).ln() / 3f64.ln();
        let table: Vec<Rgb> = (0..4096)
            .map(|i| [curve(2.0 * i as f64 / 4095.0) as f32; 3])
            .collect();
        let shaper = Shaper::new([0.0; 3], [2.0; 3], table).expect("shaper");
        let lut = Lut {
            title: Some("log".into()),
            shaper: Some(shaper),
            cube: Cube::identity(3, [0.0; 3], [1.0; 3]).expect("cube"),
        };
        let back = read(&write(&lut).expect("write")).expect("read");
        assert_eq!(back.title.as_deref(), Some("log"));
        let shaper = back.shaper.expect("shaper");
        assert_eq!((shaper.domain_min, shaper.domain_max), ([0.0; 3], [2.0; 3]));
        for (i, v) in shaper.data().iter().enumerate().step_by(101) {
            let want = curve(2.0 * i as f64 / (RESAMPLED_PRELUT - 1) as f64);
            assert!((f64::from(v[0]) - want).abs() < 1e-6, "{i}: {v:?}");
        }
    }

    #[test]
    fn bad_pre_luts_name_their_line() {
        let cases = [
            (
                ["3\n0 0.5 0.5\n0 1 2", "2\n0 1\n0 1", "2\n0 1\n0 1"],
                9,
                "must increase",
            ),
            (
                ["2\n0 1\n0 1", "3\n0 1\n0 1", "2\n0 1\n0 1"],
                12,
                "expected 3 values",
            ),
            (
                ["2\n0 1\n0 1", "2\n0 1\n0 1", "1\n0\n0"],
                14,
                "outside 2..=",
            ),
            (
                [
                    "4\n0 1 2 3\n0 0 3.4e38 3.4e38",
                    "2\n0 1\n0 1",
                    "2\n0 1\n0 1",
                ],
                8,
                "beyond 32-bit",
            ),
        ];
        for (preluts, line, message) in cases {
            let err = read(&csp(preluts)).expect_err(message);
            assert_eq!(err.line, Some(line), "{err:?}");
            assert!(err.message.contains(message), "{err:?}");
        }
    }
}
