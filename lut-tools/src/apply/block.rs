//! The portable kernel of `lut apply`: lookups (after the 1D shaper, if any), a block of pixels
//! at a time, in two passes. It runs where the CPU lacks AVX2 and FMA (see `avx2.rs` and
//! `avx512.rs`), and is the reference that those kernels are tested against.
//!
//! - Pass 1 works on structure-of-arrays copies of the block: lattice cell, fractions, the
//!   tetrahedron and its four weights, all branch-free so that the compiler turns each loop into
//!   SIMD over pixels.
//! - Pass 2 fetches four padded table entries per pixel and blends them, one 4-lane vector op per
//!   term. It is short, so the CPU keeps many cache misses in flight on large cubes.
//!
//! The same code is compiled twice: for the baseline target, and with AVX2 enabled, chosen at run
//! time. Both give bit-identical results (no fused multiply-adds); the SIMD tetrahedral kernels
//! agree with them within an ulp or two, and the SIMD trilinear ones to the bit.

use crate::lut::{Cube, Rgb, Shaper};

const BLOCK: usize = 256;

/// A table entry padded to four lanes and aligned to 16 bytes, so that a lookup is one aligned
/// load that never straddles two cache lines.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Entry([f32; 4]);

/// A 1D shaper in front of the cube, interpolated linearly between nodes. The channels' node
/// values lie in one table, where a channel whose curve repeats an earlier one's shares its
/// nodes: a log2 or sRGB shaper is one curve three times, 16 KB at 4096 nodes instead of 96 KB
/// of per-channel (value, step) pairs, so that it stays in L1 beside the cube. A lookup reads a
/// node and the next together (one 8-byte load in the SIMD kernels) and evaluates
/// `v[i] + f·(v[i+1] − v[i])` in f32.
pub(super) struct ShaperTable {
    pub(super) nodes: Vec<f32>,
    /// Where each channel's nodes start in `nodes`.
    pub(super) start: [usize; 3],
    /// Segments per channel: one fewer than its nodes.
    pub(super) segments: usize,
    pub(super) min: [f32; 3],
    pub(super) scale: [f32; 3],
    /// The last node's index, as f32.
    pub(super) last: f32,
}

impl ShaperTable {
    pub(super) fn new(shaper: &Shaper) -> Self {
        let curve = |c: usize| shaper.data().iter().map(move |v| v[c].to_bits());
        let mut nodes = Vec::with_capacity(3 * shaper.size());
        let mut start = [0; 3];
        for c in 0..3 {
            start[c] = match (0..c).find(|&p| curve(p).eq(curve(c))) {
                Some(p) => start[p],
                None => {
                    nodes.extend(curve(c).map(f32::from_bits));
                    nodes.len() - shaper.size()
                }
            };
        }
        Self {
            nodes,
            start,
            segments: shaper.size() - 1,
            min: shaper.domain_min,
            scale: shaper.node_scale(),
            last: (shaper.size() - 1) as f32,
        }
    }

    /// Channel `c`'s nodes, `segments + 1` of them.
    #[inline(always)]
    pub(super) fn curve(&self, c: usize) -> &[f32] {
        &self.nodes[self.start[c]..][..=self.segments]
    }

    #[inline(always)]
    fn eval(&self, c: usize, v: f32) -> f32 {
        let idx = (v - self.min[c]) * self.scale[c];
        let idx = if idx > 0.0 { idx.min(self.last) } else { 0.0 };
        let i = (idx as usize).min(self.segments - 1);
        let f = idx - i as f32;
        let at = self.start[c] + i;
        let (value, next) = (self.nodes[at], self.nodes[at + 1]);
        value + f * (next - value)
    }
}

pub struct BlockKernel {
    /// Trilinear instead of tetrahedral in pass 2.
    trilinear: bool,
    shaper: Option<ShaperTable>,
    table: Vec<Entry>,
    size: usize,
    min: [f32; 3],
    scale: [f32; 3],
}

