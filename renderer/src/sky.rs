//! The sky texture: an equirectangular HDR image made from the scene's sky colours and the sun,
//! with its full mip chain. It lights the scene (ambient from blurry mips, reflections by
//! roughness) and is the mip fog's colour texture.

use glam::Vec3;
use half::f16;

use crate::scene::Sky;

pub const WIDTH: u32 = 256;
pub const HEIGHT: u32 = 128;

/// Mip levels, finest first; each is RGBA16F texels, row-major.
pub fn sky_mips(sky: &Sky, sun_direction: Vec3, sun_color: Vec3) -> Vec<(u32, u32, Vec<[f16; 4]>)> {
    let sun = sun_direction.normalize_or(Vec3::Y);
    let zenith = Vec3::from(sky.zenith);
    let horizon = Vec3::from(sky.horizon);
    let ground = Vec3::from(sky.ground);
    let mut level: Vec<Vec3> = Vec::with_capacity((WIDTH * HEIGHT) as usize);
    for y in 0..HEIGHT {
        let theta = std::f32::consts::PI * (y as f32 + 0.5) / HEIGHT as f32;
        for x in 0..WIDTH {
            // The inverse of `sky_uv` in common.wgsl.
            let phi = std::f32::consts::TAU * ((x as f32 + 0.5) / WIDTH as f32 - 0.5);
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            let base = if d.y >= 0.0 {
                horizon.lerp(zenith, d.y.powf(0.5))
            } else {
                // Painted below the horizon, as the talk's artists extend the fog texture.
                horizon.lerp(ground, (-d.y * 4.0).min(1.0))
            };
            let glow = d.dot(sun).max(0.0).powi(24) * 0.8 + d.dot(sun).max(0.0).powi(4) * 0.15;
            level.push((base + sun_color * glow) * sky.intensity);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_mip_is_the_average() {
        let sky = Sky::default();
        let mips = sky_mips(&sky, Vec3::new(0.3, 0.6, 0.2), Vec3::ONE);
        assert_eq!(mips.len(), 9);
        let (w, h, top) = &mips[0];
        let mean: f32 = top.iter().map(|t| t[1].to_f32()).sum::<f32>() / (w * h) as f32;
        let (lw, lh, last) = mips.last().expect("mips");
        assert_eq!((*lw, *lh), (1, 1));
        assert!((last[0][1].to_f32() - mean).abs() < 2e-3 * mean.max(1.0));
    }
}
