//! Triangle meshes: the built-in primitives and Wavefront OBJ files, as indexed position+normal
//! vertices in object space.

use glam::Vec3;

use super::{MeshSource, SceneError};

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

/// OBJ files bigger than this many triangles are refused (the renderer is for look-dev scenes).
pub const MAX_TRIANGLES: usize = 4_000_000;

impl Mesh {
    pub fn build(
        source: &MeshSource,
        base_dir: &std::path::Path,
        field: &str,
    ) -> Result<Self, SceneError> {
        Ok(match source {
            MeshSource::Plane { size } => plane(size[0], size[1]),
            MeshSource::Sphere { radius, segments } => sphere(*radius, *segments, |_| 1.0),
            MeshSource::Box { size } => cuboid(Vec3::from(*size)),
            MeshSource::Rock {
                radius,
                seed,
                bumpiness,
            } => {
                let mut rock = sphere(*radius, 40, |n| 1.0 + bumpiness * rock_noise(n, *seed));
                rock.recompute_normals();
                rock
            }
            MeshSource::Obj { path } => load_obj(&base_dir.join(path), field)?,
        })
    }

    /// Object-space bounding box.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.vertices.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), v| {
                let p = Vec3::from(v.position);
                (lo.min(p), hi.max(p))
            },
        )
    }

    /// Area-weighted vertex normals from the faces.
    fn recompute_normals(&mut self) {
        let mut normals = vec![Vec3::ZERO; self.vertices.len()];
        for t in self.indices.chunks_exact(3) {
            let [a, b, c] =
                [t[0], t[1], t[2]].map(|i| Vec3::from(self.vertices[i as usize].position));
            let n = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += n;
            }
        }
        for (v, n) in self.vertices.iter_mut().zip(normals) {
            v.normal = n.try_normalize().unwrap_or(Vec3::Y).into();
        }
    }
}

fn plane(width: f32, depth: f32) -> Mesh {
    // A grid rather than two triangles: per-vertex work (and fog) stays smooth on big planes.
    let n = 16u32;
    let mut mesh = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let x = (i as f32 / n as f32 - 0.5) * width;
            let z = (j as f32 / n as f32 - 0.5) * depth;
            mesh.vertices.push(Vertex {
                position: [x, 0.0, z],
                normal: [0.0, 1.0, 0.0],
            });
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let b = a + n + 1;
            mesh.indices
                .extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    mesh
}

/// A UV sphere whose radius is scaled by `radius_scale(unit direction)`.
fn sphere(radius: f32, segments: u32, radius_scale: impl Fn(Vec3) -> f32) -> Mesh {
    let rings = segments.max(3);
    let sectors = rings * 2;
    let mut mesh = Mesh::default();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=sectors {
            let phi = std::f32::consts::TAU * s as f32 / sectors as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            let p = n * radius * radius_scale(n);
            mesh.vertices.push(Vertex {
                position: p.into(),
                normal: n.into(),
            });
        }
    }
    let row = sectors + 1;
    for r in 0..rings {
        for s in 0..sectors {
            let a = r * row + s;
            let b = a + row;
            mesh.indices
                .extend_from_slice(&[a, a + 1, b, a + 1, b + 1, b]);
        }
    }
    mesh
}

fn cuboid(size: Vec3) -> Mesh {
    let h = size * 0.5;
    let mut mesh = Mesh::default();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let u = Vec3::from_array(std::array::from_fn(|k| f32::from(k == (axis + 1) % 3)));
            let v = n.cross(u);
            let base = mesh.vertices.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = (n + u * a + v * b) * h;
                mesh.vertices.push(Vertex {
                    position: p.into(),
                    normal: n.into(),
                });
            }
            mesh.indices
                .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
        }
    }
    mesh
}

/// Smooth value noise on the unit sphere in [-1, 1], deterministic per seed.
fn rock_noise(n: Vec3, seed: u32) -> f32 {
    let mut sum = 0.0;
    let mut amplitude = 0.6;
    let mut frequency = 1.5;
    for octave in 0..4 {
        sum += amplitude * value_noise(n * frequency, seed.wrapping_add(octave * 7919));
        amplitude *= 0.45;
        frequency *= 2.1;
    }
    sum
}

fn value_noise(p: Vec3, seed: u32) -> f32 {
    let cell = p.floor();
    let f = p - cell;
    let w = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let corner = |dx: i32, dy: i32, dz: i32| {
        let c = cell.as_ivec3() + glam::IVec3::new(dx, dy, dz);
        let mut h = (c.x as u32).wrapping_mul(0x8da6_b343)
            ^ (c.y as u32).wrapping_mul(0xd816_3841)
            ^ (c.z as u32).wrapping_mul(0xcb1a_b31f)
            ^ seed.wrapping_mul(0x9e37_79b9);
        h ^= h >> 15;
        h = h.wrapping_mul(0x2c1b_3c6d);
        h ^= h >> 12;
        (h & 0xffff) as f32 / 32767.5 - 1.0
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), w.x);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), w.x);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), w.x);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), w.x);
    lerp(lerp(x00, x10, w.y), lerp(x01, x11, w.y), w.z)
}

