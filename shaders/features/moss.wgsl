// Moss, "micro-fiber, not micro-facet": the talk's light wrap (`ApplyLightWrap`), a microfiber
// fuzz layer over the microfacet one, and AO saturation.

// The talk's code: the terminator broadens towards a tint without adding energy; as the colour
// goes to 0 it converges to N·L. Ignores the normal map where it wraps forward.
fn apply_light_wrap(light_wrap_color: vec3<f32>, normal: vec3<f32>, vertex_normal: vec3<f32>, l: vec3<f32>) -> vec3<f32> {
    let light_wrap_distance = 0.1;
    let wrap_light = light_wrap_distance * light_wrap_color;
    var n_dot_l = dot(normal, l);
    n_dot_l = mix(max(wrap_light.r, max(wrap_light.g, wrap_light.b)), 1.0, n_dot_l);
    let wrap_forward_n_dot_l = max(n_dot_l, dot(vertex_normal, l));
    let wrap_forward = mix(wrap_light, vec3<f32>(1.0), wrap_forward_n_dot_l);
    let wrap_recede = mix(-wrap_light, vec3<f32>(1.0), n_dot_l);
    return saturate(mix(wrap_recede, wrap_forward, light_wrap_color));
}

// Microfiber sheen: the "Charlie" distribution (Estevez & Kulla 2017) with Neubelt's visibility.
fn fuzz_brdf(s: Surface, l: vec3<f32>) -> f32 {
    let h = normalize(l + s.view);
    let n_dot_h = saturate(dot(s.normal, h));
    let n_dot_l = saturate(dot(s.normal, l));
    let n_dot_v = max(dot(s.normal, s.view), 1e-4);
    let alpha = max(s.roughness * s.roughness, 0.05);
    let inv_alpha = 1.0 / alpha;
    let sin2 = max(1.0 - n_dot_h * n_dot_h, 1e-6);
    let d = (2.0 + inv_alpha) * pow(sin2, inv_alpha * 0.5) / (2.0 * PI);
    let v = 1.0 / (4.0 * (n_dot_l + n_dot_v - n_dot_l * n_dot_v) + 1e-4);
    return d * v;
}

// Direct sunlight on a moss surface from its microfacet lobes, per unit of sun radiance,
// shadow included.
fn moss_direct(s: Surface, m: MaterialData, l: vec3<f32>, shadow: f32, lobes: Lobes) -> vec3<f32> {
    let wrap = apply_light_wrap(m.moss_wrap.rgb, s.normal, s.vertex_normal, l);
    let n_dot_l = saturate(dot(s.normal, l));
    let fuzz = m.moss_wrap.a;
    // The fiber layer on top takes its share of the light before the microfacet layer sees it.
    let fiber = m.moss_fuzz.rgb * (fuzz * fuzz_brdf(s, l) * n_dot_l);
    let under = (1.0 - fuzz * 0.5) * (lobes.diffuse * wrap + lobes.specular * n_dot_l);
    // The wrapped light reaches past the shadow terminator; the cast shadow still applies.
    return (under + fiber) * shadow;
}

// Ambient occlusion with colour brought back in the dark cavities (bounce and transmission
// inside the fibers pick up the base colour).
fn moss_ao(ao: f32, base_color: vec3<f32>, m: MaterialData) -> vec3<f32> {
    let tint = base_color / max(max(base_color.r, max(base_color.g, base_color.b)), 1e-4);
    return saturate(vec3<f32>(ao) + (1.0 - ao) * m.moss_fuzz.a * ao * tint);
}
