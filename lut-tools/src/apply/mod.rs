//! Applying a LUT on the CPU, tetrahedral or trilinear, one pixel at a time in f32.
//!
//! Out-of-domain inputs clamp to the domain and NaN maps to the domain minimum (as OpenColorIO
//! does), so every finite LUT gives a finite output for every input, including ±Inf.

mod block;

use rayon::prelude::*;

use crate::color::srgb;
use crate::error::{Error, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Interpolation {
    #[default]
    Tetrahedral,
    Trilinear,
}

/// The axes (0 red, 1 green, 2 blue) stepped first and second inside the unit cell, indexed by
/// `(r > g) | (g > b) << 1 | (r > b) << 2`.
const TETRAHEDRA: [(u8, u8); 8] = [
    (2, 1), // b >= g >= r
    (2, 0), // b >= r > g
    (1, 2), // g > b >= r
    (0, 1), // unreachable: r > g > b but r <= b
    (1, 0), // unreachable: r > b >= g >= r
    (0, 2), // r > b >= g
    (1, 0), // g >= r > b
    (0, 1), // r > g > b
];

/// Maps a value in `[min, max]` to a fractional index in `[0, last]`; NaN and below-range to 0.
#[derive(Debug, Clone, Copy)]
struct Axis {
    min: f32,
    scale: f32,
    last: f32,
}

impl Axis {
    fn new(min: f32, max: f32, size: usize) -> Self {
        let last = (size - 1) as f32;
        Self {
            min,
            scale: last / (max - min),
            last,
        }
    }

    #[inline(always)]
    fn index(&self, v: f32) -> f32 {
        let i = (v - self.min) * self.scale;
        // `>` is false for NaN, so NaN goes to 0.
        if i > 0.0 {
            i.min(self.last)
        } else {
            0.0
        }
    }
}

/// A LUT ready to sample: axis scales precomputed.
pub struct Sampler<'a> {
    shaper: Option<(&'a Shaper, [Axis; 3])>,
    axes: [Axis; 3],
    size: usize,
    table: &'a [Rgb],
    interpolation: Interpolation,
    block: block::BlockKernel,
}

impl<'a> Sampler<'a> {
    pub fn new(lut: &'a Lut, interpolation: Interpolation) -> Self {
        let cube: &Cube = &lut.cube;
        let n = cube.size();
        let axes = [0, 1, 2].map(|c| Axis::new(cube.domain_min[c], cube.domain_max[c], n));
        let shaper = lut.shaper.as_ref().map(|s| {
            (
                s,
                [0, 1, 2].map(|c| Axis::new(s.domain_min[c], s.domain_max[c], s.size())),
            )
        });
        let table = cube.data();
        let block = block::BlockKernel::new(
            cube,
            lut.shaper.as_ref(),
            interpolation == Interpolation::Trilinear,
        );
        Self {
            shaper,
            axes,
            size: n,
            table,
            interpolation,
            block,
        }
    }

    #[inline]
    pub fn sample(&self, rgb: Rgb) -> Rgb {
        let rgb = match &self.shaper {
            Some((shaper, axes)) => shape(shaper, axes, rgb),
            None => rgb,
        };
        let idx = [
            self.axes[0].index(rgb[0]),
            self.axes[1].index(rgb[1]),
            self.axes[2].index(rgb[2]),
        ];
        match self.interpolation {
            Interpolation::Tetrahedral => self.tetrahedral(idx),
            Interpolation::Trilinear => self.trilinear(idx),
        }
    }

    /// Samples every pixel in place with the block kernel (same results as [`Sampler::sample`]).
    pub fn sample_slice(&self, pixels: &mut [Rgb]) {
        self.block.run(pixels);
    }

    #[inline(always)]
    fn base(&self, idx: [f32; 3]) -> (usize, [f32; 3]) {
        let top = self.size - 2;
        let i = idx.map(|v| (v as usize).min(top));
        let f = [
            idx[0] - i[0] as f32,
            idx[1] - i[1] as f32,
            idx[2] - i[2] as f32,
        ];
        (i[0] + self.size * (i[1] + self.size * i[2]), f)
    }

    /// Tetrahedral interpolation (Kasson, Nin & Plouffe 1995): the unit cell is split into six
    /// tetrahedra along its black–white diagonal and the order of the fractions picks one. The
    /// pick is branch-free (a table indexed by the three comparisons), because on real images the
    /// six cases are close to random and mispredicted branches cost more than the arithmetic.
    #[inline(always)]
    fn tetrahedral(&self, idx: [f32; 3]) -> Rgb {
        let (base, [fr, fg, fb]) = self.base(idx);
        let case = usize::from(fr > fg) | usize::from(fg > fb) << 1 | usize::from(fr > fb) << 2;
        let (first, second) = TETRAHEDRA[case];
        let strides = [1, self.size, self.size * self.size];
        let c1 = base + strides[first as usize];
        let c2 = c1 + strides[second as usize];
        let hi = fr.max(fg).max(fb);
        let lo = fr.min(fg).min(fb);
        let mid = fr.min(fg).max(fr.max(fg).min(fb)); // the median, exactly
        let t = self.table;
        let (v0, v1, v2, v3) = (
            t[base],
            t[c1],
            t[c2],
            t[base + strides[0] + strides[1] + strides[2]],
        );
        let w = [1.0 - hi, hi - mid, mid - lo, lo];
        let mut out = [0.0f32; 3];
        for c in 0..3 {
            out[c] = w[0] * v0[c] + w[1] * v1[c] + w[2] * v2[c] + w[3] * v3[c];
        }
        [out[0], out[1], out[2]]
    }

    #[inline(always)]
    fn trilinear(&self, idx: [f32; 3]) -> Rgb {
        let (base, [fr, fg, fb]) = self.base(idx);
        let (sr, sg, sb) = (1, self.size, self.size * self.size);
        let t = self.table;
        let lerp = |a: Rgb, b: Rgb, f: f32| {
            [
                a[0] + f * (b[0] - a[0]),
                a[1] + f * (b[1] - a[1]),
                a[2] + f * (b[2] - a[2]),
            ]
        };
        let x00 = lerp(t[base], t[base + sr], fr);
        let x10 = lerp(t[base + sg], t[base + sr + sg], fr);
        let x01 = lerp(t[base + sb], t[base + sr + sb], fr);
        let x11 = lerp(t[base + sg + sb], t[base + sr + sg + sb], fr);
        let y0 = lerp(x00, x10, fg);
        let y1 = lerp(x01, x11, fg);
        let z = lerp(y0, y1, fb);
        [z[0], z[1], z[2]]
    }
}

/// Linear interpolation in each channel's 1D table.
#[inline]
fn shape(shaper: &Shaper, axes: &[Axis; 3], rgb: Rgb) -> Rgb {
    let data = shaper.data();
    let top = data.len() - 2;
    let mut out = [0.0; 3];
    for c in 0..3 {
        let idx = axes[c].index(rgb[c]);
        let i = (idx as usize).min(top);
        let f = idx - i as f32;
        out[c] = data[i][c] + f * (data[i + 1][c] - data[i][c]);
    }
    out
}

#[derive(Debug, Clone, Copy, Default)]
pub struct ApplyOptions {
    pub interpolation: Interpolation,
    /// sRGB-encode linear input before the lookup (Kiln LUTs take sRGB-encoded input).
    pub encode_input_srgb: bool,
    /// 0 means all cores.
    pub threads: usize,
}

/// Applies `lut` to every pixel in place, in parallel over rows of `row_len` pixels.
/// `progress` is called with the number of rows finished so far (from any thread).
pub fn apply_pixels(
    lut: &Lut,
    pixels: &mut [Rgb],
    row_len: usize,
    options: ApplyOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<()> {
    let sampler = Sampler::new(lut, options.interpolation);
    let mut run = || {
        pixels.par_chunks_mut(row_len.max(1) * 16).for_each(|rows| {
            if options.encode_input_srgb {
                for px in rows.iter_mut() {
                    *px = px.map(srgb::encode_f32);
                }
            }
            sampler.sample_slice(rows);
            progress(rows.len() / row_len.max(1));
        })
    };
    if options.threads == 0 {
        run();
    } else {
        rayon::ThreadPoolBuilder::new()
            .num_threads(options.threads)
            .build()
            .map_err(|e| Error::Usage(format!("cannot start {} threads: {e}", options.threads)))?
            .install(run);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(size: usize, max: f32) -> Lut {
        Lut::new(Cube::identity(size, [0.0; 3], [max; 3]).expect("identity"))
    }

    #[test]
    fn identity_lut_is_identity_inside_the_domain() {
        for interp in [Interpolation::Tetrahedral, Interpolation::Trilinear] {
            let lut = identity(17, 2.0);
            let sampler = Sampler::new(&lut, interp);
            let mut rng = fastrand::Rng::with_seed(3);
            for _ in 0..10_000 {
                let v = [rng.f32() * 2.0, rng.f32() * 2.0, rng.f32() * 2.0];
                let out = sampler.sample(v);
                for c in 0..3 {
                    assert!((out[c] - v[c]).abs() < 1e-6, "{interp:?} {v:?} -> {out:?}");
                }
            }
        }
    }

    #[test]
    fn extreme_inputs_give_finite_clamped_results() {
        let lut = identity(5, 2.0);
        let sampler = Sampler::new(&lut, Interpolation::Tetrahedral);
        let cases = [
            (
                [f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
                [0.0, 2.0, 0.0],
            ),
            (
                [-1.0, 1e30, f32::MIN_POSITIVE / 2.0],
                [0.0, 2.0, f32::MIN_POSITIVE / 2.0],
            ),
        ];
        for (input, expected) in cases {
            let out = sampler.sample(input);
            assert_eq!(out, expected, "{input:?}");
        }
    }

    #[test]
    fn tetrahedral_is_exact_on_lattice_nodes_and_diagonals() {
        let mut rng = fastrand::Rng::with_seed(11);
        let data: Vec<Rgb> = (0..27).map(|_| [rng.f32(), rng.f32(), rng.f32()]).collect();
        let lut = Lut::new(Cube::new(3, [0.0; 3], [1.0; 3], data.clone()).expect("cube"));
        let sampler = Sampler::new(&lut, Interpolation::Tetrahedral);
        assert_eq!(sampler.sample([0.5, 0.0, 1.0]), data[1 + 3 * 3 * 2]);
        // On the grey diagonal of a cell, tetrahedral blends only the two diagonal corners.
        let mid = sampler.sample([0.25, 0.25, 0.25]);
        for c in 0..3 {
            let expected = 0.5 * (data[0][c] + data[1 + 3 + 9][c]);
            assert!((mid[c] - expected).abs() < 1e-6);
        }
    }

    #[test]
    fn shaper_feeds_the_cube() {
        // A shaper that squares its input, then an identity cube over [0, 1].
        let table: Vec<Rgb> = (0..1025)
            .map(|i| [(i as f32 / 1024.0).powi(2); 3])
            .collect();
        let mut lut = identity(2, 1.0);
        lut.shaper = Some(Shaper::new([0.0; 3], [1.0; 3], table).expect("shaper"));
        let out = Sampler::new(&lut, Interpolation::Trilinear).sample([0.5, 0.25, 1.0]);
        assert!((out[0] - 0.25).abs() < 1e-6 && (out[1] - 0.0625).abs() < 1e-6 && out[2] == 1.0);
    }

    #[test]
    fn the_block_kernel_equals_the_per_pixel_path_bit_for_bit() {
        let mut rng = fastrand::Rng::with_seed(21);
        let data: Vec<Rgb> = (0..17 * 17 * 17)
            .map(|_| [rng.f32(), rng.f32(), rng.f32()])
            .collect();
        let mut lut = Lut::new(Cube::new(17, [0.0; 3], [2.0; 3], data).expect("cube"));
        let mut pixels: Vec<Rgb> = (0..1000)
            .map(|_| [rng.f32() * 2.4 - 0.2, rng.f32() * 2.0, rng.f32() * 2.0])
            .collect();
        pixels.extend([
            [f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
            [1e30, -1e30, f32::MIN_POSITIVE / 8.0],
            [2.0; 3],
            [0.0; 3],
        ]);
        for with_shaper in [false, true] {
            if with_shaper {
                let table = (0..300)
                    .map(|i| [(i as f32 / 299.0).sqrt() * 2.0; 3])
                    .collect();
                lut.shaper = Some(Shaper::new([0.0; 3], [2.0; 3], table).expect("shaper"));
            }
            let sampler = Sampler::new(&lut, Interpolation::Tetrahedral);
            let mut block = pixels.clone();
            sampler.sample_slice(&mut block);
            for (px, out) in pixels.iter().zip(&block) {
                let one = sampler.sample(*px);
                assert_eq!(
                    one.map(f32::to_bits),
                    out.map(f32::to_bits),
                    "shaper {with_shaper}: {px:?}"
                );
            }
        }
    }
}
