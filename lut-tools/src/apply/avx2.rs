//! Tetrahedral and trilinear lookups with AVX2 and FMA, eight pixels to a group (x86-64 only,
//! chosen at run time by `Avx2Lut::new`).
//!
//! A block of groups goes through two passes:
//! - Pass 1 splits a group's interleaved pixels into red, green and blue vectors, runs the
//!   shaper, and computes each pixel's cell, the tetrahedron's corners (Kasson, Nin & Plouffe
//!   1995: the axis with the largest fraction is stepped first) and its four weights, which it
//!   stores transposed to four per pixel. Trilinear stores the cell's base and its three
//!   fractions.
//! - Pass 2 takes two pixels a step, one in each 128-bit lane: four table entries each,
//!   blended with one multiply and three FMAs (trilinear: eight, lerped). The group's eight
//!   pixels go back as three interleaved vectors.
//!
//! Why it is built so:
//! - Pass 1 waits on its own latency, so its dependency chain is kept short: in-lane permutes
//!   rather than lane-crossing ones; the cell in floats (a floor, and the red and green part of
//!   the entry offset from multiplies and FMAs, exact below 2^24) rather than integer multiplies;
//!   no subtraction of a domain minimum of 0; the clamp to the last cell beside the clamp to the
//!   domain rather than after the floor; the median fraction from the min/max pair that the
//!   extremes use.
//! - Pass 2 waits on cache misses on large cubes. Two pixels per 256-bit vector take a third
//!   fewer instructions than one per 4-lane vector. The passes stay apart so that many misses are
//!   in flight at once (staging the next block between the lookups leaves fewer), and the
//!   corners are not prefetched (it does not pay).
//! - The table (`Layout::Lines`) keeps a cell's two red corners in one 64-byte line, so that a
//!   pixel touches fewer distinct lines, for a third more table.
//! - The entries are loaded whole, not gathered: where the Gather Data Sampling mitigation is
//!   on, gathers are microcoded, and even without it, gathering the entries channel by channel
//!   is slower than loading each entry whole.
//! - The shaper's channels share one small table that stays in L1 (`ShaperTable`); a value's
//!   node and the next come in one 8-byte load.
//!
//! The clamps are the portable kernel's, and so are the shaper's and trilinear's arithmetic
//! (unfused), so those give its bits; tetrahedral fuses its multiply-adds and agrees within an
//! ulp or two.

use std::arch::x86_64::*;

use super::block::ShaperTable;
use super::simd::{load_entry, run_padded, Layout, PaddedCube};
use crate::lut::{Cube, Rgb, Shaper};

/// Pass 1's output for one group of eight pixels. Aligned so that none of its 32-byte stores
/// and loads straddles two cache lines.
#[derive(Clone, Copy, Default)]
#[repr(C, align(32))]
struct Staged {
    /// The tetrahedron's first three corners (the fourth is the first plus the diagonal), or
    /// trilinear's cell, as float offsets into the table.
    corner: [[i32; 8]; 3],
    /// Each pixel's four weights side by side (trilinear: its three fractions), in the order
    /// of the pairs pass 2 blends together: pixels (0, 4), (1, 5), (2, 6), (3, 7).
    weight: [[f32; 4]; 8],
}

/// How far ahead of pass 1 the image is prefetched, in floats (128 pixels): the hardware
/// prefetchers alone do not keep up.
const PREFETCH_AHEAD: usize = 384;

pub struct Avx2Lut {
    /// Trilinear instead of tetrahedral in pass 2.
    trilinear: bool,
    shaper: Option<ShaperTable>,
    cube: PaddedCube,
}

