//! The in-memory LUT: an optional per-channel 1D shaper followed by a 3D lattice.
//!
//! The lattice is stored red-fastest (`.cube` order): entry `r + N·(g + N·b)`. Formats that are
//! blue-fastest (`.3dl`, `.spi3d`, CLF) convert with [`Cube::blue_fastest_to_red_fastest`].

use crate::error::{Error, Result};

/// Largest lattice a file may declare. Anything bigger is refused before allocating.
pub const MAX_CUBE_SIZE: usize = 256;
/// Largest lattice `lut bake` makes.
pub const MAX_BAKE_SIZE: usize = 129;
/// Largest 1D shaper a file may declare.
pub const MAX_SHAPER_SIZE: usize = 1 << 17;

pub type Rgb = [f32; 3];

#[derive(Debug, Clone, PartialEq)]
pub struct Cube {
    size: usize,
    pub domain_min: Rgb,
    pub domain_max: Rgb,
    data: Vec<Rgb>,
}

/// A uniform per-channel 1D table over `[domain_min, domain_max]`; its outputs feed the cube.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaper {
    pub domain_min: Rgb,
    pub domain_max: Rgb,
    data: Vec<Rgb>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Lut {
    pub title: Option<String>,
    pub shaper: Option<Shaper>,
    pub cube: Cube,
}

fn check_domain(min: Rgb, max: Rgb, what: &str) -> Result<()> {
    for c in 0..3 {
        if !(min[c].is_finite() && max[c].is_finite() && min[c] < max[c]) {
            return Err(Error::Usage(format!(
                "{what} domain channel {c} is [{}, {}]: it needs finite min < max",
                min[c], max[c]
            )));
        }
    }
    Ok(())
}

fn check_finite(data: &[Rgb], what: &str) -> Result<()> {
    match data.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        Some(i) => Err(Error::Usage(format!(
            "{what} entry {i} is not finite: {:?}",
            data[i]
        ))),
        None => Ok(()),
    }
}

impl Cube {
    /// A lattice of `size³` red-fastest entries; every entry must be finite.
    pub fn new(size: usize, domain_min: Rgb, domain_max: Rgb, data: Vec<Rgb>) -> Result<Self> {
        let cube = Self::new_finite(size, domain_min, domain_max, data)?;
        check_finite(&cube.data, "3D")?;
        Ok(cube)
    }

    /// [`Cube::new`] for entries the caller has already checked to be finite (the bake checks
    /// each slice while it is in cache).
    pub(crate) fn new_finite(
        size: usize,
        domain_min: Rgb,
        domain_max: Rgb,
        data: Vec<Rgb>,
    ) -> Result<Self> {
        if !(2..=MAX_CUBE_SIZE).contains(&size) {
            return Err(Error::Usage(format!(
                "3D size {size} is outside 2..={MAX_CUBE_SIZE}"
            )));
        }
        if data.len() != size * size * size {
            return Err(Error::Usage(format!(
                "3D size {size} needs {} entries, got {}",
                size * size * size,
                data.len()
            )));
        }
        check_domain(domain_min, domain_max, "3D")?;
        Ok(Self {
            size,
            domain_min,
            domain_max,
            data,
        })
    }

    pub fn identity(size: usize, domain_min: Rgb, domain_max: Rgb) -> Result<Self> {
        let step = |c: usize, i: usize| {
            let t = i as f64 / (size - 1) as f64;
            (f64::from(domain_min[c]) + t * f64::from(domain_max[c] - domain_min[c])) as f32
        };
        let mut data = Vec::with_capacity(size.pow(3).min(MAX_CUBE_SIZE.pow(3)));
        for b in 0..size {
            for g in 0..size {
                for r in 0..size {
                    data.push([step(0, r), step(1, g), step(2, b)]);
                }
            }
        }
        Self::new(size, domain_min, domain_max, data)
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Entries in red-fastest order.
    pub fn data(&self) -> &[Rgb] {
        &self.data
    }

    pub fn at(&self, r: usize, g: usize, b: usize) -> Rgb {
        self.data[r + self.size * (g + self.size * b)]
    }

    /// Entries in blue-fastest order (`.3dl`, `.spi3d`, CLF).
    pub fn blue_fastest(&self) -> impl Iterator<Item = ((usize, usize, usize), Rgb)> + '_ {
        let n = self.size;
        (0..n).flat_map(move |r| {
            (0..n).flat_map(move |g| (0..n).map(move |b| ((r, g, b), self.at(r, g, b))))
        })
    }

    pub fn blue_fastest_to_red_fastest(size: usize, blue_fastest: &[Rgb]) -> Vec<Rgb> {
        let mut out = vec![[0.0; 3]; blue_fastest.len()];
        for (i, v) in blue_fastest.iter().enumerate() {
            let (r, g, b) = (i / (size * size), (i / size) % size, i % size);
            out[r + size * (g + size * b)] = *v;
        }
        out
    }

