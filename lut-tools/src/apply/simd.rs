//! What the SIMD kernels (`avx2.rs`, `avx512.rs`) share: the cube as they read it, the stages
//! written once over [`Isa`] (the shaper, the trilinear lerps, the tetrahedral weights and
//! blend), and the kernels' state and dispatch ([`SimdLut`]).

use std::arch::x86_64::{__m128, _mm_loadu_ps};

use super::block::ShaperTable;
use crate::lut::{Cube, Rgb, Shaper};

/// Floats per table entry.
pub const ENTRY: usize = 3;
/// Floats in a 64-byte line.
const LINE: usize = 16;

/// One 64-byte cache line of the table, so that the table starts on a line.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([f32; LINE]);

/// How the entries lie in the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Entry (r, g, b) at float 3·(r + N·g + N²·b), then one float of padding so that a
    /// 4-lane load of the last entry stays in the table.
    Packed,
    /// Each red row in 64-byte lines of five entries, line k holding r = 4k..=4k+4, so that
    /// neighbouring lines share an entry and a cell's two red corners are always in one line.
    /// A cell with red index r finds itself at float 3r + 4·⌊r/4⌋ of its row, and its red
    /// neighbour 3 floats on; rows are `step[1]` floats apart. A third more table than
    /// `Packed`, for a sixth fewer lines a pixel (the AVX2 kernel's layout; see there).
    Lines,
}

/// The cube's entries as three floats each, laid out for the SIMD kernels, with the per-axis
/// scale from the domain to lattice coordinates.
///
/// For a cell (r, g, b) with every coordinate at most N − 2, its base offset (see [`Layout`])
/// plus any sum of distinct `step`s is an entry, and a 4-lane load from any entry stays in the
/// table.
pub struct PaddedCube {
    table: Vec<Line>,
    pub layout: Layout,
    pub size: usize,
    pub min: [f32; 3],
    pub scale: [f32; 3],
    /// Floats from a cell's corner to the next one along red, green and blue.
    pub step: [usize; 3],
}

impl PaddedCube {
    pub fn new(cube: &Cube, layout: Layout) -> Self {
        let n = cube.size();
        let (table, step) = match layout {
            Layout::Packed => {
                let floats = cube.data().len() * ENTRY + 1;
                let mut table = vec![Line([0.0; LINE]); floats.div_ceil(LINE)];
                for (i, &v) in cube.data().iter().flatten().enumerate() {
                    table[i / LINE].0[i % LINE] = v;
                }
                (table, [ENTRY, ENTRY * n, ENTRY * n * n])
            }
            Layout::Lines => {
                let per_row = (n - 1).div_ceil(4);
                let mut table = vec![Line([0.0; LINE]); n * n * per_row];
                for (lines, entries) in table
                    .chunks_exact_mut(per_row)
                    .zip(cube.data().chunks_exact(n))
                {
                    for (k, line) in lines.iter_mut().enumerate() {
                        for (slot, v) in entries.iter().skip(4 * k).take(5).enumerate() {
                            line.0[slot * ENTRY..(slot + 1) * ENTRY].copy_from_slice(v);
                        }
                    }
                }
                let row = LINE * per_row;
                (table, [ENTRY, row, row * n])
            }
        };
        let last = (n - 1) as f32;
        Self {
            table,
            layout,
            size: n,
            min: cube.domain_min,
            scale: [0, 1, 2].map(|c| last / (cube.domain_max[c] - cube.domain_min[c])),
            step,
        }
    }

    /// The table's floats, sixteen to a line.
    pub fn table(&self) -> &[f32] {
        // SAFETY: a `Line` is sixteen f32 and nothing else (`repr(C)`, and 64 bytes is a
        // multiple of its alignment, so there is no padding between lines).
        #[allow(unsafe_code)]
        unsafe {
            std::slice::from_raw_parts(self.table.as_ptr().cast(), self.table.len() * LINE)
        }
    }

    /// Whether the table sits in L2, where short blocks suit it (see [`SimdLut::run_groups`]).
    /// Judged on the packed table, whatever the layout: at most 1 MB suits L2 sizes from 512 KB
    /// to 2 MB.
    pub fn fits_l2(&self) -> bool {
        self.size.pow(3) * ENTRY * 4 <= 1 << 20
    }
}

/// The four floats from `table[at]`: an entry and the float after it, the next entry's first
/// or padding. Where debug assertions are on, a load past the table panics.
///
/// # Safety
/// `at + 4 <= table.len()`: true of every corner of a cell whose coordinates are clamped to
/// 0..=N − 2 (see [`PaddedCube`]).
#[inline(always)]
#[allow(unsafe_code)]
pub unsafe fn load_entry(table: &[f32], at: usize) -> __m128 {
    debug_assert!(
        at + 4 <= table.len(),
        "entry at float {at}, past a table of {}",
        table.len()
    );
    // SAFETY: the caller's contract.
    unsafe { _mm_loadu_ps(table.as_ptr().add(at)) }
}

