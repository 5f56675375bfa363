//! A scene on the GPU: one vertex and index buffer for every mesh, the object and material
//! tables the shaders index, the sky texture, and the per-frame uniforms.

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::scene::mesh::Vertex;
use crate::scene::{GlassKind, LightingModel, Mesh, Scene, SceneError, MAX_PUDDLES};
use crate::{sky, Gpu};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub inv_view_proj: [[f32; 4]; 4],
    pub sun_view_proj: [[f32; 4]; 4],
    pub camera: [f32; 4],
    pub sun_direction: [f32; 4],
    pub sun_radiance: [f32; 4],
    pub fog: [f32; 4],
    pub fog_extra: [f32; 4],
    pub viewport: [f32; 4],
    pub sky_sh: [[f32; 4]; 9],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ObjectData {
    model: [[f32; 4]; 4],
    normal_model: [[f32; 4]; 4],
    info: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialData {
    base: [f32; 4],
    surface: [f32; 4],
    detail: [f32; 4],
    moss_wrap: [f32; 4],
    moss_fuzz: [f32; 4],
    wetness: [f32; 4],
    puddles: [[f32; 4]; MAX_PUDDLES],
    glass: [f32; 4],
    glass_tint: [f32; 4],
    flags: [u32; 4],
}

/// One draw's material, as the G-buffer pass reads it: a uniform at a dynamic offset, so that a
/// software rasteriser loads it once per draw instead of gathering it per fragment from a
/// storage buffer by the object index, which costs lavapipe about a quarter of the pass. Must
/// match `DrawMaterial` in `shaders/passes/gbuffer.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct DrawMaterial {
    material: MaterialData,
    /// x: the material index.
    index: [u32; 4],
    /// x: the material's ambient occlusion, also `material.base[3]`. Read from here: reading
    /// `base.w` in the G-buffer shader doubles the pass on lavapipe (Mesa 22.3), while any
    /// other field costs nothing.
    occlusion: [f32; 4],
}

/// Bytes from one object's [`DrawMaterial`] to the next: the dynamic-offset alignment every
/// adapter accepts.
pub const DRAW_MATERIAL_STRIDE: u32 = 256;
pub const DRAW_MATERIAL_SIZE: u64 = std::mem::size_of::<DrawMaterial>() as u64;
const _: () = assert!(DRAW_MATERIAL_SIZE <= DRAW_MATERIAL_STRIDE as u64);

// Must match common.wgsl.
const FLAG_BAKED: u32 = 1;
const FLAG_DETAIL: u32 = 2;
const FLAG_MOSS: u32 = 4;
const FLAG_WET: u32 = 8;
const FLAG_GLASS: u32 = 16;

/// Which pass draws an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DrawKind {
    Opaque,
    Window,
    Refractive,
}

#[derive(Debug, Clone)]
pub struct Draw {
    pub kind: DrawKind,
    pub object: u32,
    pub first_index: u32,
    pub index_count: u32,
    pub base_vertex: i32,
    /// Blend constant for windows: tint × transparency.
    pub window_tint: [f32; 3],
    /// World-space bounding box.
    pub bounds: (Vec3, Vec3),
    pub casts_shadow: bool,
}

pub struct GpuScene {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub objects: wgpu::Buffer,
    pub materials: wgpu::Buffer,
    /// Each object's [`DrawMaterial`], [`DRAW_MATERIAL_STRIDE`] apart, by object index.
    pub draw_materials: wgpu::Buffer,
    pub frame: wgpu::Buffer,
    pub sky_view: wgpu::TextureView,
    pub sky_sampler: wgpu::Sampler,
    pub sky_mip_count: u32,
    /// The sky's irradiance over π as spherical harmonics (ambient diffuse).
    pub sky_sh: [[f32; 4]; 9],
    pub draws: Vec<Draw>,
}

fn pad(v: [f32; 3], w: f32) -> [f32; 4] {
    [v[0], v[1], v[2], w]
}

/// The scene's meshes, objects and draws, gathered on the CPU before upload.
struct Gathered {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    objects: Vec<ObjectData>,
    draws: Vec<Draw>,
}