fn load_obj(path: &std::path::Path, field: &str) -> Result<Mesh, SceneError> {
    let invalid = |message: String| SceneError::Invalid {
        file: path.display().to_string(),
        field: field.to_string(),
        message,
    };
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) =
        tobj::load_obj(path, &options).map_err(|e| invalid(format!("cannot load OBJ: {e}")))?;
    let mut mesh = Mesh::default();
    let mut has_normals = true;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.vertices.len() as u32;
        let count = m.positions.len() / 3;
        has_normals &= m.normals.len() == m.positions.len();
        for i in 0..count {
            let position = [
                m.positions[3 * i],
                m.positions[3 * i + 1],
                m.positions[3 * i + 2],
            ];
            if position.iter().any(|x| !x.is_finite()) {
                return Err(invalid(format!(
                    "vertex {i} of `{}` is not finite",
                    model.name
                )));
            }
            let normal = if has_normals {
                [m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]]
            } else {
                [0.0, 1.0, 0.0]
            };
            mesh.vertices.push(Vertex { position, normal });
        }
        for &i in &m.indices {
            if i as usize >= count {
                return Err(invalid(format!(
                    "index {i} of `{}` is out of range",
                    model.name
                )));
            }
            mesh.indices.push(base + i);
        }
        if mesh.indices.len() / 3 > MAX_TRIANGLES {
            return Err(invalid(format!("more than {MAX_TRIANGLES} triangles")));
        }
    }
    if mesh.indices.is_empty() {
        return Err(invalid("the OBJ file has no faces".into()));
    }
    if !has_normals
        || mesh
            .vertices
            .iter()
            .any(|v| !v.normal.iter().all(|x| x.is_finite()))
    {
        mesh.recompute_normals();
    }
    for v in &mut mesh.vertices {
        v.normal = Vec3::from(v.normal)
            .try_normalize()
            .unwrap_or(Vec3::Y)
            .into();
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed_and_outward(mesh: &Mesh) {
        let centre = mesh
            .vertices
            .iter()
            .fold(Vec3::ZERO, |a, v| a + Vec3::from(v.position))
            / mesh.vertices.len() as f32;
        let mut outward = 0;
        let mut total = 0;
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] =
                [t[0], t[1], t[2]].map(|i| Vec3::from(mesh.vertices[i as usize].position));
            let n = (b - a).cross(c - a);
            // The pole rows are (nearly) degenerate.
            if n.length() < 1e-5 {
                continue;
            }
            total += 1;
            if n.dot((a + b + c) / 3.0 - centre) > 0.0 {
                outward += 1;
            }
        }
        assert_eq!(
            outward, total,
            "every triangle winds counter-clockwise seen from outside"
        );
    }

    #[test]
    fn primitives_wind_outward_with_unit_normals() {
        for mesh in [sphere(1.0, 12, |_| 1.0), cuboid(Vec3::new(1.0, 2.0, 3.0))] {
            closed_and_outward(&mesh);
            for v in &mesh.vertices {
                assert!((Vec3::from(v.normal).length() - 1.0).abs() < 1e-5);
            }
        }
        let (lo, hi) = cuboid(Vec3::new(1.0, 2.0, 3.0)).bounds();
        assert_eq!(
            (lo, hi),
            (Vec3::new(-0.5, -1.0, -1.5), Vec3::new(0.5, 1.0, 1.5))
        );
    }

    #[test]
    fn plane_faces_up() {
        let mesh = plane(4.0, 2.0);
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] =
                [t[0], t[1], t[2]].map(|i| Vec3::from(mesh.vertices[i as usize].position));
            assert!((b - a).cross(c - a).y > 0.0);
        }
    }

    #[test]
    fn rock_is_deterministic_and_bumpy() {
        let source = MeshSource::Rock {
            radius: 1.0,
            seed: 3,
            bumpiness: 0.3,
        };
        let a = Mesh::build(&source, std::path::Path::new("."), "mesh").expect("rock");
        let b = Mesh::build(&source, std::path::Path::new("."), "mesh").expect("rock");
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&a.vertices),
            bytemuck::cast_slice::<_, u8>(&b.vertices)
        );
        let radii: Vec<f32> = a
            .vertices
            .iter()
            .map(|v| Vec3::from(v.position).length())
            .collect();
        let spread = radii.iter().cloned().fold(0.0f32, f32::max)
            - radii.iter().cloned().fold(f32::MAX, f32::min);
        assert!(spread > 0.2 && spread < 0.9, "radius spread {spread}");
    }

    #[test]
    fn obj_errors_name_the_file() {
        let dir = std::env::temp_dir().join(format!("kiln-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let path = dir.join("bad.obj");
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").expect("write");
        let err = load_obj(&path, "objects[0].mesh").expect_err("bad index");
        let text = err.to_string();
        assert!(
            text.contains("bad.obj") && text.contains("objects[0].mesh"),
            "{text}"
        );
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 3\n").expect("write");
        let mesh = load_obj(&path, "m").expect("triangle");
        assert_eq!(mesh.indices.len(), 3);
        assert!(
            Vec3::from(mesh.vertices[0].normal).y > 0.99,
            "normals from the face"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
