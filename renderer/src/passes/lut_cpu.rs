//! The LUT pass on the CPU, for every frame on a software adapter. There the "GPU" is these
//! same cores running the LUT shader through a rasteriser, and `lut-tools`' SIMD apply of the
//! read-back HDR frame costs about half of that (`cargo bench -p renderer --bench frame`).
//! The result is the GPU pass's within one 8-bit code (`renderer/tests/frame.rs`).
//!
//! A scene frame's HDR frame is read back and sRGB-encoded once, after its scene passes; each
//! LUT-only frame (a new LUT over the last complete HDR frame) after that only samples and
//! quantises.

use std::sync::Arc;

use lut_tools::apply::{Interpolation, Sampler};
use lut_tools::color::srgb;
use lut_tools::lut::{Lut, Rgb};
use rayon::prelude::*;

use super::lut::LutMode;

/// Where frames are graded: the LUT stage of scene frames and of LUT-only frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Grading {
    /// On the CPU where the adapter is a software rasteriser (`wgpu::DeviceType::Cpu`, such as
    /// lavapipe), on the GPU otherwise.
    #[default]
    Auto,
    Gpu,
    Cpu,
}

impl Grading {
    /// Whether frames are graded on the CPU on an adapter of this type.
    pub fn on_cpu(self, device: wgpu::DeviceType) -> bool {
        match self {
            Self::Auto => device == wgpu::DeviceType::Cpu,
            Self::Gpu => false,
            Self::Cpu => true,
        }
    }
}

impl std::str::FromStr for Grading {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "auto" => Ok(Self::Auto),
            "gpu" => Ok(Self::Gpu),
            "cpu" => Ok(Self::Cpu),
            _ => Err(format!("`{text}`: expected auto, gpu or cpu")),
        }
    }
}

/// Pixels per parallel work item: a few rows, small enough to stay in L1/L2 between the
/// sample and the quantise.
const CHUNK: usize = 4096;

/// The HDR frame as the LUT's input: sRGB-encoded RGB, and alpha already in unorm8.
struct Source {
    generation: u64,
    rgb: Vec<Rgb>,
    alpha: Vec<u8>,
}

pub struct CpuLutPass {
    lut: Option<Lut>,
    mode: LutMode,
    /// Built on the first grade after a LUT or mode change.
    sampler: Option<Sampler>,
    /// Half-float bits → the extended sRGB encode the shader applies (NaN stays NaN, so the
    /// sampler sends it to the domain minimum, as the shader does).
    encode: Vec<f32>,
    /// Half-float bits → unorm8, as the Rgba8Unorm target stores the shader's alpha.
    alpha: Vec<u8>,
    source: Option<Source>,
    /// Graded frames, the last one latest, shared with their readers. A buffer no reader holds
    /// any more is graded into again, so a frame costs no 2 MB allocation and no copy.
    finals: Vec<Arc<Vec<[u8; 4]>>>,
}

/// Graded frames kept for reuse; past that, a buffer that readers still hold is left to them.
const KEPT_FINALS: usize = 4;

impl Default for CpuLutPass {
    fn default() -> Self {
        Self::new()
    }
}

impl CpuLutPass {
    pub fn new() -> Self {
        let halves = || (0..=u16::MAX).map(|bits| half::f16::from_bits(bits).to_f32());
        Self {
            lut: None,
            mode: LutMode::Tetrahedral,
            sampler: None,
            encode: halves().map(encode_like_the_shader).collect(),
            alpha: halves().map(to_unorm8).collect(),
            source: None,
            finals: Vec::new(),
        }
    }

    pub fn set_lut(&mut self, lut: &Lut) {
        self.lut = Some(lut.clone());
        self.sampler = None;
    }

    pub fn set_mode(&mut self, mode: LutMode) {
        if mode != self.mode {
            self.mode = mode;
            self.sampler = None;
        }
    }

    /// Whether the HDR frame of scene frame `generation` is already encoded.
    pub fn has_source(&self, generation: u64) -> bool {
        self.source
            .as_ref()
            .is_some_and(|s| s.generation == generation)
    }

