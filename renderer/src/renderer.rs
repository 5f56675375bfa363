//! A frame, end to end: the passes the scene needs, recorded into one command buffer, with
//! per-pass GPU timing and readbacks of the final, HDR and material-index images.

use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::{Mat4, Vec3};
use lut_tools::Lut;

use crate::features::{Feature, FeatureSet, Pass};
use crate::gpu_scene::{camera_view_proj, sun_view_proj, DrawKind, FrameUniforms, GpuScene};
use crate::passes::gbuffer::GBufferPass;
use crate::passes::glass::GlassPass;
use crate::passes::lighting::LightingPass;
use crate::passes::lut::{LutMode, LutPass};
use crate::passes::lut_cpu::{CpuLutPass, Grading};
use crate::passes::shadow::ShadowPass;
use crate::passes::{DEPTH_FORMAT, FINAL_FORMAT, GBUFFER_FORMAT, HDR_FORMAT};
use crate::scene::{Camera, Scene};
use crate::{Gpu, RenderError};

#[derive(Debug, Clone, Copy)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    pub lut_mode: LutMode,
    /// Features to leave out even though the scene uses them (for comparisons and tests).
    pub disabled: FeatureSet,
    /// Where frames are graded (the LUT pass): see [`Grading`].
    pub grading: Grading,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 960,
            height: 540,
            lut_mode: LutMode::Tetrahedral,
            disabled: FeatureSet::default(),
            grading: Grading::Auto,
        }
    }
}

/// Largest frame side accepted.
pub const MAX_SIZE: u32 = 8192;
/// How often [`Renderer::render_interleaved`] looks for a LUT while a scene pass runs, where
/// the CPU grades.
pub const MID_PASS_POLL: Duration = Duration::from_millis(2);

#[derive(Debug, Clone, serde::Serialize)]
pub struct PassTime {
    pub name: &'static str,
    pub ms: f64,
}

struct Targets {
    gbuffer: wgpu::Texture,
    gbuffer_view: wgpu::TextureView,
    depth: wgpu::TextureView,
    /// Two HDR frames: the scene passes draw into one while the other holds the last complete
    /// frame, which a LUT-only frame can re-grade in the meantime.
    hdr: [wgpu::Texture; 2],
    hdr_views: [wgpu::TextureView; 2],
    /// What refraction samples: the lit frame copied before the glass is drawn.
    scene_copy: wgpu::Texture,
    scene_copy_view: wgpu::TextureView,
    final_: wgpu::Texture,
    final_view: wgpu::TextureView,
}

impl Targets {
    fn new(gpu: &Gpu, width: u32, height: u32, refraction: bool) -> Self {
        let texture = |label, format, usage, (w, h): (u32, u32)| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        use wgpu::TextureUsages as U;
        let size = (width, height);
        let attachment = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC;
        let gbuffer = texture("gbuffer", GBUFFER_FORMAT, attachment, size);
        // COPY_DST: a capture is written straight into an HDR target.
        let hdr_usage = attachment | U::COPY_DST;
        let depth = texture(
            "depth",
            DEPTH_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            size,
        );
        let hdr = [0, 1].map(|_| texture("hdr", HDR_FORMAT, hdr_usage, size));
        let copy_size = if refraction { size } else { (1, 1) };
        let scene_copy = texture(
            "scene copy",
            HDR_FORMAT,
            U::COPY_DST | U::TEXTURE_BINDING,
            copy_size,
        );
        let final_ = texture(
            "final",
            FINAL_FORMAT,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
            size,
        );
        Self {
            gbuffer_view: gbuffer.create_view(&Default::default()),
            gbuffer,
            depth: depth.create_view(&Default::default()),
            hdr_views: [0, 1].map(|i| hdr[i].create_view(&Default::default())),
            hdr,
            scene_copy_view: scene_copy.create_view(&Default::default()),
            scene_copy,
            final_view: final_.create_view(&Default::default()),
            final_,
        }
    }
}

/// GPU timestamps around each pass, where the adapter has them.
struct Timer {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    period_ns: f64,
    count: u32,
}

impl Timer {
    fn new(gpu: &Gpu, passes: usize) -> Option<Self> {
        if !gpu.timestamps {
            return None;
        }
        let count = 2 * passes as u32;
        let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let size = u64::from(count) * 8;
        let buffer = |label, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        Some(Self {
            set,
            resolve: buffer(
                "timestamps",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "timestamps readback",
                wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            ),
            period_ns: f64::from(gpu.queue.get_timestamp_period()),
            count,
        })
    }

