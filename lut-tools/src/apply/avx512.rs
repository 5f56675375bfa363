//! Tetrahedral and trilinear lookups with AVX-512F, sixteen pixels per step (x86-64 only, chosen
//! at run time by [`Avx512Lut::new`] ahead of the AVX2 and portable kernels).
//!
//! The same two passes as `avx2.rs`, wider:
//! - Pass 1 splits sixteen interleaved pixels into red, green and blue with two two-source
//!   permutes each, runs the 1D shaper if the LUT has one (two gathers per channel, of each
//!   node and the next, the portable kernel's arithmetic), computes cells, corners and weights
//!   sixteen at a time (comparisons give mask registers, so the tetrahedron's steps are two
//!   mask blends each) and stores them. Trilinear stores the cell and its three fractions.
//! - Pass 2 blends four pixels per 512-bit register: each pixel's four table entries go into
//!   its own 128-bit lane (one load and three lane inserts per corner), its weights are spread
//!   over its lane by one permute, and one compress and one masked store write the four
//!   pixels' twelve floats. Per pixel that is seven loads instead of the AVX2 kernel's eleven.
//!   Trilinear loads the cell's eight corners the same way and lerps them in the portable
//!   kernel's order and arithmetic (`a + f·(b − a)`, unfused), so it gives the same bits.
//!
//! The cube's entries are loaded one by one, not gathered, for the reason given in `avx2.rs`; the
//! shaper's nodes are gathered, as a scalar loop over them would cost more than the cube
//! lookup. The clamps are the AVX2 kernel's. The table is packed
//! (`Layout::Packed`: three floats per entry, and one padding float at the end).

use std::arch::x86_64::*;

use super::block::ShaperTable;
use super::simd::{load_entry, run_padded, Layout, PaddedCube, ENTRY};
use crate::lut::{Cube, Rgb, Shaper};

/// Pixels per step.
const LANES: usize = 16;

pub struct Avx512Lut {
    trilinear: bool,
    shaper: Option<ShaperTable>,
    cube: PaddedCube,
}

/// Lane indices of the two permutes that pull channel `ch` out of sixteen interleaved pixels
/// held in three registers `a`, `b`, `c`: the first takes the lanes that lie in `a` or `b`,
/// the second keeps those and takes the rest from `c`.
const fn deinterleave(ch: usize) -> ([i32; LANES], [i32; LANES]) {
    let mut from_ab = [0i32; LANES];
    let mut with_c = [0i32; LANES];
    let mut k = 0;
    while k < LANES {
        let e = 3 * k + ch;
        if e < 32 {
            from_ab[k] = e as i32;
            with_c[k] = k as i32;
        } else {
            with_c[k] = (16 + e - 32) as i32;
        }
        k += 1;
    }
    (from_ab, with_c)
}

const DEINTERLEAVE: [([i32; LANES], [i32; LANES]); 3] =
    [deinterleave(0), deinterleave(1), deinterleave(2)];
/// Spreads four weights over four 128-bit lanes, one each.
const SPREAD: [i32; LANES] = [0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3];

impl Avx512Lut {
    /// `None` unless the CPU has AVX-512F. Runs `shaper` first, if given.
    pub fn new(cube: &Cube, shaper: Option<&Shaper>, trilinear: bool) -> Option<Self> {
        if !is_x86_feature_detected!("avx512f") {
            return None;
        }
        Some(Self {
            trilinear,
            shaper: shaper.map(ShaperTable::new),
            cube: PaddedCube::new(cube, Layout::Packed),
        })
    }

