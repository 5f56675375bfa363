// Glass, drawn forward after the lighting pass. As in the talk, only the diffuse part of glass
// is transparent; the specular is that of any hard surface.
// - fs_window: alpha blend with premultiplied output. The pipeline blends
//   `src + dst * constant`, the constant being the tint times the transparency.
// - fs_refraction: thin-shell and solid objects refract the lit frame (a copy of it) by a
//   screen-space offset from Snell's law, with the medium's tint and Schlick Fresnel.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> objects: array<ObjectData>;
@group(0) @binding(2) var<storage, read> materials: array<MaterialData>;
@group(0) @binding(3) var sky_texture: texture_2d<f32>;
@group(0) @binding(4) var sky_sampler: sampler;
@group(0) @binding(5) var scene_color: texture_2d<f32>;
@group(0) @binding(6) var scene_sampler: sampler;

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return transform_vertex(v, frame.view_proj);
}

struct GlassShading {
    // Lit diffuse (opaque part) and everything specular, both unexposed.
    diffuse: vec3<f32>,
    specular: vec3<f32>,
};

// Takes the material's fields one by one: lavapipe loads every field of a struct read whole.
fn surface_of(in: VertexOut, front: bool, base: vec4<f32>, surface: vec4<f32>) -> Surface {
    var s: Surface;
    s.position = in.world_position;
    var n = normalize(in.world_normal);
    if (!front) {
        n = -n;
    }
    s.normal = n;
    s.vertex_normal = n;
    s.view = normalize(frame.camera.xyz - s.position);
    s.base_color = base.rgb;
    s.roughness = surface.x;
    s.specular = surface.y;
    s.metalness = surface.z;
    s.ao = base.a;
    return s;
}

fn shade_glass(s: Surface) -> GlassShading {
    let l = frame.sun_direction.xyz;
    let lobes = microfacet_lobes(s, l);
    let sun = frame.sun_radiance.rgb * (saturate(dot(s.normal, l)) * sun_shadow(s.position, s.vertex_normal));
    var out: GlassShading;
    out.diffuse = lobes.diffuse * sun + ambient_diffuse(s);
    out.specular = lobes.specular * sun + ambient_specular(s);
    return out;
}

@fragment
fn fs_window(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let material = objects[in.object].info.x;
    let s = surface_of(in, front, materials[material].base, materials[material].surface);
    let g = shade_glass(s);
    let opacity = 1.0 - materials[material].glass.y;
    let color = g.diffuse * opacity + g.specular;
    return vec4<f32>(apply_fog(color, s.position) * frame.camera.w, opacity);
}

fn screen_uv(world: vec3<f32>) -> vec2<f32> {
    let p = frame.view_proj * vec4<f32>(world, 1.0);
    let ndc = p.xy / p.w;
    return vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
}

@fragment
fn fs_refraction(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let info = objects[in.object].info;
    let material = info.x;
    let s = surface_of(in, front, materials[material].base, materials[material].surface);
    let glass = materials[material].glass;
    let ior = glass.x;
    let eta = 1.0 / ior;
    let incident = -s.view;
    let refracted = refract(incident, s.normal, eta);
    let cos_in = max(-dot(refracted, s.normal), 1e-3);
    var travel: f32;
    let tint = materials[material].glass_tint.rgb;
    var absorption = tint;
    if (materials[material].flags.y == GLASS_SOLID) {
        // Treat the object as a sphere of its bounding radius: the chord the refracted ray
        // crosses is 2·r·cos. The tint is the colour after one radius of the medium.
        let radius = bitcast<f32>(info.y);
        travel = 2.0 * radius * cos_in;
        absorption = pow(max(tint, vec3<f32>(1e-4)), vec3<f32>(travel / max(radius, 1e-4)));
    } else {
        // A thin shell offsets the ray by its thickness and sends it on unbent.
        travel = glass.z / cos_in;
    }
    // The offset d between the bent and the straight ray, as a screen-UV shift.
    let shift = screen_uv(s.position + refracted * travel) - screen_uv(s.position + incident * travel);
    let uv = in.clip.xy * frame.viewport.zw + shift;
    let behind = textureSampleLevel(scene_color, scene_sampler, uv, 0.0).rgb / frame.camera.w;

    let g = shade_glass(s);
    let f0 = (ior - 1.0) / (ior + 1.0);
    let fresnel = fresnel_schlick(vec3<f32>(f0 * f0), dot(s.normal, s.view));
    let transmitted = behind * absorption * (1.0 - fresnel);
    let color = mix(g.diffuse, transmitted, glass.y) + g.specular;
    return vec4<f32>(apply_fog(color, s.position) * frame.camera.w, 1.0);
}
