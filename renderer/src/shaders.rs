//! WGSL programs composed from the modules in `shaders/`: a feature the scene uses brings its
//! module, one it does not brings the pass-through twin from `shaders/features/disabled/`, so
//! the code of an unused feature is never compiled.

use crate::features::{Feature, FeatureSet};

/// A module's source: compiled in, or read from `$KILN_SHADER_DIR` when that is set (to edit
/// shaders without rebuilding; a file that cannot be read falls back to the compiled-in one).
macro_rules! wgsl {
    ($path:literal) => {
        from_dir($path).unwrap_or(include_str!(concat!("../../shaders/", $path)))
    };
}

fn from_dir(path: &str) -> Option<&'static str> {
    let dir = std::env::var_os("KILN_SHADER_DIR")?;
    let text = std::fs::read_to_string(std::path::Path::new(&dir).join(path)).ok()?;
    // Leaked: a development switch, read once per pipeline.
    Some(Box::leak(text.into_boxed_str()))
}

/// A program: one render pipeline's shader source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Program {
    Shadow,
    GBuffer,
    Lighting,
    Glass,
}

impl Program {
    pub const ALL: [Program; 4] = [
        Program::Shadow,
        Program::GBuffer,
        Program::Lighting,
        Program::Glass,
    ];

    /// The features whose modules this program includes.
    pub fn features(self) -> &'static [Feature] {
        match self {
            Program::Shadow => &[],
            Program::GBuffer => &[Feature::Detail, Feature::Wetness],
            Program::Lighting => &[
                Feature::Shadows,
                Feature::MicroShadow,
                Feature::AoFresnel,
                Feature::Moss,
                Feature::Fog,
            ],
            Program::Glass => &[Feature::Shadows, Feature::Fog],
        }
    }

    fn main(self) -> &'static str {
        match self {
            Program::Shadow => wgsl!("passes/shadow.wgsl"),
            Program::GBuffer => wgsl!("passes/gbuffer.wgsl"),
            Program::Lighting => wgsl!("passes/lighting.wgsl"),
            Program::Glass => wgsl!("passes/glass.wgsl"),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Program::Shadow => "shadow",
            Program::GBuffer => "gbuffer",
            Program::Lighting => "lighting",
            Program::Glass => "glass",
        }
    }
}

fn module(feature: Feature, enabled: bool) -> &'static str {
    match (feature, enabled) {
        (Feature::Shadows, true) => wgsl!("features/shadows.wgsl"),
        (Feature::Shadows, false) => wgsl!("features/disabled/shadows.wgsl"),
        (Feature::Detail, true) => wgsl!("features/detail.wgsl"),
        (Feature::Detail, false) => wgsl!("features/disabled/detail.wgsl"),
        (Feature::MicroShadow, true) => wgsl!("features/micro_shadow.wgsl"),
        (Feature::MicroShadow, false) => wgsl!("features/disabled/micro_shadow.wgsl"),
        (Feature::AoFresnel, true) => wgsl!("features/ao_fresnel.wgsl"),
        (Feature::AoFresnel, false) => wgsl!("features/disabled/ao_fresnel.wgsl"),
        (Feature::Moss, true) => wgsl!("features/moss.wgsl"),
        (Feature::Moss, false) => wgsl!("features/disabled/moss.wgsl"),
        (Feature::Wetness, true) => wgsl!("features/wetness.wgsl"),
        (Feature::Wetness, false) => wgsl!("features/disabled/wetness.wgsl"),
        (Feature::Fog, true) => wgsl!("features/fog.wgsl"),
        (Feature::Fog, false) => wgsl!("features/disabled/fog.wgsl"),
        // The glass features decide whether the glass passes exist, not what a module holds.
        (Feature::GlassWindow | Feature::GlassRefraction, _) => "",
    }
}

/// The WGSL source of `program` with `features` enabled.
pub fn compose(program: Program, features: FeatureSet) -> String {
    let mut source = String::from(wgsl!("common.wgsl"));
    let draws_objects = program != Program::Lighting;
    let shades = matches!(program, Program::Lighting | Program::Glass);
    let parts = [
        (wgsl!("object_vertex.wgsl"), draws_objects),
        (wgsl!("brdf.wgsl"), shades),
    ];
    for (part, wanted) in parts {
        if wanted {
            source.push('\n');
            source.push_str(part);
        }
    }
    source.push('\n');
    for &f in program.features() {
        source.push_str(module(f, features.contains(f)));
        source.push('\n');
    }
    source.push_str(program.main());
    source
}

/// The LUT pass's source (one program; its two modes are an override constant).
pub fn lut_pass() -> &'static str {
    wgsl!("passes/lut.wgsl")
}
