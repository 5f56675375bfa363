//! Deferred lighting: a full-screen pass from the G-buffer into the HDR target, drawn twice
//! against the G-buffer's depth (read-only): once where a surface was drawn, once where the
//! sky shows. The depth test sorts the pixels, so neither shader runs the other's code (a
//! software rasteriser runs both sides of a branch, and the sky is a third of `default`).
//! Where a depth attachment cannot be read-only while sampled (GL), one draw does both.

use super::*;
use crate::gpu_scene::GpuScene;

/// The lighting draws: by depth class, or one for every pixel.
enum Draws {
    Classified {
        surfaces: wgpu::RenderPipeline,
        sky: wgpu::RenderPipeline,
    },
    Unclassified(wgpu::RenderPipeline),
}

pub struct LightingPass {
    draws: Draws,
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
                texture_entry(3, wgpu::TextureSampleType::Float { filterable: false }),
                texture_entry(4, FLOAT),
                sampler_entry(5, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let mut layouts = vec![&layout0];
        layouts.extend(shadow_layout);
        // The full-screen triangle sits at depth 1, the G-buffer's clear value: it is in front
        // of every surface drawn and level with the sky.
        let draw = |label, entry, compare: Option<wgpu::CompareFunction>| {
            pipeline(
                gpu,
                PipelineSpec {
                    label,
                    layouts: &layouts,
                    module: &module,
                    meshes: false,
                    cull: None,
                    fragment: Some((entry, target(HDR_FORMAT))),
                    depth: compare.map(|c| wgpu::DepthStencilState {
                        depth_compare: Some(c),
                        ..depth_test(false, Default::default())
                    }),
                },
            )
        };
        use wgpu::CompareFunction::{Greater, LessEqual};
        let draws = if gpu.read_only_depth {
            Draws::Classified {
                surfaces: draw("lighting", "fs_main", Some(Greater)),
                sky: draw("lighting sky", "fs_sky", Some(LessEqual)),
            }
        } else {
            Draws::Unclassified(draw("lighting", "fs_unclassified", None))
        };
        Self {
            draws,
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
        depth: &wgpu::TextureView,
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
            // Read-only, so the shaders may also read it as a texture.
            depth_stencil_attachment: match self.draws {
                Draws::Classified { .. } => Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: None,
                    stencil_ops: None,
                }),
                Draws::Unclassified(_) => None,
            },
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        if let Some(shadow) = shadow {
            pass.set_bind_group(1, shadow, &[]);
        }
        let mut draw = |pipeline: &wgpu::RenderPipeline| {
            pass.set_pipeline(pipeline);
            pass.draw(0..3, 0..1);
        };
        match &self.draws {
            Draws::Classified { surfaces, sky } => {
                draw(surfaces);
                draw(sky);
            }
            Draws::Unclassified(all) => draw(all),
        }
    }
}
