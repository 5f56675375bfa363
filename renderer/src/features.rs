//! The shader features and passes a scene needs, derived from the scene so that nothing it does
//! not use is recorded or compiled.

use crate::scene::{GlassKind, Scene};

/// One switchable part of the shading, each from the talk and each in its own WGSL module
/// (`shaders/features/`, with a pass-through twin in `shaders/features/disabled/`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Feature {
    /// Sun shadow map (a depth pass from the sun, PCF lookups).
    Shadows,
    /// Procedural normal, height and AO maps.
    Detail,
    /// `ApplyMicroShadow`: AO and N·L shadow the sun at the terminator.
    MicroShadow,
    /// `aoFadeTerm`: AO fades at glancing angles on baked-lighting surfaces.
    AoFresnel,
    /// Light wrap, a microfiber fuzz layer and AO saturation.
    Moss,
    /// The talk's `ClampRange` wetness stages, porosity and flat puddles.
    Wetness,
    /// Mip fog: colour from the sky's mips by depth, density from height and distance.
    Fog,
    /// Alpha-blended windows with the specular kept.
    GlassWindow,
    /// Screen-space refraction through thin-shell and solid glass.
    GlassRefraction,
}

impl Feature {
    pub const ALL: [Feature; 9] = [
        Feature::Shadows,
        Feature::Detail,
        Feature::MicroShadow,
        Feature::AoFresnel,
        Feature::Moss,
        Feature::Wetness,
        Feature::Fog,
        Feature::GlassWindow,
        Feature::GlassRefraction,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Feature::Shadows => "shadows",
            Feature::Detail => "detail",
            Feature::MicroShadow => "micro_shadow",
            Feature::AoFresnel => "ao_fresnel",
            Feature::Moss => "moss",
            Feature::Wetness => "wetness",
            Feature::Fog => "fog",
            Feature::GlassWindow => "glass_window",
            Feature::GlassRefraction => "glass_refraction",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    fn bit(self) -> u16 {
        1 << self as u16
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct FeatureSet(u16);

impl FeatureSet {
    pub fn contains(self, f: Feature) -> bool {
        self.0 & f.bit() != 0
    }

    pub fn with(self, f: Feature) -> Self {
        Self(self.0 | f.bit())
    }

    pub fn without(self, f: Feature) -> Self {
        Self(self.0 & !f.bit())
    }

    pub fn iter(self) -> impl Iterator<Item = Feature> {
        Feature::ALL.into_iter().filter(move |f| self.contains(*f))
    }

    pub fn names(self) -> Vec<&'static str> {
        self.iter().map(Feature::name).collect()
    }

    /// Every subset of `features` (for validating each shader variant).
    pub fn subsets(features: &[Feature]) -> impl Iterator<Item = FeatureSet> + '_ {
        (0u32..1 << features.len()).map(move |mask| {
            features
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .fold(FeatureSet::default(), |set, (_, f)| set.with(*f))
        })
    }

    /// What `scene` uses.
    pub fn of_scene(scene: &Scene) -> Self {
        let mut set = FeatureSet::default();
        let used = scene
            .objects
            .iter()
            .filter_map(|o| scene.materials.get(&o.material));
        if scene.sun.shadow.is_some() {
            set = set.with(Feature::Shadows);
        }
        if scene.fog.is_some() {
            set = set.with(Feature::Fog);
        }
        for m in used {
            match m.glass.as_ref().map(|g| g.kind) {
                Some(GlassKind::Window) => set = set.with(Feature::GlassWindow),
                Some(GlassKind::ThinShell | GlassKind::Solid) => {
                    set = set.with(Feature::GlassRefraction)
                }
                None => {
                    let has_ao = m.ao < 1.0 || m.detail.as_ref().is_some_and(|d| d.ao > 0.0);
                    if m.detail.is_some() {
                        set = set.with(Feature::Detail);
                    }
                    if has_ao {
                        set = set.with(Feature::MicroShadow);
                        if m.lighting == crate::scene::LightingModel::Baked {
                            set = set.with(Feature::AoFresnel);
                        }
                    }
                    if m.moss.is_some() {
                        set = set.with(Feature::Moss);
                    }
                    if m.wetness.is_some() {
                        set = set.with(Feature::Wetness);
                    }
                }
            }
        }
        set
    }
}

/// The passes a frame records, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    Shadow,
    GBuffer,
    Lighting,
    Refraction,
    Transparent,
    Lut,
}

impl Pass {
    pub fn name(self) -> &'static str {
        match self {
            Pass::Shadow => "shadow",
            Pass::GBuffer => "gbuffer",
            Pass::Lighting => "lighting",
            Pass::Refraction => "refraction",
            Pass::Transparent => "transparent",
            Pass::Lut => "lut",
        }
    }

    pub fn plan(features: FeatureSet) -> Vec<Pass> {
        let mut passes = Vec::new();
        if features.contains(Feature::Shadows) {
            passes.push(Pass::Shadow);
        }
        passes.extend([Pass::GBuffer, Pass::Lighting]);
        if features.contains(Feature::GlassRefraction) {
            passes.push(Pass::Refraction);
        }
        if features.contains(Feature::GlassWindow) {
            passes.push(Pass::Transparent);
        }
        passes.push(Pass::Lut);
        passes
    }
}
