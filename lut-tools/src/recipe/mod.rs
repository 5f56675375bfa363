//! Recipes: the JSON description of a grade, shared by the CLI, the server and the web UI.
//!
//! A recipe's input is an sRGB-encoded scene value `u` in `[0, domain.max]` per channel (the
//! talk's 0–2 sRGB LUT input). Evaluation decodes `u` with the extended sRGB curve, runs the ops
//! in order on linear values and, for `"output": "srgb"`, clamps to [0, 1] and encodes.

pub mod asc_cdl;
pub mod hable;
pub mod ops;
pub mod piecewise;
pub mod tonemap;

use serde::{Deserialize, Serialize};

pub use crate::domain::{DEFAULT_INPUT_MAX, INPUT_MAX_LIMIT};
pub use ops::{CompiledOp, Interval, Op};
pub use tonemap::{preset_names, CurveFamily, Tonemap, TonemapSpec};

use crate::color::srgb;
use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LatticeSpacing {
    /// Lattice nodes evenly spaced in the sRGB-encoded input.
    #[default]
    Srgb,
    /// A 1D shaper first, so that nodes are evenly spaced in `log2(x + c)` of the linear value.
    Log2,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    #[serde(default)]
    pub shaper: LatticeSpacing,
    /// Upper end of the sRGB-encoded input range.
    #[serde(default = "default_max")]
    pub max: f64,
    /// `c` of the log2 shaper: `t = log2(1 + x/c) / log2(1 + x_max/c)`. Keeps black exact.
    #[serde(default = "default_log2_offset")]
    pub log2_offset: f64,
}

fn default_max() -> f64 {
    DEFAULT_INPUT_MAX
}
fn default_log2_offset() -> f64 {
    1.0 / 64.0
}

impl Default for Domain {
    fn default() -> Self {
        Self {
            shaper: LatticeSpacing::Srgb,
            max: DEFAULT_INPUT_MAX,
            log2_offset: default_log2_offset(),
        }
    }
}

/// What a LUT input coordinate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Input {
    /// An sRGB-encoded scene value (the talk's 0–2 input): decoded before the ops.
    #[default]
    Srgb,
    /// The value itself: the ops see the coordinate as it is (a CDL from set, say, which works on
    /// whatever encoding the camera or grading tool feeds it).
    Linear,
}

