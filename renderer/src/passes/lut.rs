//! The LUT pass: HDR linear frame in, display sRGB out, through a 3D texture holding a
//! `lut_tools::Lut`. Same-size LUTs are re-uploaded in place; a new size makes a new texture.

use lut_tools::Lut;

use crate::{Gpu, RenderError};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LutMode {
    /// Four texel loads with weights computed in the shader (matches the CPU apply).
    Tetrahedral,
    /// Hardware trilinear filtering.
    Trilinear,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    domain_min: [f32; 4],
    domain_max: [f32; 4],
    size: [f32; 4],
}

struct LutTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    size: u32,
}

pub struct LutPass {
    tetrahedral: wgpu::RenderPipeline,
    trilinear: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    params: wgpu::Buffer,
    lut: Option<LutTexture>,
    lut_format: wgpu::TextureFormat,
    /// The frame's HDR inputs and a bind group over each and the LUT, rebuilt only when the
    /// LUT texture is replaced (a new size) or the inputs change.
    inputs: Vec<wgpu::TextureView>,
    bound: Vec<wgpu::BindGroup>,
}

impl LutPass {
    /// A pass that renders into targets of `output_format`, with the LUT in Rgba32Float where the
    /// adapter can filter it and Rgba16Float otherwise.
    pub fn new(gpu: &Gpu, output_format: wgpu::TextureFormat) -> Self {
        let lut_format = if gpu.float32_filterable {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        };
        Self::with_lut_format(gpu, output_format, lut_format)
    }

