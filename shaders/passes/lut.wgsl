// The last pass of every frame: the HDR linear frame through the baked 3D LUT (tonemap + grade),
// as in the talk: encode with the sRGB curve extended past 1, map [domain_min, domain_max] to
// the LUT's texel centres, then look up. Output is display sRGB (the LUT's output).
//
// TETRAHEDRAL selects four nearest-texel loads blended with hand-computed weights (free of the
// GPU filter's fixed-point weights); otherwise hardware trilinear filtering samples the texture.

override TETRAHEDRAL: bool = true;

struct Params {
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // x: lattice size N.
    size: vec4<f32>,
};

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var lut: texture_3d<f32>;
@group(0) @binding(2) var lut_sampler: sampler;
@group(0) @binding(3) var<uniform> params: Params;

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
    let idx = lattice_coordinate(srgb_encode(linear.rgb));
    var rgb: vec3<f32>;
    if (TETRAHEDRAL) {
        rgb = tetrahedral(idx);
    } else {
        rgb = trilinear(idx);
    }
    return vec4<f32>(rgb, linear.a);
}
