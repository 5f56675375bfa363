// The talk's micro-shadow term (`ApplyMicroShadow`): AO stands for a visibility cone of
// half-angle θ₂; light from outside it is shadowed, as a soft gradient at the terminator.
fn apply_micro_shadow(ao: f32, n: vec3<f32>, l: vec3<f32>, shadow: f32) -> f32 {
    let aperture = 2.0 * ao * ao;
    let micro_shadow = saturate(abs(dot(l, n)) + aperture - 1.0);
    return shadow * micro_shadow;
}