impl Input {
    fn is_default(&self) -> bool {
        *self == Input::Srgb
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Output {
    /// Clamp to [0, 1] and sRGB-encode: display sRGB, as the talk's LUT.
    #[default]
    Srgb,
    /// Leave linear and unclamped.
    Linear,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    #[serde(default, skip_serializing_if = "Input::is_default")]
    pub input: Input,
    #[serde(default)]
    pub domain: Domain,
    #[serde(default)]
    pub ops: Vec<Op>,
    #[serde(default)]
    pub output: Output,
}

impl Recipe {
    /// The talk's pipeline with one of the presets and nothing else.
    pub fn from_preset(name: &str) -> Self {
        Recipe {
            input: Input::Srgb,
            domain: Domain::default(),
            ops: vec![Op::Tonemap(TonemapSpec::preset(name))],
            output: Output::Srgb,
        }
    }

    /// Parses recipe JSON; the error names `source` with serde's line and the offending field.
    pub fn from_json(text: &str, source: &str) -> Result<Self> {
        // serde reads a struct from an array too (fields by position); a recipe is an object.
        let first = text.trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}');
        let not_object = !first.starts_with('{');
        if let Some(found) = not_object
            .then(|| serde_json::from_str::<serde_json::Value>(text).ok())
            .flatten()
            .map(|v| match v {
                serde_json::Value::Array(_) => "an array",
                serde_json::Value::String(_) => "a string",
                serde_json::Value::Null => "null",
                _ => "a scalar",
            })
        {
            let line = 1 + text[..text.len() - first.len()].matches('\n').count();
            return Err(Error::Parse {
                location: crate::error::Location {
                    source: source.to_string(),
                    line: Some(line),
                },
                message: format!("bad recipe: a recipe is a JSON object, found {found}"),
                kind: crate::error::ParseKind::Invalid,
            });
        }
        serde_json::from_str(text).map_err(|e| Error::Parse {
            location: crate::error::Location {
                source: source.to_string(),
                line: Some(e.line()),
            },
            message: format!("bad recipe: {e}"),
            // JSON that is not a recipe (an unknown op or field, a wrong type) is invalid;
            // text that is not JSON is malformed.
            kind: match e.classify() {
                serde_json::error::Category::Data => crate::error::ParseKind::Invalid,
                _ => crate::error::ParseKind::Malformed,
            },
        })
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Validates every op over every value it can receive from the domain and precomputes it.
    pub fn compile(&self) -> Result<Compiled> {
        let d = self.domain;
        if !(d.max.is_finite() && d.max > 0.0 && d.max <= INPUT_MAX_LIMIT) {
            return Err(Error::recipe(
                "domain.max",
                format!("must be in (0, {INPUT_MAX_LIMIT}], got {:?}", d.max),
            ));
        }
        if !(d.log2_offset.is_finite() && d.log2_offset > 0.0) {
            return Err(Error::recipe(
                "domain.log2_offset",
                format!("must be > 0, got {:?}", d.log2_offset),
            ));
        }
        let x_max = decode_input(self.input, d.max);
        let mut bounds = [Interval { lo: 0.0, hi: x_max }; 3];
        let mut ops = Vec::with_capacity(self.ops.len());
        let mut warnings = Vec::new();
        let mut source = Vec::with_capacity(self.ops.len());
        for (i, op) in self.ops.iter().enumerate() {
            let (compiled, op_warnings) = op
                .compile(bounds)
                .map_err(|(field, message)| Error::recipe(format!("ops[{i}].{field}"), message))?;
            warnings.extend(op_warnings.into_iter().map(|w| format!("ops[{i}]: {w}")));
            for step in compiled {
                bounds = step.bounds(bounds);
                if bounds
                    .iter()
                    .any(|b| !(b.lo.is_finite() && b.hi.is_finite()))
                {
                    return Err(Error::recipe(
                        format!("ops[{i}]"),
                        "values overflow to infinity over the domain",
                    ));
                }
                ops.push(step);
                source.push(i);
            }
        }
        Ok(Compiled {
            input: self.input,
            domain: d,
            x_max,
            ops,
            source,
            output: self.output,
            warnings,
        })
    }
}

fn decode_input(input: Input, u: f64) -> f64 {
    match input {
        Input::Srgb => srgb::decode(u),
        Input::Linear => u,
    }
}

/// Clamp to [0, 1] and sRGB-encode, branch-free so that baking vectorises it.
#[derive(Clone, Copy)]
struct EncodeDisplay;

impl EncodeDisplay {
    #[inline(always)]
    fn clamp(v: f64) -> f64 {
        let v = if v > 0.0 { v } else { 0.0 };
        if v < 1.0 {
            v
        } else {
            1.0
        }
    }
}

impl crate::color::fastmath::PowerMap for EncodeDisplay {
    #[inline(always)]
    fn base(self, v: f64) -> f64 {
        srgb::encode_base(Self::clamp(v))
    }
    #[inline(always)]
    fn exponent(self) -> f64 {
        srgb::ENCODE_EXPONENT
    }
    #[inline(always)]
    fn finish(self, v: f64, power: f64) -> f64 {
        srgb::encode_finish(Self::clamp(v), power)
    }
}

/// A validated recipe, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    pub input: Input,
    pub domain: Domain,
    /// Linear value at the top of the domain.
    pub x_max: f64,
    pub ops: Vec<CompiledOp>,
    /// For each compiled op, the index of the recipe op it came from.
    pub source: Vec<usize>,
    pub output: Output,
    pub warnings: Vec<String>,
}

impl Compiled {
    /// The unbaked transform of an sRGB-encoded input (clamped to the domain, NaN to 0).
    pub fn eval_code(&self, u: [f64; 3]) -> [f64; 3] {
        let clamp = |v: f64| if v > 0.0 { v.min(self.domain.max) } else { 0.0 };
        self.eval_linear(u.map(|v| self.decode_input(clamp(v))))
    }

