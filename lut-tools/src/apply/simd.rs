//! What the SIMD kernels (`avx2.rs`, `avx512.rs`) share: the cube as they read it, and the
//! padded run of the last pixels that do not fill a group.

use std::arch::x86_64::{__m128, _mm_loadu_ps};

use crate::lut::{Cube, Rgb};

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

    /// Whether the table sits in L2, where short blocks suit it (the staged corners stay in
    /// L1); a larger one waits on memory and gains from the longer blocks' misses in flight.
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
    _mm_loadu_ps(table.as_ptr().add(at))
}

/// Runs `kernel` on the last pixels (fewer than `LANES`), copied into a zero-padded group of
/// exactly `LANES`, so that they go through the same code as the rest.
pub fn run_padded<const LANES: usize>(tail: &mut [Rgb], kernel: impl FnOnce(&mut [Rgb])) {
    if tail.is_empty() {
        return;
    }
    let mut padded = [[0.0f32; 3]; LANES];
    padded[..tail.len()].copy_from_slice(tail);
    kernel(&mut padded);
    tail.copy_from_slice(&padded[..tail.len()]);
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
