//! Tetrahedral and trilinear lookups with AVX2 and FMA, eight pixels to a group (x86-64 only,
//! chosen at run time by `Avx2Lut::new`).
//!
//! A block of groups goes through two passes:
//! - Pass 1 splits a group's interleaved pixels into red, green and blue vectors, runs the
//!   shaper, and computes each pixel's cell, the tetrahedron's corners (Kasson, Nin & Plouffe
//!   1995: the axis with the largest fraction is stepped first) and its four weights, which it
//!   stores transposed to four per pixel. Trilinear stores the cell's base and its three
//!   fractions.
//! - Pass 2 (`blend`) takes two pixels a step, one in each 128-bit lane: four table entries
//!   each, blended with one multiply and three FMAs (trilinear: eight, lerped). The group's eight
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

use super::simd::{self, lane_ops, load_entry, Blocks, Isa, Layout, PaddedCube, SimdLut};
use crate::lut::Rgb;

/// Pixels to a group.
const LANES: usize = 8;

/// How far ahead of pass 1 the image is prefetched, in floats (128 pixels): the hardware
/// prefetchers alone do not keep up.
const PREFETCH_AHEAD: usize = 384;

/// Proof that the CPU has AVX2 and FMA: only [`Isa::detect`] makes one.
#[derive(Clone, Copy)]
pub struct Avx2(());

/// The AVX2 kernel.
pub type Avx2Lut = SimdLut<Avx2>;

// SAFETY: `detect` makes a token only where the CPU has AVX2 and FMA, all that the ops and the
// kernel use.
#[allow(unsafe_code)]
unsafe impl Isa for Avx2 {
    const LAYOUT: Layout = Layout::Lines;
    type F = __m256;
    type I = __m256i;

    fn detect() -> Option<Self> {
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Self(()))
    }

    lane_ops! {
        _mm256_set1_ps, _mm256_setzero_ps, _mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps,
        _mm256_fmadd_ps, _mm256_min_ps, _mm256_max_ps, _mm256_set1_epi32, _mm256_min_epi32,
        _mm256_cvttps_epi32, _mm256_cvtepi32_ps
    }

    /// Each node and the next as one 8-byte load, split into two vectors by two shuffles.
    #[inline(always)]
    #[allow(unsafe_code)]
    unsafe fn node_pairs(self, curve: &[f32], node: __m256i) -> (__m256, __m256) {
        // SAFETY (the intrinsics): `self` proves AVX2 and FMA.
        unsafe {
            let mut nodes = [0i32; LANES];
            _mm256_storeu_si256(nodes.as_mut_ptr().cast(), node);
            let pair = |k: usize| {
                let at = nodes[k] as usize;
                debug_assert!(at + 2 <= curve.len(), "shaper node {at} of {}", curve.len());
                // SAFETY: the caller's contract, `at + 1 < curve.len()`.
                curve.as_ptr().add(at).cast::<f64>().read_unaligned()
            };
            let lanes = |lo: usize| {
                let two = |k: usize| _mm_castpd_ps(_mm_set_pd(pair(k + 1), pair(k)));
                _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(two(lo)), two(lo + 4))
            };
            // [v0 n0 v1 n1 | v4 n4 v5 n5] and [v2 n2 v3 n3 | v6 n6 v7 n7] (n: the next node).
            let (a, b) = (lanes(0), lanes(2));
            (
                _mm256_shuffle_ps::<0b10_00_10_00>(a, b),
                _mm256_shuffle_ps::<0b11_01_11_01>(a, b),
            )
        }
    }
}

impl Avx2Lut {
    pub fn run(&self, pixels: &mut [Rgb]) {
        // The pixels before the first 32-byte boundary go through the padded path, so that each
        // group's three 32-byte loads and stores lie within cache lines (the allocator promises
        // only 16-byte alignment).
        let lead = (0..LANES)
            .find(|k| (pixels.as_ptr() as usize + 12 * k).is_multiple_of(32))
            .unwrap_or(0)
            .min(pixels.len());
        let (lead, rest) = pixels.split_at_mut(lead);
        self.run_short::<LANES, 1>(lead);
        self.run_groups::<LANES, 8, 128, 1>(rest);
    }

