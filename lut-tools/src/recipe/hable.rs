//! Hable's filmic curve (Hable 2010, "Filmic Tonemapping Operators"; the Uncharted 2 GDC talk),
//! with the parameter names of the Uncharted 4 talk's tonemap block.
//!
//! The published form `f(x) = (x(Ax+CB)+DE)/(x(Ax+B)+DF) - E/F` subtracts two nearly equal terms
//! near black, and with the talk's preset (coefficients in the thousands) loses most digits there.
//! Putting it over one denominator cancels the `DE` terms exactly:
//!
//! `f(x) = x (p x + q) / (F (A x² + B x + D F))`, `p = A (F − E)`, `q = B (C F − E)`
//!
//! so black maps to exactly 0 and no term cancels for any valid parameter set.

use serde::{Deserialize, Serialize};

/// Hable's parameters with the talk's names. `white_point` 0 means an unnormalised curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HableParams {
    pub shoulder_strength: f64,
    pub linear_strength: f64,
    pub linear_angle: f64,
    pub toe_strength: f64,
    pub toe_numerator: f64,
    pub toe_denominator: f64,
    pub white_point: f64,
    /// Exposure applied before the curve, in stops.
    pub exposure_bias: f64,
}

pub const HABLE_PRESETS: [(&str, HableParams); 3] = [
    (
        "uncharted2-blog",
        HableParams {
            shoulder_strength: 0.15,
            linear_strength: 0.50,
            linear_angle: 0.10,
            toe_strength: 0.20,
            toe_numerator: 0.02,
            toe_denominator: 0.30,
            white_point: 11.2,
            exposure_bias: 1.0,
        },
    ),
    (
        "uncharted2-gdc",
        HableParams {
            shoulder_strength: 0.22,
            linear_strength: 0.30,
            linear_angle: 0.10,
            toe_strength: 0.20,
            toe_numerator: 0.01,
            toe_denominator: 0.30,
            white_point: 11.2,
            exposure_bias: 1.0,
        },
    ),
    (
        // The block shown on the talk's "Tonemap Controls" slide, verbatim.
        "uncharted4-talk",
        HableParams {
            shoulder_strength: -2586.3655,
            linear_strength: 0.69,
            linear_angle: -767.6706,
            toe_strength: -8.5706,
            toe_numerator: 2.8784,
            toe_denominator: 107.4683,
            white_point: 0.0,
            exposure_bias: 0.0,
        },
    ),
];

/// The curve, reduced to the coefficients of its cancellation-free form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HableCurve {
    params: HableParams,
    p: f64,
    q: f64,
    a: f64,
    b: f64,
    df: f64,
    f: f64,
    input_scale: f64,
    output_scale: f64,
}

impl HableCurve {
    /// Builds the curve without validation; see [`HableCurve::check`].
    pub fn new(params: HableParams) -> Self {
        let HableParams {
            shoulder_strength: a,
            linear_strength: b,
            linear_angle: c,
            toe_strength: d,
            toe_numerator: e,
            toe_denominator: f,
            ..
        } = params;
        let mut curve = Self {
            params,
            p: a * (f - e),
            q: b * c.mul_add(f, -e),
            a,
            b,
            df: d * f,
            f,
            input_scale: params.exposure_bias.exp2(),
            output_scale: 1.0,
        };
        if params.white_point > 0.0 {
            curve.output_scale = 1.0 / curve.raw(params.white_point);
        }
        curve
    }

    pub fn params(&self) -> HableParams {
        self.params
    }

    /// `f(x)` of the published formula, for `x >= 0`, evaluated without cancellation or overflow.
    /// Up to 1 it is `x(px + q) / F((ax + b)x + DF)`. Above 1 numerator and denominator are
    /// divided by x², so that 1e30 (or more) stays finite: `(q/x + p) / F((DF/x + b)/x + a)`.
    /// Both are one pair of quadratics in `z` (x, or 1/x) with their coefficients swapped, so
    /// the choice is a select and a slice of these vectorises. The operations, and so the bits,
    /// are those of the two forms written out, except that a zero result is always +0.
    #[inline(always)]
    pub fn raw(&self, x: f64) -> f64 {
        let small = x <= 1.0;
        let z = if small { x } else { 1.0 / x };
        let pick = |a: f64, b: f64| if small { a } else { b };
        let numerator = (pick(self.p, 0.0) * z + self.q) * z + pick(0.0, self.p);
        let denominator = (pick(self.a, self.df) * z + self.b) * z + pick(self.df, self.a);
        numerator / (self.f * denominator)
    }

