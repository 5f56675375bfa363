//! What the SIMD kernels (`avx2.rs`, `avx512.rs`) share: the cube as they read it, and the
//! padded run of the last pixels that do not fill a group.

use crate::lut::{Cube, Rgb};

/// Floats per table entry.
pub const ENTRY: usize = 3;
/// Padding after the last entry, so that a 4-lane load of it stays in the table.
const PAD: usize = 1;

/// The cube's entries as three floats each, then the padding, with the per-axis scale from the
/// domain to lattice coordinates.
pub struct PaddedCube {
    pub table: Vec<f32>,
    pub size: usize,
    pub min: [f32; 3],
    pub scale: [f32; 3],
}

impl PaddedCube {
    pub fn new(cube: &Cube) -> Self {
        let size = cube.size();
        let last = (size - 1) as f32;
        let mut table = Vec::with_capacity(cube.data().len() * ENTRY + PAD);
        table.extend(cube.data().iter().flatten());
        table.extend([0.0; PAD]);
        Self {
            table,
            size,
            min: cube.domain_min,
            scale: [0, 1, 2].map(|c| last / (cube.domain_max[c] - cube.domain_min[c])),
        }
    }

    /// Small tables sit in L2 and favour short blocks (the corner arrays stay in L1); large
    /// ones wait on memory and favour long blocks (measured on a 2 MB-L2 Xeon).
    pub fn fits_l2(&self) -> bool {
        self.table.len() * 4 <= 1 << 20
    }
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
