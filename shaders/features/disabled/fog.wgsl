fn apply_fog(color: vec3<f32>, world_position: vec3<f32>) -> vec3<f32> {
    return color;
}
