// Deferred lighting: the sun (shadowed, micro-shadowed; moss wraps it) and sky ambient from the
// sky texture's mips, then mip fog; the sky itself where nothing was drawn. Writes the HDR
// linear frame with the camera exposure applied.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> materials: array<MaterialData>;
@group(0) @binding(2) var gbuffer_base: texture_2d<f32>;
@group(0) @binding(3) var gbuffer_normals: texture_2d<f32>;
@group(0) @binding(4) var gbuffer_surface: texture_2d<f32>;
@group(0) @binding(5) var gbuffer_depth: texture_depth_2d;
@group(0) @binding(6) var sky_texture: texture_2d<f32>;
@group(0) @binding(7) var sky_sampler: sampler;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
}

fn world_position_of(pixel: vec2<f32>, depth: f32) -> vec3<f32> {
    let ndc = vec2<f32>(pixel.x * frame.viewport.z * 2.0 - 1.0, 1.0 - pixel.y * frame.viewport.w * 2.0);
    let p = frame.inv_view_proj * vec4<f32>(ndc, depth, 1.0);
    return p.xyz / p.w;
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let pixel = vec2<i32>(position.xy);
    let depth = textureLoad(gbuffer_depth, pixel, 0);
    let exposure = frame.camera.w;
    if (depth >= 1.0) {
        let far_point = world_position_of(position.xy, 1.0);
        let d = normalize(far_point - frame.camera.xyz);
        return vec4<f32>(sky_radiance(d, 0.0) * exposure, 1.0);
    }
    let base_ao = textureLoad(gbuffer_base, pixel, 0);
    let normals = textureLoad(gbuffer_normals, pixel, 0);
    let surface = textureLoad(gbuffer_surface, pixel, 0);
    let m = materials[u32(surface.w * 255.0 + 0.5)];

    var s: Surface;
    s.position = world_position_of(position.xy, depth);
    s.normal = oct_decode(normals.xy);
    s.vertex_normal = oct_decode(normals.zw);
    s.view = normalize(frame.camera.xyz - s.position);
    s.base_color = base_ao.rgb;
    s.roughness = surface.x;
    s.specular = surface.y;
    s.metalness = surface.z;
    s.ao = apply_ao_fresnel(base_ao.a, s.vertex_normal, s.view, m.flags.x);

    let l = frame.sun_direction.xyz;
    let shadow = apply_micro_shadow(s.ao, s.normal, l, sun_shadow(s.position, s.vertex_normal));
    var direct: vec3<f32>;
    var occlusion = vec3<f32>(s.ao);
    if ((m.flags.x & FLAG_MOSS) != 0u) {
        direct = moss_direct(s, m, l, shadow);
        occlusion = moss_ao(s.ao, s.base_color, m);
    } else {
        let lobes = microfacet_lobes(s, l);
        direct = (lobes.diffuse + lobes.specular) * (saturate(dot(s.normal, l)) * shadow);
    }
    let ambient = (ambient_diffuse(s) + ambient_specular(s)) * occlusion;
    let lit = direct * frame.sun_radiance.rgb + ambient;
    return vec4<f32>(apply_fog(lit, s.position) * exposure, 1.0);
}