impl Gathered {
    fn of(scene: &Scene) -> Result<Self, SceneError> {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut objects = Vec::new();
        let mut draws = Vec::new();
        for (i, object) in scene.objects.iter().enumerate() {
            let mesh = Mesh::build(&object.mesh, &scene.base_dir, &format!("objects[{i}].mesh"))?;
            let model = object.transform.matrix();
            let (lo, hi) = mesh.bounds();
            let corners = (0..8).map(|c| {
                model.transform_point3(Vec3::new(
                    if c & 1 == 0 { lo.x } else { hi.x },
                    if c & 2 == 0 { lo.y } else { hi.y },
                    if c & 4 == 0 { lo.z } else { hi.z },
                ))
            });
            let bounds = corners.fold(
                (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
                |(a, b), p| (a.min(p), b.max(p)),
            );
            let material_index = scene.material_index(&object.material).unwrap_or(0);
            let material = &scene.materials[&object.material];
            let radius = (bounds.1 - bounds.0).max_element() * 0.5;
            objects.push(ObjectData {
                model: model.to_cols_array_2d(),
                normal_model: model.inverse().transpose().to_cols_array_2d(),
                info: [material_index as u32, radius.to_bits(), 0, 0],
            });
            let (kind, window_tint) = match &material.glass {
                None => (DrawKind::Opaque, [0.0; 3]),
                Some(g) if g.kind == GlassKind::Window => {
                    (DrawKind::Window, g.tint.map(|t| t * g.transparency))
                }
                Some(_) => (DrawKind::Refractive, [0.0; 3]),
            };
            draws.push(Draw {
                kind,
                object: i as u32,
                first_index: indices.len() as u32,
                index_count: mesh.indices.len() as u32,
                base_vertex: vertices.len() as i32,
                window_tint,
                bounds,
                casts_shadow: object.cast_shadow && kind == DrawKind::Opaque,
            });
            vertices.extend_from_slice(&mesh.vertices);
            indices.extend_from_slice(&mesh.indices);
        }
        // Small objects first and big ones (the ground) last: the depth test then rejects the
        // hidden part of the big surfaces before their fragment shader runs, which is what a
        // software rasteriser spends its time on.
        draws.sort_by(|a, b| {
            let size = |d: &Draw| (d.bounds.1 - d.bounds.0).length();
            size(a).total_cmp(&size(b))
        });
        Ok(Self {
            vertices,
            indices,
            objects,
            draws,
        })
    }
}

/// Each object's [`DrawMaterial`], at the dynamic-offset stride.
fn draw_material_bytes(objects: &[ObjectData], materials: &[MaterialData]) -> Vec<u8> {
    let mut draw_materials = vec![0u8; objects.len().max(1) * DRAW_MATERIAL_STRIDE as usize];
    for (slot, object) in draw_materials
        .chunks_exact_mut(DRAW_MATERIAL_STRIDE as usize)
        .zip(objects)
    {
        let index = object.info[0];
        let material = materials[index as usize];
        let entry = DrawMaterial {
            material,
            index: [index, 0, 0, 0],
            occlusion: [material.base[3], 0.0, 0.0, 0.0],
        };
        slot[..DRAW_MATERIAL_SIZE as usize].copy_from_slice(bytemuck::bytes_of(&entry));
    }

    draw_materials
}

/// The sky: its octahedral radiance with mips, sampler and irradiance.
struct SkyTextures {
    view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    mip_count: u32,
    sh: [[f32; 4]; 9],
}

fn upload_sky(gpu: &Gpu, scene: &Scene) -> SkyTextures {
    let device = &gpu.device;
    let sun = &scene.sun;
    let model = sky::SkyModel::new(
        &scene.sky,
        Vec3::from(sun.direction),
        Vec3::from(sun.color) * sun.intensity.min(4.0),
    );
    let mips = sky::sky_mips(&model);
    let sky_texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("sky"),
        size: wgpu::Extent3d {
            width: sky::WIDTH,
            height: sky::HEIGHT,
            depth_or_array_layers: 1,
        },
        mip_level_count: mips.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba16Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, (w, h, texels)) in mips.iter().enumerate() {
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &sky_texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 8),
                rows_per_image: Some(*h),
            },
            wgpu::Extent3d {
                width: *w,
                height: *h,
                depth_or_array_layers: 1,
            },
        );
    }
    let sky_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("sky"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    SkyTextures {
        view: sky_texture.create_view(&Default::default()),
        sampler: sky_sampler,
        mip_count: mips.len() as u32,
        sh: model.irradiance_sh(),
    }
}

impl GpuScene {
    pub fn new(gpu: &Gpu, scene: &Scene) -> Result<Self, SceneError> {
        let device = &gpu.device;
        let Gathered {
            vertices,
            indices,
            objects,
            draws,
        } = Gathered::of(scene)?;
        let materials: Vec<MaterialData> = scene.materials.values().map(material_data).collect();
        let draw_materials = draw_material_bytes(&objects, &materials);
        let buffer = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let vertices = buffer(
            "vertices",
            bytemuck::cast_slice(&vertices),
            wgpu::BufferUsages::VERTEX,
        );
        let indices = buffer(
            "indices",
            bytemuck::cast_slice(&indices),
            wgpu::BufferUsages::INDEX,
        );
        let objects = buffer("objects", bytemuck::cast_slice(&objects), storage);
        let materials = buffer("materials", bytemuck::cast_slice(&materials), storage);
        let draw_materials = buffer(
            "draw materials",
            &draw_materials,
            wgpu::BufferUsages::UNIFORM,
        );
        let frame = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        let sky = upload_sky(gpu, scene);
        Ok(Self {
            vertices,
            indices,
            objects,
            materials,
            draw_materials,
            frame,
            sky_view: sky.view,
            sky_sampler: sky.sampler,
            sky_mip_count: sky.mip_count,
            sky_sh: sky.sh,
            draws,
        })
    }

    /// Where `draw`'s [`DrawMaterial`] starts in `draw_materials`.
    pub fn draw_material_offset(draw: &Draw) -> u32 {
        draw.object * DRAW_MATERIAL_STRIDE
    }