impl Avx2Lut {
    /// `None` unless the CPU has AVX2 and FMA. Runs `shaper` first, if given.
    pub fn new(cube: &Cube, shaper: Option<&Shaper>, trilinear: bool) -> Option<Self> {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            return None;
        }
        Some(Self {
            trilinear,
            shaper: shaper.map(ShaperTable::new),
            cube: PaddedCube::new(cube, Layout::Lines),
        })
    }

    pub fn run(&self, pixels: &mut [Rgb]) {
        // The pixels before the first 32-byte boundary go through the padded path, so that each
        // group's three 32-byte loads and stores lie within cache lines (the allocator promises
        // only 16-byte alignment).
        let lead = (0..8)
            .find(|k| (pixels.as_ptr() as usize + 12 * k).is_multiple_of(32))
            .unwrap_or(0)
            .min(pixels.len());
        let (lead, rest) = pixels.split_at_mut(lead);
        self.run_short(lead);
        let mut groups = rest.chunks_exact_mut(8);
        // Short blocks for tables that fit L2 (the staged corners stay in L1), long ones for
        // larger tables, which wait on memory and gain from more misses in flight.
        // SAFETY: `new` returned `Some`, so the CPU has AVX2 and FMA.
        #[allow(unsafe_code)]
        unsafe {
            match (self.cube.fits_l2(), self.trilinear) {
                (true, false) => self.run_blocks::<8, false>(groups.by_ref()),
                (false, false) => self.run_blocks::<128, false>(groups.by_ref()),
                (true, true) => self.run_blocks::<8, true>(groups.by_ref()),
                (false, true) => self.run_blocks::<128, true>(groups.by_ref()),
            }
        }
        self.run_short(groups.into_remainder());
    }

    /// Fewer than eight pixels, padded to a group.
    fn run_short(&self, pixels: &mut [Rgb]) {
        run_padded::<8>(pixels, |group| {
            // SAFETY: as in `run`.
            #[allow(unsafe_code)]
            unsafe {
                if self.trilinear {
                    self.run_blocks::<1, true>(std::iter::once(group))
                } else {
                    self.run_blocks::<1, false>(std::iter::once(group))
                }
            }
        });
    }

    /// Runs every group of exactly eight pixels, `G` groups per block, tetrahedral or
    /// (`TRILINEAR`) trilinear.
    #[target_feature(enable = "avx2,fma")]
    fn run_blocks<'a, const G: usize, const TRILINEAR: bool>(
        &self,
        groups: impl Iterator<Item = &'a mut [Rgb]>,
    ) {
        let n = self.cube.size as i32;
        let last = _mm256_set1_ps((self.cube.size - 1) as f32);
        let top = _mm256_set1_ps((n - 2) as f32);
        let min = self.cube.min.map(|m| _mm256_set1_ps(m));
        let zero_min = self.cube.min == [0.0; 3];
        let scale = self.cube.scale.map(|s| _mm256_set1_ps(s));
        debug_assert_eq!(self.cube.layout, Layout::Lines);
        let axis = self.cube.step;
        let diagonal = axis[0] + axis[1] + axis[2];
        let stride = axis.map(|s| _mm256_set1_epi32(s as i32));
        let stride_ps = stride.map(|s| _mm256_castsi256_ps(s));
        let stride_f = [axis[0], axis[1]].map(|s| _mm256_set1_ps(s as f32));
        // The shaper as `ShaperTable::eval` evaluates it: clamp the node coordinate to the
        // table (NaN to 0: `max` returns its second operand), then v + f·(next − v), unfused.
        let shape = |x: __m256, ch: usize| {
            let Some(s) = &self.shaper else {
                return x;
            };
            let idx = _mm256_mul_ps(
                _mm256_sub_ps(x, _mm256_set1_ps(s.min[ch])),
                _mm256_set1_ps(s.scale[ch]),
            );
            let idx = _mm256_min_ps(
                _mm256_max_ps(idx, _mm256_setzero_ps()),
                _mm256_set1_ps(s.last),
            );
            let node = _mm256_min_epi32(
                _mm256_cvttps_epi32(idx),
                _mm256_set1_epi32(s.segments as i32 - 1),
            );
            let f = _mm256_sub_ps(idx, _mm256_cvtepi32_ps(node));
            let mut nodes = [0i32; 8];
            // SAFETY: `nodes` holds eight i32.
            #[allow(unsafe_code)]
            unsafe {
                _mm256_storeu_si256(nodes.as_mut_ptr().cast(), node)
            };
            let curve = s.curve(ch);
            // A node and the next as 64 bits.
            let pair = |k: usize| {
                let at = nodes[k] as usize;
                debug_assert!(at + 2 <= curve.len(), "shaper node {at} of {}", curve.len());
                // SAFETY: 0 <= node <= segments - 1 (clamped above), so the node and the next
                // are two of the channel's segments + 1 nodes in `curve`.
                #[allow(unsafe_code)]
                unsafe {
                    curve.as_ptr().add(at).cast::<f64>().read_unaligned()
                }
            };
            let lanes = |lo: usize| {
                let two = |k: usize| _mm_castpd_ps(_mm_set_pd(pair(k + 1), pair(k)));
                _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(two(lo)), two(lo + 4))
            };
            // [v0 n0 v1 n1 | v4 n4 v5 n5] and [v2 n2 v3 n3 | v6 n6 v7 n7] (n: the next node).
            let (a, b) = (lanes(0), lanes(2));
            let value = _mm256_shuffle_ps::<0b10_00_10_00>(a, b);
            let next = _mm256_shuffle_ps::<0b11_01_11_01>(a, b);
            _mm256_add_ps(value, _mm256_mul_ps(f, _mm256_sub_ps(next, value)))
        };
        let mut staged = [Staged::default(); G];
        let mut block: Vec<&mut [Rgb]> = Vec::with_capacity(G);
        let mut groups = groups.peekable();
        while groups.peek().is_some() {
            block.clear();
            block.extend(groups.by_ref().take(G));
            for (group, staged) in block.iter().zip(&mut staged) {
                let flat = group.as_flattened();
                debug_assert_eq!(flat.len(), 24);
                // The pixels a block ahead. A prefetch never faults, even past the image's end.
                _mm_prefetch::<_MM_HINT_T0>(flat.as_ptr().wrapping_add(PREFETCH_AHEAD).cast());
                // SAFETY: `flat` holds exactly 24 floats (a group of eight pixels).
                #[allow(unsafe_code)]
                let (a, b, c) = unsafe {
                    let p = flat.as_ptr();
                    let pair = |lo: usize| {
                        _mm256_insertf128_ps::<1>(
                            _mm256_castps128_ps256(_mm_loadu_ps(p.add(lo))),
                            _mm_loadu_ps(p.add(lo + 12)),
                        )
                    };
                    (pair(0), pair(4), pair(8))
                };
                // Per lane: a = [r0 g0 b0 r1], b = [g1 b1 r2 g2], c = [b2 r3 g3 b3] (pixels 4–7
                // likewise in the high lane).
                let red = _mm256_permute_ps::<0b01_10_11_00>(_mm256_blend_ps::<0b0010_0010>(
                    _mm256_blend_ps::<0b0100_0100>(a, b),
                    c,
                ));
                let green = _mm256_permute_ps::<0b10_11_00_01>(_mm256_blend_ps::<0b0100_0100>(
                    _mm256_blend_ps::<0b1001_1001>(a, b),
                    c,
                ));
                let blue = _mm256_permute_ps::<0b11_00_01_10>(_mm256_blend_ps::<0b1001_1001>(
                    _mm256_blend_ps::<0b0010_0010>(a, b),
                    c,
                ));
                // Cell and fraction, in floats: the cell is a whole number, so `v - whole` is
                // exact, the portable kernel's bits. `max(v, 0)`
                // returns 0 for NaN (the second operand), so NaN goes to the domain minimum, as
                // in the portable kernel.
                // `min(v, top)` before the floor is `min(floor(v), top)` for v >= 0.
                let cell = |x: __m256, ch: usize| {
                    // `x - 0` is `x` to the bit (and -0 goes to 0 at the `max`).
                    let x = if zero_min {
                        x
                    } else {
                        _mm256_sub_ps(x, min[ch])
                    };
                    let v = _mm256_mul_ps(x, scale[ch]);
                    let v = _mm256_max_ps(v, _mm256_setzero_ps());
                    let whole = _mm256_floor_ps(_mm256_min_ps(v, top));
                    (whole, _mm256_sub_ps(_mm256_min_ps(v, last), whole))
                };
                let (wr, fr) = cell(shape(red, 0), 0);
                let (wg, fg) = cell(shape(green, 1), 1);
                let (wb, fb) = cell(shape(blue, 2), 2);
                // The entry's offset in its row of lines is 3r + 4·⌊r/4⌋ (`r/4` is exact). Red
                // and green in floats (at most 3·254 + 4·63 + 254·16·64 < 2^24 for the largest
                // cube), blue in integers: its part reaches 254·16·64·256, past what a float
                // holds exactly.
                let line = _mm256_floor_ps(_mm256_mul_ps(wr, _mm256_set1_ps(0.25)));
                let red =
                    _mm256_fmadd_ps(line, _mm256_set1_ps(4.0), _mm256_mul_ps(wr, stride_f[0]));
                let base = _mm256_add_epi32(
                    _mm256_cvttps_epi32(_mm256_fmadd_ps(wg, stride_f[1], red)),
                    _mm256_mullo_epi32(_mm256_cvttps_epi32(wb), stride[2]),
                );
                let store_i = |dst: &mut [i32; 8], v: __m256i| {
                    // SAFETY: `dst` holds eight i32, 32-byte aligned (`Staged`).
                    #[allow(unsafe_code)]
                    unsafe {
                        _mm256_store_si256(dst.as_mut_ptr().cast(), v)
                    };
                };
                // Transposed to one [w0 w1 w2 w3] per pixel: t[k] holds pixels k and k + 4.
                let store_weights = |weight: &mut [[f32; 4]; 8], [w0, w1, w2, w3]: [__m256; 4]| {
                    let a0 = _mm256_unpacklo_ps(w0, w1);
                    let a1 = _mm256_unpackhi_ps(w0, w1);
                    let a2 = _mm256_unpacklo_ps(w2, w3);
                    let a3 = _mm256_unpackhi_ps(w2, w3);
                    let t = [
                        _mm256_shuffle_ps::<0x44>(a0, a2),
                        _mm256_shuffle_ps::<0xEE>(a0, a2),
                        _mm256_shuffle_ps::<0x44>(a1, a3),
                        _mm256_shuffle_ps::<0xEE>(a1, a3),
                    ];
                    for (pair, v) in weight.chunks_exact_mut(2).zip(t) {
                        // SAFETY: `pair` holds eight f32, 32-byte aligned (`Staged`).
                        #[allow(unsafe_code)]
                        unsafe {
                            _mm256_store_ps(pair.as_mut_ptr().cast(), v)
                        };
                    }
                };
                store_i(&mut staged.corner[0], base);
                if TRILINEAR {
                    // The fractions take the weights' place.
                    store_weights(&mut staged.weight, [fr, fg, fb, _mm256_setzero_ps()]);
                    continue;
                }
                let rg = _mm256_cmp_ps::<_CMP_GT_OQ>(fr, fg);
                let gb = _mm256_cmp_ps::<_CMP_GT_OQ>(fg, fb);
                let rb = _mm256_cmp_ps::<_CMP_GT_OQ>(fr, fb);
                // First step: red if it is the largest, else green if it beats blue, else blue.
                let first = _mm256_blendv_ps(
                    _mm256_blendv_ps(stride_ps[2], stride_ps[1], _mm256_andnot_ps(rg, gb)),
                    stride_ps[0],
                    _mm256_and_ps(rg, rb),
                );
                // Second step, and the median fraction: red if it is the median, else green if
                // `rg == gb`, else blue. Ties pick an equal fraction, so the weights are the
                // portable kernel's sorted ones.
                let red_mid = _mm256_xor_ps(rg, rb);
                let blue_mid = _mm256_xor_ps(rg, gb);
                let second = _mm256_blendv_ps(
                    _mm256_blendv_ps(stride_ps[1], stride_ps[2], blue_mid),
                    stride_ps[0],
                    red_mid,
                );
                let (max_rg, min_rg) = (_mm256_max_ps(fr, fg), _mm256_min_ps(fr, fg));
                let hi = _mm256_max_ps(max_rg, fb);
                let lo = _mm256_min_ps(min_rg, fb);
                let mid = _mm256_max_ps(min_rg, _mm256_min_ps(max_rg, fb));
                let c1 = _mm256_add_epi32(base, _mm256_castps_si256(first));
                let c2 = _mm256_add_epi32(
                    base,
                    _mm256_add_epi32(_mm256_castps_si256(first), _mm256_castps_si256(second)),
                );
                store_i(&mut staged.corner[1], c1);
                store_i(&mut staged.corner[2], c2);
                store_weights(
                    &mut staged.weight,
                    [
                        _mm256_sub_ps(_mm256_set1_ps(1.0), hi),
                        _mm256_sub_ps(hi, mid),
                        _mm256_sub_ps(mid, lo),
                        lo,
                    ],
                );
            }
            // Pass 2, two pixels a step, each in its own 128-bit lane: four table entries per
            // pixel, blended with one multiply and three FMAs in the portable kernel's order.
            let t = self.cube.table();
            for (group, staged) in block.iter_mut().zip(&staged) {
                let flat = group.as_flattened_mut();
                let [corner0, corner1, corner2] = &staged.corner;
                let mut out = [_mm256_setzero_ps(); 4];
                for (k, o) in out.iter_mut().enumerate() {
                    let (a, b) = (k, k + 4);
                    // SAFETY: every cell coordinate was clamped to 0..=N-2 above, so c0 is a
                    // cell's base offset and every corner is c0 plus distinct steps: an entry,
                    // from which a 4-lane load stays in the table (`PaddedCube`, `load_entry`).
                    // `staged.weight[2 * k..]` starts with the pair's two records (eight
                    // floats, 32-byte aligned).
                    #[allow(unsafe_code)]
                    unsafe {
                        let entries = |c: [usize; 2]| {
                            _mm256_insertf128_ps::<1>(
                                _mm256_castps128_ps256(load_entry(t, c[0])),
                                load_entry(t, c[1]),
                            )
                        };
                        let c0 = [corner0[a] as usize, corner0[b] as usize];
                        let w = _mm256_load_ps(staged.weight[2 * k..].as_ptr().cast());
                        *o = if TRILINEAR {
                            // The cell's eight corners, all at most `diagonal` past c0, lerped
                            // unfused in the portable kernel's order: the same bits.
                            let at = |offset: usize| entries([c0[0] + offset, c0[1] + offset]);
                            let lerp = |a: __m256, b: __m256, f: __m256| {
                                _mm256_add_ps(a, _mm256_mul_ps(f, _mm256_sub_ps(b, a)))
                            };
                            let fr = _mm256_permute_ps::<0x00>(w);
                            let fg = _mm256_permute_ps::<0x55>(w);
                            let fb = _mm256_permute_ps::<0xAA>(w);
                            let [sr, sg, sb] = axis;
                            let x00 = lerp(at(0), at(sr), fr);
                            let x10 = lerp(at(sg), at(sr + sg), fr);
                            let x01 = lerp(at(sb), at(sr + sb), fr);
                            let x11 = lerp(at(sg + sb), at(sr + sg + sb), fr);
                            lerp(lerp(x00, x10, fg), lerp(x01, x11, fg), fb)
                        } else {
                            let v0 = entries(c0);
                            let v1 = entries([corner1[a] as usize, corner1[b] as usize]);
                            let v2 = entries([corner2[a] as usize, corner2[b] as usize]);
                            let v3 = entries([c0[0] + diagonal, c0[1] + diagonal]);
                            let v = _mm256_mul_ps(_mm256_permute_ps::<0x00>(w), v0);
                            let v = _mm256_fmadd_ps(_mm256_permute_ps::<0x55>(w), v1, v);
                            let v = _mm256_fmadd_ps(_mm256_permute_ps::<0xAA>(w), v2, v);
                            _mm256_fmadd_ps(_mm256_permute_ps::<0xFF>(w), v3, v)
                        };
                    }
                }
                // Per lane, four [r g b _] to [r0 g0 b0 r1] [g1 b1 r2 g2] [b2 r3 g3 b3]; the low
                // lanes hold pixels 0–3 and the high lanes pixels 4–7.
                let [p0, p1, p2, p3] = out;
                let o0 = _mm256_blend_ps::<0b1000_1000>(p0, _mm256_permute_ps::<0>(p1));
                let o1 = _mm256_shuffle_ps::<0b01_00_10_01>(p1, p2);
                let o2 = _mm256_shuffle_ps::<0b10_01_10_00>(
                    _mm256_shuffle_ps::<0b00_00_10_10>(p2, p3),
                    p3,
                );
                // SAFETY: `flat` holds exactly 24 floats.
                #[allow(unsafe_code)]
                unsafe {
                    let q = flat.as_mut_ptr();
                    _mm256_storeu_ps(q, _mm256_permute2f128_ps::<0x20>(o0, o1));
                    _mm256_storeu_ps(q.add(8), _mm256_permute2f128_ps::<0x30>(o2, o0));
                    _mm256_storeu_ps(q.add(16), _mm256_permute2f128_ps::<0x31>(o1, o2));
                }
            }
        }
    }
}
