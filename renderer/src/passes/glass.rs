//! Glass, forward after lighting: the refraction pass (thin-shell and solid objects sample a
//! copy of the lit frame) and the transparent pass (alpha-blended windows).

use super::*;
use crate::gpu_scene::{DrawKind, GpuScene};

pub struct GlassPass {
    refraction: Option<wgpu::RenderPipeline>,
    window: Option<wgpu::RenderPipeline>,
    layout: wgpu::BindGroupLayout,
    bind_group: Option<wgpu::BindGroup>,
    scene_sampler: wgpu::Sampler,
}

impl GlassPass {
    pub fn new(
        gpu: &Gpu,
        features: FeatureSet,
        shadow_layout: Option<&wgpu::BindGroupLayout>,
    ) -> Self {
        let module = shader(gpu, Program::Glass, features);
        let layout0 = layout(
            gpu,
            "glass",
            &[
                uniform_entry(0),
                storage_entry(1),
                storage_entry(2),
                texture_entry(3, FLOAT),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
                texture_entry(5, FLOAT),
                sampler_entry(6, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let mut layouts = vec![&layout0];
        layouts.extend(shadow_layout);
        let pipeline = |entry: &str, blend: Option<wgpu::BlendState>, depth_write: bool| {
            pipeline(
                gpu,
                PipelineSpec {
                    label: entry,
                    layouts: &layouts,
                    module: &module,
                    meshes: true,
                    cull: Some(wgpu::Face::Back),
                    fragment: Some((
                        entry,
                        wgpu::ColorTargetState {
                            blend,
                            ..target(HDR_FORMAT)
                        },
                    )),
                    depth: Some(depth_test(depth_write, Default::default())),
                },
            )
        };
        // Premultiplied: src + dst × (tint × transparency), the constant set per window.
        let window_blend = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::Constant,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent::OVER,
        };
        let refraction = features
            .contains(crate::Feature::GlassRefraction)
            .then(|| pipeline("fs_refraction", None, true));
        let window = features
            .contains(crate::Feature::GlassWindow)
            .then(|| pipeline("fs_window", Some(window_blend), false));
        let scene_sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("refracted scene"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            refraction,
            window,
            layout: layout0,
            bind_group: None,
            scene_sampler,
        }
    }

    /// Binds the copy of the lit frame that refraction samples (again after a resize).
    pub fn bind(&mut self, gpu: &Gpu, scene: &GpuScene, scene_copy: &wgpu::TextureView) {
        use wgpu::BindingResource::{Sampler, TextureView};
        self.bind_group = Some(bind_group(
            gpu,
            "glass",
            &self.layout,
            &[
                scene.frame.as_entire_binding(),
                scene.objects.as_entire_binding(),
                scene.materials.as_entire_binding(),
                TextureView(&scene.sky_view),
                Sampler(&scene.sky_sampler),
                TextureView(scene_copy),
                Sampler(&self.scene_sampler),
            ],
        ));
    }

    /// One of the two glass passes into `hdr`, depth-tested against the opaque scene.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        kind: DrawKind,
        hdr: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        shadow: Option<&wgpu::BindGroup>,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let pipeline = match kind {
            DrawKind::Refractive => self.refraction.as_ref(),
            DrawKind::Window => self.window.as_ref(),
            DrawKind::Opaque => None,
        };
        let Some(pipeline) = pipeline else { return };
        let attachments = [color_attachment(hdr, wgpu::LoadOp::Load)];
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(if kind == DrawKind::Window {
                "transparent"
            } else {
                "refraction"
            }),
            color_attachments: &attachments,
            depth_stencil_attachment: depth_attachment(depth, wgpu::LoadOp::Load),
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        if let Some(shadow) = shadow {
            pass.set_bind_group(1, shadow, &[]);
        }
        scene.draw(
            &mut pass,
            |d| d.kind == kind,
            |pass, d| {
                if kind == DrawKind::Window {
                    let [r, g, b] = d.window_tint.map(f64::from);
                    pass.set_blend_constant(wgpu::Color { r, g, b, a: 1.0 });
                }
            },
        );
    }
}
