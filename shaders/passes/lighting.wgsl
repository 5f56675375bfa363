// Deferred lighting: the sun (shadowed, micro-shadowed; moss wraps it) and sky ambient from the
// sky texture's mips, then mip fog (fs_main, where a surface was drawn); the sky itself where
// nothing was (fs_sky). The depth test picks the pixels of each; fs_unclassified does both
// where it cannot. Writes the HDR linear frame with the camera exposure applied.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> materials: array<MaterialData>;
@group(0) @binding(2) var gbuffer: texture_2d<u32>;
// The depth buffer read as a plain float texture: GLSL has no texel fetch from depth textures.
@group(0) @binding(3) var gbuffer_depth: texture_2d<f32>;
@group(0) @binding(4) var sky_texture: texture_2d<f32>;
@group(0) @binding(5) var sky_sampler: sampler;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    // At depth 1: in front of every surface, level with the sky (the G-buffer's clear value).
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 1.0, 1.0);
}

fn world_position_of(pixel: vec2<f32>, depth: f32) -> vec3<f32> {
    let ndc = vec2<f32>(pixel.x * frame.viewport.z * 2.0 - 1.0, 1.0 - pixel.y * frame.viewport.w * 2.0);
    let p = frame.inv_view_proj * vec4<f32>(ndc, depth, 1.0);
    return p.xyz / p.w;
}

// A surface pixel: lit, then fogged.
fn shade_surface(position: vec4<f32>, depth: f32) -> vec3<f32> {
    let pixel = vec2<i32>(position.xy);
    // Unpacked as gbuffer.wgsl packs it.
    let packed = textureLoad(gbuffer, pixel, 0);
    let base_ao = unpack4x8unorm(packed.x);
    let surface = unpack4x8unorm(packed.w);
    // One field, not the whole material: lavapipe loads every field of a struct read whole,
    // per pixel, and that was a third of this pass at 960×540 (on a Zen 3).
    let material = packed.w >> 24u;
    let flags = materials[material].flags.x;

    // The fog colour: the sky texture along the view ray, at the fog's mip for this distance.
    let position_ws = world_position_of(position.xy, depth);
    let to_point = position_ws - frame.camera.xyz;
    let distance = length(to_point);
    let direction = to_point / distance;
    let along_view = sky_radiance(direction, fog_mip(distance));

    var s: Surface;
    s.position = position_ws;
    s.normal = oct_decode(unpack2x16snorm(packed.y));
    s.vertex_normal = oct_decode(unpack2x16snorm(packed.z));
    s.view = -direction;
    s.base_color = base_ao.rgb * base_ao.rgb;
    s.roughness = surface.x;
    s.specular = surface.y;
    s.metalness = surface.z;
    s.ao = apply_ao_fresnel(base_ao.a, s.vertex_normal, s.view, flags);

    let l = frame.sun_direction.xyz;
    let shadow = apply_micro_shadow(s.ao, s.normal, l, sun_shadow(s.position, s.vertex_normal));
    // One microfacet evaluation; moss reshapes it.
    let lobes = microfacet_lobes(s, l);
    var direct = (lobes.diffuse + lobes.specular) * (saturate(dot(s.normal, l)) * shadow);
    var occlusion = vec3<f32>(s.ao);
    if ((flags & FLAG_MOSS) != 0u) {
        let m = materials[material];
        direct = moss_direct(s, m, l, shadow, lobes);
        occlusion = moss_ao(s.ao, s.base_color, m);
    }
    let ambient = (ambient_diffuse(s) + ambient_specular(s)) * occlusion;
    let lit = direct * frame.sun_radiance.rgb + ambient;
    let fogged = mix(lit, along_view, fog_amount(frame.camera.xyz, direction, distance));
    return fogged * frame.camera.w;
}

// A pixel where nothing was drawn: the sky texture along the view ray.
fn shade_sky(position: vec4<f32>) -> vec3<f32> {
    let to_far = world_position_of(position.xy, 1.0) - frame.camera.xyz;
    return sky_radiance(to_far / length(to_far), 0.0) * frame.camera.w;
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let depth = textureLoad(gbuffer_depth, vec2<i32>(position.xy), 0).x;
    return vec4<f32>(shade_surface(position, depth), 1.0);
}

@fragment
fn fs_sky(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(shade_sky(position), 1.0);
}

// Both in one draw, where the depth test cannot sort the pixels (GL).
@fragment
fn fs_unclassified(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let depth = textureLoad(gbuffer_depth, vec2<i32>(position.xy), 0).x;
    return vec4<f32>(select(shade_surface(position, depth), shade_sky(position), depth >= 1.0), 1.0);
}
