// The base microfacet BRDF: Disney/Burley diffuse and GGX specular with height-correlated
// Smith visibility and Schlick Fresnel [Burley2012, Heitz2014].

struct Surface {
    position: vec3<f32>,
    // Shading normal (normal-mapped) and the geometry (vertex) normal.
    normal: vec3<f32>,
    vertex_normal: vec3<f32>,
    // Unit vector towards the camera.
    view: vec3<f32>,
    base_color: vec3<f32>,
    roughness: f32,
    specular: f32,
    metalness: f32,
    ao: f32,
};

fn f0_of(s: Surface) -> vec3<f32> {
    // Disney's specular parameter: 0.5 is 4% reflectance.
    return mix(vec3<f32>(0.08 * s.specular), s.base_color, s.metalness);
}

fn pow5(x: f32) -> f32 {
    let x2 = x * x;
    return x2 * x2 * x;
}

fn fresnel_schlick(f0: vec3<f32>, cos_theta: f32) -> vec3<f32> {
    return f0 + (1.0 - f0) * pow5(1.0 - saturate(cos_theta));
}

fn burley_diffuse(roughness: f32, n_dot_l: f32, n_dot_v: f32, l_dot_h: f32) -> f32 {
    let fd90 = 0.5 + 2.0 * roughness * l_dot_h * l_dot_h;
    let l = pow5(1.0 - n_dot_l);
    let v = pow5(1.0 - n_dot_v);
    return (1.0 + (fd90 - 1.0) * l) * (1.0 + (fd90 - 1.0) * v) / PI;
}

fn ggx_distribution(alpha: f32, n_dot_h: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Height-correlated Smith visibility, G / (4 N·L N·V).
fn smith_visibility(alpha: f32, n_dot_l: f32, n_dot_v: f32) -> f32 {
    let a2 = alpha * alpha;
    let gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    let gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-6);
}

// Diffuse and specular reflectance for light from `l`, without N·L.
struct Lobes {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
};

fn microfacet_lobes(s: Surface, l: vec3<f32>) -> Lobes {
    let h = normalize(l + s.view);
    let n_dot_l = saturate(dot(s.normal, l));
    let n_dot_v = max(dot(s.normal, s.view), 1e-4);
    let n_dot_h = saturate(dot(s.normal, h));
    let l_dot_h = saturate(dot(l, h));
    // Keep a floor on roughness so the sun does not become a sub-pixel spike.
    let alpha = max(s.roughness * s.roughness, 0.002);
    let f = fresnel_schlick(f0_of(s), l_dot_h);
    var lobes: Lobes;
    lobes.diffuse = s.base_color * (1.0 - s.metalness)
        * burley_diffuse(s.roughness, n_dot_l, n_dot_v, l_dot_h);
    lobes.specular = f * (ggx_distribution(alpha, n_dot_h) * smith_visibility(alpha, n_dot_l, n_dot_v));
    return lobes;
}

// Sky ambient: diffuse from the sky's irradiance in spherical harmonics, reflections from the
// sky texture's mips chosen by roughness with an analytic split-sum fit (Karis 2014, mobile
// approximation).
fn env_brdf_approx(f0: vec3<f32>, roughness: f32, n_dot_v: f32) -> vec3<f32> {
    let c0 = vec4<f32>(-1.0, -0.0275, -0.572, 0.022);
    let c1 = vec4<f32>(1.0, 0.0425, 1.04, -0.04);
    let r = roughness * c0 + c1;
    let a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    let ab = vec2<f32>(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
}

fn sky_radiance(d: vec3<f32>, mip: f32) -> vec3<f32> {
    return textureSampleLevel(sky_texture, sky_sampler, sky_uv(d), mip).rgb;
}

// Irradiance over π along `n` (the same basis order as sky.rs).
fn sky_irradiance(n: vec3<f32>) -> vec3<f32> {
    let c = frame.sky_sh;
    let e = c[0].rgb * 0.282095
        + c[1].rgb * (0.488603 * n.y) + c[2].rgb * (0.488603 * n.z) + c[3].rgb * (0.488603 * n.x)
        + c[4].rgb * (1.092548 * n.x * n.y) + c[5].rgb * (1.092548 * n.y * n.z)
        + c[6].rgb * (0.315392 * (3.0 * n.z * n.z - 1.0)) + c[7].rgb * (1.092548 * n.x * n.z)
        + c[8].rgb * (0.546274 * (n.x * n.x - n.y * n.y));
    return max(e, vec3<f32>(0.0));
}

fn ambient_diffuse(s: Surface) -> vec3<f32> {
    return s.base_color * (1.0 - s.metalness) * sky_irradiance(s.normal);
}

fn ambient_specular(s: Surface) -> vec3<f32> {
    let mips = frame.fog_extra.z;
    let r = reflect(-s.view, s.normal);
    let n_dot_v = max(dot(s.normal, s.view), 1e-4);
    return sky_radiance(r, s.roughness * (mips - 1.0)) * env_brdf_approx(f0_of(s), s.roughness, n_dot_v);
}
