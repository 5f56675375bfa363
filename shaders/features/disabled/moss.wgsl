fn moss_direct(s: Surface, m: MaterialData, l: vec3<f32>, shadow: f32, lobes: Lobes) -> vec3<f32> {
    return (lobes.diffuse + lobes.specular) * (saturate(dot(s.normal, l)) * shadow);
}

fn moss_ao(ao: f32, base_color: vec3<f32>, m: MaterialData) -> vec3<f32> {
    return vec3<f32>(ao);
}
