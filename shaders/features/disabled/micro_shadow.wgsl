fn apply_micro_shadow(ao: f32, n: vec3<f32>, l: vec3<f32>, shadow: f32) -> f32 {
    return shadow;
}
