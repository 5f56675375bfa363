// The G-buffer: every opaque object's material inputs after the detail maps and wetness, packed
// into one Rgba32Uint target (one store here, one load in lighting; a software rasteriser pays
// per target and per load) plus Depth32Float:
//   x: unorm8 ×4: sqrt(base colour) rgb (gamma 2 keeps the darks), ambient occlusion
//   y: snorm16 ×2: shading normal, octahedral
//   z: snorm16 ×2: vertex (geometry) normal, octahedral
//   w: unorm8 ×4: roughness, specular, metalness, material index (255: nothing drawn, the sky)

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> objects: array<ObjectData>;

// The draw's material: a uniform at a per-draw offset, read once per draw rather than gathered
// per fragment by object index (which a software rasteriser pays for in every pixel).
struct DrawMaterial {
    material: MaterialData,
    // x: the material index.
    index: vec4<u32>,
    // x: the material's ambient occlusion (also material.base.a, which lavapipe reads slowly
    // here: see gpu_scene.rs).
    occlusion: vec4<f32>,
};
@group(1) @binding(0) var<uniform> draw: DrawMaterial;

// A material's inputs at one point, before packing.
struct MaterialSample {
    base_color: vec3<f32>,
    roughness: f32,
    specular: f32,
    metalness: f32,
    ao: f32,
    vertex_normal: vec3<f32>,
    // How strongly the detail normal map bends the vertex normal.
    normal_strength: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return transform_vertex(v, frame.view_proj);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<u32> {
    let index = draw.index.x;
    let m = draw.material;
    var vertex_normal = normalize(in.world_normal);
    if (!front) {
        vertex_normal = -vertex_normal;
    }
    let detail = sample_detail(in.world_position, m);
    var s: MaterialSample;
    s.base_color = m.base.rgb;
    s.roughness = m.surface.x;
    s.specular = m.surface.y;
    s.metalness = m.surface.z;
    s.ao = draw.occlusion.x * detail.ao;
    s.vertex_normal = vertex_normal;
    s.normal_strength = m.detail.y;
    s = apply_wetness(s, m, in.world_position, detail.height);
    // Surface-gradient bump mapping: remove the gradient's normal component, tilt against it.
    let g = detail.gradient - s.vertex_normal * dot(detail.gradient, s.vertex_normal);
    let normal = normalize(s.vertex_normal - s.normal_strength * g);
    return vec4<u32>(
        pack4x8unorm(vec4<f32>(sqrt(saturate(s.base_color)), s.ao)),
        pack2x16snorm(oct_encode(normal)),
        pack2x16snorm(oct_encode(s.vertex_normal)),
        pack4x8unorm(vec4<f32>(s.roughness, s.specular, s.metalness, f32(index) / 255.0)),
    );
}
