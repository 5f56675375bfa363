// Deferred lighting: the sun (shadowed, micro-shadowed; moss wraps it) and sky ambient from the
// sky texture's mips, then mip fog; the sky itself where nothing was drawn. Writes the HDR
// linear frame with the camera exposure applied.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> materials: array<MaterialData>;
@group(0) @binding(2) var gbuffer: texture_2d<u32>;
@group(0) @binding(3) var gbuffer_depth: texture_depth_2d;
@group(0) @binding(4) var sky_texture: texture_2d<f32>;
@group(0) @binding(5) var sky_sampler: sampler;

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
    // Unpacked as gbuffer.wgsl packs it.
    let packed = textureLoad(gbuffer, pixel, 0);
    let base_ao = unpack4x8unorm(packed.x);
    let surface = unpack4x8unorm(packed.w);
    let m = materials[packed.w >> 24u];

    // Sky pixels and fog share one lookup along the view ray: mip 0 for the sky, the fog's mip
    // by distance for surfaces. (A software rasteriser runs both sides of a branch, so the sky
    // is not a separate early-out.)
    let is_sky = depth >= 1.0;
    let position_ws = world_position_of(position.xy, depth);
    let to_point = position_ws - frame.camera.xyz;
    let distance = length(to_point);
    let direction = to_point / distance;
    let along_view = sky_radiance(direction, select(fog_mip(distance), 0.0, is_sky));

    var s: Surface;
    s.position = position_ws;
    s.normal = oct_decode(unpack2x16snorm(packed.y));
    s.vertex_normal = oct_decode(unpack2x16snorm(packed.z));
    s.view = -direction;
    s.base_color = base_ao.rgb * base_ao.rgb;
    s.roughness = surface.x;
    s.specular = surface.y;
    s.metalness = surface.z;
    s.ao = apply_ao_fresnel(base_ao.a, s.vertex_normal, s.view, m.flags.x);

    let l = frame.sun_direction.xyz;
    let shadow = apply_micro_shadow(s.ao, s.normal, l, sun_shadow(s.position, s.vertex_normal));
    // One microfacet evaluation; moss reshapes it.
    let lobes = microfacet_lobes(s, l);
    var direct = (lobes.diffuse + lobes.specular) * (saturate(dot(s.normal, l)) * shadow);
    var occlusion = vec3<f32>(s.ao);
    if ((m.flags.x & FLAG_MOSS) != 0u) {
        direct = moss_direct(s, m, l, shadow, lobes);
        occlusion = moss_ao(s.ao, s.base_color, m);
    }
    let ambient = (ambient_diffuse(s) + ambient_specular(s)) * occlusion;
    let lit = direct * frame.sun_radiance.rgb + ambient;
    let fogged = mix(lit, along_view, fog_amount(frame.camera.xyz, direction, distance));
    return vec4<f32>(select(fogged, along_view, is_sky) * frame.camera.w, 1.0);
}
