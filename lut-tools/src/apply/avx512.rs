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

use super::simd::{self, lane_ops, load_entry, Blocks, Isa, Layout, PaddedCube, SimdLut, ENTRY};
use crate::lut::Rgb;

/// Pixels per step.
const LANES: usize = 16;

/// Proof that the CPU has AVX-512F: only [`Isa::detect`] makes one.
#[derive(Clone, Copy)]
pub struct Avx512(());

/// The AVX-512 kernel.
pub type Avx512Lut = SimdLut<Avx512>;

// Shaped like `unsafe impl Isa for Avx2` (and `duplicates` pairs them): the intrinsics named
// here are what the two ISAs differ by, and all the rest is shared through the trait.
// SAFETY: `detect` makes a token only where the CPU has AVX-512F, all that the ops and the
// kernel use.
#[allow(unsafe_code)]
unsafe impl Isa for Avx512 {
    const LAYOUT: Layout = Layout::Packed;
    type F = __m512;
    type I = __m512i;

    fn detect() -> Option<Self> {
        is_x86_feature_detected!("avx512f").then_some(Self(()))
    }

    lane_ops! {
        _mm512_set1_ps, _mm512_setzero_ps, _mm512_add_ps, _mm512_sub_ps, _mm512_mul_ps,
        _mm512_fmadd_ps, _mm512_min_ps, _mm512_max_ps, _mm512_set1_epi32, _mm512_min_epi32,
        _mm512_cvttps_epi32, _mm512_cvtepi32_ps
    }

    /// Two gathers: each node, and the next.
    #[inline(always)]
    #[allow(unsafe_code)]
    unsafe fn node_pairs(self, curve: &[f32], node: __m512i) -> (__m512, __m512) {
        // SAFETY (the intrinsics): `self` proves AVX-512F; the gathers read `curve[node]` and
        // `curve[node + 1]`, within it by the caller's contract.
        unsafe {
            if cfg!(debug_assertions) {
                let mut at = [0i32; LANES];
                _mm512_storeu_si512(at.as_mut_ptr().cast(), node);
                for at in at.map(|a| a as usize) {
                    assert!(at + 2 <= curve.len(), "shaper node {at} of {}", curve.len());
                }
            }
            let curve = curve.as_ptr();
            (
                _mm512_i32gather_ps::<4>(node, curve.cast()),
                _mm512_i32gather_ps::<4>(node, curve.add(1).cast()),
            )
        }
    }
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
    pub fn run(&self, pixels: &mut [Rgb]) {
        self.run_groups::<LANES, 128, 1024, LANES>(pixels);
    }