    fn writes(&self, pass: usize) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(2 * pass as u32),
            end_of_pass_write_index: Some(2 * pass as u32 + 1),
        })
    }
}

pub struct Renderer {
    gpu: Gpu,
    scene: GpuScene,
    features: FeatureSet,
    passes: Vec<Pass>,
    width: u32,
    height: u32,
    targets: Targets,
    shadow: Option<ShadowPass>,
    shadow_settings: Option<(u32, f32, f32)>,
    gbuffer: GBufferPass,
    lighting: LightingPass,
    glass: Option<GlassPass>,
    /// The WGSL LUT pass; none where the CPU grades.
    lut: Option<LutPass>,
    lut_mode: LutMode,
    camera: Camera,
    sun: (Vec3, Vec3),
    fog: [f32; 4],
    fog_extra: [f32; 4],
    casters: (Vec3, Vec3),
    timer: Option<Timer>,
    /// Which of the two HDR targets holds the last complete frame.
    front: usize,
    /// Scene frames completed: names the HDR frame in `front`.
    scene_frames: u64,
    /// Grades every frame, in place of the LUT pass, where the CPU does it faster than the
    /// adapter.
    cpu_lut: Option<CpuLutPass>,
    /// The latest final frame is `cpu_lut`'s, not the GPU target's.
    final_on_cpu: bool,
}

