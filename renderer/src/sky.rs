//! The sky texture: an octahedral-mapped HDR image (see `sky_uv` in common.wgsl) made from the
//! scene's sky colours and the sun, with its full mip chain. It lights the scene (ambient from blurry mips, reflections by
//! roughness) and is the mip fog's colour texture.

use glam::Vec3;
use half::f16;

use crate::scene::Sky;

pub const WIDTH: u32 = 256;
pub const HEIGHT: u32 = 256;

/// The sky's radiance by direction, before it is put in a texture.
pub struct SkyModel {
    zenith: Vec3,
    horizon: Vec3,
    ground: Vec3,
    sun: Vec3,
    sun_color: Vec3,
    intensity: f32,
}

impl SkyModel {
    pub fn new(sky: &Sky, sun_direction: Vec3, sun_color: Vec3) -> Self {
        Self {
            zenith: Vec3::from(sky.zenith),
            horizon: Vec3::from(sky.horizon),
            ground: Vec3::from(sky.ground),
            sun: sun_direction.normalize_or(Vec3::Y),
            sun_color,
            intensity: sky.intensity,
        }
    }

    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let base = if d.y >= 0.0 {
            self.horizon.lerp(self.zenith, d.y.powf(0.5))
        } else {
            // Painted below the horizon, as the talk's artists extend the fog texture.
            self.horizon.lerp(self.ground, (-d.y * 4.0).min(1.0))
        };
        let c = d.dot(self.sun).max(0.0);
        let glow = c.powi(24) * 0.8 + c.powi(4) * 0.15;
        (base + self.sun_color * glow) * self.intensity
    }

    /// Irradiance over π as order-2 spherical harmonics (Ramamoorthi & Hanrahan 2001): the
    /// cosine-convolved sky, so `albedo × Σ c_i·Y_i(n)` is the ambient diffuse radiance.
    /// Integrated over a Fibonacci sphere of 8192 points.
    pub fn irradiance_sh(&self) -> [[f32; 4]; 9] {
        const N: usize = 8192;
        let mut sh = [Vec3::ZERO; 9];
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        for i in 0..N {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / N as f32;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let phi = golden * i as f32;
            let d = Vec3::new(r * phi.cos(), y, r * phi.sin());
            let l = self.radiance(d);
            for (c, basis) in sh.iter_mut().zip(sh_basis(d)) {
                *c += l * basis;
            }
        }
        let weight = 4.0 * std::f32::consts::PI / N as f32;
        // Â_l / π for l = 0, 1, 2.
        let band = [
            1.0,
            2.0 / 3.0,
            2.0 / 3.0,
            2.0 / 3.0,
            0.25,
            0.25,
            0.25,
            0.25,
            0.25,
        ];
        std::array::from_fn(|i| (sh[i] * weight * band[i]).extend(0.0).into())
    }
}

/// The real SH basis up to l = 2, in the order common.wgsl evaluates it.
pub fn sh_basis(d: Vec3) -> [f32; 9] {
    [
        0.282095,
        0.488603 * d.y,
        0.488603 * d.z,
        0.488603 * d.x,
        1.092548 * d.x * d.y,
        1.092548 * d.y * d.z,
        0.315392 * (3.0 * d.z * d.z - 1.0),
        1.092548 * d.x * d.z,
        0.546274 * (d.x * d.x - d.y * d.y),
    ]
}

/// Mip levels, finest first; each is RGBA16F texels, row-major.
pub fn sky_mips(model: &SkyModel) -> Vec<(u32, u32, Vec<[f16; 4]>)> {
    let mut level: Vec<Vec3> = Vec::with_capacity((WIDTH * HEIGHT) as usize);
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            let d = direction_of(
                (x as f32 + 0.5) / WIDTH as f32,
                (y as f32 + 0.5) / HEIGHT as f32,
            );
            level.push(model.radiance(d));
        }
    }
    let mut mips = Vec::new();
    let (mut w, mut h) = (WIDTH, HEIGHT);
    loop {
        let texels = level
            .iter()
            .map(|c| [c.x, c.y, c.z, 1.0].map(f16::from_f32))
            .collect();
        mips.push((w, h, texels));
        if w == 1 && h == 1 {
            break;
        }
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = Vec::with_capacity((nw * nh) as usize);
        for y in 0..nh {
            for x in 0..nw {
                let mut sum = Vec3::ZERO;
                let mut count = 0.0;
                for dy in 0..(h / nh) {
                    for dx in 0..(w / nw) {
                        sum += level[((y * (h / nh) + dy) * w + x * (w / nw) + dx) as usize];
                        count += 1.0;
                    }
                }
                next.push(sum / count);
            }
        }
        level = next;
        (w, h) = (nw, nh);
    }
    mips
}

/// The inverse of `sky_uv` in common.wgsl: octahedral decode with the map's z as world y.
fn direction_of(u: f32, v: f32) -> Vec3 {
    let (ex, ey) = ((u - 0.5) * 2.0, (0.5 - v) * 2.0);
    let mut n = Vec3::new(ex, ey, 1.0 - ex.abs() - ey.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    let n = n.normalize();
    Vec3::new(n.x, n.z, n.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sh_irradiance_of_a_uniform_sky_is_its_radiance() {
        let grey = Sky {
            zenith: [0.5; 3],
            horizon: [0.5; 3],
            ground: [0.5; 3],
            intensity: 1.0,
        };
        let model = SkyModel::new(&grey, Vec3::Y, Vec3::ZERO);
        let sh = model.irradiance_sh();
        for n in [Vec3::Y, Vec3::X, Vec3::new(0.3, -0.8, 0.5).normalize()] {
            let e: f32 = sh.iter().zip(sh_basis(n)).map(|(c, b)| c[0] * b).sum();
            assert!((e - 0.5).abs() < 1e-3, "E/π = {e} at {n}");
        }
        // A sky bright only above: the up-facing irradiance is larger than the down-facing one.
        let half = Sky {
            zenith: [1.0; 3],
            horizon: [1.0; 3],
            ground: [0.0; 3],
            intensity: 1.0,
        };
        let sh = SkyModel::new(&half, Vec3::Y, Vec3::ZERO).irradiance_sh();
        let at = |n: Vec3| -> f32 { sh.iter().zip(sh_basis(n)).map(|(c, b)| c[0] * b).sum() };
        assert!(
            at(Vec3::Y) > 0.9 && at(Vec3::NEG_Y) < 0.1,
            "{} {}",
            at(Vec3::Y),
            at(Vec3::NEG_Y)
        );
    }

    #[test]
    fn the_last_mip_is_the_average() {
        let model = SkyModel::new(&Sky::default(), Vec3::new(0.3, 0.6, 0.2), Vec3::ONE);
        let mips = sky_mips(&model);
        assert_eq!(mips.len(), 9);
        // The centre texel looks straight up, the corners straight down.
        assert!(direction_of(0.5, 0.5).y > 0.99);
        assert!(direction_of(0.001, 0.001).y < -0.99);
        let (w, h, top) = &mips[0];
        let mean: f32 = top.iter().map(|t| t[1].to_f32()).sum::<f32>() / (w * h) as f32;
        let (lw, lh, last) = mips.last().expect("mips");
        assert_eq!((*lw, *lh), (1, 1));
        assert!((last[0][1].to_f32() - mean).abs() < 2e-3 * mean.max(1.0));
    }
}
