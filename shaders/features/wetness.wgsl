// The talk's unified wetness: one mask drives four regions (dry; darkened; shrink-wrapped;
// flat standing water above 98%). Porosity decides how much the base colour darkens; when it
// is absent the roughness stands in.

// How far inside `puddle` (world x, world z, radius) the point is, as wetness; 0 for an unused
// slot. 1.25 at the centre so the core is flat water; the height map breaks up the rim.
fn puddle_wetness(puddle: vec4<f32>, used: bool, world_position: vec3<f32>, height: f32) -> f32 {
    let r = distance(world_position.xz, puddle.xy) / puddle.z;
    let inside = 1.25 * (1.0 - r) + (0.5 - height) * 0.6;
    return select(0.0, saturate(inside * 1.6), used);
}

// The wetness of `world_position`: the material's base wetness, raised inside puddles, and
// pooling first where the height map is low. The four puddle slots are spelled out: a loop
// over them indexes the array dynamically, which a software rasteriser spills to memory, at a
// large share of the G-buffer pass on lavapipe.
fn wetness_mask(world_position: vec3<f32>, m: MaterialData, height: f32) -> f32 {
    let count = u32(m.wetness.y);
    let p = world_position;
    let a = max(puddle_wetness(m.puddles[0], count > 0u, p, height), puddle_wetness(m.puddles[1], count > 1u, p, height));
    let b = max(puddle_wetness(m.puddles[2], count > 2u, p, height), puddle_wetness(m.puddles[3], count > 3u, p, height));
    return max(m.wetness.x, max(a, b));
}

fn apply_wetness(s: MaterialSample, m: MaterialData, world_position: vec3<f32>, height: f32) -> MaterialSample {
    if ((m.flags.x & FLAG_WET) == 0u) {
        return s;
    }
    let wetness = wetness_mask(world_position, m, height);
    var porosity = m.surface.w;
    if (porosity < 0.0) {
        porosity = s.roughness;
    }
    var out = s;
    let base_color_sqr = s.base_color * s.base_color;
    out.base_color = mix(s.base_color, base_color_sqr, clamp_range(wetness, 0.0, 0.35) * porosity);
    out.roughness = mix(s.roughness, 0.1, clamp_range(wetness, 0.2, 1.0));
    out.specular = mix(s.specular, 0.25, clamp_range(wetness, 0.25, 0.5));
    out.ao = mix(s.ao, 1.0, clamp_range(wetness, 0.45, 0.95));
    // normalTS -> (0.5, 0.5) is a flat tangent-space normal: the detail normal fades out.
    out.normal_strength = mix(s.normal_strength, 0.0, clamp_range(wetness, 0.45, 0.95));
    out.vertex_normal = normalize(mix(s.vertex_normal, vec3<f32>(0.0, 1.0, 0.0), clamp_range(wetness, 0.98, 1.0)));
    return out;
}