    pub fn run(&self, pixels: &mut [Rgb]) {
        let mut groups = pixels.chunks_exact_mut(LANES);
        // SAFETY: `new` returned `Some`, so the CPU has AVX-512F.
        #[allow(unsafe_code)]
        unsafe {
            match (self.cube.fits_l2(), self.trilinear) {
                (true, false) => self.run_blocks::<128, false>(groups.by_ref()),
                (false, false) => self.run_blocks::<1024, false>(groups.by_ref()),
                (true, true) => self.run_blocks::<128, true>(groups.by_ref()),
                (false, true) => self.run_blocks::<1024, true>(groups.by_ref()),
            }
        }
        run_padded::<LANES>(groups.into_remainder(), |group| {
            let group = std::iter::once(group);
            // SAFETY: as above.
            #[allow(unsafe_code)]
            unsafe {
                if self.trilinear {
                    self.run_blocks::<LANES, true>(group);
                } else {
                    self.run_blocks::<LANES, false>(group);
                }
            }
        });
    }

    /// Runs every group of exactly sixteen pixels, `B / 16` groups per block, tetrahedral or
    /// (`TRILINEAR`) trilinear.
    #[target_feature(enable = "avx512f")]
    fn run_blocks<'a, const B: usize, const TRILINEAR: bool>(
        &self,
        groups: impl Iterator<Item = &'a mut [Rgb]>,
    ) {
        let n = self.cube.size as i32;
        let last = _mm512_set1_ps((self.cube.size - 1) as f32);
        let top = _mm512_set1_epi32(n - 2);
        let min = self.cube.min.map(|m| _mm512_set1_ps(m));
        let scale = self.cube.scale.map(|s| _mm512_set1_ps(s));
        let stride = [1, n, n * n].map(|s| _mm512_set1_epi32(s * ENTRY as i32));
        let axis = [1, self.cube.size, self.cube.size * self.cube.size].map(|s| s * ENTRY);
        let diagonal = axis[0] + axis[1] + axis[2];
        let load_lanes = |v: &[i32; LANES]| {
            // SAFETY: `v` holds sixteen i32.
            #[allow(unsafe_code)]
            unsafe {
                _mm512_loadu_si512(v.as_ptr().cast())
            }
        };
        let split = DEINTERLEAVE.map(|(ab, c)| (load_lanes(&ab), load_lanes(&c)));
        // The shaper as `ShaperTable::eval` evaluates it: clamp the node coordinate to the
        // table (NaN to 0: `max` returns its second operand), then v + f·(next − v), unfused.
        let shape = |x: __m512, ch: usize| {
            let Some(s) = &self.shaper else {
                return x;
            };
            let idx = _mm512_mul_ps(
                _mm512_sub_ps(x, _mm512_set1_ps(s.min[ch])),
                _mm512_set1_ps(s.scale[ch]),
            );
            let idx = _mm512_min_ps(
                _mm512_max_ps(idx, _mm512_setzero_ps()),
                _mm512_set1_ps(s.last),
            );
            let node = _mm512_min_epi32(
                _mm512_cvttps_epi32(idx),
                _mm512_set1_epi32(s.segments as i32 - 1),
            );
            let f = _mm512_sub_ps(idx, _mm512_cvtepi32_ps(node));
            let curve = s.curve(ch);
            if cfg!(debug_assertions) {
                let mut at = [0i32; LANES];
                // SAFETY: `at` holds sixteen i32.
                #[allow(unsafe_code)]
                unsafe {
                    _mm512_storeu_si512(at.as_mut_ptr().cast(), node)
                };
                for at in at.map(|a| a as usize) {
                    assert!(at + 2 <= curve.len(), "shaper node {at} of {}", curve.len());
                }
            }
            // SAFETY: 0 <= node <= segments - 1, so `node` and `node + 1` index the channel's
            // segments + 1 nodes in `curve`.
            #[allow(unsafe_code)]
            let (value, next) = unsafe {
                let curve = curve.as_ptr();
                (
                    _mm512_i32gather_ps::<4>(node, curve.cast()),
                    _mm512_i32gather_ps::<4>(node, curve.add(1).cast()),
                )
            };
            _mm512_add_ps(value, _mm512_mul_ps(f, _mm512_sub_ps(next, value)))
        };
        let spread = load_lanes(&SPREAD);
        let mut corner = [[0i32; B]; 3];
        let mut weight = [[0.0f32; B]; 4];
        let mut block: Vec<&mut [Rgb]> = Vec::with_capacity(B / LANES);
        let mut groups = groups.peekable();
        while groups.peek().is_some() {
            block.clear();
            block.extend(groups.by_ref().take(B / LANES));
            for (g, group) in block.iter().enumerate() {
                let flat = group.as_flattened();
                debug_assert_eq!(flat.len(), 3 * LANES);
                // SAFETY: `flat` holds exactly 48 floats (a group of sixteen pixels).
                #[allow(unsafe_code)]
                let (a, b, c) = unsafe {
                    let p = flat.as_ptr();
                    (
                        _mm512_loadu_ps(p),
                        _mm512_loadu_ps(p.add(16)),
                        _mm512_loadu_ps(p.add(32)),
                    )
                };
                let channel = |ch: usize| {
                    let (ab, with_c) = split[ch];
                    _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, ab, b), with_c, c)
                };
                // Cell and fraction. `max(v, 0)` returns 0 for NaN (the second operand), so NaN
                // goes to the domain minimum, as in the portable kernel.
                let cell = |x: __m512, ch: usize| {
                    let v = _mm512_mul_ps(_mm512_sub_ps(x, min[ch]), scale[ch]);
                    let v = _mm512_min_ps(_mm512_max_ps(v, _mm512_setzero_ps()), last);
                    let whole = _mm512_min_epi32(_mm512_cvttps_epi32(v), top);
                    (whole, _mm512_sub_ps(v, _mm512_cvtepi32_ps(whole)))
                };
                let (ir, fr) = cell(shape(channel(0), 0), 0);
                let (ig, fg) = cell(shape(channel(1), 1), 1);
                let (ib, fb) = cell(shape(channel(2), 2), 2);
                let base = _mm512_add_epi32(
                    _mm512_mullo_epi32(ir, stride[0]),
                    _mm512_add_epi32(
                        _mm512_mullo_epi32(ig, stride[1]),
                        _mm512_mullo_epi32(ib, stride[2]),
                    ),
                );
                let at = g * LANES;
                let store_i = |dst: &mut [i32; B], v: __m512i| {
                    let lanes = &mut dst[at..at + LANES];
                    // SAFETY: `lanes` holds sixteen i32.
                    #[allow(unsafe_code)]
                    unsafe {
                        _mm512_storeu_si512(lanes.as_mut_ptr().cast(), v)
                    };
                };
                let store_f = |dst: &mut [f32; B], v: __m512| {
                    let lanes = &mut dst[at..at + LANES];
                    // SAFETY: `lanes` holds sixteen f32.
                    #[allow(unsafe_code)]
                    unsafe {
                        _mm512_storeu_ps(lanes.as_mut_ptr(), v)
                    };
                };
                store_i(&mut corner[0], base);
                if TRILINEAR {
                    store_f(&mut weight[0], fr);
                    store_f(&mut weight[1], fg);
                    store_f(&mut weight[2], fb);
                    continue;
                }
                let rg = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fr, fg);
                let gb = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fg, fb);
                let rb = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fr, fb);
                // First step: red if it is the largest, else green if it beats blue, else blue.
                let first = _mm512_mask_blend_epi32(
                    rg & rb,
                    _mm512_mask_blend_epi32(!rg & gb, stride[2], stride[1]),
                    stride[0],
                );
                // Second step: red if it is the median, else green if it is, else blue.
                let second = _mm512_mask_blend_epi32(
                    rg ^ rb,
                    _mm512_mask_blend_epi32(!(rg ^ gb), stride[2], stride[1]),
                    stride[0],
                );
                let hi = _mm512_max_ps(_mm512_max_ps(fr, fg), fb);
                let lo = _mm512_min_ps(_mm512_min_ps(fr, fg), fb);
                let mid = _mm512_max_ps(
                    _mm512_min_ps(fr, fg),
                    _mm512_min_ps(_mm512_max_ps(fr, fg), fb),
                );
                let c1 = _mm512_add_epi32(base, first);
                let c2 = _mm512_add_epi32(c1, second);
                store_i(&mut corner[1], c1);
                store_i(&mut corner[2], c2);
                store_f(&mut weight[0], _mm512_sub_ps(_mm512_set1_ps(1.0), hi));
                store_f(&mut weight[1], _mm512_sub_ps(hi, mid));
                store_f(&mut weight[2], _mm512_sub_ps(mid, lo));
                store_f(&mut weight[3], lo);
            }
            let t = self.cube.table();
            for (g, group) in block.iter_mut().enumerate() {
                let flat = group.as_flattened_mut();
                for quad in 0..LANES / 4 {
                    let j = g * LANES + quad * 4;
                    let c0: [usize; 4] = std::array::from_fn(|k| corner[0][j + k] as usize);
                    // SAFETY: every cell coordinate was clamped to 0..=N-2 above, so
                    // c0 <= 3·(N-2)(1+N+N²) and c0 + diagonal <= 3·(N³-1) (every corner of the
                    // cell lies between the two): each 4-lane load starts at an entry and ends
                    // at most one float past the last one, which is the padding.
                    #[allow(unsafe_code)]
                    let entries = |at: [usize; 4]| unsafe {
                        let v = _mm512_castps128_ps512(load_entry(t, at[0]));
                        let v = _mm512_insertf32x4::<1>(v, load_entry(t, at[1]));
                        let v = _mm512_insertf32x4::<2>(v, load_entry(t, at[2]));
                        _mm512_insertf32x4::<3>(v, load_entry(t, at[3]))
                    };
                    let weights = |w: &[f32; B]| {
                        let four = &w[j..j + 4];
                        // SAFETY: `four` holds four f32.
                        #[allow(unsafe_code)]
                        let v = unsafe { _mm_loadu_ps(four.as_ptr()) };
                        _mm512_permutexvar_ps(spread, _mm512_castps128_ps512(v))
                    };
                    let v = if TRILINEAR {
                        let at = |offset: usize| entries(c0.map(|c| c + offset));
                        let lerp = |a: __m512, b: __m512, f: __m512| {
                            _mm512_add_ps(a, _mm512_mul_ps(f, _mm512_sub_ps(b, a)))
                        };
                        let (fr, fg, fb) = (
                            weights(&weight[0]),
                            weights(&weight[1]),
                            weights(&weight[2]),
                        );
                        let [sr, sg, sb] = axis;
                        let x00 = lerp(at(0), at(sr), fr);
                        let x10 = lerp(at(sg), at(sr + sg), fr);
                        let x01 = lerp(at(sb), at(sr + sb), fr);
                        let x11 = lerp(at(sg + sb), at(sr + sg + sb), fr);
                        lerp(lerp(x00, x10, fg), lerp(x01, x11, fg), fb)
                    } else {
                        let c1: [usize; 4] = std::array::from_fn(|k| corner[1][j + k] as usize);
                        let c2: [usize; 4] = std::array::from_fn(|k| corner[2][j + k] as usize);
                        let v = _mm512_mul_ps(weights(&weight[0]), entries(c0));
                        let v = _mm512_fmadd_ps(weights(&weight[1]), entries(c1), v);
                        let v = _mm512_fmadd_ps(weights(&weight[2]), entries(c2), v);
                        _mm512_fmadd_ps(weights(&weight[3]), entries(c0.map(|c| c + diagonal)), v)
                    };
                    // Lanes [r g b _] × 4 to twelve floats, in pixel order.
                    let packed = _mm512_maskz_compress_ps(0x7777, v);
                    let dst = &mut flat[quad * 12..quad * 12 + 12];
                    // SAFETY: `dst` holds twelve floats and the mask writes the first twelve.
                    #[allow(unsafe_code)]
                    unsafe {
                        _mm512_mask_storeu_ps(dst.as_mut_ptr(), 0x0fff, packed)
                    };
                }
            }
        }
    }
}
