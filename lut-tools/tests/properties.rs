//! Property tests over the whole parameter domain: curves are monotonic and finite, any valid
//! recipe bakes to finite values (or is refused with a field), identity LUTs are identities.

use lut_tools::lut::{Cube, Lut};
use lut_tools::recipe::{Op, Recipe, TonemapSpec};
use lut_tools::{bake, Interpolation, Sampler};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn monotonic_presets_stay_monotonic_and_finite(a in 0.0f64..1e3, b in 0.0f64..1e3) {
        for name in ["uncharted2-blog", "uncharted2-gdc", "piecewise-default", "piecewise-soft", "piecewise-punchy"] {
            let curve = TonemapSpec::preset(name).resolve().expect("preset");
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            let (y_lo, y_hi) = (curve.eval(lo), curve.eval(hi));
            prop_assert!(y_lo.is_finite() && y_hi.is_finite());
            prop_assert!(y_lo <= y_hi + 1e-15, "{name}: f({lo}) = {y_lo} > f({hi}) = {y_hi}");
        }
    }

    #[test]
    fn any_valid_recipe_bakes_to_finite_values(
        stops in -8.0f64..8.0,
        slope in proptest::array::uniform3(0.0f64..4.0),
        offset in proptest::array::uniform3(-0.5f64..0.5),
        power in proptest::array::uniform3(0.1f64..4.0),
        saturation in 0.0f64..3.0,
        contrast in 0.1f64..3.0,
        pivot in 0.01f64..1.0,
        temperature in 4000.0f64..25000.0,
        lift in proptest::array::uniform3(-0.5f64..0.5),
        gamma in proptest::array::uniform3(0.2f64..5.0),
        white in 0.5f64..50.0,
        preset in 0usize..6,
    ) {
        let presets = ["uncharted2-blog", "uncharted2-gdc", "uncharted4-talk", "piecewise-default", "piecewise-soft", "piecewise-punchy"];
        let mut tonemap = TonemapSpec::preset(presets[preset]);
        if preset < 2 {
            tonemap.white_point = Some(white);
        }
        let recipe = Recipe {
            ops: vec![
                Op::Exposure { stops },
                Op::WhiteBalance { temperature },
                Op::Cdl { slope, offset, power, saturation },
                Op::Contrast { amount: contrast, pivot },
                Op::LiftGammaGain { lift, gamma, gain: [1.0; 3] },
                Op::Tonemap(tonemap),
            ],
            ..Recipe::from_preset("uncharted2-blog")
        };
        match bake(&recipe, 5) {
            Ok(baked) => prop_assert!(baked.lut.cube.data().iter().flatten().all(|v| v.is_finite())),
            Err(e) => prop_assert!(matches!(e, lut_tools::Error::Recipe { .. }), "unexpected error kind: {e}"),
        }
    }

    #[test]
    fn identity_luts_are_identities(size in 2usize..20, max in 0.5f32..4.0, points in proptest::collection::vec(proptest::array::uniform3(0.0f32..1.0), 1..64)) {
        let lut = Lut::new(Cube::identity(size, [0.0; 3], [max; 3]).expect("identity"));
        for interpolation in [Interpolation::Tetrahedral, Interpolation::Trilinear] {
            let sampler = Sampler::new(&lut, interpolation);
            for p in &points {
                let v = p.map(|c| c * max);
                let out = sampler.sample(v);
                for c in 0..3 {
                    prop_assert!((out[c] - v[c]).abs() <= 2e-6 * max, "{v:?} -> {out:?}");
                }
            }
        }
    }
}
