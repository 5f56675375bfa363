fn fog_mip(distance: f32) -> f32 {
    return 0.0;
}

fn fog_amount(camera: vec3<f32>, direction: vec3<f32>, distance: f32) -> f32 {
    return 0.0;
}

fn apply_fog(color: vec3<f32>, world_position: vec3<f32>) -> vec3<f32> {
    return color;
}
