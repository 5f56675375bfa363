//! The scene file: a documented JSON format (see the README's "Scene files") read with serde.
//! Unknown fields are refused, and every error names the file and the field path.

mod builtin;
pub mod mesh;

pub use mesh::Mesh;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use builtin::{builtin, BUILTIN_NAMES};

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: {message}")]
    Read { file: String, message: String },
    #[error("{file}:{line}:{column}: field `{field}`: {message}")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        field: String,
        message: String,
    },
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub camera: Camera,
    pub sun: Sun,
    #[serde(default)]
    pub sky: Sky,
    #[serde(default)]
    pub fog: Option<Fog>,
    pub materials: BTreeMap<String, Material>,
    pub objects: Vec<Object>,
    /// Where relative mesh paths are resolved (the scene file's folder); not in the JSON.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub position: [f32; 3],
    pub target: [f32; 3],
    #[serde(default = "default_fov")]
    pub fov_degrees: f32,
    #[serde(default = "default_near")]
    pub near: f32,
    #[serde(default = "default_far")]
    pub far: f32,
    /// Stops applied to the lit HDR frame before the LUT.
    #[serde(default)]
    pub exposure: f32,
}

fn default_fov() -> f32 {
    50.0
}
fn default_near() -> f32 {
    0.1
}
fn default_far() -> f32 {
    400.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sun {
    /// Points towards the sun.
    pub direction: [f32; 3],
    #[serde(default = "white")]
    pub color: [f32; 3],
    pub intensity: f32,
    #[serde(default)]
    pub shadow: Option<Shadow>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shadow {
    #[serde(default = "default_shadow_resolution")]
    pub resolution: u32,
    /// Normal offset of the lookup, in shadow-map texels.
    #[serde(default = "default_shadow_bias")]
    pub bias: f32,
    /// How far from the camera shadows reach (world units).
    #[serde(default = "default_shadow_distance")]
    pub distance: f32,
}

fn default_shadow_distance() -> f32 {
    30.0
}

fn default_shadow_resolution() -> u32 {
    1024
}
fn default_shadow_bias() -> f32 {
    1.5
}

/// The procedural sky: an equirectangular HDR image with a zenith-to-horizon gradient, a ground
/// colour below the horizon and a sun glow. The fog texture is made from it (as in the talk,
/// where artists extend the sky below the horizon).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sky {
    pub zenith: [f32; 3],
    pub horizon: [f32; 3],
    pub ground: [f32; 3],
    #[serde(default = "one")]
    pub intensity: f32,
}

impl Default for Sky {
    fn default() -> Self {
        Self {
            zenith: [0.25, 0.45, 0.9],
            horizon: [0.8, 0.85, 0.9],
            ground: [0.35, 0.3, 0.25],
            intensity: 0.4,
        }
    }
}

/// Mip fog: colour from the sky texture's mips chosen by depth, density from distance and
/// height falloff.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fog {
    /// Depth at which the fog colour comes from the 1×1 mip (the average of the sky).
    pub near: f32,
    /// Depth at which it comes from the full-resolution mip.
    pub far: f32,
    /// Extinction per world unit at `base_height`.
    pub density: f32,
    /// Exponential falloff of density with height (per world unit); 0 is uniform fog.
    #[serde(default)]
    pub height_falloff: f32,
    #[serde(default)]
    pub base_height: f32,
    /// Distance before which there is no fog.
    #[serde(default)]
    pub start: f32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Linear base colour.
    pub base_color: [f32; 3],
    #[serde(default = "half")]
    pub roughness: f32,
    /// Specular reflectance at normal incidence, remapped as in the Disney BRDF (0.5 = 4%).
    #[serde(default = "half")]
    pub specular: f32,
    #[serde(default)]
    pub metalness: f32,
    /// Ambient occlusion (1 = none).
    #[serde(default = "one")]
    pub ao: f32,
    #[serde(default)]
    pub lighting: LightingModel,
    /// Procedural normal, height and AO maps.
    #[serde(default)]
    pub detail: Option<Detail>,
    #[serde(default)]
    pub moss: Option<Moss>,
    #[serde(default)]
    pub wetness: Option<Wetness>,
    #[serde(default)]
    pub glass: Option<Glass>,
}

