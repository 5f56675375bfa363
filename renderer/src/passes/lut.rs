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
    shaper_min: [f32; 4],
    shaper_scale: [f32; 4],
    /// Last node index, steps, steps per texture row, rows per channel.
    shaper: [f32; 4],
}

/// Shaper steps per row of the shaper texture (a 2^17-node shaper takes 32 rows a channel).
const SHAPER_ROW: usize = 4096;

/// Steps per row and rows per channel of the shaper texture for `steps` steps.
fn shaper_rows(steps: usize) -> (usize, usize) {
    let per_row = steps.min(SHAPER_ROW);
    (per_row, steps.div_ceil(per_row))
}

struct LutTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    size: u32,
}

/// The 1D shaper's (value, step) pairs, Rg32Float, each channel's in its own rows.
struct ShaperTexture {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    extent: wgpu::Extent3d,
}

/// A pipeline per mode, tetrahedral first.
type Pipelines = [wgpu::RenderPipeline; 2];

pub struct LutPass {
    plain: Pipelines,
    /// With the shader's shaper stage; built when the first LUT with a shaper arrives.
    shaped: Option<Pipelines>,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    output_format: wgpu::TextureFormat,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    params: wgpu::Buffer,
    lut: Option<LutTexture>,
    lut_format: wgpu::TextureFormat,
    /// The shaper in use, if the LUT has one; a 1×1 stand-in is bound otherwise.
    shaper: ShaperTexture,
    has_shaper: bool,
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
                texture_entry(4, wgpu::TextureViewDimension::D2, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lut pass"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let plain = [true, false].map(|tetrahedral| {
            make_pipeline(
                gpu,
                &module,
                &pipeline_layout,
                output_format,
                tetrahedral,
                false,
            )
        });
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
            plain,
            shaped: None,
            shaper: shaper_texture(gpu, 1, 1),
            has_shaper: false,
            module,
            pipeline_layout,
            output_format,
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
        let rebind_shaper = self.set_shaper(gpu, lut.shaper.as_ref());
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
        let (shaper_min, shaper_scale, shaper) = match &lut.shaper {
            Some(s) => {
                let steps = s.size() - 1;
                let (per_row, rows) = shaper_rows(steps);
                (
                    pad(s.domain_min, 0.0),
                    pad(s.node_scale(), 0.0),
                    [steps as f32, steps as f32, per_row as f32, rows as f32],
                )
            }
            None => ([0.0; 4], [0.0; 4], [1.0, 1.0, 1.0, 1.0]),
        };
        let params = Params {
            domain_min: pad(cube.domain_min, 0.0),
            domain_max: pad(cube.domain_max, 0.0),
            size: [n as f32, 0.0, 0.0, 0.0],
            shaper_min,
            shaper_scale,
            shaper,
        };
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        if new_texture || rebind_shaper {
            self.rebind(gpu);
        }
        Ok(())
    }

    /// Uploads `shaper`'s (value, step) pairs, as lut-tools' CPU apply evaluates them, into a
    /// texture of their size (in place when it matches), and builds the shaped pipelines the
    /// first time. Returns whether the bind groups need the texture anew.
    fn set_shaper(&mut self, gpu: &Gpu, shaper: Option<&lut_tools::lut::Shaper>) -> bool {
        let Some(shaper) = shaper else {
            self.has_shaper = false;
            return false;
        };
        self.has_shaper = true;
        if self.shaped.is_none() {
            self.shaped = Some([true, false].map(|tetrahedral| {
                make_pipeline(
                    gpu,
                    &self.module,
                    &self.pipeline_layout,
                    self.output_format,
                    tetrahedral,
                    true,
                )
            }));
        }
        let (per_row, rows) = shaper_rows(shaper.size() - 1);
        let width = per_row as u32;
        let height = (3 * rows) as u32;
        let replace = self.shaper.extent.width != width || self.shaper.extent.height != height;
        if replace {
            self.shaper = shaper_texture(gpu, width, height);
        }
        let mut texels = vec![[0.0f32; 2]; per_row * 3 * rows];
        for c in 0..3 {
            for (k, step) in shaper.steps(c).enumerate() {
                texels[(c * rows + k / per_row) * per_row + k % per_row] = step;
            }
        }
        gpu.queue.write_texture(
            self.shaper.texture.as_image_copy(),
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(width * 8),
                rows_per_image: Some(height),
            },
            self.shaper.extent,
        );
        replace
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
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::TextureView(&self.shaper.view),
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
        let pipelines = match &self.shaped {
            Some(shaped) if self.has_shaper => shaped,
            _ => &self.plain,
        };
        pass.set_pipeline(match mode {
            LutMode::Tetrahedral => &pipelines[0],
            LutMode::Trilinear => &pipelines[1],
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

fn make_pipeline(
    gpu: &Gpu,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    output_format: wgpu::TextureFormat,
    tetrahedral: bool,
    shaper: bool,
) -> wgpu::RenderPipeline {
    let flag = |on: bool| if on { 1.0 } else { 0.0 };
    let constants = [("TETRAHEDRAL", flag(tetrahedral)), ("SHAPER", flag(shaper))];
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(match (tetrahedral, shaper) {
                (true, false) => "lut pass (tetrahedral)",
                (false, false) => "lut pass (trilinear)",
                (true, true) => "lut pass (shaper, tetrahedral)",
                (false, true) => "lut pass (shaper, trilinear)",
            }),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module,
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
}

fn shaper_texture(gpu: &Gpu, width: u32, height: u32) -> ShaperTexture {
    let extent = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    };
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("lut shaper"),
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rg32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    ShaperTexture {
        view: texture.create_view(&Default::default()),
        texture,
        extent,
    }
}
