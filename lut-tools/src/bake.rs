//! Baking a recipe into a LUT, in f64, one blue slice per task.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::lut::{Cube, Lut, Rgb, Shaper, MAX_BAKE_SIZE};
use crate::recipe::{Compiled, LatticeSpacing, Recipe};

pub const DEFAULT_SIZE: usize = 33;
/// Entries in the 1D shaper written for a log2 lattice.
pub const LOG2_SHAPER_SIZE: usize = 4096;

#[derive(Debug, Clone)]
pub struct Baked {
    pub lut: Lut,
    pub warnings: Vec<String>,
}

/// Validates `recipe` over its whole domain and bakes it into a `size³` LUT.
pub fn bake(recipe: &Recipe, size: usize) -> Result<Baked> {
    let compiled = recipe.compile()?;
    bake_compiled(&compiled, size)
}

pub fn bake_compiled(compiled: &Compiled, size: usize) -> Result<Baked> {
    bake_compiled_until(compiled, size, &|| false)
}

/// As [`bake_compiled`], but `cancelled` is asked before each blue slice, and once it says
/// true the bake ends with [`Error::Cancelled`]: a server drops a bake whose client has gone.
pub fn bake_compiled_until(
    compiled: &Compiled,
    size: usize,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Baked> {
    if !(2..=MAX_BAKE_SIZE).contains(&size) {
        return Err(Error::Usage(format!(
            "size {size} is outside 2..={MAX_BAKE_SIZE}"
        )));
    }
    let last = (size - 1) as f64;
    let axis: Vec<f64> = (0..size)
        .map(|i| match compiled.domain.shaper {
            LatticeSpacing::Srgb => compiled.decode_input(compiled.domain.max * i as f64 / last),
            LatticeSpacing::Log2 => compiled.log2_linear(i as f64 / last),
        })
        .collect();

    // Leading per-channel ops depend on one axis value each: evaluate them once per axis node.
    let prefix = compiled.per_channel_prefix();
    let all_per_channel = prefix == compiled.ops.len();
    let axis_out: Vec<[f64; 3]> = axis
        .iter()
        .map(|x| {
            let mut v = [*x; 3];
            for op in &compiled.ops[..prefix] {
                v = op.apply(v);
            }
            if all_per_channel {
                compiled.finish(v)
            } else {
                v
            }
        })
        .collect();

    let mut data: Vec<Rgb> = vec![[0.0; 3]; size * size * size];
    let first_non_finite = data
        .par_chunks_mut(size * size)
        .enumerate()
        .filter_map(|(b, slice)| {
            if cancelled() {
                return None;
            }
            // One blue slice at a time, op by op over the whole slice.
            let mut values = vec![[0.0f64; 3]; size * size];
            for (g, row) in values.chunks_exact_mut(size).enumerate() {
                for (r, v) in row.iter_mut().enumerate() {
                    *v = [axis_out[r][0], axis_out[g][1], axis_out[b][2]];
                }
            }
            if !all_per_channel {
                for op in &compiled.ops[prefix..] {
                    op.apply_slice(&mut values);
                }
                compiled.finish_slice(&mut values);
            }
            // Checked while the slice is in cache; the scan for where runs only on failure.
            let mut finite = true;
            for (out, v) in slice.iter_mut().zip(&values) {
                *out = [v[0] as f32, v[1] as f32, v[2] as f32];
                finite &= out.iter().all(|c| c.is_finite());
            }
            if finite {
                return None;
            }
            let i = slice
                .iter()
                .position(|v| !v.iter().all(|c| c.is_finite()))?;
            Some(b * size * size + i)
        })
        .min();
    if cancelled() {
        return Err(Error::Cancelled);
    }
    if let Some(i) = first_non_finite {
        return Err(explain_non_finite(compiled, &axis, size, i));
    }

    let (cube_min, cube_max, shaper) = match compiled.domain.shaper {
        LatticeSpacing::Srgb => ([0.0; 3], [compiled.domain.max as f32; 3], None),
        LatticeSpacing::Log2 => {
            let n = LOG2_SHAPER_SIZE;
            let table = (0..n)
                .map(|i| {
                    let u = compiled.domain.max * i as f64 / (n - 1) as f64;
                    [compiled.log2_coordinate(compiled.decode_input(u)) as f32; 3]
                })
                .collect();
            (
                [0.0; 3],
                [1.0; 3],
                Some(Shaper::new(
                    [0.0; 3],
                    [compiled.domain.max as f32; 3],
                    table,
                )?),
            )
        }
    };
    let cube = Cube::new_finite(size, cube_min, cube_max, data)?;
    Ok(Baked {
        lut: Lut {
            title: None,
            shaper,
            cube,
        },
        warnings: compiled.warnings.clone(),
    })
}

/// Finds the op that first produced a non-finite value at lattice entry `index`.
fn explain_non_finite(compiled: &Compiled, axis: &[f64], size: usize, index: usize) -> Error {
    let (r, g, b) = (index % size, (index / size) % size, index / (size * size));
    let mut v = [axis[r], axis[g], axis[b]];
    for (i, op) in compiled.ops.iter().enumerate() {
        v = op.apply(v);
        if !v.iter().all(|c| c.is_finite()) {
            let op = compiled.source[i];
            return Error::recipe(
                format!("ops[{op}]"),
                format!("gives {v:?} at lattice node ({r}, {g}, {b})"),
            );
        }
    }
    Error::recipe(
        "output",
        format!("is {v:?} at lattice node ({r}, {g}, {b}), beyond the f32 range of a LUT"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cancelled_bake_stops_with_cancelled_and_an_uncancelled_one_matches_bake() {
        let recipe = Recipe::from_preset("uncharted2-blog");
        let compiled = recipe.compile().expect("compiles");
        let asked = std::sync::atomic::AtomicUsize::new(0);
        let e = bake_compiled_until(&compiled, 17, &|| {
            asked.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 3
        })
        .expect_err("cancelled after three slices");
        assert!(matches!(e, Error::Cancelled), "{e:?}");
        let whole = bake_compiled_until(&compiled, 17, &|| false).expect("bakes");
        assert_eq!(
            whole.lut.cube.data(),
            bake(&recipe, 17).expect("bakes").lut.cube.data()
        );
    }
    use crate::recipe::{Op, TonemapSpec};

    #[test]
    fn lattice_nodes_equal_the_unbaked_recipe() {
        let recipe = Recipe {
            ops: vec![
                Op::Exposure { stops: 0.5 },
                Op::Saturation { amount: 1.3 },
                Op::Tonemap(TonemapSpec::preset("uncharted2-gdc")),
            ],
            ..Recipe::from_preset("uncharted2-gdc")
        };
        let baked = bake(&recipe, 9).expect("bake");
        let compiled = recipe.compile().expect("compile");
        for (r, g, b) in [(0, 0, 0), (8, 8, 8), (3, 5, 7), (8, 0, 4)] {
            let u = [r, g, b].map(|i| 2.0 * f64::from(i) / 8.0);
            let expected = compiled.eval_code(u).map(|c| c as f32);
            assert_eq!(
                baked.lut.cube.at(r as usize, g as usize, b as usize),
                expected
            );
        }
        assert_eq!(
            baked.lut.cube.at(0, 0, 0),
            [0.0; 3],
            "black maps to exactly 0"
        );
    }

    #[test]
    fn per_channel_recipes_bake_separably_with_the_same_result() {
        let recipe = Recipe::from_preset("uncharted4-talk");
        let baked = bake(&recipe, 5).expect("bake");
        let compiled = recipe.compile().expect("compile");
        let u = [0.5, 1.0, 2.0];
        assert_eq!(
            baked.lut.cube.at(1, 2, 4),
            compiled.eval_code(u).map(|c| c as f32)
        );
    }

    #[test]
    fn a_non_finite_entry_is_an_error_naming_the_op_and_the_node() {
        // Compilation refuses such recipes, so the compiled ops are set by hand here.
        let compiled = |ops: Vec<crate::recipe::CompiledOp>| {
            let mut c = Recipe {
                output: crate::recipe::Output::Linear,
                ..Recipe::from_preset("uncharted2-blog")
            }
            .compile()
            .expect("compile");
            c.source = (0..ops.len()).collect();
            c.ops = ops;
            c
        };
        let message = |c: &Compiled| match bake_compiled(c, 5) {
            Ok(_) => panic!("a non-finite entry was baked"),
            Err(e) => e.to_string(),
        };
        use crate::recipe::CompiledOp::{Saturation, Scale};
        // Per channel: f64 overflow in the second scale, first at red's second node.
        let m = message(&compiled(vec![Scale([1e200; 3]), Scale([1e200; 3])]));
        assert!(m.contains("ops[1]") && m.contains("node (1, 0, 0)"), "{m}");
        // Mixing channels (the per-slice path): finite in f64, beyond f32 at red's second node.
        let m = message(&compiled(vec![Scale([1e300; 3]), Saturation(1.5)]));
        assert!(m.contains("node (1, 0, 0)") && m.contains("f32"), "{m}");
    }

    #[test]
    fn sizes_outside_the_range_are_refused() {
        assert!(bake(&Recipe::from_preset("uncharted2-blog"), 1).is_err());
        assert!(bake(&Recipe::from_preset("uncharted2-blog"), 130).is_err());
    }
}