impl BlockKernel {
    pub fn new(cube: &Cube, shaper: Option<&Shaper>, trilinear: bool) -> Self {
        let size = cube.size();
        let last = (size - 1) as f32;
        Self {
            trilinear,
            shaper: shaper.map(ShaperTable::new),
            table: cube
                .data()
                .iter()
                .map(|v| Entry([v[0], v[1], v[2], 0.0]))
                .collect(),
            size,
            min: cube.domain_min,
            scale: [0, 1, 2].map(|c| last / (cube.domain_max[c] - cube.domain_min[c])),
        }
    }

    pub fn run(&self, pixels: &mut [Rgb]) {
        // AVX2 without FMA: the portable kernel keeps its unfused results.
        fast_path!(std::arch::is_x86_feature_detected!("avx2") => self.run_avx2(pixels); self.run_generic(pixels))
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2(&self, pixels: &mut [Rgb]) {
        self.run_generic(pixels);
    }

    #[inline(always)]
    fn run_generic(&self, pixels: &mut [Rgb]) {
        let n = self.size as i32;
        let top = n - 2;
        let last = (self.size - 1) as f32;
        let strides = [1, n, n * n];
        let diagonal = (1 + n + n * n) as usize;
        let mut channel = [[0.0f32; BLOCK]; 3];
        let mut cell = [[0i32; BLOCK]; 3];
        let mut frac = [[0.0f32; BLOCK]; 3];
        let mut corner = [[0u32; BLOCK]; 3];
        let mut weight = [[0.0f32; BLOCK]; 4];
        let mut blended = [[0.0f32; 4]; BLOCK];
        for block in pixels.chunks_mut(BLOCK) {
            let len = block.len();
            for (i, px) in block.iter().enumerate() {
                for c in 0..3 {
                    channel[c][i] = px[c];
                }
            }
            if let Some(shaper) = &self.shaper {
                for c in 0..3 {
                    for v in &mut channel[c][..len] {
                        *v = shaper.eval(c, *v);
                    }
                }
            }
            // Cell and fraction per channel. `>`/`<` selects map to SIMD max/min, and send NaN
            // (for which both comparisons are false) to 0.
            for c in 0..3 {
                let (min, scale) = (self.min[c], self.scale[c]);
                for i in 0..len {
                    let v = (channel[c][i] - min) * scale;
                    let v = if v > 0.0 { v } else { 0.0 };
                    let v = if v < last { v } else { last };
                    let whole = v as i32;
                    let whole = if whole < top { whole } else { top };
                    cell[c][i] = whole;
                    frac[c][i] = v - whole as f32;
                }
            }
            if self.trilinear {
                self.blend_trilinear(&cell, &frac, len, &mut blended);
                for (px, v) in block.iter_mut().zip(&blended) {
                    *px = [v[0], v[1], v[2]];
                }
                continue;
            }
            // The tetrahedron: the axis with the largest fraction is stepped first, the median
            // second (Kasson, Nin & Plouffe 1995); weights from the sorted fractions.
            for i in 0..len {
                let (fr, fg, fb) = (frac[0][i], frac[1][i], frac[2][i]);
                let (rg, gb, rb) = (fr > fg, fg > fb, fr > fb);
                let first = if rg && rb {
                    strides[0]
                } else if !rg && gb {
                    strides[1]
                } else {
                    strides[2]
                };
                let second = if rg != rb {
                    strides[0]
                } else if rg == gb {
                    strides[1]
                } else {
                    strides[2]
                };
                let hi = max(max(fr, fg), fb);
                let lo = min(min(fr, fg), fb);
                let mid = max(min(fr, fg), min(max(fr, fg), fb));
                let base = cell[0][i] + n * (cell[1][i] + n * cell[2][i]);
                corner[0][i] = base as u32;
                corner[1][i] = (base + first) as u32;
                corner[2][i] = (base + first + second) as u32;
                weight[0][i] = 1.0 - hi;
                weight[1][i] = hi - mid;
                weight[2][i] = mid - lo;
                weight[3][i] = lo;
            }
            let t = &self.table;
            for i in 0..len {
                let c0 = corner[0][i] as usize;
                let (v0, v1, v2, v3) = (
                    t[c0].0,
                    t[corner[1][i] as usize].0,
                    t[corner[2][i] as usize].0,
                    t[c0 + diagonal].0,
                );
                let (w0, w1, w2, w3) = (weight[0][i], weight[1][i], weight[2][i], weight[3][i]);
                // All four lanes, so that each term is one vector op.
                for c in 0..4 {
                    blended[i][c] = w0 * v0[c] + w1 * v1[c] + w2 * v2[c] + w3 * v3[c];
                }
            }
            for (px, v) in block.iter_mut().zip(&blended) {
                *px = [v[0], v[1], v[2]];
            }
        }
    }
}

impl BlockKernel {
    /// Pass 2 of trilinear: eight entries per pixel, blended axis by axis in the same order as
    /// the per-pixel path (red, then green, then blue), so that both give identical results.
    #[inline(always)]
    fn blend_trilinear(
        &self,
        cell: &[[i32; BLOCK]; 3],
        frac: &[[f32; BLOCK]; 3],
        len: usize,
        out: &mut [[f32; 4]; BLOCK],
    ) {
        let n = self.size;
        let (sr, sg, sb) = (1, n, n * n);
        let t = &self.table;
        let lerp = |a: [f32; 4], b: [f32; 4], f: f32| {
            let mut v = [0.0f32; 4];
            for c in 0..4 {
                v[c] = a[c] + f * (b[c] - a[c]);
            }
            v
        };
        for i in 0..len {
            let base = cell[0][i] as usize + n * (cell[1][i] as usize + n * cell[2][i] as usize);
            let (fr, fg, fb) = (frac[0][i], frac[1][i], frac[2][i]);
            let x00 = lerp(t[base].0, t[base + sr].0, fr);
            let x10 = lerp(t[base + sg].0, t[base + sr + sg].0, fr);
            let x01 = lerp(t[base + sb].0, t[base + sr + sb].0, fr);
            let x11 = lerp(t[base + sg + sb].0, t[base + sr + sg + sb].0, fr);
            out[i] = lerp(lerp(x00, x10, fg), lerp(x01, x11, fg), fb);
        }
    }
}

#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Channels with the same curve share its nodes; each channel evaluates its own curve, as
    /// `v[i] + f·(v[i+1] − v[i])` at its own domain's node coordinate.
    #[test]
    fn shaper_channels_share_repeated_curves_and_evaluate_their_own() {
        let curves = |t: f32| [t.sqrt(), t * t, t.sqrt()];
        let data: Vec<Rgb> = (0..9).map(|i| curves(i as f32 / 8.0)).collect();
        let shaper = Shaper::new([0.0, 1.0, 0.0], [1.0, 3.0, 1.0], data.clone()).expect("shaper");
        let table = ShaperTable::new(&shaper);
        assert_eq!(table.nodes.len(), 2 * 9);
        assert_eq!(table.start, [0, 9, 0]);
        for (c, x) in [(0, 0.3f32), (1, 1.6), (2, 0.3), (1, 3.0), (0, -1.0)] {
            let idx = ((x - shaper.domain_min[c]) * shaper.node_scale()[c]).clamp(0.0, 8.0);
            let i = (idx as usize).min(7);
            let f = idx - i as f32;
            let (v, next) = (data[i][c], data[i + 1][c]);
            assert_eq!(table.eval(c, x), v + f * (next - v), "channel {c} at {x}");
        }
        let same = Shaper::new([0.0; 3], [1.0; 3], vec![[0.5; 3]; 4]).expect("flat");
        assert_eq!(ShaperTable::new(&same).nodes.len(), 4);
    }
}
