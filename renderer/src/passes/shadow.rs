//! The sun's shadow map: opaque objects, depth only, from the sun.

use super::*;
use crate::gpu_scene::GpuScene;

pub struct ShadowPass {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    pub map: wgpu::TextureView,
    /// Group 1 of the lighting and glass programs.
    pub lookup: wgpu::BindGroup,
    pub lookup_layout: wgpu::BindGroupLayout,
}

impl ShadowPass {
    pub fn new(gpu: &Gpu, scene: &GpuScene, resolution: u32) -> Self {
        let module = shader(gpu, Program::Shadow, FeatureSet::default());
        let layout0 = layout(gpu, "shadow", &[uniform_entry(0), storage_entry(1)]);
        let pipeline = pipeline(
            gpu,
            PipelineSpec {
                label: "shadow",
                layouts: &[&layout0],
                module: &module,
                meshes: true,
                // No culling: planes and open meshes cast from both sides.
                cull: None,
                fragment: None,
                depth: Some(depth_test(
                    true,
                    wgpu::DepthBiasState {
                        constant: 2,
                        slope_scale: 1.5,
                        clamp: 0.0,
                    },
                )),
            },
        );
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d {
                width: resolution,
                height: resolution,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let map = texture.create_view(&Default::default());
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow compare"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let lookup_layout = shadow_lookup_layout(gpu);
        let lookup = bind_group(
            gpu,
            "shadow lookup",
            &lookup_layout,
            &[
                wgpu::BindingResource::TextureView(&map),
                wgpu::BindingResource::Sampler(&sampler),
            ],
        );
        let bind_group = bind_group(
            gpu,
            "shadow",
            &layout0,
            &[
                scene.frame.as_entire_binding(),
                scene.objects.as_entire_binding(),
            ],
        );
        Self {
            pipeline,
            bind_group,
            map,
            lookup,
            lookup_layout,
        }
    }

    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: depth_attachment(&self.map, wgpu::LoadOp::Clear(1.0)),
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        scene.draw(&mut pass, |d| d.casts_shadow, |_, _| {});
    }
}
