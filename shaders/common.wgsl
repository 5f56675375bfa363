// Shared by every scene program: the per-frame, per-object and per-material data (laid out as
// the Rust side writes them, 16-byte aligned) and small helpers.

const PI: f32 = 3.14159265358979;

struct Frame {
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    sun_view_proj: mat4x4<f32>,
    // xyz: camera position; w: exposure multiplier (2^stops).
    camera: vec4<f32>,
    // xyz: unit vector towards the sun; w: shadow-map texel size in world units.
    sun_direction: vec4<f32>,
    // rgb: sun colour times intensity; w: shadow bias in texels.
    sun_radiance: vec4<f32>,
    // near, far, density, height_falloff.
    fog: vec4<f32>,
    // base_height, start, mip count of the sky texture, unused.
    fog_extra: vec4<f32>,
    // width, height, 1/width, 1/height.
    viewport: vec4<f32>,
    // The sky's irradiance over π, order-2 spherical harmonics (rgb).
    sky_sh: array<vec4<f32>, 9>,
};

struct ObjectData {
    model: mat4x4<f32>,
    // Inverse transpose of the model matrix, for normals.
    normal_model: mat4x4<f32>,
    // x: material index; y: bounding radius in world units (bit-cast f32).
    info: vec4<u32>,
};

const FLAG_BAKED: u32 = 1u;
const FLAG_DETAIL: u32 = 2u;
const FLAG_MOSS: u32 = 4u;
const FLAG_WET: u32 = 8u;
const FLAG_GLASS: u32 = 16u;

const GLASS_WINDOW: u32 = 0u;
const GLASS_THIN_SHELL: u32 = 1u;
const GLASS_SOLID: u32 = 2u;

struct MaterialData {
    // rgb: linear base colour; a: ambient occlusion.
    base: vec4<f32>,
    // roughness, specular, metalness, porosity (negative: use roughness, as the talk says).
    surface: vec4<f32>,
    // scale, normal strength, height amplitude, AO strength.
    detail: vec4<f32>,
    // rgb: light-wrap colour; a: fuzz amount.
    moss_wrap: vec4<f32>,
    // rgb: fuzz colour; a: AO saturation.
    moss_fuzz: vec4<f32>,
    // x: base wetness; y: puddle count.
    wetness: vec4<f32>,
    // Puddles: world x, world z, radius.
    puddles: array<vec4<f32>, 4>,
    // ior, transparency, thickness, unused.
    glass: vec4<f32>,
    // rgb: medium tint.
    glass_tint: vec4<f32>,
    // x: FLAG_* bits; y: GLASS_* kind.
    flags: vec4<u32>,
};

// The talk's wetness helper: where `x` sits between `minimum` and `maximum`, clamped to [0, 1].
fn clamp_range(x: f32, minimum: f32, maximum: f32) -> f32 {
    return saturate((x - minimum) / (maximum - minimum));
}

fn luminance(c: vec3<f32>) -> f32 {
    return dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
}

// Octahedral unit-vector encoding into [-1, 1]^2 (Cigolle et al. 2014).
fn oct_encode(n: vec3<f32>) -> vec2<f32> {
    let p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if (n.z >= 0.0) {
        return p;
    }
    return (1.0 - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
}

fn oct_decode(e: vec2<f32>) -> vec3<f32> {
    var n = vec3<f32>(e, 1.0 - abs(e.x) - abs(e.y));
    let t = saturate(-n.z);
    n.x = n.x + select(t, -t, n.x >= 0.0);
    n.y = n.y + select(t, -t, n.y >= 0.0);
    return normalize(n);
}

// Direction to sky-texture UV: the octahedral map (cheap to evaluate, unlike atan2/acos, and
// without a pole).
fn sky_uv(d: vec3<f32>) -> vec2<f32> {
    return oct_encode(d.xzy) * vec2<f32>(0.5, -0.5) + 0.5;
}