/// "baked" surfaces get AO Fresnel (the talk's environment surfaces); "probe" ones (characters)
/// do not, since their AO already includes in-game occlusion.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightingModel {
    #[default]
    Baked,
    Probe,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Detail {
    /// Noise frequency in cycles per world unit.
    pub scale: f32,
    /// Normal-map strength (0 = flat).
    #[serde(default = "half")]
    pub normal: f32,
    /// Height-map amplitude; wetness pools in the low parts.
    #[serde(default = "half")]
    pub height: f32,
    /// How dark the AO map gets in the cavities (0 = no AO map).
    #[serde(default = "half")]
    pub ao: f32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Moss {
    /// Tint of the wrapped light (`ApplyLightWrap`); as it goes to 0 the wrap converges to N·L.
    pub wrap_color: [f32; 3],
    /// Colour of the microfiber layer on top of the microfacet one.
    pub fuzz_color: [f32; 3],
    #[serde(default = "one")]
    pub fuzz: f32,
    /// How much colour comes back where the AO is dark.
    #[serde(default = "half")]
    pub ao_saturation: f32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wetness {
    /// Wetness everywhere on the surface (0 dry … 1 standing water).
    #[serde(default)]
    pub amount: f32,
    /// The talk's porosity; when absent the roughness is used instead.
    #[serde(default)]
    pub porosity: Option<f32>,
    /// Puddles: wetness rises to 1 at the centre and falls to `amount` at the radius.
    #[serde(default)]
    pub puddles: Vec<Puddle>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Puddle {
    /// World x and z.
    pub center: [f32; 2],
    pub radius: f32,
}

pub const MAX_PUDDLES: usize = 4;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GlassKind {
    /// Alpha-blended, no refraction: only the diffuse part is transparent.
    Window,
    /// Screen-space refraction through a hollow shell (an ornament).
    ThinShell,
    /// Screen-space refraction through a solid (a crystal ball, ice).
    Solid,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Glass {
    pub kind: GlassKind,
    #[serde(default = "default_ior")]
    pub ior: f32,
    /// Linear tint of the medium.
    #[serde(default = "white")]
    pub tint: [f32; 3],
    /// 1 = clear; lower values show the (opaque) diffuse, for grime or labels.
    #[serde(default = "one")]
    pub transparency: f32,
    /// Shell thickness (thin_shell) in world units.
    #[serde(default = "default_thickness")]
    pub thickness: f32,
}

fn default_ior() -> f32 {
    1.5
}
fn default_thickness() -> f32 {
    0.05
}
fn white() -> [f32; 3] {
    [1.0; 3]
}
fn one() -> f32 {
    1.0
}
fn half() -> f32 {
    0.5
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    #[serde(default)]
    pub name: Option<String>,
    pub mesh: MeshSource,
    pub material: String,
    #[serde(default)]
    pub transform: Transform,
    /// Whether it is drawn into the sun's shadow map (a flat ground cannot shadow anything).
    #[serde(default = "yes")]
    pub cast_shadow: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "primitive", rename_all = "snake_case")]
pub enum MeshSource {
    Plane {
        size: [f32; 2],
    },
    Sphere {
        radius: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    Box {
        size: [f32; 3],
    },
    /// A sphere displaced by smooth noise.
    Rock {
        radius: f32,
        #[serde(default)]
        seed: u32,
        #[serde(default = "default_bumpiness")]
        bumpiness: f32,
    },
    /// A Wavefront OBJ file, relative to the scene file.
    Obj {
        path: PathBuf,
    },
}

fn default_segments() -> u32 {
    32
}
fn default_bumpiness() -> f32 {
    0.25
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transform {
    #[serde(default)]
    pub translation: [f32; 3],
    /// Euler angles in degrees, applied X then Y then Z.
    #[serde(default)]
    pub rotation_degrees: [f32; 3],
    #[serde(default = "unit_scale")]
    pub scale: [f32; 3],
}

fn unit_scale() -> [f32; 3] {
    [1.0; 3]
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translation: [0.0; 3],
            rotation_degrees: [0.0; 3],
            scale: [1.0; 3],
        }
    }
}

impl Transform {
    pub fn matrix(&self) -> glam::Mat4 {
        let [rx, ry, rz] = self.rotation_degrees.map(f32::to_radians);
        glam::Mat4::from_scale_rotation_translation(
            glam::Vec3::from(self.scale),
            glam::Quat::from_euler(glam::EulerRot::ZYX, rz, ry, rx),
            glam::Vec3::from(self.translation),
        )
    }
}

impl Scene {
    /// Reads a built-in scene by name, or a scene file.
    pub fn load(name_or_path: &str) -> Result<Self, SceneError> {
        if let Some(source) = builtin(name_or_path) {
            return Self::from_json(source, &format!("built-in scene `{name_or_path}`"), ".");
        }
        let path = Path::new(name_or_path);
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Read {
            file: path.display().to_string(),
            message: if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "no such file, and not a built-in scene ({})",
                    BUILTIN_NAMES.join(", ")
                )
            } else {
                e.to_string()
            },
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_json(&text, &path.display().to_string(), base)
    }

    /// Parses and validates `text`; `file` names it in errors.
    pub fn from_json(
        text: &str,
        file: &str,
        base_dir: impl AsRef<Path>,
    ) -> Result<Self, SceneError> {
        let mut deserializer = serde_json::Deserializer::from_str(text);
        let mut scene: Scene =
            serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
                let field = e.path().to_string();
                let inner = e.into_inner();
                SceneError::Syntax {
                    file: file.to_string(),
                    line: inner.line(),
                    column: inner.column(),
                    field,
                    message: strip_position(&inner.to_string()),
                }
            })?;
        scene.base_dir = base_dir.as_ref().to_path_buf();
        scene
            .validate()
            .map_err(|(field, message)| SceneError::Invalid {
                file: file.to_string(),
                field,
                message,
            })?;
        Ok(scene)
    }

    /// The first field out of its domain, with why.
    fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::default();
        self.validate_view(&mut v);
        self.validate_materials(&mut v);
        self.validate_objects(&mut v);
        v.first_error.map_or(Ok(()), Err)
    }

    /// The camera, the sun and its shadow, the sky and the fog.
    fn validate_view(&self, v: &mut Validator) {
        let c = &self.camera;
        v.finite3("camera.position", c.position);
        v.finite3("camera.target", c.target);
        if glam::Vec3::from(c.position).distance(glam::Vec3::from(c.target)) < 1e-4 {
            v.fail("camera.target", "must differ from camera.position");
        }
        v.range("camera.fov_degrees", c.fov_degrees, 1.0, 170.0);
        v.range("camera.near", c.near, 1e-4, 1e4);
        v.range("camera.far", c.far, c.near * 1.001, 1e7);
        v.range("camera.exposure", c.exposure, -20.0, 20.0);
        v.direction("sun.direction", self.sun.direction);
        v.color("sun.color", self.sun.color, 1e4);
        v.range("sun.intensity", self.sun.intensity, 0.0, 1e5);
        if let Some(shadow) = &self.sun.shadow {
            if !(64..=8192).contains(&shadow.resolution) {
                v.fail("sun.shadow.resolution", "must be in 64..=8192");
            }
            v.range("sun.shadow.bias", shadow.bias, 0.0, 100.0);
            v.range("sun.shadow.distance", shadow.distance, 0.1, 1e5);
        }
        v.color("sky.zenith", self.sky.zenith, 1e4);
        v.color("sky.horizon", self.sky.horizon, 1e4);
        v.color("sky.ground", self.sky.ground, 1e4);
        v.range("sky.intensity", self.sky.intensity, 0.0, 1e4);
        if let Some(fog) = &self.fog {
            v.range("fog.near", fog.near, 0.0, 1e7);
            v.range("fog.far", fog.far, fog.near + 1e-3, 1e7);
            v.range("fog.density", fog.density, 0.0, 100.0);
            v.range("fog.height_falloff", fog.height_falloff, 0.0, 100.0);
            v.range("fog.base_height", fog.base_height, -1e6, 1e6);
            v.range("fog.start", fog.start, 0.0, 1e7);
        }
    }

    fn validate_materials(&self, v: &mut Validator) {
        if self.materials.len() > 255 {
            v.fail("materials", "at most 255 materials");
        }
        for (name, m) in &self.materials {
            let f = |field: &str| format!("materials.{name}.{field}");
            v.color(&f("base_color"), m.base_color, 1.0);
            v.range(&f("roughness"), m.roughness, 0.0, 1.0);
            v.range(&f("specular"), m.specular, 0.0, 1.0);
            v.range(&f("metalness"), m.metalness, 0.0, 1.0);
            v.range(&f("ao"), m.ao, 0.0, 1.0);
            if let Some(d) = &m.detail {
                v.range(&f("detail.scale"), d.scale, 1e-3, 1e3);
                v.range(&f("detail.normal"), d.normal, 0.0, 4.0);
                v.range(&f("detail.height"), d.height, 0.0, 1.0);
                v.range(&f("detail.ao"), d.ao, 0.0, 1.0);
            }
            if let Some(moss) = &m.moss {
                v.color(&f("moss.wrap_color"), moss.wrap_color, 1.0);
                v.color(&f("moss.fuzz_color"), moss.fuzz_color, 1.0);
                v.range(&f("moss.fuzz"), moss.fuzz, 0.0, 1.0);
                v.range(&f("moss.ao_saturation"), moss.ao_saturation, 0.0, 1.0);
            }
            if let Some(w) = &m.wetness {
                v.range(&f("wetness.amount"), w.amount, 0.0, 1.0);
                if let Some(p) = w.porosity {
                    v.range(&f("wetness.porosity"), p, 0.0, 1.0);
                }
                if w.puddles.len() > MAX_PUDDLES {
                    v.fail(
                        &f("wetness.puddles"),
                        &format!("at most {MAX_PUDDLES} puddles"),
                    );
                }
                for (i, p) in w.puddles.iter().enumerate() {
                    v.finite3(
                        &f(&format!("wetness.puddles[{i}].center")),
                        [p.center[0], p.center[1], 0.0],
                    );
                    v.range(
                        &f(&format!("wetness.puddles[{i}].radius")),
                        p.radius,
                        1e-3,
                        1e6,
                    );
                }
            }
            if let Some(g) = &m.glass {
                v.range(&f("glass.ior"), g.ior, 1.0, 3.0);
                v.color(&f("glass.tint"), g.tint, 1.0);
                v.range(&f("glass.transparency"), g.transparency, 0.0, 1.0);
                v.range(&f("glass.thickness"), g.thickness, 0.0, 1e3);
                if m.moss.is_some() || m.wetness.is_some() {
                    v.fail(&f("glass"), "a glass material cannot also be moss or wet");
                }
            }
        }
    }

    fn validate_objects(&self, v: &mut Validator) {
        if self.objects.is_empty() {
            v.fail("objects", "a scene needs at least one object");
        }
        for (i, o) in self.objects.iter().enumerate() {
            let f = |field: &str| format!("objects[{i}].{field}");
            if !self.materials.contains_key(&o.material) {
                v.fail(
                    &f("material"),
                    &format!("no material named `{}` in `materials`", o.material),
                );
            }
            let t = &o.transform;
            v.finite3(&f("transform.translation"), t.translation);
            v.finite3(&f("transform.rotation_degrees"), t.rotation_degrees);
            v.finite3(&f("transform.scale"), t.scale);
            if t.scale.iter().any(|s| s.abs() < 1e-6) {
                v.fail(&f("transform.scale"), "no component may be 0");
            }
            match &o.mesh {
                MeshSource::Plane { size } => {
                    v.range(&f("mesh.size[0]"), size[0], 1e-4, 1e6);
                    v.range(&f("mesh.size[1]"), size[1], 1e-4, 1e6);
                }
                MeshSource::Sphere { radius, segments } => {
                    v.range(&f("mesh.radius"), *radius, 1e-4, 1e6);
                    if !(3..=512).contains(segments) {
                        v.fail(&f("mesh.segments"), "must be in 3..=512");
                    }
                }
                MeshSource::Box { size } => {
                    for (k, s) in size.iter().enumerate() {
                        v.range(&f(&format!("mesh.size[{k}]")), *s, 1e-4, 1e6);
                    }
                }
                MeshSource::Rock {
                    radius, bumpiness, ..
                } => {
                    v.range(&f("mesh.radius"), *radius, 1e-4, 1e6);
                    v.range(&f("mesh.bumpiness"), *bumpiness, 0.0, 0.9);
                }
                MeshSource::Obj { .. } => {}
            }
        }
    }

    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.materials.keys().position(|k| k == name)
    }
}

