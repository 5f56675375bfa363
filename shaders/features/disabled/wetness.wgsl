fn apply_wetness(s: MaterialSample, m: MaterialData, world_position: vec3<f32>, height: f32) -> MaterialSample {
    return s;
}
