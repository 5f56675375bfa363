//! Our f64 Hable curve against an exact evaluation of the published formula in rational
//! arithmetic: every f64 parameter and input is a rational number, so the exact value of
//! `(x(Ax+CB)+DE)/(x(Ax+B)+DF) - E/F` is computable and rounds to the true f64 result.

use lut_tools::recipe::hable::{HableCurve, HABLE_PRESETS};
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};

fn exact(v: f64) -> BigRational {
    BigRational::from_float(v).expect("finite")
}

/// `f(x)` of the published formula, exactly, then rounded once to f64.
fn published_exact(p: &lut_tools::recipe::hable::HableParams, x: f64) -> f64 {
    let (a, b, c, d, e, f) = (
        exact(p.shoulder_strength),
        exact(p.linear_strength),
        exact(p.linear_angle),
        exact(p.toe_strength),
        exact(p.toe_numerator),
        exact(p.toe_denominator),
    );
    let x = exact(x);
    let num = &x * (&a * &x + &c * &b) + &d * &e;
    let den = &x * (&a * &x + &b) + &d * &f;
    let value = num / den - e / f;
    if value.is_zero() {
        0.0
    } else {
        value.to_f64().expect("f64")
    }
}

/// The same formula evaluated naively in f64, to show what the rearrangement buys.
fn published_naive(p: &lut_tools::recipe::hable::HableParams, x: f64) -> f64 {
    let (a, b, c, d, e, f) = (
        p.shoulder_strength,
        p.linear_strength,
        p.linear_angle,
        p.toe_strength,
        p.toe_numerator,
        p.toe_denominator,
    );
    (x * (a * x + c * b) + d * e) / (x * (a * x + b) + d * f) - e / f
}

fn inputs() -> Vec<f64> {
    let mut xs = vec![
        0.0, 1e-12, 1e-9, 1e-6, 1e-4, 0.01, 0.18, 0.5, 1.0, 2.0, 4.9538, 11.2, 1e3, 1e6,
    ];
    xs.extend((1..200).map(|i| f64::from(i) * 0.025));
    xs
}

#[test]
fn unnormalised_curve_is_within_a_few_ulps_of_exact_everywhere() {
    for (name, params) in HABLE_PRESETS {
        let unbiased = lut_tools::recipe::hable::HableParams {
            exposure_bias: 0.0,
            white_point: 0.0,
            ..params
        };
        let curve = HableCurve::new(unbiased);
        for x in inputs() {
            let ours = curve.eval(x);
            let truth = published_exact(&params, x);
            let tolerance = 8.0 * f64::EPSILON * truth.abs();
            assert!(
                (ours - truth).abs() <= tolerance,
                "{name} at x = {x}: ours {ours:e}, exact {truth:e}"
            );
        }
        assert_eq!(curve.eval(0.0), 0.0, "{name}: black is exactly 0");
    }
}

#[test]
fn the_naive_formula_loses_digits_near_black_where_ours_does_not() {
    let talk = HABLE_PRESETS
        .iter()
        .find(|(n, _)| *n == "uncharted4-talk")
        .map(|(_, p)| *p)
        .expect("talk");
    let x = 1e-12;
    let truth = published_exact(&talk, x);
    let naive = published_naive(&talk, x);
    let ours = HableCurve::new(talk).eval(x);
    let rel = |v: f64| ((v - truth) / truth).abs();
    assert!(
        rel(naive) > 1e-7,
        "the naive form should cancel here (rel err {:e})",
        rel(naive)
    );
    assert!(rel(ours) < 1e-14, "ours: rel err {:e}", rel(ours));
}
