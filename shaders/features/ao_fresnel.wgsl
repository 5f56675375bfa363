// The talk's AO Fresnel (`aoFadeTerm`): baked cracks would be hidden by the geometry at glancing
// angles, so AO fades to 1 there. Geometry normal, not the normal map's; baked surfaces only.
fn apply_ao_fresnel(ao: f32, vertex_normal: vec3<f32>, view: vec3<f32>, flags: u32) -> f32 {
    if ((flags & FLAG_BAKED) == 0u) {
        return ao;
    }
    let ao_fade_term = saturate(dot(vertex_normal, view));
    return mix(1.0, ao, ao_fade_term);
}
