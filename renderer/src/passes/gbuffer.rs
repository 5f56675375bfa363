//! The G-buffer pass: opaque objects into one packed colour target and depth (packing in
//! `shaders/passes/gbuffer.wgsl`).

use super::*;
use crate::gpu_scene::{DrawKind, GpuScene, DRAW_MATERIAL_SIZE};

pub struct GBufferPass {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    /// The draw's material, at [`GpuScene::draw_material_offset`].
    draw_group: wgpu::BindGroup,
}

impl GBufferPass {
    pub fn new(gpu: &Gpu, scene: &GpuScene, features: FeatureSet) -> Self {
        let module = shader(gpu, Program::GBuffer, features);
        let layout0 = layout(gpu, "gbuffer", &[uniform_entry(0), storage_entry(1)]);
        let layout1 = layout(
            gpu,
            "gbuffer draw",
            &[dynamic_uniform_entry(0, DRAW_MATERIAL_SIZE)],
        );
        let pipeline = pipeline(
            gpu,
            PipelineSpec {
                label: "gbuffer",
                layouts: &[&layout0, &layout1],
                module: &module,
                meshes: true,
                cull: Some(wgpu::Face::Back),
                fragment: Some(("fs_main", target(GBUFFER_FORMAT))),
                depth: Some(depth_test(true, Default::default())),
            },
        );
        let draw_group = bind_group(
            gpu,
            "gbuffer draw",
            &layout1,
            &[wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &scene.draw_materials,
                offset: 0,
                size: wgpu::BufferSize::new(DRAW_MATERIAL_SIZE),
            })],
        );
        let bind_group = bind_group(
            gpu,
            "gbuffer",
            &layout0,
            &[
                scene.frame.as_entire_binding(),
                scene.objects.as_entire_binding(),
            ],
        );
        Self {
            pipeline,
            bind_group,
            draw_group,
        }
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        gbuffer: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        // Material index 255 in the top byte of w: nothing drawn (the sky).
        let clear = wgpu::Color {
            r: 0.0,
            g: 0.0,
            b: 0.0,
            a: f64::from(255u32 << 24),
        };
        let attachments = [color_attachment(gbuffer, wgpu::LoadOp::Clear(clear))];
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("gbuffer"),
            color_attachments: &attachments,
            depth_stencil_attachment: depth_attachment(depth, wgpu::LoadOp::Clear(1.0)),
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        scene.draw(
            &mut pass,
            |d| d.kind == DrawKind::Opaque,
            |pass, d| {
                pass.set_bind_group(1, &self.draw_group, &[GpuScene::draw_material_offset(d)]);
            },
        );
    }
}
