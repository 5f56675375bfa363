//! `lut bench`: in-memory timings of a bake, a `.cube` parse and an apply, medians of several
//! runs. A benchmark, not a test: nothing here asserts a time.

use std::time::Instant;

use serde::Serialize;

use crate::apply::{ApplyOptions, Sampler};
use crate::bake::bake;
use crate::error::{Error, Result};
use crate::formats::{cube, ReadLimits};
use crate::lut::Rgb;
use crate::recipe::Recipe;
use crate::stats::{median, sort};

pub const BENCH_WIDTH: usize = 1920;
pub const BENCH_HEIGHT: usize = 1080;

#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    pub size: usize,
    pub interpolation: String,
    pub threads: usize,
    pub bake_ms: f64,
    pub parse_ms: f64,
    pub apply_mpix_s: f64,
    /// One thread reading and writing every pixel of the same image in place, and nothing
    /// else: the speed no single-thread apply of that image can beat on this machine.
    pub memory_floor_mpix_s: f64,
}

/// Median time of one thread rotating the channels of every pixel of a copy of `input` in
/// place: an apply's memory traffic with no lookup.
pub fn time_memory_floor(input: &[Rgb], runs: usize) -> Result<f64> {
    let mut pixels = input.to_vec();
    median_ms(runs, || {
        for p in pixels.iter_mut() {
            *p = [p[1], p[2], p[0]];
        }
        std::hint::black_box(&mut pixels);
        Ok(())
    })
}

/// The median ([`crate::stats::median`]) of `runs` timed calls of `f`, in milliseconds; an
/// error for no runs.
pub fn median_ms(runs: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        f()?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    median(sort(&mut times)).ok_or_else(|| Error::Usage("no runs: give at least 1".into()))
}

/// A 1920×1080 image of uniform random values in `[0, max]`, fixed seed.
pub fn random_image(max: f32, seed: u64) -> Vec<Rgb> {
    let mut rng = fastrand::Rng::with_seed(seed);
    (0..BENCH_WIDTH * BENCH_HEIGHT)
        .map(|_| [rng.f32() * max, rng.f32() * max, rng.f32() * max])
        .collect()
}

/// Median time of applying `lut` to a fresh copy of `input`. Neither the copy nor building the
/// sampler (the padded table, as OCIO's CPU processor is built before its apply) is timed.
pub fn time_apply(
    lut: &crate::Lut,
    input: &[Rgb],
    options: ApplyOptions,
    runs: usize,
) -> Result<f64> {
    let sampler = Sampler::new(lut, options.interpolation);
    let mut pixels = input.to_vec();
    let mut times = Vec::with_capacity(runs);
    for _ in 0..runs.max(1) {
        pixels.copy_from_slice(input);
        let start = Instant::now();
        sampler.apply(
            &mut pixels,
            BENCH_WIDTH,
            options.encode_input_srgb,
            options.threads,
            &|_| {},
        )?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    median(sort(&mut times)).ok_or_else(|| Error::Usage("no runs: give at least 1".into()))
}

pub fn run(
    recipe: &Recipe,
    size: usize,
    options: ApplyOptions,
    runs: usize,
) -> Result<BenchResult> {
    let mut baked = None;
    let bake_ms = median_ms(runs, || {
        baked = Some(bake(recipe, size)?.lut);
        Ok(())
    })?;
    let lut = baked.ok_or_else(|| crate::Error::Usage("no runs".into()))?;
    let text = cube::write(&lut)?;
    let parse_ms = median_ms(runs, || {
        cube::read(&text, &ReadLimits::default()).map_err(|e| e.in_source("<bench>"))?;
        Ok(())
    })?;
    // Linear input spans what the encode maps onto the domain.
    let top = if options.encode_input_srgb {
        crate::color::srgb::decode(recipe.domain.max)
    } else {
        recipe.domain.max
    };
    let input = random_image(top as f32, 42);
    let apply_ms = time_apply(&lut, &input, options, runs)?;
    let floor_ms = time_memory_floor(&input, runs)?;
    let mpix_s = |ms: f64| (BENCH_WIDTH * BENCH_HEIGHT) as f64 / 1e6 / (ms / 1e3);
    Ok(BenchResult {
        size,
        interpolation: format!("{:?}", options.interpolation).to_lowercase(),
        threads: if options.threads == 0 {
            rayon::current_num_threads()
        } else {
            options.threads
        },
        bake_ms,
        parse_ms,
        apply_mpix_s: mpix_s(apply_ms),
        memory_floor_mpix_s: mpix_s(floor_ms),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_runs_is_an_error_not_a_panic() {
        assert!(median_ms(0, || Ok(())).is_err());
        assert!(median_ms(3, || Ok(())).is_ok_and(|ms| ms >= 0.0));
    }
}