    /// The value the ops see for input coordinate `u`.
    pub fn decode_input(&self, u: f64) -> f64 {
        decode_input(self.input, u)
    }

    /// Runs the ops and the output encoding on linear values.
    pub fn eval_linear(&self, x: [f64; 3]) -> [f64; 3] {
        self.finish(self.run_ops(x, 0))
    }

    pub fn run_ops(&self, mut x: [f64; 3], from: usize) -> [f64; 3] {
        for op in &self.ops[from..] {
            x = op.apply(x);
        }
        x
    }

    pub fn finish(&self, x: [f64; 3]) -> [f64; 3] {
        let mut one = [x];
        self.finish_slice(&mut one);
        one[0]
    }

    /// The output encoding: clamp to [0, 1] and sRGB-encode, or nothing for linear output.
    pub fn finish_slice(&self, values: &mut [[f64; 3]]) {
        if self.output == Output::Srgb {
            crate::color::fastmath::map_powers_in_place(values.as_flattened_mut(), EncodeDisplay);
        }
    }

    /// Number of leading ops that act on each channel alone.
    pub fn per_channel_prefix(&self) -> usize {
        self.ops.iter().take_while(|op| op.is_per_channel()).count()
    }

    /// The log2 shaper: linear value to lattice coordinate in [0, 1].
    pub fn log2_coordinate(&self, x: f64) -> f64 {
        let c = self.domain.log2_offset;
        let x = if x > 0.0 { x.min(self.x_max) } else { 0.0 };
        (x / c).ln_1p() / (self.x_max / c).ln_1p()
    }

    /// Inverse of [`Compiled::log2_coordinate`].
    pub fn log2_linear(&self, t: f64) -> f64 {
        let c = self.domain.log2_offset;
        c * (t * (self.x_max / c).ln_1p()).exp_m1()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ISSUE_EXAMPLE: &str = r#"{"domain": {"shaper": "srgb", "max": 2.0},
     "ops": [{"op": "exposure", "stops": 0.5},
             {"op": "cdl", "slope": [1.1,1,0.9], "offset": [0.01,0,-0.01], "power": [1,1.1,0.95], "saturation": 0.9},
             {"op": "multiply", "rgb": [0.6, 1.0, 1.0]},
             {"op": "saturation", "amount": 1.2},
             {"op": "contrast", "amount": 1.1, "pivot": 0.18},
             {"op": "tonemap", "preset": "uncharted2-blog", "white_point": 9.0}],
     "output": "srgb"}"#;