    pub fn has(&self, kind: DrawKind) -> bool {
        self.draws.iter().any(|d| d.kind == kind)
    }

    /// Binds the mesh buffers and draws every object `wanted` picks (its object index as the
    /// instance), calling `per_draw` before each.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        wanted: impl Fn(&Draw) -> bool,
        per_draw: impl Fn(&mut wgpu::RenderPass<'_>, &Draw),
    ) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        for d in self.draws.iter().filter(|d| wanted(d)) {
            per_draw(pass, d);
            pass.draw_indexed(
                d.first_index..d.first_index + d.index_count,
                d.base_vertex,
                d.object..d.object + 1,
            );
        }
    }
}

fn material_data(m: &crate::scene::Material) -> MaterialData {
    let mut flags = 0;
    if m.lighting == LightingModel::Baked {
        flags |= FLAG_BAKED;
    }
    let mut data = MaterialData {
        base: pad(m.base_color, m.ao),
        surface: [m.roughness, m.specular, m.metalness, -1.0],
        ..Default::default()
    };
    if let Some(d) = &m.detail {
        flags |= FLAG_DETAIL;
        data.detail = [d.scale, d.normal, d.height, d.ao];
    }
    if let Some(moss) = &m.moss {
        flags |= FLAG_MOSS;
        data.moss_wrap = pad(moss.wrap_color, moss.fuzz);
        data.moss_fuzz = pad(moss.fuzz_color, moss.ao_saturation);
    }
    if let Some(w) = &m.wetness {
        flags |= FLAG_WET;
        data.surface[3] = w.porosity.unwrap_or(-1.0);
        data.wetness = [w.amount, w.puddles.len() as f32, 0.0, 0.0];
        for (slot, p) in data.puddles.iter_mut().zip(&w.puddles) {
            *slot = [p.center[0], p.center[1], p.radius, 0.0];
        }
    }
    let mut kind = 0;
    if let Some(g) = &m.glass {
        flags |= FLAG_GLASS;
        data.glass = [g.ior, g.transparency, g.thickness, 0.0];
        data.glass_tint = pad(g.tint, 1.0);
        kind = match g.kind {
            GlassKind::Window => 0,
            GlassKind::ThinShell => 1,
            GlassKind::Solid => 2,
        };
    }
    data.flags = [flags, kind, 0, 0];
    data
}

/// The camera's view-projection (wgpu clip space, depth 0..1).
pub fn camera_view_proj(camera: &crate::scene::Camera, aspect: f32) -> Mat4 {
    let view = Mat4::look_at_rh(
        Vec3::from(camera.position),
        Vec3::from(camera.target),
        up_for(Vec3::from(camera.target) - Vec3::from(camera.position)),
    );
    let proj = Mat4::perspective_rh(
        camera.fov_degrees.to_radians(),
        aspect,
        camera.near,
        camera.far,
    );
    proj * view
}

/// An up vector not parallel to `forward`.
fn up_for(forward: Vec3) -> Vec3 {
    if forward.normalize_or_zero().y.abs() > 0.999 {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// The sun's orthographic view-projection, fitted to the camera's view out to `distance`
/// (a bounding sphere, so it does not change size as the camera turns), deep enough to take in
/// every caster in `casters`, and snapped to whole texels so shadows do not crawl.
pub fn sun_view_proj(
    camera: &crate::scene::Camera,
    aspect: f32,
    sun_direction: Vec3,
    distance: f32,
    resolution: u32,
    casters: (Vec3, Vec3),
) -> (Mat4, f32) {
    let eye = Vec3::from(camera.position);
    let forward = (Vec3::from(camera.target) - eye).normalize_or(Vec3::NEG_Z);
    let far = distance.min(camera.far);
    let tan_half = (camera.fov_degrees.to_radians() * 0.5).tan();
    let far_corner = Vec3::new(tan_half * aspect * far, tan_half * far, far).length();
    // The sphere through the apex and the far corners, centred on the view axis.
    let centre_distance = (far_corner * far_corner / (2.0 * far)).min(far);
    let centre = eye + forward * centre_distance;
    let radius = centre_distance.max(far_corner - centre_distance).max(1e-3);
    let l = sun_direction.normalize_or(Vec3::Y);
    // A fixed light-space frame through the origin; the window moves in whole texels.
    let view = Mat4::look_at_rh(l, Vec3::ZERO, up_for(-l));
    let texel = 2.0 * radius / resolution as f32;
    let c = view.transform_point3(centre);
    let (cx, cy) = ((c.x / texel).round() * texel, (c.y / texel).round() * texel);
    let (lo, hi) = casters;
    let mut z_near = -c.z - radius;
    let mut z_far = -c.z + radius;
    for k in 0..8 {
        let p = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let z = -view.transform_point3(p).z;
        z_near = z_near.min(z);
        z_far = z_far.max(z);
    }
    let proj = Mat4::orthographic_rh(
        cx - radius,
        cx + radius,
        cy - radius,
        cy + radius,
        z_near - 1.0,
        z_far + 1.0,
    );
    (proj * view, texel)
}