    /// Pass 2 for one group: its eight pixels, blended from the staged corners and weights.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn blend<const TRILINEAR: bool>(
        &self,
        table: &[f32],
        staged: &Staged,
        group: &mut [Rgb; LANES],
    ) {
        let step = self.cube.step;
        let diagonal = step[0] + step[1] + step[2];
        let [corner0, corner1, corner2] = &staged.corner;
        let mut out = [_mm256_setzero_ps(); 4];
        for (k, o) in out.iter_mut().enumerate() {
            let pair = |corner: &[i32; LANES]| [corner[k] as usize, corner[k + 4] as usize];
            let c0 = pair(corner0);
            let w = staged.weights(k);
            // SAFETY: every cell coordinate was clamped to 0..=N-2 in pass 1, so c0 is a cell's
            // base offset and every corner is c0 plus distinct steps: an entry, from which a
            // 4-lane load stays in the table (`PaddedCube`).
            #[allow(unsafe_code)]
            let entries = |at: [usize; 2]| unsafe { entry_pair(table, at) };
            *o = if TRILINEAR {
                // The cell's eight corners, all at most `diagonal` past c0.
                let fractions = [
                    _mm256_permute_ps::<0x00>(w),
                    _mm256_permute_ps::<0x55>(w),
                    _mm256_permute_ps::<0xAA>(w),
                ];
                let corner = |offset: usize| entries(c0.map(|c| c + offset));
                simd::trilinear(self.isa, corner, step, fractions)
            } else {
                let weights = [
                    _mm256_permute_ps::<0x00>(w),
                    _mm256_permute_ps::<0x55>(w),
                    _mm256_permute_ps::<0xAA>(w),
                    _mm256_permute_ps::<0xFF>(w),
                ];
                let corners = [
                    entries(c0),
                    entries(pair(corner1)),
                    entries(pair(corner2)),
                    entries(c0.map(|c| c + diagonal)),
                ];
                simd::tetrahedral_blend(self.isa, weights, corners)
            };
        }
        store_pixels(group, out);
    }
}

impl Blocks<LANES> for Avx2Lut {
    /// `G` groups to a block.
    #[target_feature(enable = "avx2,fma")]
    #[allow(unsafe_code)]
    unsafe fn run_blocks<'a, const G: usize, const TRILINEAR: bool>(
        &self,
        groups: impl Iterator<Item = &'a mut [Rgb; LANES]>,
    ) {
        debug_assert_eq!(self.cube.layout, Layout::Lines);
        let (isa, shaper) = (self.isa, self.shaper.as_ref());
        let pass1 = Pass1::new(&self.cube);
        let table = self.cube.table();
        let mut staged = [Staged::default(); G];
        let mut block: Vec<&mut [Rgb; LANES]> = Vec::with_capacity(G);
        let mut groups = groups.peekable();
        while groups.peek().is_some() {
            block.clear();
            block.extend(groups.by_ref().take(G));
            // Pass 1 is written out here: as a function of its own it is too large for the
            // compiler to inline, and the call would take its constants out of registers.
            for (group, staged) in block.iter().zip(&mut staged) {
                // The pixels a block ahead. A prefetch never faults, even past the image's end.
                let ahead = group.as_flattened().as_ptr().wrapping_add(PREFETCH_AHEAD);
                _mm_prefetch::<_MM_HINT_T0>(ahead.cast());
                let [red, green, blue] = split_channels(group);
                let (wr, fr) = pass1.cell(simd::shape(isa, shaper, red, 0), 0);
                let (wg, fg) = pass1.cell(simd::shape(isa, shaper, green, 1), 1);
                let (wb, fb) = pass1.cell(simd::shape(isa, shaper, blue, 2), 2);
                let base = pass1.base(wr, wg, wb);
                staged.store_corner(0, base);
                if TRILINEAR {
                    // The fractions take the weights' place.
                    staged.store_weights([fr, fg, fb, _mm256_setzero_ps()]);
                    continue;
                }
                let [c1, c2] = pass1.corners(base, [fr, fg, fb]);
                staged.store_corner(1, c1);
                staged.store_corner(2, c2);
                staged.store_weights(simd::tetrahedral_weights(isa, [fr, fg, fb]));
            }
            for (group, staged) in block.iter_mut().zip(&staged) {
                self.blend::<TRILINEAR>(table, staged, group);
            }
        }
    }
}

/// Pass 1's output for one group. Aligned so that none of its 32-byte stores and loads
/// straddles two cache lines.
#[derive(Clone, Copy, Default)]
#[repr(C, align(32))]
struct Staged {
    /// The tetrahedron's first three corners (the fourth is the first plus the diagonal), or
    /// trilinear's cell, as float offsets into the table.
    corner: [[i32; LANES]; 3],
    /// Each pixel's four weights side by side (trilinear: its three fractions), in the order
    /// of the pairs pass 2 blends together: pixels (0, 4), (1, 5), (2, 6), (3, 7).
    weight: [[f32; 4]; LANES],
}

impl Staged {
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn store_corner(&mut self, i: usize, v: __m256i) {
        // SAFETY: `corner[i]` holds eight i32, 32-byte aligned (the struct is, and each array
        // is 32 bytes).
        #[allow(unsafe_code)]
        unsafe {
            _mm256_store_si256(self.corner[i].as_mut_ptr().cast(), v)
        };
    }

