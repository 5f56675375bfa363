//! Hable's 2017 piecewise power curve ("Filmic Tonemapping with Piecewise Power Curves",
//! filmicworlds.com, 2017): a power-law toe, a linear middle section raised to `gamma`, and a
//! mirrored power-law shoulder, joined with matching slopes. The artist-facing parameters are
//! converted to the curve's direct parameters with the formulas of that article.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PiecewiseParams {
    /// 0..=1: how far the toe pulls blacks down.
    pub toe_strength: f64,
    /// 0..=1: how much of the range the toe covers.
    pub toe_length: f64,
    /// >= 0, in stops: the headroom the shoulder compresses.
    pub shoulder_strength: f64,
    /// 0 < .. <= 1: how much of the range the shoulder covers.
    pub shoulder_length: f64,
    /// 0..=1: overshoot of the shoulder past white.
    pub shoulder_angle: f64,
    /// > 0: power applied to the middle section.
    pub gamma: f64,
    /// Exposure applied before the curve, in stops.
    pub exposure_bias: f64,
}

pub const PIECEWISE_PRESETS: [(&str, PiecewiseParams); 3] = [
    (
        // The defaults of the article's demo.
        "piecewise-default",
        PiecewiseParams {
            toe_strength: 0.5,
            toe_length: 0.5,
            shoulder_strength: 2.0,
            shoulder_length: 0.5,
            shoulder_angle: 1.0,
            gamma: 1.0,
            exposure_bias: 0.0,
        },
    ),
    (
        "piecewise-soft",
        PiecewiseParams {
            toe_strength: 0.2,
            toe_length: 0.3,
            shoulder_strength: 3.0,
            shoulder_length: 0.8,
            shoulder_angle: 0.3,
            gamma: 1.0,
            exposure_bias: 0.0,
        },
    ),
    (
        "piecewise-punchy",
        PiecewiseParams {
            toe_strength: 0.8,
            toe_length: 0.6,
            shoulder_strength: 1.5,
            shoulder_length: 0.4,
            shoulder_angle: 0.6,
            gamma: 1.1,
            exposure_bias: 0.5,
        },
    ),
];

/// `y = exp(ln_a + b ln(x'))·scale_y + offset_y` with `x' = (x − offset_x)·scale_x`, 0 for `x' <= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    offset_x: f64,
    offset_y: f64,
    scale_x: f64,
    scale_y: f64,
    ln_a: f64,
    b: f64,
}

impl Segment {
    fn eval(&self, x: f64) -> f64 {
        let x0 = (x - self.offset_x) * self.scale_x;
        let y0 = if x0 > 0.0 {
            (self.ln_a + self.b * x0.ln()).exp()
        } else {
            0.0
        };
        y0 * self.scale_y + self.offset_y
    }

