// The talk's mip fog: the fog colour comes from the sky texture at the view direction, from a
// blurrier mip the closer the surface (the 1×1 mip is the average of the whole sky), and the
// density from exponential height fog integrated along the view ray.

// (1 - e^-x) / x without cancellation near 0.
fn one_minus_exp_over_x(x: f32) -> f32 {
    if (abs(x) < 1e-3) {
        return 1.0 - x * (0.5 - x / 6.0);
    }
    return (1.0 - exp(-x)) / x;
}

fn fog_amount(camera: vec3<f32>, direction: vec3<f32>, distance: f32) -> f32 {
    let density = frame.fog.z;
    let falloff = frame.fog.w;
    let base_height = frame.fog_extra.x;
    let start = frame.fog_extra.y;
    let length = max(distance - start, 0.0);
    let origin_height = camera.y + direction.y * min(start, distance) - base_height;
    // ∫ density·e^(-falloff·(h0 + t·dy)) dt over [0, length].
    let rise = falloff * direction.y * length;
    let optical_depth = density * exp(-falloff * origin_height) * length * one_minus_exp_over_x(rise);
    return 1.0 - exp(-max(optical_depth, 0.0));
}

// The mip of the sky texture the fog colour comes from at `distance`: the talk's
// `(1 - saturate((depth - near) / (far - near))) * numMipLevels`.
fn fog_mip(distance: f32) -> f32 {
    let near = frame.fog.x;
    let far = frame.fog.y;
    let mips = frame.fog_extra.z - 1.0;
    return (1.0 - saturate((distance - near) / (far - near))) * mips;
}

// Fog over a surface at `world_position` (the glass passes; the lighting pass shares the fog
// colour's texture lookup with the sky's).
fn apply_fog(color: vec3<f32>, world_position: vec3<f32>) -> vec3<f32> {
    let camera = frame.camera.xyz;
    let to_surface = world_position - camera;
    let distance = length(to_surface);
    let direction = to_surface / max(distance, 1e-6);
    let fog_color = textureSampleLevel(sky_texture, sky_sampler, sky_uv(direction), fog_mip(distance)).rgb;
    return mix(color, fog_color, fog_amount(camera, direction, distance));
}
