fn apply_ao_fresnel(ao: f32, vertex_normal: vec3<f32>, view: vec3<f32>, flags: u32) -> f32 {
    return ao;
}
