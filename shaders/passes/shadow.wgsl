// Sun shadow map: depth only, from the sun's orthographic view.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<storage, read> objects: array<ObjectData>;

@vertex
fn vs_main(v: VertexIn) -> @builtin(position) vec4<f32> {
    return transform_vertex(v, frame.sun_view_proj).clip;
}
