struct DetailSample {
    gradient: vec3<f32>,
    height: f32,
    ao: f32,
};

fn sample_detail(world_position: vec3<f32>, m: MaterialData) -> DetailSample {
    return DetailSample(vec3<f32>(0.0), 0.5, 1.0);
}
