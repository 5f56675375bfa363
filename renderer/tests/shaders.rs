//! Every WGSL program validates on the CPU with naga, for every combination of the features it
//! can be composed with, and the LUT pass for both of its override values.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use renderer::shaders::{compose, Program};
use renderer::{Feature, FeatureSet};

fn validate(name: &str, source: &str, constants: &[(&str, f64)]) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::all())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    let constants: naga::back::PipelineConstants =
        constants.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let (specialised, _) =
        naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
            .unwrap_or_else(|e| panic!("{name} {constants:?}: {e:?}"));
    Validator::new(ValidationFlags::all(), Capabilities::all())
        .validate(&specialised)
        .unwrap_or_else(|e| panic!("{name} {constants:?}: {e:?}"));
}

#[test]
fn every_program_validates_with_every_feature_combination() {
    let mut checked = 0;
    for program in Program::ALL {
        for features in FeatureSet::subsets(program.features()) {
            let name = format!("{} {:?}", program.name(), features.names());
            validate(&name, &compose(program, features), &[]);
            checked += 1;
        }
    }
    // shadow 1 + gbuffer 4 + lighting 32 + glass 4.
    assert_eq!(checked, 41);
}

#[test]
fn the_lut_pass_validates_in_both_modes_with_and_without_a_shaper() {
    let source = include_str!("../../shaders/passes/lut.wgsl");
    for shaper in [0.0, 1.0] {
        validate(
            "lut tetrahedral",
            source,
            &[("TETRAHEDRAL", 1.0), ("SHAPER", shaper)],
        );
        validate(
            "lut trilinear",
            source,
            &[("TETRAHEDRAL", 0.0), ("SHAPER", shaper)],
        );
    }
}

#[test]
fn a_disabled_feature_brings_none_of_its_code() {
    let all = Feature::ALL
        .iter()
        .fold(FeatureSet::default(), |s, f| s.with(*f));
    let none = FeatureSet::default();
    let lighting_on = compose(Program::Lighting, all);
    let lighting_off = compose(Program::Lighting, none);
    for marker in [
        "fuzz_brdf",
        "apply_light_wrap",
        "one_minus_exp_over_x",
        "textureSampleCompareLevel",
        "aperture",
    ] {
        assert!(
            lighting_on.contains(marker),
            "{marker} missing with the feature on"
        );
        assert!(
            !lighting_off.contains(marker),
            "{marker} compiled with the feature off"
        );
    }
    let gbuffer_off = compose(Program::GBuffer, none);
    for marker in ["value_noise", "clamp_range(wetness"] {
        assert!(compose(Program::GBuffer, all).contains(marker));
        assert!(
            !gbuffer_off.contains(marker),
            "{marker} compiled with the feature off"
        );
    }
}