    /// Stores eight pixels' four weights, transposed to one [w0 w1 w2 w3] per pixel: pair k
    /// holds pixels k and k + 4.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn store_weights(&mut self, [w0, w1, w2, w3]: [__m256; 4]) {
        let a0 = _mm256_unpacklo_ps(w0, w1);
        let a1 = _mm256_unpackhi_ps(w0, w1);
        let a2 = _mm256_unpacklo_ps(w2, w3);
        let a3 = _mm256_unpackhi_ps(w2, w3);
        let pairs = [
            _mm256_shuffle_ps::<0x44>(a0, a2),
            _mm256_shuffle_ps::<0xEE>(a0, a2),
            _mm256_shuffle_ps::<0x44>(a1, a3),
            _mm256_shuffle_ps::<0xEE>(a1, a3),
        ];
        for (pair, v) in self.weight.chunks_exact_mut(2).zip(pairs) {
            // SAFETY: `pair` holds eight f32, 32-byte aligned (as in `store_corner`).
            #[allow(unsafe_code)]
            unsafe {
                _mm256_store_ps(pair.as_mut_ptr().cast(), v)
            };
        }
    }

    /// The weights of pixels k and k + 4, in the low and the high lane.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn weights(&self, k: usize) -> __m256 {
        let pair = &self.weight[2 * k..2 * k + 2];
        // SAFETY: `pair` holds eight f32, 32-byte aligned (as in `store_corner`).
        #[allow(unsafe_code)]
        unsafe {
            _mm256_load_ps(pair.as_ptr().cast())
        }
    }
}

/// What pass 1 needs of the cube, in vectors.
struct Pass1 {
    min: [__m256; 3],
    /// Every channel's minimum is 0, so the subtraction is left out: `x − 0` is `x` to the bit
    /// (and −0 goes to 0 at the clamp).
    zero_min: bool,
    scale: [__m256; 3],
    last: __m256,
    top: __m256,
    /// Floats from a corner to the next along red, green and blue, as i32 lanes (held as f32
    /// for the blends) ...
    step: [__m256; 3],
    /// ... and as f32, red and green.
    step_f: [__m256; 2],
}

impl Pass1 {
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn new(cube: &PaddedCube) -> Self {
        let s = cube.step;
        Self {
            min: cube.min.map(|m| _mm256_set1_ps(m)),
            zero_min: cube.min == [0.0; 3],
            scale: cube.scale.map(|s| _mm256_set1_ps(s)),
            last: _mm256_set1_ps((cube.size - 1) as f32),
            top: _mm256_set1_ps((cube.size - 2) as f32),
            step: s.map(|s| _mm256_castsi256_ps(_mm256_set1_epi32(s as i32))),
            step_f: [s[0], s[1]].map(|s| _mm256_set1_ps(s as f32)),
        }
    }

    /// Channel `ch`'s cell and fraction, in floats: the cell is a whole number, so `v − whole`
    /// is exact, the portable kernel's bits. `max(v, 0)` gives 0 for NaN (the second operand),
    /// so NaN goes to the domain minimum as in the portable kernel; `min(v, top)` before the
    /// floor is `min(floor(v), top)` for v ≥ 0.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn cell(&self, x: __m256, ch: usize) -> (__m256, __m256) {
        let x = if self.zero_min {
            x
        } else {
            _mm256_sub_ps(x, self.min[ch])
        };
        let v = _mm256_mul_ps(x, self.scale[ch]);
        let v = _mm256_max_ps(v, _mm256_setzero_ps());
        let whole = _mm256_floor_ps(_mm256_min_ps(v, self.top));
        (whole, _mm256_sub_ps(_mm256_min_ps(v, self.last), whole))
    }

    /// The cell's base offset in the table. In its row of lines a cell with red index r lies at
    /// 3r + 4·⌊r/4⌋ (`r/4` is exact). Red and green in floats (at most 3·254 + 4·63 + 254·16·64
    /// < 2^24 for the largest cube), blue in integers: its part reaches 254·16·64·256, past
    /// what a float holds exactly.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn base(&self, wr: __m256, wg: __m256, wb: __m256) -> __m256i {
        let line = _mm256_floor_ps(_mm256_mul_ps(wr, _mm256_set1_ps(0.25)));
        let red = _mm256_fmadd_ps(line, _mm256_set1_ps(4.0), _mm256_mul_ps(wr, self.step_f[0]));
        _mm256_add_epi32(
            _mm256_cvttps_epi32(_mm256_fmadd_ps(wg, self.step_f[1], red)),
            _mm256_mullo_epi32(_mm256_cvttps_epi32(wb), _mm256_castps_si256(self.step[2])),
        )
    }

    /// The tetrahedron's second and third corners: `base` plus the first step, and plus the
    /// second.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn corners(&self, base: __m256i, [fr, fg, fb]: [__m256; 3]) -> [__m256i; 2] {
        let [sr, sg, sb] = self.step;
        let rg = _mm256_cmp_ps::<_CMP_GT_OQ>(fr, fg);
        let gb = _mm256_cmp_ps::<_CMP_GT_OQ>(fg, fb);
        let rb = _mm256_cmp_ps::<_CMP_GT_OQ>(fr, fb);
        // First step: red if it is the largest, else green if it beats blue, else blue.
        let first = _mm256_blendv_ps(
            _mm256_blendv_ps(sb, sg, _mm256_andnot_ps(rg, gb)),
            sr,
            _mm256_and_ps(rg, rb),
        );
        // Second step: red if it is the median, else green if `rg == gb`, else blue. Ties pick
        // an equal fraction, so the weights are the portable kernel's sorted ones.
        let red_mid = _mm256_xor_ps(rg, rb);
        let blue_mid = _mm256_xor_ps(rg, gb);
        let second = _mm256_blendv_ps(_mm256_blendv_ps(sg, sb, blue_mid), sr, red_mid);
        let first = _mm256_castps_si256(first);
        [
            _mm256_add_epi32(base, first),
            _mm256_add_epi32(base, _mm256_add_epi32(first, _mm256_castps_si256(second))),
        ]
    }
}

