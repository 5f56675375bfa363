// Sun shadow map: a depth render from the sun, looked up once with 2×2 hardware PCF (a
// software rasteriser pays for every extra tap; four taps cost a fifth of the lighting pass).
// The lookup point is pushed along the geometry normal by the bias (in shadow-map texels) to
// keep acne off surfaces lit at grazing angles. Its bindings are group 1, present only when the
// scene has shadows.

@group(1) @binding(0) var shadow_map: texture_depth_2d;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;

fn sun_shadow(world_position: vec3<f32>, vertex_normal: vec3<f32>) -> f32 {
    let texel = frame.sun_direction.w;
    let offset = vertex_normal * (frame.sun_radiance.w * texel);
    let p = frame.sun_view_proj * vec4<f32>(world_position + offset, 1.0);
    let ndc = p.xyz / p.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z > 1.0) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z);
}