    /// As [`LutPass::new`] with the LUT texture format chosen by the caller (Rgba32Float needs
    /// `Gpu::float32_filterable` for trilinear mode; Rgba16Float works everywhere).
    pub fn with_lut_format(
        gpu: &Gpu,
        output_format: wgpu::TextureFormat,
        lut_format: wgpu::TextureFormat,
    ) -> Self {
        let device = &gpu.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lut_pass.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::shaders::lut_pass().into()),
        });
        let texture_entry = |binding, view_dimension, filterable| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable },
                view_dimension,
                multisampled: false,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lut pass"),
            entries: &[
                texture_entry(0, wgpu::TextureViewDimension::D2, false),
                texture_entry(1, wgpu::TextureViewDimension::D3, true),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lut pass"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |tetrahedral: bool| {
            let constants = [("TETRAHEDRAL", if tetrahedral { 1.0 } else { 0.0 })];
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if tetrahedral {
                    "lut pass (tetrahedral)"
                } else {
                    "lut pass (trilinear)"
                }),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    targets: &[Some(wgpu::ColorTargetState {
                        format: output_format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("lut trilinear"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lut params"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            tetrahedral: pipeline(true),
            trilinear: pipeline(false),
            layout,
            sampler,
            params,
            lut: None,
            lut_format,
            inputs: Vec::new(),
            bound: Vec::new(),
        }
    }

    /// Uploads `lut`: in place when its size matches the current texture, else into a new one.
    pub fn set_lut(&mut self, gpu: &Gpu, lut: &Lut) -> Result<(), RenderError> {
        if lut.shaper.is_some() {
            return Err(RenderError::Unsupported(
                "the GPU LUT pass does not take LUTs with a 1D shaper yet".into(),
            ));
        }
        let cube = &lut.cube;
        let n = cube.size() as u32;
        let new_texture = self.lut.as_ref().is_none_or(|t| t.size != n);
        if new_texture {
            let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("lut"),
                size: wgpu::Extent3d {
                    width: n,
                    height: n,
                    depth_or_array_layers: n,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format: self.lut_format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            self.lut = Some(LutTexture {
                texture,
                view,
                size: n,
            });
        }
        let Some(target) = &self.lut else {
            return Err(RenderError::Gpu("no LUT texture".into()));
        };
        // Red fastest, then green, then blue: the 3D texture's x, y, z.
        let upload = |bytes: &[u8], texel: u32| {
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &target.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(n * texel),
                    rows_per_image: Some(n),
                },
                wgpu::Extent3d {
                    width: n,
                    height: n,
                    depth_or_array_layers: n,
                },
            )
        };
        match self.lut_format {
            wgpu::TextureFormat::Rgba32Float => {
                let texels: Vec<[f32; 4]> = cube
                    .data()
                    .iter()
                    .map(|v| [v[0], v[1], v[2], 1.0])
                    .collect();
                upload(bytemuck::cast_slice(&texels), 16);
            }
            _ => {
                let texels: Vec<[half::f16; 4]> = cube
                    .data()
                    .iter()
                    .map(|v| [v[0], v[1], v[2], 1.0].map(half::f16::from_f32))
                    .collect();
                upload(bytemuck::cast_slice(&texels), 8);
            }
        }
        let pad = |v: [f32; 3], w: f32| [v[0], v[1], v[2], w];
        let params = Params {
            domain_min: pad(cube.domain_min, 0.0),
            domain_max: pad(cube.domain_max, 0.0),
            size: [n as f32, 0.0, 0.0, 0.0],
        };
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        if new_texture {
            self.rebind(gpu);
        }
        Ok(())
    }

    /// The size of the LUT in use, if any.
    pub fn lut_size(&self) -> Option<u32> {
        self.lut.as_ref().map(|t| t.size)
    }

    /// Sets the HDR frames that [`LutPass::encode_bound`] reads, by index.
    pub fn set_inputs(&mut self, gpu: &Gpu, hdr: &[&wgpu::TextureView]) {
        self.inputs = hdr.iter().map(|v| (*v).clone()).collect();
        self.rebind(gpu);
    }

    fn rebind(&mut self, gpu: &Gpu) {
        self.bound = match &self.lut {
            Some(lut) => self
                .inputs
                .iter()
                .map(|input| self.bind_group(gpu, input, &lut.view))
                .collect(),
            None => Vec::new(),
        };
    }

    fn bind_group(
        &self,
        gpu: &Gpu,
        hdr: &wgpu::TextureView,
        lut: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lut pass"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(hdr),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(lut),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.params.as_entire_binding(),
                },
            ],
        })
    }

    /// Records the pass from input `input` of [`LutPass::set_inputs`] into `target`.
    pub fn encode_bound(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        input: usize,
        target: &wgpu::TextureView,
        mode: LutMode,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) -> Result<(), RenderError> {
        let bind_group = self
            .bound
            .get(input)
            .ok_or_else(|| RenderError::Gpu("the LUT pass has no LUT or no input yet".into()))?;
        self.record(encoder, bind_group, target, mode, timestamps);
        Ok(())
    }

    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        target: &wgpu::TextureView,
        mode: LutMode,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let attachments = [Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })];
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lut pass"),
            color_attachments: &attachments,
            timestamp_writes: timestamps,
            ..Default::default()
        });
        pass.set_pipeline(match mode {
            LutMode::Tetrahedral => &self.tetrahedral,
            LutMode::Trilinear => &self.trilinear,
        });
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Records the pass: `hdr` (linear, sampled by texel) into `target`, with a bind group made
    /// for this call (for one-off use; frames use [`LutPass::encode_bound`]).
    pub fn encode(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        hdr: &wgpu::TextureView,
        target: &wgpu::TextureView,
        mode: LutMode,
    ) -> Result<(), RenderError> {
        let lut = self
            .lut
            .as_ref()
            .ok_or_else(|| RenderError::Gpu("no LUT has been set".into()))?;
        let bind_group = self.bind_group(gpu, hdr, &lut.view);
        self.record(encoder, &bind_group, target, mode, None);
        Ok(())
    }

    /// Runs the pass on an RGBA f32 image and reads the result back (for tests and offline use).
    pub fn apply_image(
        &self,
        gpu: &Gpu,
        pixels: &[[f32; 4]],
        width: u32,
        height: u32,
        mode: LutMode,
    ) -> Result<Vec<[f32; 4]>, RenderError> {
        let device = &gpu.device;
        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage,
                view_formats: &[],
            })
        };
        let hdr = texture(
            "hdr",
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        );
        let out = texture(
            "lut output",
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &hdr,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(pixels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(width * 16),
                rows_per_image: Some(height),
            },
            extent,
        );
        let row = (width * 16).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lut readback"),
            size: u64::from(row * height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("lut apply"),
        });
        self.encode(
            gpu,
            &mut encoder,
            &hdr.create_view(&Default::default()),
            &out.create_view(&Default::default()),
            mode,
        )?;
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &out,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(height),
                },
            },
            extent,
        );
        gpu.queue.submit([encoder.finish()]);
        let slice = readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mapped = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut result = Vec::with_capacity((width * height) as usize);
        for y in 0..height as usize {
            let start = y * row as usize;
            let texels: &[[f32; 4]] =
                bytemuck::cast_slice(&mapped[start..start + width as usize * 16]);
            result.extend_from_slice(texels);
        }
        Ok(result)
    }
}