/// One vector ISA, as the shared code uses it: the token that proves the CPU has it, what its
/// kernel reads, and the lane-wise ops that the shared stages are written in.
///
/// An implementation is a zero-sized token that only [`Isa::detect`] makes, so the ops are safe
/// to call. Each is one intrinsic and `#[inline(always)]`, so that it lands in the kernel's
/// `#[target_feature]` function and compiles to one instruction there, as the intrinsic written
/// in place would.
///
/// # Safety
/// `detect` returns a token only where the CPU has every feature that the ops and the kernel's
/// [`Blocks::run_blocks`] use: [`SimdLut`] runs the kernel wherever it holds a token.
#[allow(unsafe_code)]
pub unsafe trait Isa: Copy {
    /// The table layout the kernel reads.
    const LAYOUT: Layout;
    /// f32 lanes.
    type F: Copy;
    /// As many i32 lanes.
    type I: Copy;
    /// The token, where the CPU has the ISA.
    fn detect() -> Option<Self>;
    fn splat(self, v: f32) -> Self::F;
    fn zero(self) -> Self::F;
    fn add(self, a: Self::F, b: Self::F) -> Self::F;
    fn sub(self, a: Self::F, b: Self::F) -> Self::F;
    fn mul(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a·b + c`, rounded once.
    fn fmadd(self, a: Self::F, b: Self::F, c: Self::F) -> Self::F;
    /// `a < b ? a : b`, so `b` where either is NaN.
    fn min(self, a: Self::F, b: Self::F) -> Self::F;
    /// `a > b ? a : b`, so `b` where either is NaN.
    fn max(self, a: Self::F, b: Self::F) -> Self::F;
    fn splat_i32(self, v: i32) -> Self::I;
    fn min_i32(self, a: Self::I, b: Self::I) -> Self::I;
    /// Truncated toward zero.
    fn to_i32(self, v: Self::F) -> Self::I;
    fn to_f32(self, v: Self::I) -> Self::F;
    /// `curve[node]` and `curve[node + 1]` on each lane. Where debug assertions are on, a node
    /// outside the curve panics.
    ///
    /// # Safety
    /// Every lane of `node` is in `0..curve.len() - 1`.
    #[allow(unsafe_code)]
    unsafe fn node_pairs(self, curve: &[f32], node: Self::I) -> (Self::F, Self::F);
}

/// The one-intrinsic methods of an [`Isa`] implementation, given the ISA's intrinsics in the
/// trait's order.
macro_rules! lane_ops {
    ($splat:ident, $zero:ident, $add:ident, $sub:ident, $mul:ident, $fmadd:ident, $min:ident,
     $max:ident, $splat_i32:ident, $min_i32:ident, $to_i32:ident, $to_f32:ident) => {
        lane_ops!(@op splat(v: f32) -> Self::F = $splat);
        lane_ops!(@op zero() -> Self::F = $zero);
        lane_ops!(@op add(a: Self::F, b: Self::F) -> Self::F = $add);
        lane_ops!(@op sub(a: Self::F, b: Self::F) -> Self::F = $sub);
        lane_ops!(@op mul(a: Self::F, b: Self::F) -> Self::F = $mul);
        lane_ops!(@op fmadd(a: Self::F, b: Self::F, c: Self::F) -> Self::F = $fmadd);
        lane_ops!(@op min(a: Self::F, b: Self::F) -> Self::F = $min);
        lane_ops!(@op max(a: Self::F, b: Self::F) -> Self::F = $max);
        lane_ops!(@op splat_i32(v: i32) -> Self::I = $splat_i32);
        lane_ops!(@op min_i32(a: Self::I, b: Self::I) -> Self::I = $min_i32);
        lane_ops!(@op to_i32(v: Self::F) -> Self::I = $to_i32);
        lane_ops!(@op to_f32(v: Self::I) -> Self::F = $to_f32);
    };
    (@op $name:ident($($arg:ident: $ty:ty),*) -> $ret:ty = $intrinsic:ident) => {
        #[inline(always)]
        fn $name(self, $($arg: $ty),*) -> $ret {
            // SAFETY: `Self` is made only where the CPU has the intrinsic's ISA.
            #[allow(unsafe_code)]
            unsafe {
                $intrinsic($($arg),*)
            }
        }
    };
}
pub(super) use lane_ops;

/// `a + f·(b − a)`, unfused, as the portable kernel computes it.
#[inline(always)]
pub fn lerp<S: Isa>(s: S, a: S::F, b: S::F, f: S::F) -> S::F {
    s.add(a, s.mul(f, s.sub(b, a)))
}

/// Channel `ch` of `x` through the shaper, as [`ShaperTable::eval`] computes it, so that the
/// shaped values are the portable kernel's bits: the node coordinate clamped to the curve (NaN
/// to 0, as `max` gives its second operand), then `v + f·(next − v)` unfused.
#[inline(always)]
pub fn shape<S: Isa>(s: S, shaper: Option<&ShaperTable>, x: S::F, ch: usize) -> S::F {
    let Some(t) = shaper else {
        return x;
    };
    let idx = s.mul(s.sub(x, s.splat(t.min[ch])), s.splat(t.scale[ch]));
    let idx = s.min(s.max(idx, s.zero()), s.splat(t.last));
    let node = s.min_i32(s.to_i32(idx), s.splat_i32(t.segments as i32 - 1));
    let f = s.sub(idx, s.to_f32(node));
    // SAFETY: `node` is clamped to 0..=segments - 1, and the curve has segments + 1 nodes.
    #[allow(unsafe_code)]
    let (value, next) = unsafe { s.node_pairs(t.curve(ch), node) };
    lerp(s, value, next, f)
}

/// The tetrahedron's four weights from a cell's fractions: 1 − hi, hi − mid, mid − lo and lo of
/// the sorted fractions, as in the portable kernel. The median comes from the min/max pair the
/// extremes use, which keeps pass 1's dependency chain short.
#[inline(always)]
pub fn tetrahedral_weights<S: Isa>(s: S, [fr, fg, fb]: [S::F; 3]) -> [S::F; 4] {
    let (max_rg, min_rg) = (s.max(fr, fg), s.min(fr, fg));
    let hi = s.max(max_rg, fb);
    let lo = s.min(min_rg, fb);
    let mid = s.max(min_rg, s.min(max_rg, fb));
    [s.sub(s.splat(1.0), hi), s.sub(hi, mid), s.sub(mid, lo), lo]
}

/// `w0·v0 + w1·v1 + w2·v2 + w3·v3`, one multiply and three FMAs in the portable kernel's order.
#[inline(always)]
pub fn tetrahedral_blend<S: Isa>(
    s: S,
    [w0, w1, w2, w3]: [S::F; 4],
    [v0, v1, v2, v3]: [S::F; 4],
) -> S::F {
    let v = s.mul(w0, v0);
    let v = s.fmadd(w1, v1, v);
    let v = s.fmadd(w2, v2, v);
    s.fmadd(w3, v3, v)
}

/// A cell's eight corners lerped red first, then green, then blue, unfused: the portable
/// kernel's order and arithmetic, so the same bits. `corner(offset)` gives the entries `offset`
/// floats past the cell's base, and `step` is the offset of the next corner along each axis.
#[inline(always)]
pub fn trilinear<S: Isa>(
    s: S,
    corner: impl Fn(usize) -> S::F,
    [sr, sg, sb]: [usize; 3],
    [fr, fg, fb]: [S::F; 3],
) -> S::F {
    let x00 = lerp(s, corner(0), corner(sr), fr);
    let x10 = lerp(s, corner(sg), corner(sr + sg), fr);
    let x01 = lerp(s, corner(sb), corner(sr + sb), fr);
    let x11 = lerp(s, corner(sg + sb), corner(sr + sg + sb), fr);
    lerp(s, lerp(s, x00, x10, fg), lerp(s, x01, x11, fg), fb)
}

/// A SIMD kernel: the ISA's token, the interpolation, and the shaper and the cube as its passes
/// read them.
pub struct SimdLut<S> {
    pub isa: S,
    /// Trilinear instead of tetrahedral in pass 2.
    pub trilinear: bool,
    pub shaper: Option<ShaperTable>,
    pub cube: PaddedCube,
}

impl<S: Isa> SimdLut<S> {
    /// `None` unless the CPU has the ISA. Runs `shaper` first, if given.
    pub fn new(cube: &Cube, shaper: Option<&Shaper>, trilinear: bool) -> Option<Self> {
        Some(Self {
            isa: S::detect()?,
            trilinear,
            shaper: shaper.map(ShaperTable::new),
            cube: PaddedCube::new(cube, S::LAYOUT),
        })
    }

    /// Runs `pixels`: the whole groups in blocks of `SHORT` where the table fits L2 (so that
    /// the staged corners stay in L1) and of `LONG` where it does not (a large table waits on
    /// memory, and long blocks keep more misses in flight), then the rest as in
    /// [`SimdLut::run_short`].
    #[inline]
    pub fn run_groups<const LANES: usize, const SHORT: usize, const LONG: usize, const ONE: usize>(
        &self,
        pixels: &mut [Rgb],
    ) where
        Self: Blocks<LANES>,
    {
        let (groups, tail) = pixels.as_chunks_mut::<LANES>();
        let groups = groups.iter_mut();
        // SAFETY: `self.isa` exists, so the CPU has the ISA.
        #[allow(unsafe_code)]
        unsafe {
            match (self.cube.fits_l2(), self.trilinear) {
                (true, false) => self.run_blocks::<SHORT, false>(groups),
                (false, false) => self.run_blocks::<LONG, false>(groups),
                (true, true) => self.run_blocks::<SHORT, true>(groups),
                (false, true) => self.run_blocks::<LONG, true>(groups),
            }
        }
        self.run_short::<LANES, ONE>(tail);
    }

    /// Runs fewer than `LANES` pixels, copied into a zero-padded group so that they go through
    /// the same code as the rest, in a block of `ONE` (one group, in the kernel's unit).
    #[inline]
    pub fn run_short<const LANES: usize, const ONE: usize>(&self, pixels: &mut [Rgb])
    where
        Self: Blocks<LANES>,
    {
        debug_assert!(pixels.len() < LANES);
        if pixels.is_empty() {
            return;
        }
        let mut group = [[0.0f32; 3]; LANES];
        group[..pixels.len()].copy_from_slice(pixels);
        let one = std::iter::once(&mut group);
        // SAFETY: as in `run_groups`.
        #[allow(unsafe_code)]
        unsafe {
            if self.trilinear {
                self.run_blocks::<ONE, true>(one);
            } else {
                self.run_blocks::<ONE, false>(one);
            }
        }
        pixels.copy_from_slice(&group[..pixels.len()]);
    }
}

/// A SIMD kernel's passes over whole groups of `LANES` pixels, compiled once for each block
/// length and interpolation that [`SimdLut::run_groups`] picks.
pub trait Blocks<const LANES: usize> {
    /// Runs every group, `BLOCK` to a block in the kernel's unit (groups or pixels),
    /// tetrahedral or (`TRILINEAR`) trilinear.
    ///
    /// # Safety
    /// The CPU has the kernel's ISA.
    #[allow(unsafe_code)]
    unsafe fn run_blocks<'a, const BLOCK: usize, const TRILINEAR: bool>(
        &self,
        groups: impl Iterator<Item = &'a mut [Rgb; LANES]>,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernels' table loads are checked against the table's length where debug assertions
    /// are on (the kernel tests run there under `cargo test` without `--release`).
    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "past a table")]
    fn a_load_past_the_table_panics_in_debug_builds() {
        let cube = Cube::identity(2, [0.0; 3], [1.0; 3]).expect("identity");
        let padded = PaddedCube::new(&cube, Layout::Packed);
        let table = padded.table();
        // SAFETY: `at` breaks the contract on purpose, and the debug assertion panics before
        // the load.
        #[allow(unsafe_code)]
        unsafe {
            load_entry(table, table.len() - 3)
        };
    }

    /// Every corner of every cell, read where the kernels read it, is the cube's entry.
    #[test]
    fn each_layout_puts_every_corner_where_the_kernels_look() {
        for size in [2, 3, 5, 6, 9, 47] {
            let data: Vec<Rgb> = (0..size * size * size)
                .map(|i| [i as f32, -(i as f32), 0.5 * i as f32])
                .collect();
            let cube = Cube::new(size, [0.0; 3], [1.0; 3], data).expect("cube");
            for layout in [Layout::Packed, Layout::Lines] {
                let padded = PaddedCube::new(&cube, layout);
                let table = padded.table();
                let floats = table.len();
                for b in 0..size - 1 {
                    for g in 0..size - 1 {
                        for r in 0..size - 1 {
                            let red = match layout {
                                Layout::Packed => ENTRY * r,
                                Layout::Lines => ENTRY * r + 4 * (r / 4),
                            };
                            let base = red + g * padded.step[1] + b * padded.step[2];
                            for corner in 0..8 {
                                let d = [corner & 1, (corner >> 1) & 1, corner >> 2];
                                let at =
                                    base + (0..3).map(|c| d[c] * padded.step[c]).sum::<usize>();
                                assert!(at + 4 <= floats, "{layout:?} {size}: load past the end");
                                let want =
                                    cube.data()[r + d[0] + size * (g + d[1] + size * (b + d[2]))];
                                assert_eq!(
                                    table[at..at + 3],
                                    want,
                                    "{layout:?} {size}: ({r}, {g}, {b}) + {d:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}