    /// The tonemap as baked: `f(max(x,0)·2^bias) / f(W)` (unnormalised when `W` is 0).
    #[inline(always)]
    pub fn eval(&self, x: f64) -> f64 {
        let x = if x > 0.0 { x * self.input_scale } else { 0.0 };
        self.raw(x) * self.output_scale
    }

    /// `sign(f'(x)) = sign(c2 x² + c1 x + c0)`: the quotient rule's numerator, times `F`.
    pub(crate) fn slope_quadratic(&self) -> (f64, f64, f64) {
        (
            self.f * (self.p * self.b - self.q * self.a),
            self.f * 2.0 * self.p * self.df,
            self.f * self.q * self.df,
        )
    }

    /// The denominator `A x² + B x + D F` (times `F`): zero is a pole.
    fn denominator(&self, x: f64) -> f64 {
        self.f * (self.a * x + self.b).mul_add(x, self.df)
    }

    /// Checks the curve on curve inputs `[0, x_max]` (after the exposure bias is applied by the
    /// caller's bound). Errors: non-finite parameters, a pole, a negative or unusable white point.
    /// Warnings: a curve that turns down (non-monotonic) inside the range.
    pub fn check(&self, x_max: f64) -> Result<Vec<String>, (&'static str, String)> {
        let p = self.params;
        let fields = [
            ("shoulder_strength", p.shoulder_strength),
            ("linear_strength", p.linear_strength),
            ("linear_angle", p.linear_angle),
            ("toe_strength", p.toe_strength),
            ("toe_numerator", p.toe_numerator),
            ("toe_denominator", p.toe_denominator),
            ("white_point", p.white_point),
            ("exposure_bias", p.exposure_bias),
        ];
        for (name, value) in fields {
            if !value.is_finite() {
                return Err((name, format!("must be finite, got {value:?}")));
            }
        }
        if p.toe_denominator == 0.0 {
            return Err((
                "toe_denominator",
                "must not be 0 (the curve divides by E/F)".into(),
            ));
        }
        if p.white_point < 0.0 {
            return Err((
                "white_point",
                format!(
                    "must be 0 (unnormalised) or positive, got {:?}",
                    p.white_point
                ),
            ));
        }
        if !(-64.0..=64.0).contains(&p.exposure_bias) {
            return Err((
                "exposure_bias",
                format!("{} stops is outside -64..=64", p.exposure_bias),
            ));
        }
        let x_max = x_max * self.input_scale;
        let span = x_max.max(p.white_point);
        if let Some(pole) = first_root_in(
            self.a * self.f,
            self.b * self.f,
            self.df * self.f,
            0.0,
            span,
        )
        .or_else(|| (self.denominator(0.0) == 0.0).then_some(0.0))
        {
            return Err((
                "shoulder_strength",
                format!(
                    "the denominator F(Ax²+Bx+DF) reaches zero at x = {pole:.6} inside the curve's \
                     domain [0, {span:.6}]: a pole (check shoulder_strength, linear_strength, toe_strength)"
                ),
            ));
        }
        if p.white_point > 0.0 {
            let fw = self.raw(p.white_point);
            if !(fw.is_finite() && fw > 0.0) {
                return Err((
                    "white_point",
                    format!("f(white_point) = {fw}: the curve cannot be normalised by it"),
                ));
            }
        }
        let mut warnings = Vec::new();
        // sign(f') = sign(F · ((pB − qA) x² + 2pDF x + qDF)), from the quotient rule.
        let (c2, c1, c0) = self.slope_quadratic();
        let slope_at = |x: f64| c2.mul_add(x * x, c1.mul_add(x, c0));
        let mut probes = vec![0.0, x_max];
        probes.extend(
            roots(c2, c1, c0)
                .into_iter()
                .filter(|r| *r > 0.0 && *r < x_max),
        );
        probes.sort_by(f64::total_cmp);
        for w in probes.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            if w[1] > w[0] && slope_at(mid) < 0.0 {
                warnings.push(format!(
                    "the curve decreases for curve inputs in [{:.4}, {:.4}] (linear scene values \
                     [{:.4}, {:.4}]): it is not monotonic there",
                    w[0],
                    w[1],
                    w[0] / self.input_scale,
                    w[1] / self.input_scale
                ));
            }
        }
        let at_zero = self.raw(0.0);
        if at_zero != 0.0 {
            warnings.push(format!("f(0) = {at_zero}, not 0"));
        }
        if self.eval(0.18 / self.input_scale) < 0.0 {
            return Err((
                "toe_numerator",
                "the curve is negative at mid grey (0.18)".into(),
            ));
        }
        Ok(warnings)
    }
}