/// serde_json appends " at line L column C"; the error already carries them.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

/// Collects the first failed check (field path, message).
#[derive(Default)]
struct Validator {
    first_error: Option<(String, String)>,
}

impl Validator {
    fn fail(&mut self, field: &str, message: &str) {
        if self.first_error.is_none() {
            self.first_error = Some((field.to_string(), message.to_string()));
        }
    }

    fn range(&mut self, field: &str, value: f32, min: f32, max: f32) {
        if !(value >= min && value <= max) {
            self.fail(field, &format!("{value} is outside [{min}, {max}]"));
        }
    }

    fn finite3(&mut self, field: &str, value: [f32; 3]) {
        if value.iter().any(|x| !x.is_finite() || x.abs() > 1e7) {
            self.fail(field, &format!("{value:?} must be finite and within ±1e7"));
        }
    }

    fn color(&mut self, field: &str, value: [f32; 3], max: f32) {
        if value.iter().any(|x| !(*x >= 0.0 && *x <= max)) {
            self.fail(
                field,
                &format!("{value:?}: each channel must be in [0, {max}]"),
            );
        }
    }

    fn direction(&mut self, field: &str, value: [f32; 3]) {
        self.finite3(field, value);
        if glam::Vec3::from(value).length() < 1e-6 {
            self.fail(field, "must not be the zero vector");
        }
    }
}