    #[test]
    fn json_that_is_not_an_object_is_an_invalid_recipe_with_its_line() {
        for (text, found, line) in [
            ("[]", "an array", 1),
            (
                "\n\n  [{\"op\": \"exposure\", \"stops\": 1}]",
                "an array",
                3,
            ),
            ("3.5", "a scalar", 1),
            ("\"srgb\"", "a string", 1),
            ("null", "null", 1),
        ] {
            let e = Recipe::from_json(text, "r.json").expect_err(text);
            assert_eq!(e.line(), Some(line), "{text}");
            assert!(e.to_string().contains(found), "{text}: {e}");
            assert!(
                matches!(
                    e,
                    Error::Parse {
                        kind: crate::error::ParseKind::Invalid,
                        ..
                    }
                ),
                "{text}: {e:?}"
            );
        }
        let e = Recipe::from_json("nonsense", "r.json").expect_err("not JSON");
        assert!(
            matches!(
                e,
                Error::Parse {
                    kind: crate::error::ParseKind::Malformed,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(Recipe::from_json("  {}", "r.json").is_ok());
    }

    #[test]
    fn the_documented_example_parses_compiles_and_round_trips() {
        let recipe = Recipe::from_json(ISSUE_EXAMPLE, "example.json").expect("parse");
        let compiled = recipe.compile().expect("valid");
        assert_eq!(
            compiled.ops.len(),
            7,
            "the CDL compiles to its per-channel part and a saturation"
        );
        assert_eq!(compiled.source, [0, 1, 1, 2, 3, 4, 5]);
        assert!(compiled.warnings.is_empty(), "{:?}", compiled.warnings);
        // The CDL offset lifts red black and pushes blue below 0, which the output clamps.
        let black = compiled.eval_code([0.0; 3]);
        assert!(black[0] > 0.0 && black[2] == 0.0, "{black:?}");
        let back = Recipe::from_json(&recipe.to_json(), "back").expect("reparse");
        assert_eq!(back, recipe);
    }

    #[test]
    fn linear_input_skips_the_decode() {
        let text = r#"{"input": "linear", "domain": {"max": 1.5}, "ops": [{"op": "exposure", "stops": 1}], "output": "linear"}"#;
        let recipe = Recipe::from_json(text, "linear.json").expect("parse");
        let compiled = recipe.compile().expect("valid");
        assert_eq!(compiled.x_max, 1.5);
        assert_eq!(compiled.eval_code([0.25, 1.0, 2.0]), [0.5, 2.0, 3.0]);
        let lut = crate::bake::bake(&recipe, 4).expect("bake").lut;
        assert_eq!(
            (lut.cube.at(1, 2, 3), lut.cube.domain_max),
            ([1.0, 2.0, 3.0], [1.5; 3])
        );
        // The default is left out when written, so recipes without it read back unchanged.
        assert!(recipe.to_json().contains("\"input\": \"linear\""));
        assert!(!Recipe::from_preset("uncharted2-blog")
            .to_json()
            .contains("input"));
        assert_eq!(
            Recipe::from_json(&recipe.to_json(), "back").expect("reparse"),
            recipe
        );
    }

    #[test]
    fn errors_name_the_op_and_field() {
        let bad = r#"{"ops": [{"op": "exposure", "stops": 1}, {"op": "tonemap", "preset": "uncharted2-gdc", "white_point": -2}]}"#;
        let err = Recipe::from_json(bad, "r.json")
            .expect("parse")
            .compile()
            .expect_err("negative white");
        assert!(err.to_string().contains("ops[1].white_point"), "{err}");
        let unknown = r#"{"ops": [], "grade": 1}"#;
        let err = Recipe::from_json(unknown, "r.json").expect_err("unknown field");
        assert!(
            err.to_string().contains("r.json:1") && err.to_string().contains("grade"),
            "{err}"
        );
    }

    #[test]
    fn tonemap_is_checked_over_what_reaches_it() {
        // +3 stops before the talk's curve pushes the domain far past its turning point.
        let recipe = Recipe {
            ops: vec![
                Op::Exposure { stops: 3.0 },
                Op::Tonemap(TonemapSpec::preset("uncharted4-talk")),
            ],
            ..Recipe::from_preset("uncharted4-talk")
        };
        let compiled = recipe.compile().expect("valid");
        assert!(compiled
            .warnings
            .iter()
            .any(|w| w.starts_with("ops[1]") && w.contains("monotonic")));
    }

    #[test]
    fn log2_shaper_round_trips_and_keeps_black() {
        let compiled = Recipe {
            domain: Domain {
                shaper: LatticeSpacing::Log2,
                ..Domain::default()
            },
            ..Recipe::from_preset("uncharted2-blog")
        }
        .compile()
        .expect("valid");
        assert_eq!(compiled.log2_coordinate(0.0), 0.0);
        assert!((compiled.log2_coordinate(compiled.x_max) - 1.0).abs() < 1e-15);
        for i in 0..=100 {
            let t = f64::from(i) / 100.0;
            assert!((compiled.log2_coordinate(compiled.log2_linear(t)) - t).abs() < 1e-13);
        }
    }
}