impl Renderer {
    pub fn new(gpu: Gpu, scene: &Scene, options: RenderOptions) -> Result<Self, RenderError> {
        check_size(options.width, options.height)?;
        let scene_data = GpuScene::new(&gpu, scene)?;
        let mut features = FeatureSet::of_scene(scene);
        for f in options.disabled.iter() {
            features = features.without(f);
        }
        // Glass features come from the objects actually present.
        if !scene_data.has(DrawKind::Window) {
            features = features.without(Feature::GlassWindow);
        }
        if !scene_data.has(DrawKind::Refractive) {
            features = features.without(Feature::GlassRefraction);
        }
        let passes = Pass::plan(features);
        let refraction = features.contains(Feature::GlassRefraction);
        let targets = Targets::new(&gpu, options.width, options.height, refraction);

        // Shader and pipeline errors (say, an edited shader from $KILN_SHADER_DIR, or a shader
        // a backend cannot translate, which is an internal error) come back as errors rather
        // than wgpu's default panic.
        let internal = gpu.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shadow_settings = scene
            .sun
            .shadow
            .as_ref()
            .map(|s| (s.resolution, s.bias, s.distance));
        let shadow = match shadow_settings {
            Some((resolution, ..)) if features.contains(Feature::Shadows) => {
                Some(ShadowPass::new(&gpu, &scene_data, resolution))
            }
            _ => None,
        };
        let shadow_layout = shadow.as_ref().map(|s| &s.lookup_layout);
        let gbuffer = GBufferPass::new(&gpu, &scene_data, features);
        let mut lighting = LightingPass::new(&gpu, features, shadow_layout);
        lighting.bind(&gpu, &scene_data, &targets.gbuffer_view, &targets.depth);
        let glass = (features.contains(Feature::GlassWindow) || refraction).then(|| {
            let mut glass = GlassPass::new(&gpu, features, shadow_layout);
            glass.bind(&gpu, &scene_data, &targets.scene_copy_view);
            glass
        });
        let grades_on_cpu = options.grading.on_cpu(gpu.info.device_type);
        let lut = (!grades_on_cpu).then(|| {
            let mut lut = LutPass::new(&gpu, FINAL_FORMAT);
            lut.set_inputs(&gpu, &[&targets.hdr_views[0], &targets.hdr_views[1]]);
            lut
        });
        let validation = pollster::block_on(validation.pop());
        if let Some(e) = validation.or(pollster::block_on(internal.pop())) {
            return Err(RenderError::Gpu(format!(
                "building the frame's pipelines: {e}"
            )));
        }

        let casters = scene_data.draws.iter().filter(|d| d.casts_shadow).fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), d| (a.min(d.bounds.0), b.max(d.bounds.1)),
        );
        let (fog, fog_extra) = match (&scene.fog, features.contains(Feature::Fog)) {
            (Some(f), true) => (
                [f.near, f.far, f.density, f.height_falloff],
                [f.base_height, f.start, scene_data.sky_mip_count as f32, 0.0],
            ),
            _ => (
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, scene_data.sky_mip_count as f32, 0.0],
            ),
        };
        let sun = (
            Vec3::from(scene.sun.direction).normalize(),
            Vec3::from(scene.sun.color) * scene.sun.intensity,
        );
        let cpu_lut = grades_on_cpu.then(CpuLutPass::new);
        // The LUT pass is always last; graded on the CPU, it is timed there.
        let timer = Timer::new(&gpu, passes.len() - usize::from(cpu_lut.is_some()));
        Ok(Self {
            gpu,
            scene: scene_data,
            features,
            passes,
            width: options.width,
            height: options.height,
            targets,
            shadow,
            shadow_settings,
            gbuffer,
            lighting,
            glass,
            lut,
            lut_mode: options.lut_mode,
            camera: scene.camera,
            sun,
            fog,
            fog_extra,
            casters,
            timer,
            front: 0,
            scene_frames: 0,
            cpu_lut,
            final_on_cpu: false,
        })
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    pub fn features(&self) -> FeatureSet {
        self.features
    }

    pub fn passes(&self) -> &[Pass] {
        &self.passes
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    pub fn camera(&self) -> Camera {
        self.camera
    }

    /// Moves the camera; the next frame uses it.
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
    }

    pub fn set_lut_mode(&mut self, mode: LutMode) {
        self.lut_mode = mode;
        if let Some(cpu) = &mut self.cpu_lut {
            cpu.set_mode(mode);
        }
    }

    /// Swaps in a new LUT between frames (same size: in place; new size: new texture and bind
    /// group). Where the CPU grades, the GPU never sees it.
    pub fn set_lut(&mut self, lut: &Lut) -> Result<(), RenderError> {
        if let Some(cpu) = &mut self.cpu_lut {
            cpu.set_lut(lut);
        }
        if let Some(pass) = &mut self.lut {
            pass.set_lut(&self.gpu, lut)?;
        }
        Ok(())
    }

    /// Whether frames are graded on the CPU (then [`Renderer::read_final`] returns its frame).
    pub fn grades_on_cpu(&self) -> bool {
        self.cpu_lut.is_some()
    }

    /// The passes recorded for the GPU: all but the LUT pass where the CPU grades.
    fn gpu_passes(&self) -> usize {
        self.passes.len() - usize::from(self.cpu_lut.is_some())
    }

    /// A new scene frame is complete in `back`.
    fn flip(&mut self, back: usize) {
        self.front = back;
        self.scene_frames += 1;
        self.final_on_cpu = false;
    }

    pub fn timestamps(&self) -> bool {
        self.timer.is_some()
    }

    /// Shows `pixels` as the HDR frame in place of a rendered one: a capture from the user's
    /// own engine, linear scene-referred RGB, `width × height`, top row first. The LUT pass
    /// then grades it ([`Renderer::render_lut_only`]), as it grades a scene frame. Values are
    /// held as half floats, as the HDR target holds a scene frame; a value that is not finite
    /// becomes 0, and one past half's range its largest finite value.
    pub fn show_capture(&mut self, pixels: &[[f32; 3]]) -> Result<(), RenderError> {
        let (w, h) = (self.width, self.height);
        if pixels.len() != w as usize * h as usize {
            return Err(RenderError::Unsupported(format!(
                "a capture of {} pixels for a {w}×{h} frame",
                pixels.len()
            )));
        }
        let half = |v: f32| {
            let v = if v.is_nan() { 0.0 } else { v };
            half::f16::from_f32(v.clamp(-65504.0, 65504.0))
        };
        let texels: Vec<[half::f16; 4]> = pixels
            .iter()
            .map(|p| [half(p[0]), half(p[1]), half(p[2]), half::f16::ONE])
            .collect();
        let back = 1 - self.front;
        self.gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.targets.hdr[back],
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 8),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.flip(back);
        Ok(())
    }

    fn write_uniforms(&self) {
        let aspect = self.width as f32 / self.height as f32;
        let view_proj = camera_view_proj(&self.camera, aspect);
        let (sun_view_proj, texel, bias) = match self.shadow_settings {
            Some((resolution, bias, distance)) => {
                let (m, texel) = sun_view_proj(
                    &self.camera,
                    aspect,
                    self.sun.0,
                    distance,
                    resolution,
                    self.casters,
                );
                (m, texel, bias)
            }
            None => (Mat4::IDENTITY, 0.0, 0.0),
        };
        let uniforms = FrameUniforms {
            view_proj: view_proj.to_cols_array_2d(),
            inv_view_proj: view_proj.inverse().to_cols_array_2d(),
            sun_view_proj: sun_view_proj.to_cols_array_2d(),
            camera: {
                let p = self.camera.position;
                [p[0], p[1], p[2], self.camera.exposure.exp2()]
            },
            sun_direction: self.sun.0.extend(texel).into(),
            sun_radiance: self.sun.1.extend(bias).into(),
            fog: self.fog,
            fog_extra: self.fog_extra,
            viewport: [
                self.width as f32,
                self.height as f32,
                1.0 / self.width as f32,
                1.0 / self.height as f32,
            ],
            sky_sh: self.scene.sky_sh,
        };
        self.gpu
            .queue
            .write_buffer(&self.scene.frame, 0, bytemuck::bytes_of(&uniforms));
    }

    /// Records one pass.
    /// Records pass `index`; the scene passes draw into HDR target `hdr`, the LUT pass reads it.
    fn encode_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        index: usize,
        timestamps: bool,
        hdr: usize,
    ) -> Result<(), RenderError> {
        let t = self
            .timer
            .as_ref()
            .filter(|_| timestamps)
            .and_then(|t| t.writes(index));
        let shadow = self.shadow.as_ref().map(|s| &s.lookup);
        let targets = &self.targets;
        match self.passes[index] {
            Pass::Shadow => {
                if let Some(s) = &self.shadow {
                    s.encode(encoder, &self.scene, t);
                }
            }
            Pass::GBuffer => self.gbuffer.encode(
                encoder,
                &self.scene,
                &targets.gbuffer_view,
                &targets.depth,
                t,
            ),
            Pass::Lighting => {
                self.lighting
                    .encode(encoder, &targets.hdr_views[hdr], &targets.depth, shadow, t)
            }
            Pass::Refraction => {
                encoder.copy_texture_to_texture(
                    targets.hdr[hdr].as_image_copy(),
                    targets.scene_copy.as_image_copy(),
                    wgpu::Extent3d {
                        width: self.width,
                        height: self.height,
                        depth_or_array_layers: 1,
                    },
                );
                if let Some(g) = &self.glass {
                    g.encode(
                        encoder,
                        &self.scene,
                        DrawKind::Refractive,
                        &targets.hdr_views[hdr],
                        &targets.depth,
                        shadow,
                        t,
                    );
                }
            }
            Pass::Transparent => {
                if let Some(g) = &self.glass {
                    g.encode(
                        encoder,
                        &self.scene,
                        DrawKind::Window,
                        &targets.hdr_views[hdr],
                        &targets.depth,
                        shadow,
                        t,
                    );
                }
            }
            Pass::Lut => match &self.lut {
                Some(pass) => {
                    pass.encode_bound(encoder, hdr, &targets.final_view, self.lut_mode, t)?
                }
                None => {
                    return Err(RenderError::Gpu(
                        "the LUT pass runs on the CPU here, not the GPU".into(),
                    ))
                }
            },
        }
        Ok(())
    }

    fn wait(&self) -> Result<(), RenderError> {
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        match self.gpu.take_error() {
            Some(e) => Err(RenderError::Gpu(e)),
            None => Ok(()),
        }
    }

    /// Renders a frame and waits for it.
    pub fn render(&mut self) -> Result<(), RenderError> {
        self.write_uniforms();
        let back = 1 - self.front;
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        for i in 0..self.gpu_passes() {
            self.encode_pass(&mut encoder, i, false, back)?;
        }
        self.gpu.queue.submit([encoder.finish()]);
        self.wait()?;
        self.flip(back);
        // The new frame's LUT pass, where the CPU grades.
        if self.cpu_lut.is_some() {
            self.grade_on_cpu()?;
        }
        Ok(())
    }

    /// Renders a frame with each scene pass submitted on its own. After each, `between` may
    /// swap in a LUT and call [`Renderer::render_lut_only`], which re-grades the last complete
    /// frame while this one is unfinished; so a LUT waits at most one pass, not one frame. Then
    /// the LUT pass finishes the new frame with the LUT in use by then. `between` gets the
    /// number of scene passes still to run: after the last (0), the frame's own LUT pass is
    /// next, and a LUT set then is shown as soon as a LUT-only frame would show it.
    ///
    /// Where [`Renderer::grades_on_cpu`], a LUT-only frame needs nothing from the GPU, so
    /// `between` is also called every [`MID_PASS_POLL`] while a scene pass runs, with that
    /// pass counted as still to run: a LUT then waits for none of the passes (on lavapipe the
    /// G-buffer pass alone can take 60 ms).
    pub fn render_interleaved(
        &mut self,
        mut between: impl FnMut(&mut Self, usize),
    ) -> Result<(), RenderError> {
        self.write_uniforms();
        let back = 1 - self.front;
        let lut = self.passes.len() - 1;
        for i in 0..lut {
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            self.encode_pass(&mut encoder, i, false, back)?;
            self.gpu.queue.submit([encoder.finish()]);
            if self.cpu_lut.is_some() {
                while !self.done_within(MID_PASS_POLL)? {
                    between(self, lut - i);
                }
            }
            self.wait()?;
            between(self, lut - i - 1);
        }
        self.flip(back);
        if self.cpu_lut.is_some() {
            return self.grade_on_cpu();
        }
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        self.encode_pass(&mut encoder, lut, false, back)?;
        self.gpu.queue.submit([encoder.finish()]);
        self.wait()
    }

    /// Waits up to `timeout` for the work submitted so far; `false` if it is still running.
    fn done_within(&self, timeout: Duration) -> Result<bool, RenderError> {
        let wait = wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(timeout),
        };
        match self.gpu.device.poll(wait) {
            Ok(_) => Ok(true),
            Err(wgpu::PollError::Timeout) => Ok(false),
            Err(e) => Err(RenderError::Gpu(e.to_string())),
        }
    }

    /// Re-runs only the LUT pass over the last complete HDR frame: what a new LUT costs when
    /// the camera and scene have not moved. Needs a frame rendered before. Where
    /// [`Renderer::grades_on_cpu`], `lut-tools` grades the read-back HDR frame instead (read
    /// back once per scene frame), and [`Renderer::read_final`] returns that.
    pub fn render_lut_only(&mut self) -> Result<(), RenderError> {
        if self.cpu_lut.is_some() {
            return self.grade_on_cpu();
        }
        let lut = self.passes.len() - 1;
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        self.encode_pass(&mut encoder, lut, false, self.front)?;
        self.gpu.queue.submit([encoder.finish()]);
        self.wait()
    }

    /// Grades the last complete HDR frame on the CPU, reading it back first if this is its
    /// first grade.
    fn grade_on_cpu(&mut self) -> Result<(), RenderError> {
        let generation = self.scene_frames;
        let needs_source = self
            .cpu_lut
            .as_ref()
            .is_some_and(|c| !c.has_source(generation));
        if needs_source {
            let width = self.width as usize;
            if let Some(mut cpu) = self.cpu_lut.take() {
                let read = self.map_texture(&self.targets.hdr[self.front], 8, |mapped, row| {
                    cpu.set_source(generation, mapped, row, width);
                });
                self.cpu_lut = Some(cpu);
                read?;
            }
        }
        let graded = self.cpu_lut.as_mut().and_then(|c| c.grade()).is_some();
        if !graded {
            return Err(RenderError::Gpu(
                "grading on the CPU needs a LUT and a frame rendered before".into(),
            ));
        }
        self.final_on_cpu = true;
        Ok(())
    }

    /// Renders a frame and returns each pass's GPU time: timestamp queries where the adapter
    /// has them, otherwise each pass submitted on its own and timed on the CPU. The LUT pass,
    /// where the CPU grades, is timed there (read-back included).
    pub fn render_timed(&mut self) -> Result<Vec<PassTime>, RenderError> {
        let mut times = self.render_gpu_passes_timed()?;
        if self.cpu_lut.is_some() {
            let start = Instant::now();
            self.grade_on_cpu()?;
            times.push(PassTime {
                name: Pass::Lut.name(),
                ms: start.elapsed().as_secs_f64() * 1e3,
            });
        }
        Ok(times)
    }

    fn render_gpu_passes_timed(&mut self) -> Result<Vec<PassTime>, RenderError> {
        self.write_uniforms();
        let back = 1 - self.front;
        self.flip(back);
        let count = self.gpu_passes();
        if let Some(timer) = &self.timer {
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            for i in 0..count {
                self.encode_pass(&mut encoder, i, true, back)?;
            }
            encoder.resolve_query_set(&timer.set, 0..timer.count, &timer.resolve, 0);
            encoder.copy_buffer_to_buffer(
                &timer.resolve,
                0,
                &timer.readback,
                0,
                u64::from(timer.count) * 8,
            );
            self.gpu.queue.submit([encoder.finish()]);
            let slice = timer.readback.slice(..);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            self.wait()?;
            let ticks: Vec<u64> = {
                let mapped = slice
                    .get_mapped_range()
                    .map_err(|e| RenderError::Gpu(e.to_string()))?;
                bytemuck::cast_slice(&mapped).to_vec()
            };
            timer.readback.unmap();
            return Ok(self.passes[..count]
                .iter()
                .enumerate()
                .map(|(i, p)| PassTime {
                    name: p.name(),
                    ms: ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * timer.period_ns
                        / 1e6,
                })
                .collect());
        }
        let mut times = Vec::with_capacity(self.passes.len());
        for i in 0..count {
            let start = Instant::now();
            let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
            self.encode_pass(&mut encoder, i, false, back)?;
            self.gpu.queue.submit([encoder.finish()]);
            self.wait()?;
            times.push(PassTime {
                name: self.passes[i].name(),
                ms: start.elapsed().as_secs_f64() * 1e3,
            });
        }
        Ok(times)
    }

    /// Copies `texture` to a mapped buffer and hands `read` its bytes and row pitch (rows are
    /// padded to 256 bytes).
    fn map_texture<R>(
        &self,
        texture: &wgpu::Texture,
        bytes_per_pixel: u32,
        read: impl FnOnce(&[u8], usize) -> R,
    ) -> Result<R, RenderError> {
        let (width, height) = (self.width, self.height);
        let row = (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(row * height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        self.wait()?;
        let mapped = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        Ok(read(&mapped, row as usize))
    }

    fn read_texture(
        &self,
        texture: &wgpu::Texture,
        bytes_per_pixel: u32,
    ) -> Result<Vec<u8>, RenderError> {
        let packed = (self.width * bytes_per_pixel) as usize;
        self.map_texture(texture, bytes_per_pixel, |mapped, row| {
            let mut out = Vec::with_capacity(packed * self.height as usize);
            for line in mapped.chunks(row).take(self.height as usize) {
                out.extend_from_slice(&line[..packed]);
            }
            out
        })
    }

    /// The final display-sRGB frame, RGBA8, row-major. Where the CPU grades, the frame itself,
    /// shared rather than copied.
    pub fn read_final(&self) -> Result<Arc<Vec<[u8; 4]>>, RenderError> {
        if let Some(cpu) = self.cpu_lut.as_ref().filter(|_| self.final_on_cpu) {
            return Ok(cpu.final_frame());
        }
        let width = self.width as usize;
        self.map_texture(&self.targets.final_, 4, |mapped, row| {
            let mut out = Vec::with_capacity(width * self.height as usize);
            for line in mapped.chunks(row).take(self.height as usize) {
                out.extend_from_slice(bytemuck::cast_slice(&line[..4 * width]));
            }
            Arc::new(out)
        })
    }

    /// The HDR linear frame before the LUT (exposure applied).
    pub fn read_hdr(&self) -> Result<Vec<[f32; 4]>, RenderError> {
        let bytes = self.read_texture(&self.targets.hdr[self.front], 8)?;
        let halves: &[half::f16] = bytemuck::cast_slice(&bytes);
        Ok(halves
            .chunks_exact(4)
            .map(|c| [c[0].to_f32(), c[1].to_f32(), c[2].to_f32(), c[3].to_f32()])
            .collect())
    }

    /// Each pixel's material index in the scene's (sorted) material table; 255 where the sky
    /// shows. Glass is drawn forward and does not appear here.
    pub fn read_material_ids(&self) -> Result<Vec<u8>, RenderError> {
        let bytes = self.read_texture(&self.targets.gbuffer, 16)?;
        // The top byte of the packed w word (little-endian u32s).
        Ok(bytes.chunks_exact(16).map(|c| c[15]).collect())
    }
}

pub fn check_size(width: u32, height: u32) -> Result<(), RenderError> {
    if width == 0 || height == 0 || width > MAX_SIZE || height > MAX_SIZE {
        return Err(RenderError::Unsupported(format!(
            "frame size {width}×{height}: each side must be in 1..={MAX_SIZE}"
        )));
    }
    Ok(())
}
