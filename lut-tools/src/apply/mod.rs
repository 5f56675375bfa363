//! Applying a LUT on the CPU, tetrahedral or trilinear, one pixel at a time in f32.
//!
//! Out-of-domain inputs clamp to the domain and NaN maps to the domain minimum (as OpenColorIO
//! does), so every finite LUT gives a finite output for every input, including ±Inf.

// Each unsafe operation in an unsafe function states its own reason.
#![deny(unsafe_op_in_unsafe_fn)]

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod block;
#[cfg(target_arch = "x86_64")]
mod simd;

use rayon::prelude::*;

use crate::color::srgb;
use crate::error::{Error, Result};
use crate::lut::{Cube, Lut, Rgb};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Interpolation {
    #[default]
    Tetrahedral,
    Trilinear,
}

/// A LUT ready to sample with the widest kernel the CPU has for the interpolation: AVX-512,
/// else AVX2 with FMA, else the portable block kernel. Only the chosen kernel builds its table.
pub struct Sampler {
    kernel: Kernel,
}

/// Each runs the LUT's shaper itself.
enum Kernel {
    #[cfg(target_arch = "x86_64")]
    Avx512(avx512::Avx512Lut),
    #[cfg(target_arch = "x86_64")]
    Avx2(avx2::Avx2Lut),
    Portable(block::BlockKernel),
}

impl Sampler {
    pub fn new(lut: &Lut, interpolation: Interpolation) -> Self {
        let (cube, shaper) = (&lut.cube, lut.shaper.as_ref());
        let trilinear = interpolation == Interpolation::Trilinear;
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(k) = avx512::Avx512Lut::new(cube, shaper, trilinear) {
                return Self {
                    kernel: Kernel::Avx512(k),
                };
            }
            if let Some(k) = avx2::Avx2Lut::new(cube, shaper, trilinear) {
                return Self {
                    kernel: Kernel::Avx2(k),
                };
            }
        }
        Self {
            kernel: Kernel::Portable(block::BlockKernel::new(cube, shaper, trilinear)),
        }
    }

    /// One lookup. For many, [`Sampler::sample_slice`] is far faster.
    pub fn sample(&self, rgb: Rgb) -> Rgb {
        let mut one = [rgb];
        self.sample_slice(&mut one);
        one[0]
    }

    /// Samples every pixel in place.
    pub fn sample_slice(&self, pixels: &mut [Rgb]) {
        match &self.kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512(k) => k.run(pixels),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2(k) => k.run(pixels),
            Kernel::Portable(k) => k.run(pixels),
        }
    }
}

/// `lut` sampled at the nodes of a `size`³ lattice over its input domain, as OpenColorIO's Baker
/// samples a transform: the shaper, where there is one, is folded into the new cube.
pub fn resample(lut: &Lut, size: usize, interpolation: Interpolation) -> Result<Lut> {
    let (lo, hi) = lut.input_domain();
    let nodes = Cube::identity(size, lo, hi)?;
    let mut data = nodes.data().to_vec();
    Sampler::new(lut, interpolation).sample_slice(&mut data);
    let mut out = Lut::new(Cube::new(size, lo, hi, data)?);
    out.title.clone_from(&lut.title);
    Ok(out)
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
    Sampler::new(lut, options.interpolation).apply(
        pixels,
        row_len,
        options.encode_input_srgb,
        options.threads,
        progress,
    )
}