    /// Takes scene frame `generation`'s HDR frame: Rgba16Float texels, little-endian, `width`
    /// to a row, rows `pitch` bytes apart.
    pub fn set_source(&mut self, generation: u64, texels: &[u8], pitch: usize, width: usize) {
        let mut source = self.source.take().unwrap_or(Source {
            generation,
            rgb: Vec::new(),
            alpha: Vec::new(),
        });
        source.generation = generation;
        let height = texels.len().div_ceil(pitch.max(1));
        source.rgb.resize(width * height, [0.0; 3]);
        source.alpha.resize(width * height, 0);
        let (encode, alpha) = (&self.encode, &self.alpha);
        let half = |t: &[u8], c: usize| usize::from(u16::from_le_bytes([t[2 * c], t[2 * c + 1]]));
        source
            .rgb
            .par_chunks_mut(width.max(1))
            .zip(source.alpha.par_chunks_mut(width.max(1)))
            .zip(texels.par_chunks(pitch.max(1)))
            .for_each(|((rgb, a), line)| {
                for ((px, a), t) in rgb.iter_mut().zip(a).zip(line.chunks_exact(8)) {
                    *px = [encode[half(t, 0)], encode[half(t, 1)], encode[half(t, 2)]];
                    *a = alpha[half(t, 3)];
                }
            });
        self.source = Some(source);
    }

    /// Grades the source frame through the LUT into RGBA8, as the GPU pass writes its target,
    /// and returns it. `None` before a LUT and a source are set.
    pub fn grade(&mut self) -> Option<Arc<Vec<[u8; 4]>>> {
        let lut = self.lut.as_ref()?;
        let source = self.source.as_ref()?;
        let mode = self.mode;
        let sampler = self.sampler.get_or_insert_with(|| {
            let interpolation = match mode {
                LutMode::Tetrahedral => Interpolation::Tetrahedral,
                LutMode::Trilinear => Interpolation::Trilinear,
            };
            Sampler::new(lut, interpolation)
        });
        let sampler = &*sampler;
        // Only this thread hands out clones, so a buffer held by nobody else stays so.
        let mut buffer = match self.finals.iter().position(|f| Arc::strong_count(f) == 1) {
            Some(i) => self.finals.swap_remove(i),
            None => Arc::default(),
        };
        let out = Arc::make_mut(&mut buffer);
        out.resize(source.rgb.len(), [0; 4]);
        out.par_chunks_mut(CHUNK)
            .zip(source.rgb.par_chunks(CHUNK))
            .zip(source.alpha.par_chunks(CHUNK))
            .for_each_init(
                || Vec::with_capacity(CHUNK),
                |work: &mut Vec<Rgb>, ((out, rgb), alpha)| {
                    work.clear();
                    work.extend_from_slice(rgb);
                    sampler.sample_slice(work);
                    quantise(out, work, alpha);
                },
            );
        if self.finals.len() >= KEPT_FINALS {
            self.finals.remove(0);
        }
        self.finals.push(buffer.clone());
        Some(buffer)
    }

    /// The last graded frame (empty before the first).
    pub fn final_frame(&self) -> Arc<Vec<[u8; 4]>> {
        self.finals.last().cloned().unwrap_or_default()
    }
}

/// The shader's `srgb_encode` in f64: linear below 0.0031308, the curve above, +Inf kept.
fn encode_like_the_shader(x: f32) -> f32 {
    if x.is_nan() || x == f32::INFINITY {
        return x;
    }
    srgb::encode_f32(x)
}

/// Graded RGB and alpha to RGBA8, as the GPU stores the pass's output. Compiled for AVX2 as
/// well, where the CPU has it: with SSE2 alone the channel interleave is scalar.
fn quantise(out: &mut [[u8; 4]], rgb: &[Rgb], alpha: &[u8]) {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        #[allow(unsafe_code)]
        unsafe {
            quantise_avx2(out, rgb, alpha)
        };
        return;
    }
    quantise_portable(out, rgb, alpha);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn quantise_avx2(out: &mut [[u8; 4]], rgb: &[Rgb], alpha: &[u8]) {
    quantise_portable(out, rgb, alpha);
}

#[inline(always)]
fn quantise_portable(out: &mut [[u8; 4]], rgb: &[Rgb], alpha: &[u8]) {
    for ((o, v), a) in out.iter_mut().zip(rgb).zip(alpha) {
        *o = [to_unorm8(v[0]), to_unorm8(v[1]), to_unorm8(v[2]), *a];
    }
}

