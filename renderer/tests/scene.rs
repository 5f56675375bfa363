//! Scene files: the built-ins load, the features and passes follow from what a scene uses, and
//! bad files are refused with the file, the line and the field.

use renderer::{Feature, FeatureSet, Pass, Scene};

fn features(name: &str) -> FeatureSet {
    FeatureSet::of_scene(&Scene::load(name).expect("built-in scene"))
}

#[test]
fn default_uses_every_feature_and_minimal_only_shadows() {
    let default = features("default");
    for f in Feature::ALL {
        assert!(default.contains(f), "default scene lacks {}", f.name());
    }
    assert_eq!(features("minimal").names(), ["shadows"]);
}

#[test]
fn passes_follow_the_features() {
    let names = |set: FeatureSet| Pass::plan(set).iter().map(|p| p.name()).collect::<Vec<_>>();
    assert_eq!(
        names(features("default")),
        [
            "shadow",
            "gbuffer",
            "lighting",
            "refraction",
            "transparent",
            "lut"
        ]
    );
    assert_eq!(
        names(features("minimal")),
        ["shadow", "gbuffer", "lighting", "lut"]
    );
    assert_eq!(names(FeatureSet::default()), ["gbuffer", "lighting", "lut"]);
}

fn error(json: &str) -> String {
    Scene::from_json(json, "scene.json", ".")
        .expect_err("refused")
        .to_string()
}

const GOOD: &str = r#"{
  "camera": {"position": [0, 1, 5], "target": [0, 0, 0]},
  "sun": {"direction": [0, 1, 0], "intensity": 2},
  "materials": {"grey": {"base_color": [0.5, 0.5, 0.5]}},
  "objects": [{"mesh": {"primitive": "sphere", "radius": 1}, "material": "grey"}]
}"#;

#[test]
fn a_good_scene_loads() {
    let scene = Scene::from_json(GOOD, "scene.json", ".").expect("valid");
    assert_eq!(scene.objects.len(), 1);
    assert_eq!(FeatureSet::of_scene(&scene), FeatureSet::default());
}

#[test]
fn unknown_fields_name_the_file_line_and_path() {
    let text = GOOD.replace("\"base_color\"", "\"colour\": 1, \"base_color\"");
    let e = error(&text);
    assert!(e.starts_with("scene.json:4:"), "{e}");
    assert!(e.contains("materials.grey") && e.contains("colour"), "{e}");
}

#[test]
fn out_of_range_values_name_the_field() {
    let e = error(&GOOD.replace("[0.5, 0.5, 0.5]}", "[0.5, 0.5, 0.5], \"roughness\": 1.5}"));
    assert!(
        e.contains("materials.grey.roughness") && e.contains("1.5"),
        "{e}"
    );
    let e = error(&GOOD.replace("\"radius\": 1", "\"radius\": -1"));
    assert!(e.contains("objects[0].mesh.radius"), "{e}");
    let e = error(&GOOD.replace("\"direction\": [0, 1, 0]", "\"direction\": [0, 0, 0]"));
    assert!(e.contains("sun.direction"), "{e}");
    let e = error(&GOOD.replace("\"target\": [0, 0, 0]", "\"target\": [0, 1, 5]"));
    assert!(e.contains("camera.target"), "{e}");
}

#[test]
fn a_missing_material_or_mesh_file_is_named() {
    let e = error(&GOOD.replace("\"material\": \"grey\"", "\"material\": \"gold\""));
    assert!(
        e.contains("objects[0].material") && e.contains("gold"),
        "{e}"
    );
    let e = error(&GOOD.replace(
        "\"primitive\": \"sphere\", \"radius\": 1",
        "\"primitive\": \"cone\"",
    ));
    assert!(e.contains("objects[0].mesh") && e.contains("cone"), "{e}");
    let e = Scene::load("/nonexistent/kiln-scene.json")
        .expect_err("missing")
        .to_string();
    assert!(
        e.contains("/nonexistent/kiln-scene.json") && e.contains("default, minimal"),
        "{e}"
    );
}

#[test]
fn malformed_json_is_located() {
    let e = error("{\n  \"camera\": {\"position\": [0, 1,\n");
    assert!(e.starts_with("scene.json:"), "{e}");
}
