// No shadow map in this scene: the sun reaches everything.
fn sun_shadow(world_position: vec3<f32>, vertex_normal: vec3<f32>) -> f32 {
    return 1.0;
}