/// A float to unorm8 as a GPU stores it: clamped to [0, 1], scaled, rounded to nearest even.
/// Adding 2^23 puts the rounded integer in the low mantissa bits, which vectorises where a
/// float-to-int cast does not; NaN (kept by the clamp) comes out as 0.
#[inline(always)]
fn to_unorm8(v: f32) -> u8 {
    ((v.clamp(0.0, 1.0) * 255.0 + 8_388_608.0).to_bits() & 0xff) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(x: f32) -> usize {
        usize::from(half::f16::from_f32(x).to_bits())
    }

    #[test]
    fn the_encode_table_follows_the_shader_at_its_edges() {
        let pass = CpuLutPass::new();
        assert_eq!(pass.encode[bits(0.0)], 0.0);
        assert_eq!(pass.encode[bits(1.0)], 1.0);
        assert!((pass.encode[bits(-0.5)] - -0.5 * 12.92).abs() < 1e-5);
        assert_eq!(pass.encode[bits(f32::INFINITY)], f32::INFINITY);
        assert!(pass.encode[bits(f32::NAN)].is_nan());
        assert!((pass.encode[bits(2.0)] - srgb::encode_f32(2.0)).abs() < 1e-7);
        assert_eq!(pass.alpha[bits(1.0)], 255);
        assert_eq!(pass.alpha[bits(-1.0)], 0);
        assert_eq!(pass.alpha[bits(f32::NAN)], 0);
    }

    #[test]
    fn an_identity_lut_grades_to_the_encoded_frame() {
        let mut pass = CpuLutPass::new();
        assert!(pass.grade().is_none(), "graded with no LUT or source");
        let identity = lut_tools::lut::Cube::identity(17, [0.0; 3], [1.0; 3]).expect("identity");
        pass.set_lut(&Lut::new(identity));
        let texels: Vec<[u16; 4]> = (0..10_000)
            .map(|i| {
                let v = i as f32 / 10_000.0;
                [v, 1.0 - v, v * v, 1.0].map(|c| half::f16::from_f32(c).to_bits())
            })
            .collect();
        // 100 texels to a row, rows padded to 1024 bytes.
        let mut bytes = Vec::new();
        for row in texels.chunks(100) {
            bytes.extend(row.iter().flatten().flat_map(|h| h.to_le_bytes()));
            bytes.resize(bytes.len() + 1024 - 800, 0xff);
        }
        pass.set_source(1, &bytes, 1024, 100);
        assert!(pass.has_source(1) && !pass.has_source(2));
        let graded = pass.grade().expect("graded");
        for (t, g) in texels.iter().zip(graded.iter()) {
            for c in 0..3 {
                let expected = srgb::encode_f32(half::f16::from_bits(t[c]).to_f32());
                assert!(
                    (f32::from(g[c]) - expected * 255.0).abs() <= 0.5 + 1e-3,
                    "{t:?} -> {g:?}"
                );
            }
            assert_eq!(g[3], 255);
        }
    }

    /// A frame a reader still holds is never graded over; one nobody holds is reused.
    #[test]
    fn a_held_frame_is_kept_and_a_released_one_reused() {
        let mut pass = CpuLutPass::new();
        let identity = lut_tools::lut::Cube::identity(2, [0.0; 3], [1.0; 3]).expect("identity");
        pass.set_lut(&Lut::new(identity));
        let half_bits = |v: f32| half::f16::from_f32(v).to_bits().to_le_bytes();
        let texel = |v: f32| {
            [v, v, v, 1.0]
                .iter()
                .flat_map(|&c| half_bits(c))
                .collect::<Vec<u8>>()
        };
        pass.set_source(1, &texel(0.25), 8, 1);
        let held = pass.grade().expect("graded");
        let first = held[0];
        pass.set_source(2, &texel(1.0), 8, 1);
        let second = pass.grade().expect("graded");
        assert_eq!(held[0], first, "the held frame changed");
        assert_ne!(second[0], first);
        assert!(!Arc::ptr_eq(&held, &second));
        assert!(Arc::ptr_eq(&pass.final_frame(), &second));
        let released = Arc::as_ptr(&held);
        drop(held);
        drop(second);
        let third = pass.grade().expect("graded");
        assert!(
            pass.finals.iter().any(|f| Arc::as_ptr(f) == released)
                || Arc::as_ptr(&third) == released,
            "the released buffer was dropped instead of kept"
        );
        assert!(
            pass.finals.len() <= 2,
            "{} buffers for two frames",
            pass.finals.len()
        );
    }
}