/// A group's red, green and blue. Loaded as pixels 0–3 in the low 128-bit lanes and 4–7 in the
/// high ones, so that each channel comes out with two blends and an in-lane permute.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn split_channels(group: &[Rgb; LANES]) -> [__m256; 3] {
    let p = group.as_flattened().as_ptr();
    // SAFETY: `p` points to the group's 24 floats, and each load reads four of them.
    #[allow(unsafe_code)]
    let pair = |lo: usize| unsafe {
        _mm256_insertf128_ps::<1>(
            _mm256_castps128_ps256(_mm_loadu_ps(p.add(lo))),
            _mm_loadu_ps(p.add(lo + 12)),
        )
    };
    let (a, b, c) = (pair(0), pair(4), pair(8));
    // Per lane: a = [r0 g0 b0 r1], b = [g1 b1 r2 g2], c = [b2 r3 g3 b3] (pixels 4–7 likewise in
    // the high lane).
    [
        _mm256_permute_ps::<0b01_10_11_00>(_mm256_blend_ps::<0b0010_0010>(
            _mm256_blend_ps::<0b0100_0100>(a, b),
            c,
        )),
        _mm256_permute_ps::<0b10_11_00_01>(_mm256_blend_ps::<0b0100_0100>(
            _mm256_blend_ps::<0b1001_1001>(a, b),
            c,
        )),
        _mm256_permute_ps::<0b11_00_01_10>(_mm256_blend_ps::<0b1001_1001>(
            _mm256_blend_ps::<0b0010_0010>(a, b),
            c,
        )),
    ]
}

/// The entries at `at[0]` and `at[1]`, in the low and the high 128-bit lane.
///
/// # Safety
/// [`load_entry`]'s, for both offsets.
#[target_feature(enable = "avx2,fma")]
#[inline]
#[allow(unsafe_code)]
unsafe fn entry_pair(table: &[f32], at: [usize; 2]) -> __m256 {
    // SAFETY: the caller's contract.
    let (lo, hi) = unsafe { (load_entry(table, at[0]), load_entry(table, at[1])) };
    _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), hi)
}

/// Writes a group's pixels from pass 2's four vectors, each [r g b _] per lane, the low lanes
/// holding pixels 0–3 and the high lanes pixels 4–7: per lane they become [r0 g0 b0 r1]
/// [g1 b1 r2 g2] [b2 r3 g3 b3], then three 32-byte stores.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn store_pixels(group: &mut [Rgb; LANES], [p0, p1, p2, p3]: [__m256; 4]) {
    let o0 = _mm256_blend_ps::<0b1000_1000>(p0, _mm256_permute_ps::<0>(p1));
    let o1 = _mm256_shuffle_ps::<0b01_00_10_01>(p1, p2);
    let o2 = _mm256_shuffle_ps::<0b10_01_10_00>(_mm256_shuffle_ps::<0b00_00_10_10>(p2, p3), p3);
    let q = group.as_flattened_mut().as_mut_ptr();
    // SAFETY: `q` points to the group's 24 floats, and each store writes eight of them.
    #[allow(unsafe_code)]
    unsafe {
        _mm256_storeu_ps(q, _mm256_permute2f128_ps::<0x20>(o0, o1));
        _mm256_storeu_ps(q.add(8), _mm256_permute2f128_ps::<0x30>(o2, o0));
        _mm256_storeu_ps(q.add(16), _mm256_permute2f128_ps::<0x31>(o1, o2));
    }
}
