//! Accuracy of a LUT against a reference: another LUT, or a recipe (the unbaked transform).
//! Errors are reported as absolute code-value differences and as ΔE2000 and ΔE ITP
//! (see [`crate::color::delta_e`] for the conventions).

use rayon::prelude::*;
use serde::Serialize;

use crate::apply::{Interpolation, Sampler};
use crate::color::delta_e::DeltaE;
use crate::lut::{Lut, Rgb};
use crate::recipe::Compiled;
use crate::stats;

pub enum Reference<'a> {
    Lut(Sampler),
    Recipe(&'a Compiled),
}

/// Inputs per batch handed to a sampler.
const BATCH: usize = 4096;

/// `sampler` over every input, in parallel batches.
fn sample_all(sampler: &Sampler, inputs: &[Rgb]) -> Vec<[f64; 3]> {
    let mut out = inputs.to_vec();
    out.par_chunks_mut(BATCH)
        .for_each(|batch| sampler.sample_slice(batch));
    out.into_iter().map(|v| v.map(f64::from)).collect()
}

impl Reference<'_> {
    fn eval_all(&self, inputs: &[Rgb]) -> Vec<[f64; 3]> {
        match self {
            Reference::Lut(sampler) => sample_all(sampler, inputs),
            Reference::Recipe(compiled) => inputs
                .par_iter()
                .map(|i| compiled.eval_code(i.map(f64::from)))
                .collect(),
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Stats {
    pub max: f64,
    pub mean: f64,
    pub p99: f64,
}

impl Stats {
    fn of(mut values: Vec<f64>) -> Self {
        if values.is_empty() {
            return Stats {
                max: 0.0,
                mean: 0.0,
                p99: 0.0,
            };
        }
        let sorted = stats::sort(&mut values);
        let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
        Stats {
            max: sorted[sorted.len() - 1],
            mean,
            p99: stats::percentile(sorted, 0.99).unwrap_or(0.0),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub input: Rgb,
    pub ours: [f64; 3],
    pub reference: [f64; 3],
    pub abs: f64,
    pub delta_e_2000: f64,
    pub delta_e_itp: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub samples: usize,
    pub interpolation: String,
    pub abs: Stats,
    pub delta_e_2000: Stats,
    pub delta_e_itp: Stats,
    /// The input where the absolute error is largest.
    pub worst_input: Rgb,
}

/// A fixed, reproducible sample of the input domain `[lo, hi]³`: the corners, the grey axis and
/// the edges in fine steps (highlights up to the domain edge), then seeded uniform points.
pub fn sample_domain(lo: Rgb, hi: Rgb, count: usize, seed: u64) -> Vec<Rgb> {
    let at = |c: usize, t: f64| (f64::from(lo[c]) + t * f64::from(hi[c] - lo[c])) as f32;
    let mut points = Vec::with_capacity(count.max(64));
    for corner in 0..8 {
        points.push([0, 1, 2].map(|c| if corner >> c & 1 == 1 { hi[c] } else { lo[c] }));
    }
    let steps = 256;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        points.push([at(0, t), at(1, t), at(2, t)]);
        points.push([at(0, t), lo[1], lo[2]]);
        points.push([lo[0], at(1, t), lo[2]]);
        points.push([lo[0], lo[1], at(2, t)]);
        points.push([hi[0], hi[1], at(2, t)]);
        points.push([at(0, t), hi[1], hi[2]]);
    }
    let mut rng = fastrand::Rng::with_seed(seed);
    while points.len() < count {
        points.push([at(0, rng.f64()), at(1, rng.f64()), at(2, rng.f64())]);
    }
    points.truncate(count.max(8));
    points
}

/// Compares `lut` (sampled with `interpolation`) against `reference` on `inputs`.
pub fn check(
    lut: &Lut,
    reference: &Reference,
    inputs: &[Rgb],
    interpolation: Interpolation,
    keep_samples: bool,
) -> (CheckReport, Vec<Sample>) {
    let ours_all = sample_all(&Sampler::new(lut, interpolation), inputs);
    let reference_all = reference.eval_all(inputs);
    let de = DeltaE::default();
    let samples: Vec<Sample> = (inputs, ours_all, reference_all)
        .into_par_iter()
        .map(|(input, ours, reference)| {
            let abs = (0..3)
                .map(|c| (ours[c] - reference[c]).abs())
                .fold(0.0, f64::max);
            Sample {
                input: *input,
                ours,
                reference,
                abs,
                delta_e_2000: de.ciede2000(ours, reference),
                delta_e_itp: de.itp(ours, reference),
            }
        })
        .collect();
    let worst = samples
        .iter()
        .max_by(|a, b| a.abs.total_cmp(&b.abs))
        .map_or([0.0; 3], |s| s.input);
    let report = CheckReport {
        samples: samples.len(),
        interpolation: format!("{interpolation:?}").to_lowercase(),
        abs: Stats::of(samples.iter().map(|s| s.abs).collect()),
        delta_e_2000: Stats::of(samples.iter().map(|s| s.delta_e_2000).collect()),
        delta_e_itp: Stats::of(samples.iter().map(|s| s.delta_e_itp).collect()),
        worst_input: worst,
    };
    (report, if keep_samples { samples } else { Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::bake;
    use crate::recipe::Recipe;

    #[test]
    fn a_lut_checked_against_itself_has_zero_error() {
        let lut = bake(&Recipe::from_preset("uncharted2-blog"), 17)
            .expect("bake")
            .lut;
        let inputs = sample_domain([0.0; 3], [2.0; 3], 5000, 1);
        let (report, _) = check(
            &lut,
            &Reference::Lut(Sampler::new(&lut, Interpolation::Tetrahedral)),
            &inputs,
            Interpolation::Tetrahedral,
            false,
        );
        assert_eq!(report.abs.max, 0.0);
        assert_eq!(report.delta_e_2000.max, 0.0);
    }

    #[test]
    fn error_against_the_recipe_shrinks_with_size() {
        let recipe = Recipe::from_preset("uncharted2-gdc");
        let compiled = recipe.compile().expect("compile");
        let inputs = sample_domain([0.0; 3], [2.0; 3], 20_000, 2);
        let error = |size| {
            let lut = bake(&recipe, size).expect("bake").lut;
            check(
                &lut,
                &Reference::Recipe(&compiled),
                &inputs,
                Interpolation::Tetrahedral,
                false,
            )
            .0
            .abs
            .max
        };
        let (small, large) = (error(9), error(65));
        assert!(large < small / 4.0, "9³: {small}, 65³: {large}");
        assert!(large < 2e-3, "65³ max error {large}");
    }

    #[test]
    fn stats_percentile_is_an_element() {
        let s = Stats::of((1..=100).map(f64::from).collect());
        assert_eq!((s.max, s.p99, s.mean), (100.0, 99.0, 50.5));
    }
}
