// Procedural detail maps: height, its gradient (the normal map) and cavity AO from two octaves
// of 3D value noise with analytic derivatives, evaluated at the world position.

struct DetailSample {
    // World-space gradient of the height field (perturbs the normal).
    gradient: vec3<f32>,
    // Height in [0, 1]; 0.5 where there is no detail.
    height: f32,
    // Cavity AO from the height map.
    ao: f32,
};

fn hash3(p: vec3<i32>) -> f32 {
    // PCG-style integer hash (Jarzynski & Olano 2020) to [0, 1).
    var v = bitcast<vec3<u32>>(p) * 1664525u + 1013904223u;
    v.x = v.x + v.y * v.z;
    v.y = v.y + v.z * v.x;
    v.z = v.z + v.x * v.y;
    v = v ^ (v >> vec3<u32>(16u));
    v.x = v.x + v.y * v.z;
    return f32(v.x >> 8u) * (1.0 / 16777216.0);
}

// Value noise in [0, 1] and its gradient (xyz) as vec4(gradient, value).
fn value_noise(p: vec3<f32>) -> vec4<f32> {
    let cell = floor(p);
    let f = p - cell;
    let c = vec3<i32>(cell);
    let u = f * f * (3.0 - 2.0 * f);
    let du = 6.0 * f * (1.0 - f);
    let a = hash3(c);
    let b = hash3(c + vec3<i32>(1, 0, 0));
    let cc = hash3(c + vec3<i32>(0, 1, 0));
    let d = hash3(c + vec3<i32>(1, 1, 0));
    let e = hash3(c + vec3<i32>(0, 0, 1));
    let g = hash3(c + vec3<i32>(1, 0, 1));
    let h = hash3(c + vec3<i32>(0, 1, 1));
    let k = hash3(c + vec3<i32>(1, 1, 1));
    let k1 = b - a;
    let k2 = cc - a;
    let k3 = e - a;
    let k4 = a - b - cc + d;
    let k5 = a - cc - e + h;
    let k6 = a - b - e + g;
    let k7 = -a + b + cc - d + e - g - h + k;
    let value = a + k1 * u.x + k2 * u.y + k3 * u.z + k4 * u.x * u.y + k5 * u.y * u.z
        + k6 * u.z * u.x + k7 * u.x * u.y * u.z;
    let gradient = du * vec3<f32>(
        k1 + k4 * u.y + k6 * u.z + k7 * u.y * u.z,
        k2 + k5 * u.z + k4 * u.x + k7 * u.z * u.x,
        k3 + k6 * u.x + k5 * u.y + k7 * u.x * u.y,
    );
    return vec4<f32>(gradient, value);
}

fn sample_detail(world_position: vec3<f32>, m: MaterialData) -> DetailSample {
    var out: DetailSample;
    out.gradient = vec3<f32>(0.0);
    out.height = 0.5;
    out.ao = 1.0;
    if ((m.flags.x & FLAG_DETAIL) == 0u) {
        return out;
    }
    let scale = m.detail.x;
    let p = world_position * scale;
    let n1 = value_noise(p);
    let n2 = value_noise(p * 2.7 + vec3<f32>(17.0, 5.0, 11.0));
    let height = (n1.w * 0.7 + n2.w * 0.3);
    // d(height)/d(world): the chain rule through the frequency scale.
    out.gradient = (n1.xyz * 0.7 + n2.xyz * (0.3 * 2.7)) * scale * m.detail.z;
    out.height = mix(0.5, height, m.detail.z);
    let cavity = saturate(1.0 - height);
    out.ao = 1.0 - m.detail.w * cavity * cavity;
    return out;
}