    /// Pass 2 for group `g` of the block: its sixteen pixels, four at a time, blended from the
    /// staged corners and weights.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn blend<const B: usize, const TRILINEAR: bool>(
        &self,
        table: &[f32],
        spread: __m512i,
        staged: &Staged<B>,
        g: usize,
        group: &mut [Rgb; LANES],
    ) {
        let n = self.cube.size;
        let axis = [1, n, n * n].map(|s| s * ENTRY);
        let diagonal = axis[0] + axis[1] + axis[2];
        let (corner, weight) = (&staged.corner, &staged.weight);
        let flat = group.as_flattened_mut();
        for quad in 0..LANES / 4 {
            let j = g * LANES + quad * 4;
            let four = |c: &[i32; B]| -> [usize; 4] { std::array::from_fn(|k| c[j + k] as usize) };
            let c0 = four(&corner[0]);
            // SAFETY: every cell coordinate was clamped to 0..=N-2 in pass 1, so
            // c0 <= 3·(N-2)(1+N+N²) and c0 + diagonal <= 3·(N³-1) (every corner of the
            // cell lies between the two): each 4-lane load starts at an entry and ends
            // at most one float past the last one, which is the padding.
            #[allow(unsafe_code)]
            let entries = |at: [usize; 4]| unsafe {
                let v = _mm512_castps128_ps512(load_entry(table, at[0]));
                let v = _mm512_insertf32x4::<1>(v, load_entry(table, at[1]));
                let v = _mm512_insertf32x4::<2>(v, load_entry(table, at[2]));
                _mm512_insertf32x4::<3>(v, load_entry(table, at[3]))
            };
            let weights = |w: &[f32; B]| {
                let four = &w[j..j + 4];
                // SAFETY: `four` holds four f32.
                #[allow(unsafe_code)]
                let v = unsafe { _mm_loadu_ps(four.as_ptr()) };
                _mm512_permutexvar_ps(spread, _mm512_castps128_ps512(v))
            };
            let v = if TRILINEAR {
                let fractions = [
                    weights(&weight[0]),
                    weights(&weight[1]),
                    weights(&weight[2]),
                ];
                let corner = |offset: usize| entries(c0.map(|c| c + offset));
                simd::trilinear(self.isa, corner, axis, fractions)
            } else {
                let weights = weight.each_ref().map(weights);
                let corners = [
                    entries(c0),
                    entries(four(&corner[1])),
                    entries(four(&corner[2])),
                    entries(c0.map(|c| c + diagonal)),
                ];
                simd::tetrahedral_blend(self.isa, weights, corners)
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

// The trait method's signature, which each kernel's implementation repeats.
impl Blocks<LANES> for Avx512Lut {
    /// `B` pixels (`B / 16` groups) to a block.
    #[target_feature(enable = "avx512f")]
    #[allow(unsafe_code)]
    unsafe fn run_blocks<'a, const B: usize, const TRILINEAR: bool>(
        &self,
        groups: impl Iterator<Item = &'a mut [Rgb; LANES]>,
    ) {
        let (isa, shaper) = (self.isa, self.shaper.as_ref());
        let pass1 = Pass1::new(&self.cube);
        let table = self.cube.table();
        let spread = load_lanes(&SPREAD);
        let mut staged = Staged::<B> {
            corner: [[0i32; B]; 3],
            weight: [[0.0f32; B]; 4],
        };
        let mut block: Vec<&mut [Rgb; LANES]> = Vec::with_capacity(B / LANES);
        let mut groups = groups.peekable();
        while groups.peek().is_some() {
            block.clear();
            block.extend(groups.by_ref().take(B / LANES));
            // Pass 1 is written out here: as a function of its own it is too large for the
            // compiler to inline, and the call would take its constants out of registers.
            for (g, group) in block.iter().enumerate() {
                let [red, green, blue] = pass1.split_channels(group);
                let (ir, fr) = pass1.cell(simd::shape(isa, shaper, red, 0), 0);
                let (ig, fg) = pass1.cell(simd::shape(isa, shaper, green, 1), 1);
                let (ib, fb) = pass1.cell(simd::shape(isa, shaper, blue, 2), 2);
                let base = pass1.base(ir, ig, ib);
                let at = g * LANES;
                store_i32(&mut staged.corner[0], at, base);
                if TRILINEAR {
                    for (w, f) in staged.weight.iter_mut().zip([fr, fg, fb]) {
                        store_f32(w, at, f);
                    }
                    continue;
                }
                let [c1, c2] = pass1.corners(base, [fr, fg, fb]);
                store_i32(&mut staged.corner[1], at, c1);
                store_i32(&mut staged.corner[2], at, c2);
                let weights = simd::tetrahedral_weights(isa, [fr, fg, fb]);
                for (w, v) in staged.weight.iter_mut().zip(weights) {
                    store_f32(w, at, v);
                }
            }
            for (g, group) in block.iter_mut().enumerate() {
                self.blend::<B, TRILINEAR>(table, spread, &staged, g, group);
            }
        }
    }
}

/// Pass 1's output for a block of `B` pixels.
struct Staged<const B: usize> {
    /// The tetrahedron's first three corners (the fourth is the first plus the diagonal), or
    /// trilinear's cell, as float offsets into the table.
    corner: [[i32; B]; 3],
    /// The tetrahedron's four weights (trilinear: the three fractions).
    weight: [[f32; B]; 4],
}

/// What pass 1 needs of the cube, in vectors.
struct Pass1 {
    min: [__m512; 3],
    scale: [__m512; 3],
    last: __m512,
    top: __m512i,
    /// Floats from a corner to the next along red, green and blue.
    stride: [__m512i; 3],
    /// The permutes that split the channels (see `deinterleave`).
    split: [(__m512i, __m512i); 3],
}

impl Pass1 {
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn new(cube: &PaddedCube) -> Self {
        let n = cube.size as i32;
        Self {
            min: cube.min.map(|m| _mm512_set1_ps(m)),
            scale: cube.scale.map(|s| _mm512_set1_ps(s)),
            last: _mm512_set1_ps((cube.size - 1) as f32),
            top: _mm512_set1_epi32(n - 2),
            stride: [1, n, n * n].map(|s| _mm512_set1_epi32(s * ENTRY as i32)),
            split: DEINTERLEAVE.map(|(ab, c)| (load_lanes(&ab), load_lanes(&c))),
        }
    }

    /// A group's red, green and blue.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn split_channels(&self, group: &[Rgb; LANES]) -> [__m512; 3] {
        let p = group.as_flattened().as_ptr();
        // SAFETY: `p` points to the group's 48 floats, and each load reads sixteen of them.
        #[allow(unsafe_code)]
        let (a, b, c) = unsafe {
            (
                _mm512_loadu_ps(p),
                _mm512_loadu_ps(p.add(16)),
                _mm512_loadu_ps(p.add(32)),
            )
        };
        self.split
            .map(|(ab, with_c)| _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, ab, b), with_c, c))
    }

    /// Channel `ch`'s cell and fraction. `max(v, 0)` returns 0 for NaN (the second operand), so
    /// NaN goes to the domain minimum, as in the portable kernel.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn cell(&self, x: __m512, ch: usize) -> (__m512i, __m512) {
        let v = _mm512_mul_ps(_mm512_sub_ps(x, self.min[ch]), self.scale[ch]);
        let v = _mm512_min_ps(_mm512_max_ps(v, _mm512_setzero_ps()), self.last);
        let whole = _mm512_min_epi32(_mm512_cvttps_epi32(v), self.top);
        (whole, _mm512_sub_ps(v, _mm512_cvtepi32_ps(whole)))
    }

    /// The cell's offset in the table.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn base(&self, ir: __m512i, ig: __m512i, ib: __m512i) -> __m512i {
        let [sr, sg, sb] = self.stride;
        _mm512_add_epi32(
            _mm512_mullo_epi32(ir, sr),
            _mm512_add_epi32(_mm512_mullo_epi32(ig, sg), _mm512_mullo_epi32(ib, sb)),
        )
    }

    /// The tetrahedron's second and third corners: `base` plus the first step, and plus the
    /// second.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn corners(&self, base: __m512i, [fr, fg, fb]: [__m512; 3]) -> [__m512i; 2] {
        // The AVX2 kernel's selection (`duplicates` pairs the two), written again because here
        // it is in mask registers: `Isa` leaves comparisons and masks to each kernel.
        let [sr, sg, sb] = self.stride;
        let rg = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fr, fg);
        let gb = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fg, fb);
        let rb = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(fr, fb);
        // First step: red if it is the largest, else green if it beats blue, else blue.
        let first = _mm512_mask_blend_epi32(rg & rb, _mm512_mask_blend_epi32(!rg & gb, sb, sg), sr);
        // Second step: red if it is the median, else green if it is, else blue.
        let second =
            _mm512_mask_blend_epi32(rg ^ rb, _mm512_mask_blend_epi32(!(rg ^ gb), sb, sg), sr);
        let c1 = _mm512_add_epi32(base, first);
        [c1, _mm512_add_epi32(c1, second)]
    }
}