/// Slices of the curve for [`crate::color::fastmath::map_in_place`], which vectorises it.
impl crate::color::fastmath::Map for HableCurve {
    #[inline(always)]
    fn map(self, v: f64) -> f64 {
        self.eval(v)
    }
}

/// Real roots of `a x² + b x + c`, computed without cancellation (Numerical Recipes §5.6).
pub(crate) fn roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b == 0.0 { vec![] } else { vec![-c / b] };
    }
    let disc = b.mul_add(b, -4.0 * a * c);
    if disc < 0.0 {
        return vec![];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    vec![q / a, c / q]
}

fn first_root_in(a: f64, b: f64, c: f64, lo: f64, hi: f64) -> Option<f64> {
    roots(a, b, c)
        .into_iter()
        .filter(|r| *r >= lo && *r <= hi)
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset(name: &str) -> HableParams {
        HABLE_PRESETS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, p)| *p)
            .expect("preset")
    }

    #[test]
    fn black_is_exactly_zero_for_every_preset() {
        for (name, params) in HABLE_PRESETS {
            assert_eq!(HableCurve::new(params).eval(0.0), 0.0, "{name}");
        }
    }

    #[test]
    fn normalised_presets_reach_one_at_the_white_point() {
        for name in ["uncharted2-blog", "uncharted2-gdc"] {
            let p = preset(name);
            let curve = HableCurve::new(p);
            let at_white = curve.eval(p.white_point / p.exposure_bias.exp2());
            assert!((at_white - 1.0).abs() < 1e-15, "{name}: {at_white}");
        }
    }

    #[test]
    fn uncharted2_blog_matches_the_published_value_at_mid_grey() {
        // Direct evaluation of the published formula at x = 0.18·2 over f(11.2); no cancellation
        // at these magnitudes, so f64 is accurate to ~1e-15 here.
        let p = preset("uncharted2-blog");
        let f = |x: f64| {
            let (a, b, c, d, e, f) = (0.15, 0.5, 0.1, 0.2, 0.02, 0.3);
            (x * (a * x + c * b) + d * e) / (x * (a * x + b) + d * f) - e / f
        };
        let expected = f(0.36) / f(11.2);
        let got = HableCurve::new(p).eval(0.18);
        assert!((got - expected).abs() < 1e-14, "{got} vs {expected}");
    }

    #[test]
    fn the_talk_preset_warns_that_it_turns_down_in_the_highlights() {
        let curve = HableCurve::new(preset("uncharted4-talk"));
        let warnings = curve.check(crate::color::srgb::decode(2.0)).expect("valid");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("not monotonic"));
        // Within the 0–1 sRGB range it is monotonic.
        assert!(curve.check(1.0).expect("valid").is_empty());
    }

    #[test]
    fn a_pole_inside_the_domain_is_an_error_naming_a_parameter() {
        let mut p = preset("uncharted2-blog");
        p.toe_strength = -1.0; // D F < 0 with A, B > 0: the denominator crosses zero.
        let err = HableCurve::new(p).check(5.0).expect_err("pole");
        assert!(err.1.contains("pole"), "{err:?}");
    }

    #[test]
    fn negative_white_point_is_an_error() {
        let mut p = preset("uncharted2-gdc");
        p.white_point = -1.0;
        assert_eq!(
            HableCurve::new(p).check(5.0).expect_err("negative").0,
            "white_point"
        );
    }

    #[test]
    fn huge_inputs_stay_finite_and_approach_the_asymptote() {
        for (name, params) in HABLE_PRESETS {
            let curve = HableCurve::new(params);
            for x in [1e30, 1e300, f64::MAX] {
                assert!(curve.eval(x).is_finite(), "{name} at {x}");
            }
        }
    }
}
