//! The G-buffer pass: opaque objects into one packed colour target and depth (packing in
//! `shaders/passes/gbuffer.wgsl`).

use super::*;
use crate::gpu_scene::{DrawKind, GpuScene};

pub struct GBufferPass {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
}

impl GBufferPass {
    pub fn new(gpu: &Gpu, scene: &GpuScene, features: FeatureSet) -> Self {
        let module = shader(gpu, Program::GBuffer, features);
        let layout0 = layout(
            gpu,
            "gbuffer",
            &[uniform_entry(0), storage_entry(1), storage_entry(2)],
        );
        let pipeline_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("gbuffer"),
                bind_group_layouts: &[Some(&layout0)],
                immediate_size: 0,
            });
        let targets = [Some(wgpu::ColorTargetState {
            format: GBUFFER_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let pipeline = gpu
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("gbuffer"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout())],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                primitive: wgpu::PrimitiveState {
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            });
        let bind_group = bind_group(
            gpu,
            "gbuffer",
            &layout0,
            &[
                scene.frame.as_entire_binding(),
                scene.objects.as_entire_binding(),
                scene.materials.as_entire_binding(),
            ],
        );
        Self {
            pipeline,
            bind_group,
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
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        scene.draw(&mut pass, |d| d.kind == DrawKind::Opaque, |_, _| {});
    }
}
