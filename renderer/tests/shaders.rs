//! Every WGSL file in `shaders/` parses and validates on the CPU with naga, for every value of
//! its feature switches (override constants).

use std::path::Path;

use naga::valid::{Capabilities, ValidationFlags, Validator};

/// The override constants each shader is specialised by.
fn variants(file: &str) -> Vec<Vec<(&'static str, f64)>> {
    match file {
        "lut_pass.wgsl" => vec![vec![("TETRAHEDRAL", 1.0)], vec![("TETRAHEDRAL", 0.0)]],
        _ => vec![vec![]],
    }
}

#[test]
fn every_shader_variant_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("shaders/") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
            .to_string();
        let source = std::fs::read_to_string(&path).expect("read");
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        let info = Validator::new(ValidationFlags::all(), Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        for constants in variants(&name) {
            let constants: naga::back::PipelineConstants = constants
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect();
            let (specialised, _) =
                naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
                    .unwrap_or_else(|e| panic!("{name} {constants:?}: {e:?}"));
            Validator::new(ValidationFlags::all(), Capabilities::all())
                .validate(&specialised)
                .unwrap_or_else(|e| panic!("{name} {constants:?}: {e:?}"));
            checked += 1;
        }
    }
    assert!(
        checked >= 2,
        "no shader variants found in {}",
        dir.display()
    );
}
