//! Deferred lighting: a full-screen pass from the G-buffer into the HDR target.

use super::*;
use crate::gpu_scene::GpuScene;

pub struct LightingPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    bind_group: Option<wgpu::BindGroup>,
}

impl LightingPass {
    pub fn new(
        gpu: &Gpu,
        features: FeatureSet,
        shadow_layout: Option<&wgpu::BindGroupLayout>,
    ) -> Self {
        let module = shader(gpu, Program::Lighting, features);
        let layout0 = layout(
            gpu,
            "lighting",
            &[
                uniform_entry(0),
                storage_entry(1),
                texture_entry(2, wgpu::TextureSampleType::Uint),
                texture_entry(3, wgpu::TextureSampleType::Depth),
                texture_entry(4, FLOAT),
                sampler_entry(5, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let mut layouts = vec![&layout0];
        layouts.extend(shadow_layout);
        let pipeline = pipeline(
            gpu,
            PipelineSpec {
                label: "lighting",
                layouts: &layouts,
                module: &module,
                meshes: false,
                cull: None,
                fragment: Some(("fs_main", target(HDR_FORMAT))),
                depth: None,
            },
        );
        Self {
            pipeline,
            layout: layout0,
            bind_group: None,
        }
    }

    /// Binds the G-buffer (again after a resize).
    pub fn bind(
        &mut self,
        gpu: &Gpu,
        scene: &GpuScene,
        gbuffer: &wgpu::TextureView,
        depth: &wgpu::TextureView,
    ) {
        use wgpu::BindingResource::{Sampler, TextureView};
        self.bind_group = Some(bind_group(
            gpu,
            "lighting",
            &self.layout,
            &[
                scene.frame.as_entire_binding(),
                scene.materials.as_entire_binding(),
                TextureView(gbuffer),
                TextureView(depth),
                TextureView(&scene.sky_view),
                Sampler(&scene.sky_sampler),
            ],
        ));
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        hdr: &wgpu::TextureView,
        shadow: Option<&wgpu::BindGroup>,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let attachments = [color_attachment(
            hdr,
            wgpu::LoadOp::Clear(wgpu::Color::BLACK),
        )];
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lighting"),
            color_attachments: &attachments,
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        if let Some(shadow) = shadow {
            pass.set_bind_group(1, shadow, &[]);
        }
        pass.draw(0..3, 0..1);
    }
}
