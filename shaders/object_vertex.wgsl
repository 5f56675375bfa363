// The vertex stage of every pass that draws scene objects: object to world to clip.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @builtin(instance_index) object: u32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
    @location(2) @interpolate(flat) object: u32,
};

fn transform_vertex(v: VertexIn, view_proj: mat4x4<f32>) -> VertexOut {
    let o = objects[v.object];
    let world = o.model * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = view_proj * world;
    out.world_position = world.xyz;
    out.world_normal = (o.normal_model * vec4<f32>(v.normal, 0.0)).xyz;
    out.object = v.object;
    return out;
}