#[target_feature(enable = "avx512f")]
#[inline]
fn load_lanes(v: &[i32; LANES]) -> __m512i {
    // SAFETY: `v` holds sixteen i32.
    #[allow(unsafe_code)]
    unsafe {
        _mm512_loadu_si512(v.as_ptr().cast())
    }
}

// `store_i32` and `store_f32` differ only in the lane type and its intrinsic: two short
// functions read more plainly than a trait over the two types.
/// Stores sixteen i32 to `dst[at..]`.
#[target_feature(enable = "avx512f")]
#[inline]
fn store_i32<const B: usize>(dst: &mut [i32; B], at: usize, v: __m512i) {
    let lanes = &mut dst[at..at + LANES];
    // SAFETY: `lanes` holds sixteen i32.
    #[allow(unsafe_code)]
    unsafe {
        _mm512_storeu_si512(lanes.as_mut_ptr().cast(), v)
    };
}

/// Stores sixteen f32 to `dst[at..]`.
#[target_feature(enable = "avx512f")]
#[inline]
fn store_f32<const B: usize>(dst: &mut [f32; B], at: usize, v: __m512) {
    let lanes = &mut dst[at..at + LANES];
    // SAFETY: `lanes` holds sixteen f32.
    #[allow(unsafe_code)]
    unsafe {
        _mm512_storeu_ps(lanes.as_mut_ptr(), v)
    };
}
