// The last pass of every frame: the HDR linear frame through the baked 3D LUT (tonemap + grade),
// as in the talk: encode with the sRGB curve extended past 1, map [domain_min, domain_max] to
// the LUT's texel centres, then look up. Output is display sRGB (the LUT's output).
//
// TETRAHEDRAL selects four nearest-texel loads blended with hand-computed weights (free of the
// GPU filter's fixed-point weights); otherwise hardware trilinear filtering samples the texture.

override TETRAHEDRAL: bool = true;
// A 1D shaper per channel between the encode and the cube (Resolve `.cube` shapers, `.csp`
// pre-LUTs, log2 domains), evaluated as lut-tools' CPU apply does. Off: no shaper code at all.
override SHAPER: bool = false;

struct Params {
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // x: lattice size N.
    size: vec4<f32>,
    // The shaper's domain minimum and node-index scale per channel.
    shaper_min: vec4<f32>,
    shaper_scale: vec4<f32>,
    // x: the last node's index; y: its steps (nodes - 1); z: steps per texture row; w: rows per
    // channel.
    shaper: vec4<f32>,
};

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var lut: texture_3d<f32>;
@group(0) @binding(2) var lut_sampler: sampler;
@group(0) @binding(3) var<uniform> params: Params;
// Step k of channel c at (k % z, c·w + k / z): x the node's value, y the step to the next.
@group(0) @binding(4) var shaper_steps: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle that covers the screen.
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
}

// IEC 61966-2-1 sRGB encode, extended past 1; negative values stay on the linear segment.
fn srgb_encode(x: vec3<f32>) -> vec3<f32> {
    let curve = 1.055 * pow(max(x, vec3<f32>(0.0031308)), vec3<f32>(1.0 / 2.4)) - 0.055;
    // NaN fails `>` and takes the linear side, which keeps it NaN for lattice_coordinate.
    return select(x * 12.92, curve, x > vec3<f32>(0.0031308));
}

// Clamp the node coordinate to the table (NaN to 0), then node value + fraction · step.
fn shape_channel(v: f32, channel: u32, min_value: f32, scale: f32) -> f32 {
    let idx = (v - min_value) * scale;
    let clamped = select(0.0, min(idx, params.shaper.x), idx > 0.0);
    let node = min(u32(clamped), u32(params.shaper.y) - 1u);
    let f = clamped - f32(node);
    let per_row = u32(params.shaper.z);
    let row = channel * u32(params.shaper.w) + node / per_row;
    let step = textureLoad(shaper_steps, vec2<u32>(node % per_row, row), 0);
    return step.x + f * step.y;
}

fn shape(u: vec3<f32>) -> vec3<f32> {
    let m = params.shaper_min;
    let k = params.shaper_scale;
    return vec3<f32>(
        shape_channel(u.x, 0u, m.x, k.x),
        shape_channel(u.y, 1u, m.y, k.y),
        shape_channel(u.z, 2u, m.z, k.z),
    );
}

// Fractional lattice coordinate in [0, N-1]; NaN and values below the domain go to 0 (as the
// CPU apply and OpenColorIO do), values above it to N-1.
fn lattice_coordinate(u: vec3<f32>) -> vec3<f32> {
    let last = params.size.x - 1.0;
    let t = (u - params.domain_min.xyz) / (params.domain_max.xyz - params.domain_min.xyz) * last;
    let positive = select(vec3<f32>(0.0), t, t > vec3<f32>(0.0));
    return min(positive, vec3<f32>(last));
}

fn fetch(p: vec3<i32>) -> vec3<f32> {
    return textureLoad(lut, p, 0).rgb;
}

fn tetrahedral(idx: vec3<f32>) -> vec3<f32> {
    let top = params.size.x - 2.0;
    let base = min(floor(idx), vec3<f32>(top));
    let f = idx - base;
    let b = vec3<i32>(base);
    let hi = max(max(f.x, f.y), f.z);
    let lo = min(min(f.x, f.y), f.z);
    let mid = max(min(f.x, f.y), min(max(f.x, f.y), f.z));
    // The axis with the largest fraction is stepped first, the median second.
    var first = vec3<i32>(0, 0, 1);
    if (f.x > f.y && f.x > f.z) {
        first = vec3<i32>(1, 0, 0);
    } else if (!(f.x > f.y) && f.y > f.z) {
        first = vec3<i32>(0, 1, 0);
    }
    var second = vec3<i32>(0, 0, 1);
    if ((f.x > f.y) != (f.x > f.z)) {
        second = vec3<i32>(1, 0, 0);
    } else if ((f.x > f.y) == (f.y > f.z)) {
        second = vec3<i32>(0, 1, 0);
    }
    let c0 = fetch(b);
    let c1 = fetch(b + first);
    let c2 = fetch(b + first + second);
    let c3 = fetch(b + vec3<i32>(1, 1, 1));
    return (1.0 - hi) * c0 + (hi - mid) * c1 + (mid - lo) * c2 + lo * c3;
}

fn trilinear(idx: vec3<f32>) -> vec3<f32> {
    // Texel centres: coordinate (i + 0.5) / N.
    let uvw = (idx + 0.5) / params.size.x;
    return textureSampleLevel(lut, lut_sampler, uvw, 0.0).rgb;
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let linear = textureLoad(hdr, vec2<i32>(position.xy), 0);
    var u = srgb_encode(linear.rgb);
    if (SHAPER) {
        u = shape(u);
    }
    let idx = lattice_coordinate(u);
    var rgb: vec3<f32>;
    if (TETRAHEDRAL) {
        rgb = tetrahedral(idx);
    } else {
        rgb = trilinear(idx);
    }
    return vec4<f32>(rgb, linear.a);
}