    pub fn uniform_domain(&self) -> Option<(f32, f32)> {
        let (lo, hi) = (self.domain_min, self.domain_max);
        (lo.iter().all(|v| *v == lo[0]) && hi.iter().all(|v| *v == hi[0])).then_some((lo[0], hi[0]))
    }
}

impl Shaper {
    pub fn new(domain_min: Rgb, domain_max: Rgb, data: Vec<Rgb>) -> Result<Self> {
        if !(2..=MAX_SHAPER_SIZE).contains(&data.len()) {
            return Err(Error::Usage(format!(
                "1D size {} is outside 2..={MAX_SHAPER_SIZE}",
                data.len()
            )));
        }
        check_domain(domain_min, domain_max, "1D")?;
        check_finite(&data, "1D")?;
        Ok(Self {
            domain_min,
            domain_max,
            data,
        })
    }

    pub fn size(&self) -> usize {
        self.data.len()
    }

    pub fn data(&self) -> &[Rgb] {
        &self.data
    }

    /// Per channel, node index per unit of input: the apply's node coordinate is
    /// `(v - domain_min) · node_scale`.
    pub fn node_scale(&self) -> Rgb {
        [0, 1, 2].map(|c| (self.size() - 1) as f32 / (self.domain_max[c] - self.domain_min[c]))
    }

    /// Channel `c`'s segments as (node value, step to the next node): the apply evaluates
    /// segment `i` at fraction `f` as `value + f · step`.
    pub fn steps(&self, c: usize) -> impl Iterator<Item = [f32; 2]> + '_ {
        self.data
            .windows(2)
            .map(move |w| [w[0][c], w[1][c] - w[0][c]])
    }

    pub fn uniform_domain(&self) -> Option<(f32, f32)> {
        let (lo, hi) = (self.domain_min, self.domain_max);
        (lo.iter().all(|v| *v == lo[0]) && hi.iter().all(|v| *v == hi[0])).then_some((lo[0], hi[0]))
    }
}

impl Lut {
    pub fn new(cube: Cube) -> Self {
        Self {
            title: None,
            shaper: None,
            cube,
        }
    }

    /// A 1D LUT: `shaper` in front of a size-2 identity cube that spans its outputs, which is
    /// exact (linear interpolation of an identity).
    pub fn one_dimensional(shaper: Shaper) -> Result<Self> {
        let data = shaper.data();
        let lo = [0, 1, 2].map(|c| data.iter().map(|v| v[c]).fold(f32::INFINITY, f32::min));
        let mut hi = [0, 1, 2].map(|c| data.iter().map(|v| v[c]).fold(f32::NEG_INFINITY, f32::max));
        for c in 0..3 {
            if hi[c] <= lo[c] {
                hi[c] = lo[c] + 1.0;
            }
        }
        Ok(Self {
            title: None,
            shaper: Some(shaper),
            cube: Cube::identity(2, lo, hi)?,
        })
    }

    /// The shaper of a 1D LUT: one whose cube is a size-2 identity, as
    /// [`Lut::one_dimensional`] builds.
    pub fn as_one_dimensional(&self) -> Option<&Shaper> {
        let cube = &self.cube;
        let identity = Cube::identity(2, cube.domain_min, cube.domain_max).ok()?;
        (cube.size() == 2 && identity.data() == cube.data())
            .then_some(self.shaper.as_ref())
            .flatten()
    }

    /// The range of input values the LUT covers (the shaper's when there is one).
    pub fn input_domain(&self) -> (Rgb, Rgb) {
        match &self.shaper {
            Some(s) => (s.domain_min, s.domain_max),
            None => (self.cube.domain_min, self.cube.domain_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_convert_both_ways() {
        let cube = Cube::identity(5, [0.0; 3], [2.0; 3]).expect("identity");
        let blue: Vec<Rgb> = cube.blue_fastest().map(|(_, v)| v).collect();
        assert_eq!(Cube::blue_fastest_to_red_fastest(5, &blue), cube.data());
        assert_eq!(cube.at(4, 0, 0), [2.0, 0.0, 0.0]);
        assert_eq!(blue[1], [0.0, 0.0, 0.5]);
    }

    #[test]
    fn non_finite_entries_and_bad_sizes_are_refused() {
        assert!(Cube::new(2, [0.0; 3], [1.0; 3], vec![[f32::NAN, 0.0, 0.0]; 8]).is_err());
        assert!(Cube::new(1, [0.0; 3], [1.0; 3], vec![[0.0; 3]]).is_err());
        assert!(Cube::new(2, [1.0; 3], [1.0; 3], vec![[0.0; 3]; 8]).is_err());
        assert!(Cube::new(2, [0.0; 3], [1.0; 3], vec![[0.0; 3]; 7]).is_err());
    }
}