impl Sampler {
    /// [`apply_pixels`] with this sampler, for callers that apply one LUT many times.
    pub fn apply(
        &self,
        pixels: &mut [Rgb],
        row_len: usize,
        encode_input_srgb: bool,
        threads: usize,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<()> {
        let rows_per_chunk = row_len.max(1) * 16;
        let apply_rows = |rows: &mut [Rgb]| {
            if encode_input_srgb {
                srgb::encode_f32_slice(rows.as_flattened_mut());
            }
            self.sample_slice(rows);
            progress(rows.len() / row_len.max(1));
        };
        let run = |pixels: &mut [Rgb]| pixels.par_chunks_mut(rows_per_chunk).for_each(apply_rows);
        match threads {
            0 => run(pixels),
            // On the calling thread: a pool of one would move the image to another core's cache.
            1 => pixels.chunks_mut(rows_per_chunk).for_each(apply_rows),
            n => rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Usage(format!("cannot start {n} threads: {e}")))?
                .install(|| run(pixels)),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lut::{Cube, Shaper};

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

    /// The SIMD kernels (those this CPU has) against the portable one, on random cubes with
    /// odd domains, a shaper, lengths that are not a multiple of sixteen, and non-finite inputs.
    type Kernel<'a> = Box<dyn Fn(&mut [Rgb]) + 'a>;

    /// Each SIMD kernel this CPU has for `interpolation`, and the sampler's choice.
    fn simd_kernels(lut: &Lut, interpolation: Interpolation) -> Vec<(&'static str, Kernel<'_>)> {
        let mut kernels: Vec<(&str, Kernel)> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            let trilinear = interpolation == Interpolation::Trilinear;
            if let Some(k) = avx2::Avx2Lut::new(&lut.cube, lut.shaper.as_ref(), trilinear) {
                kernels.push(("avx2", Box::new(move |p| k.run(p))));
            }
            if let Some(k) = avx512::Avx512Lut::new(&lut.cube, lut.shaper.as_ref(), trilinear) {
                kernels.push(("avx512", Box::new(move |p| k.run(p))));
            }
        }
        let sampler = Sampler::new(lut, interpolation);
        kernels.push(("sampler", Box::new(move |p| sampler.sample_slice(p))));
        kernels
    }

    #[test]
    fn every_kernel_agrees_with_the_portable_one() {
        let mut rng = fastrand::Rng::with_seed(5);
        // 47 and 65: tables past L2, which the SIMD kernels run in long blocks.
        for (size, with_shaper, len) in [
            (2, false, 7),
            (17, true, 1001),
            (33, false, 4099),
            (47, true, 4099),
            (65, false, 2003),
        ] {
            let data: Vec<Rgb> = (0..size * size * size)
                .map(|_| [rng.f32(), rng.f32() * 4.0 - 1.0, rng.f32()])
                .collect();
            let mut lut =
                Lut::new(Cube::new(size, [-0.25, 0.0, 0.1], [2.0, 1.0, 1.5], data).expect("cube"));
            // At 17³ one curve for all three channels (their nodes shared); at 47³ two curves,
            // the third channel repeating the first, over different domains.
            if with_shaper {
                let shaper = if size == 17 {
                    let table = (0..64).map(|i| [(i as f32 / 63.0).sqrt(); 3]).collect();
                    Shaper::new([0.0; 3], [2.0; 3], table)
                } else {
                    let table = (0..100)
                        .map(|i| i as f32 / 99.0)
                        .map(|t| [t.sqrt(), t * t, t.sqrt()])
                        .collect();
                    Shaper::new([0.0, -0.5, 0.0], [2.0, 1.5, 2.0], table)
                };
                lut.shaper = Some(shaper.expect("shaper"));
            }
            let special = [
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                -3.0,
                1e30,
                1e-40,
            ];
            let pixels: Vec<Rgb> = (0..len)
                .map(|i| {
                    let mut px = [rng.f32() * 2.6 - 0.3, rng.f32() * 1.2, rng.f32() * 1.6];
                    if i % 97 == 0 {
                        px[i % 3] = special[(i / 97) % special.len()];
                    }
                    px
                })
                .collect();
            let portable = block::BlockKernel::new(&lut.cube, lut.shaper.as_ref(), false);
            let mut expected = pixels.clone();
            portable.run(&mut expected);
            for (name, kernel) in &simd_kernels(&lut, Interpolation::Tetrahedral) {
                let mut got = pixels.clone();
                kernel(&mut got);
                for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
                    for c in 0..3 {
                        assert!(
                            g[c].is_finite() && (g[c] - e[c]).abs() <= 1e-6,
                            "{name}, size {size} pixel {i} {:?}: {g:?} vs {e:?}",
                            pixels[i]
                        );
                    }
                }
            }
            // Trilinear: the SIMD kernels lerp in the portable kernel's order, unfused, so the
            // results are the same bits.
            let mut expected = pixels.clone();
            block::BlockKernel::new(&lut.cube, lut.shaper.as_ref(), true).run(&mut expected);
            for (name, kernel) in &simd_kernels(&lut, Interpolation::Trilinear) {
                let mut got = pixels.clone();
                kernel(&mut got);
                for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
                    assert!(
                        g.map(f32::to_bits) == e.map(f32::to_bits),
                        "{name} trilinear, size {size} pixel {i} {:?}: {g:?} vs {e:?}",
                        pixels[i]
                    );
                }
            }
        }
    }

    /// A cube big enough that its entry offsets pass 2^24 (past what an f32 holds exactly): the
    /// SIMD kernels must still find every entry.
    #[test]
    fn kernels_index_cubes_whose_offsets_pass_f32_precision() {
        let n = 181;
        let data = Cube::identity(n, [0.0; 3], [1.0; 3])
            .expect("identity")
            .data()
            .iter()
            .map(|v| [v[0], v[1] * 0.5, v[2] * v[2]])
            .collect();
        let lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"));
        let mut rng = fastrand::Rng::with_seed(3);
        let pixels: Vec<Rgb> = (0..2003)
            .map(|i| match i {
                0 => [1.0; 3],
                1 => [0.0, 0.0, 1.0],
                _ => [rng.f32(), rng.f32(), 0.9 + 0.1 * rng.f32()],
            })
            .collect();
        for interp in [Interpolation::Tetrahedral, Interpolation::Trilinear] {
            let mut expected = pixels.clone();
            block::BlockKernel::new(&lut.cube, None, interp == Interpolation::Trilinear)
                .run(&mut expected);
            for (name, kernel) in &simd_kernels(&lut, interp) {
                let mut got = pixels.clone();
                kernel(&mut got);
                for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
                    for c in 0..3 {
                        assert!(
                            (g[c] - e[c]).abs() <= 1e-6,
                            "{name} {interp:?}, pixel {i} {:?}: {g:?} vs {e:?}",
                            pixels[i]
                        );
                    }
                }
            }
        }
    }

    /// The AVX2 kernel sends the pixels before a 32-byte boundary through its padded path, so a
    /// slice starting anywhere must give each pixel the bits it gets in the whole image.
    #[test]
    fn a_pixel_does_not_depend_on_where_its_slice_starts() {
        let lut = crate::bake::bake(&crate::Recipe::from_preset("uncharted2-blog"), 17)
            .expect("bake")
            .lut;
        let mut rng = fastrand::Rng::with_seed(9);
        let pixels: Vec<Rgb> = (0..203)
            .map(|_| [rng.f32() * 2.0, rng.f32() * 2.0, rng.f32() * 2.0])
            .collect();
        for interp in [Interpolation::Tetrahedral, Interpolation::Trilinear] {
            for (name, kernel) in &simd_kernels(&lut, interp) {
                let mut whole = pixels.clone();
                kernel(&mut whole);
                for start in 1..12 {
                    for end in [start + 1, start + 9, pixels.len()] {
                        // A sub-slice of one buffer, so that each start has its own alignment.
                        let mut buffer = pixels.clone();
                        kernel(&mut buffer[start..end]);
                        assert!(
                            buffer[start..end]
                                .iter()
                                .zip(&whole[start..end])
                                .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits)),
                            "{name} {interp:?}, pixels {start}..{end}"
                        );
                    }
                }
            }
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
    fn resampling_to_the_same_size_changes_no_bit() {
        let lut = crate::bake::bake(&crate::Recipe::from_preset("uncharted2-blog"), 9)
            .expect("bake")
            .lut;
        for interp in [Interpolation::Tetrahedral, Interpolation::Trilinear] {
            let same = resample(&lut, 9, interp).expect("resample");
            assert_eq!(same.cube.data(), lut.cube.data(), "{interp:?}");
            assert_eq!(same.input_domain(), lut.input_domain());
        }
    }

    #[test]
    fn resampling_folds_the_shaper_into_the_new_cube() {
        // The squaring shaper of `shaper_feeds_the_cube`, before a cube that doubles its input.
        let table: Vec<Rgb> = (0..1025)
            .map(|i| [(i as f32 / 1024.0).powi(2); 3])
            .collect();
        let data = Cube::identity(2, [0.0; 3], [1.0; 3])
            .expect("identity")
            .data()
            .iter()
            .map(|v| v.map(|c| 2.0 * c))
            .collect();
        let mut lut = Lut::new(Cube::new(2, [0.0; 3], [1.0; 3], data).expect("cube"));
        lut.shaper = Some(Shaper::new([0.0; 3], [1.0; 3], table).expect("shaper"));
        let out = resample(&lut, 5, Interpolation::Tetrahedral).expect("resample");
        assert!(out.shaper.is_none());
        assert_eq!(out.cube.size(), 5);
        for (i, v) in out.cube.data().iter().enumerate() {
            let node = [i % 5, i / 5 % 5, i / 25].map(|k| k as f32 / 4.0);
            for c in 0..3 {
                let want = 2.0 * node[c] * node[c];
                assert!((v[c] - want).abs() < 1e-5, "node {node:?}: {v:?}");
            }
        }
    }
}