    fn is_finite(&self) -> bool {
        [
            self.offset_x,
            self.offset_y,
            self.scale_x,
            self.scale_y,
            self.ln_a,
            self.b,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiecewiseCurve {
    params: PiecewiseParams,
    inv_white: f64,
    x0: f64,
    x1: f64,
    segments: [Segment; 3],
    input_scale: f64,
}

impl PiecewiseCurve {
    /// Validates the parameters and solves the three segments; the error names the field.
    pub fn new(params: PiecewiseParams) -> Result<Self, (&'static str, String)> {
        let ranges: [(&'static str, f64, f64, f64); 7] = [
            ("toe_strength", params.toe_strength, 0.0, 1.0),
            ("toe_length", params.toe_length, 0.0, 1.0),
            ("shoulder_strength", params.shoulder_strength, 0.0, 16.0),
            ("shoulder_length", params.shoulder_length, 1e-5, 1.0),
            ("shoulder_angle", params.shoulder_angle, 0.0, 1.0),
            ("gamma", params.gamma, 1e-3, 10.0),
            ("exposure_bias", params.exposure_bias, -64.0, 64.0),
        ];
        for (name, value, lo, hi) in ranges {
            if !(value.is_finite() && (lo..=hi).contains(&value)) {
                return Err((name, format!("must be in {lo}..={hi}, got {value:?}")));
            }
        }
        // User parameters to direct parameters.
        let toe_length = params.toe_length.powf(2.2); // perceptual spacing of the slider
        let x0 = 0.5 * toe_length;
        let y0 = (1.0 - params.toe_strength) * x0;
        let remaining_y = 1.0 - y0;
        let initial_w = x0 + remaining_y;
        let y1_offset = (1.0 - params.shoulder_length) * remaining_y;
        let x1 = x0 + y1_offset;
        let y1 = y0 + y1_offset;
        let extra_w = params.shoulder_strength.exp2() - 1.0;
        let white = initial_w + extra_w;
        let overshoot_x = (white * 2.0) * params.shoulder_angle * params.shoulder_strength;
        let overshoot_y = 0.5 * params.shoulder_angle * params.shoulder_strength;
        let g = params.gamma;

        // Work in x normalised by the white point.
        let (x0, x1, overshoot_x) = (x0 / white, x1 / white, overshoot_x / white);
        let (m, b) = if x1 > x0 {
            ((y1 - y0) / (x1 - x0), y0 - (y1 - y0) / (x1 - x0) * x0)
        } else {
            (1.0, y0 - x0)
        };
        let mid = Segment {
            offset_x: -(b / m),
            offset_y: 0.0,
            scale_x: 1.0,
            scale_y: 1.0,
            ln_a: g * m.ln(),
            b: g,
        };
        let slope_gamma = |x: f64| g * m * (m * x + b).powf(g - 1.0);
        let toe_m = slope_gamma(x0);
        let shoulder_m = slope_gamma(x1);
        let y0 = y0.powf(g).max(1e-5);
        let y1 = y1.powf(g).max(1e-5);
        let overshoot_y = (1.0 + overshoot_y).powf(g) - 1.0;

        // A power segment through (x, y) with slope m: b = m x / y, ln a = ln y − b ln x.
        let solve = |x: f64, y: f64, slope: f64| {
            let b = slope * x / y;
            (y.ln() - b * x.ln(), b)
        };
        let toe = if x0 > 0.0 {
            let (ln_a, b) = solve(x0, y0, toe_m);
            Segment {
                offset_x: 0.0,
                offset_y: 0.0,
                scale_x: 1.0,
                scale_y: 1.0,
                ln_a,
                b,
            }
        } else {
            mid // a zero-length toe is never evaluated
        };
        let shoulder_x = (1.0 + overshoot_x) - x1;
        let shoulder_y = (1.0 + overshoot_y) - y1;
        if !(shoulder_x > 0.0 && shoulder_y > 0.0) {
            return Err((
                "shoulder_length",
                "the shoulder has no room above the linear section; lower shoulder_length or raise shoulder_strength"
                    .into(),
            ));
        }
        let (ln_a, b_s) = solve(shoulder_x, shoulder_y, shoulder_m);
        let shoulder = Segment {
            offset_x: 1.0 + overshoot_x,
            offset_y: 1.0 + overshoot_y,
            scale_x: -1.0,
            scale_y: -1.0,
            ln_a,
            b: b_s,
        };
        let mut segments = [toe, mid, shoulder];
        // Normalise so that the white point maps to 1.
        let inv_scale = 1.0 / shoulder.eval(1.0);
        for s in &mut segments {
            s.offset_y *= inv_scale;
            s.scale_y *= inv_scale;
        }
        let curve = Self {
            params,
            inv_white: 1.0 / white,
            x0,
            x1,
            segments,
            input_scale: params.exposure_bias.exp2(),
        };
        if !(inv_scale.is_finite() && inv_scale > 0.0 && segments.iter().all(Segment::is_finite)) {
            return Err((
                "shoulder_strength",
                "the curve's segments are not finite for these parameters".into(),
            ));
        }
        if segments.iter().any(|s| s.b <= 0.0) {
            return Err((
                "toe_strength",
                "a segment of the curve would decrease (power ≤ 0)".into(),
            ));
        }
        Ok(curve)
    }

    pub fn params(&self) -> PiecewiseParams {
        self.params
    }

    /// The linear scene value that maps to 1.
    pub fn white_point(&self) -> f64 {
        1.0 / self.inv_white / self.input_scale
    }

    pub fn eval(&self, x: f64) -> f64 {
        let x = if x > 0.0 { x * self.input_scale } else { 0.0 };
        let nx = x * self.inv_white;
        let segment = if nx < self.x0 {
            0
        } else if nx < self.x1 {
            1
        } else {
            2
        };
        self.segments[segment].eval(nx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_monotonic_continuous_and_hit_white() {
        for (name, params) in PIECEWISE_PRESETS {
            let curve = PiecewiseCurve::new(params).expect(name);
            assert_eq!(curve.eval(0.0), 0.0, "{name}");
            let white = curve.white_point();
            assert!((curve.eval(white) - 1.0).abs() < 1e-12, "{name}");
            let mut last = 0.0;
            for i in 1..=100_000 {
                let y = curve.eval(f64::from(i) * 1e-4 * white * 2.0);
                assert!(
                    y.is_finite() && y >= last - 1e-15,
                    "{name} at step {i}: {y} < {last}"
                );
                // Joins are continuous: no step larger than the slope allows.
                assert!(y - last < 0.01, "{name} jumps at step {i}");
                last = y;
            }
        }
    }

    #[test]
    fn out_of_range_parameters_name_the_field() {
        let mut p = PIECEWISE_PRESETS[0].1;
        p.gamma = 0.0;
        assert_eq!(PiecewiseCurve::new(p).expect_err("gamma").0, "gamma");
        p = PIECEWISE_PRESETS[0].1;
        p.toe_strength = 1.5;
        assert_eq!(PiecewiseCurve::new(p).expect_err("toe").0, "toe_strength");
    }
}
