//! The grade ops of a recipe: their JSON shape, validation, value bounds and evaluation in f64.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::tonemap::{Tonemap, TonemapSpec};
use crate::color::delta_e::bt709_to_xyz;
use crate::color::fastmath::{map_in_place, map_powers_in_place, PowerMap};

/// Rec.709 luma weights, used by `saturation` and by the CDL saturation (as in OpenColorIO).
pub const LUMA_709: [f64; 3] = [0.2126, 0.7152, 0.0722];
pub const MID_GREY: f64 = 0.18;

fn ones() -> [f64; 3] {
    [1.0; 3]
}
fn one() -> f64 {
    1.0
}
fn mid_grey() -> f64 {
    MID_GREY
}

/// One grade op as written in a recipe. Unknown ops and unknown fields are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Op {
    /// `x · 2^stops`.
    Exposure { stops: f64 },
    /// ASC CDL, no-clamp style: `y = slope·x + offset`; `y^power` where `y > 0` (else `y`);
    /// then saturation around Rec.709 luma.
    Cdl {
        #[serde(default = "ones")]
        slope: [f64; 3],
        #[serde(default)]
        offset: [f64; 3],
        #[serde(default = "ones")]
        power: [f64; 3],
        #[serde(default = "one")]
        saturation: f64,
    },
    /// Per-channel multiply (the talk's "cyan multiply" tint).
    Multiply { rgb: [f64; 3] },
    /// `luma + amount·(x − luma)`, Rec.709 luma.
    Saturation { amount: f64 },
    /// `pivot · max(0, x/pivot)^amount`.
    Contrast {
        amount: f64,
        #[serde(default = "mid_grey")]
        pivot: f64,
    },
    /// `y = gain·(x + lift·(1 − x))`, then `y^(1/gamma)` where `y > 0` (else `y`), per channel.
    LiftGammaGain {
        #[serde(default)]
        lift: [f64; 3],
        #[serde(default = "ones")]
        gamma: [f64; 3],
        #[serde(default = "ones")]
        gain: [f64; 3],
    },
    /// Treats a CIE daylight illuminant of `temperature` kelvin as the scene's white and adapts it
    /// to D65 with the Bradford transform, in linear BT.709.
    WhiteBalance { temperature: f64 },
    /// A filmic tonemap curve; see [`TonemapSpec`].
    Tonemap(TonemapSpec),
}

/// A closed interval of values one channel can take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    pub fn map_monotonic(self, f: impl Fn(f64) -> f64) -> Self {
        Interval {
            lo: f(self.lo),
            hi: f(self.hi),
        }
    }
}

/// An op with its parameters checked and its derived values (matrices, curves) computed.
#[derive(Debug, Clone, PartialEq)]
pub enum CompiledOp {
    Scale([f64; 3]),
    /// The per-channel part of a CDL; its saturation compiles to a separate `Saturation`.
    Cdl {
        slope: [f64; 3],
        offset: [f64; 3],
        power: [f64; 3],
    },
    Saturation(f64),
    Contrast {
        amount: f64,
        pivot: f64,
    },
    LiftGammaGain {
        lift: [f64; 3],
        inv_gamma: [f64; 3],
        gain: [f64; 3],
    },
    Matrix(DMat3),
    Tonemap(Tonemap),
}

fn check_finite(field: &str, values: &[f64]) -> Result<(), (String, String)> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err((field.to_string(), format!("must be finite, got {v:?}"))),
        None => Ok(()),
    }
}

fn check_range(
    field: &str,
    values: &[f64],
    ok: impl Fn(f64) -> bool,
    rule: &str,
) -> Result<(), (String, String)> {
    check_finite(field, values)?;
    for (i, v) in values.iter().enumerate() {
        if !ok(*v) {
            let at = if values.len() > 1 {
                format!("[{i}]")
            } else {
                String::new()
            };
            return Err((format!("{field}{at}"), format!("must be {rule}, got {v:?}")));
        }
    }
    Ok(())
}

impl Op {
    /// Checks the parameters and precomputes. `input` bounds the values reaching this op, so the
    /// tonemap can be checked over everything it will see. Returns the op and its warnings;
    /// errors carry the field name (relative to the op) and the reason.
    pub fn compile(
        &self,
        input: [Interval; 3],
    ) -> Result<(Vec<CompiledOp>, Vec<String>), (String, String)> {
        let mut warnings = Vec::new();
        let op = match self {
            Op::Exposure { stops } => {
                check_range("stops", &[*stops], |s| s.abs() <= 64.0, "within ±64")?;
                CompiledOp::Scale([stops.exp2(); 3])
            }
            Op::Multiply { rgb } => {
                check_range("rgb", rgb, |v| v >= 0.0, ">= 0")?;
                CompiledOp::Scale(*rgb)
            }
            Op::Cdl {
                slope,
                offset,
                power,
                saturation,
            } => {
                check_range("slope", slope, |v| v >= 0.0, ">= 0")?;
                check_finite("offset", offset)?;
                check_range("power", power, |v| v > 0.0, "> 0")?;
                check_range("saturation", &[*saturation], |v| v >= 0.0, ">= 0")?;
                // Split off the saturation so that baking can run the per-channel part per axis.
                let per_channel = CompiledOp::Cdl {
                    slope: *slope,
                    offset: *offset,
                    power: *power,
                };
                let ops = if *saturation == 1.0 {
                    vec![per_channel]
                } else {
                    vec![per_channel, CompiledOp::Saturation(*saturation)]
                };
                return Ok((ops, warnings));
            }
            Op::Saturation { amount } => {
                check_range("amount", &[*amount], |v| v >= 0.0, ">= 0")?;
                CompiledOp::Saturation(*amount)
            }
            Op::Contrast { amount, pivot } => {
                check_range("amount", &[*amount], |v| v > 0.0, "> 0")?;
                check_range("pivot", &[*pivot], |v| v > 0.0, "> 0")?;
                CompiledOp::Contrast {
                    amount: *amount,
                    pivot: *pivot,
                }
            }
            Op::LiftGammaGain { lift, gamma, gain } => {
                check_range("lift", lift, |v| v < 1.0, "< 1")?;
                check_range("gamma", gamma, |v| v > 0.0, "> 0")?;
                check_range("gain", gain, |v| v >= 0.0, ">= 0")?;
                CompiledOp::LiftGammaGain {
                    lift: *lift,
                    inv_gamma: gamma.map(|g| 1.0 / g),
                    gain: *gain,
                }
            }
            Op::WhiteBalance { temperature } => {
                check_range(
                    "temperature",
                    &[*temperature],
                    |t| (4000.0..=25000.0).contains(&t),
                    "in 4000..=25000 K (the CIE daylight locus)",
                )?;
                CompiledOp::Matrix(white_balance_matrix(*temperature))
            }
            Op::Tonemap(spec) => {
                let curve = spec.resolve()?;
                let x_max = input.iter().map(|i| i.hi).fold(0.0, f64::max);
                warnings.extend(curve.check(x_max)?);
                CompiledOp::Tonemap(curve)
            }
        };
        Ok((vec![op], warnings))
    }
}

impl CompiledOp {
    /// True when each output channel depends only on the same input channel, so baking can
    /// evaluate it once per lattice axis value instead of once per lattice point.
    pub fn is_per_channel(&self) -> bool {
        match self {
            CompiledOp::Saturation(amount) => *amount == 1.0,
            CompiledOp::Matrix(_) => false,
            _ => true,
        }
    }

    pub fn apply(&self, rgb: [f64; 3]) -> [f64; 3] {
        let mut one = [rgb];
        self.apply_slice(&mut one);
        one[0]
    }

    /// Applies the op to every value; the match on the op is outside the loop, which is what
    /// makes baking a large lattice fast.
    pub fn apply_slice(&self, values: &mut [[f64; 3]]) {
        fast_path!(crate::color::fastmath::has_avx2_fma() => self.apply_slice_fma(values); self.apply_slice_generic(values))
    }

    /// The linear ops' loops four lanes wide. The powers and curves dispatch on their own
    /// (`map_powers_in_place`, `map_in_place`), so this changes no bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn apply_slice_fma(&self, values: &mut [[f64; 3]]) {
        self.apply_slice_generic(values);
    }

    /// One plain loop per op over the slice, so that each vectorises on its own; the loops'
    /// shapes repeat, their bodies do not.
    #[inline(always)]
    fn apply_slice_generic(&self, values: &mut [[f64; 3]]) {
        match self {
            CompiledOp::Scale(s) => {
                for v in values {
                    for c in 0..3 {
                        v[c] *= s[c];
                    }
                }
            }
            CompiledOp::Cdl {
                slope,
                offset,
                power,
            } => {
                for v in values.iter_mut() {
                    for c in 0..3 {
                        v[c] = slope[c] * v[c] + offset[c];
                    }
                }
                positive_powers(values, *power);
            }
            CompiledOp::Saturation(amount) => {
                for v in values {
                    *v = saturate(*v, *amount);
                }
            }
            CompiledOp::Contrast { amount, pivot } => {
                // Over the flat slice, so that the power vectorises.
                map_powers_in_place(
                    values.as_flattened_mut(),
                    Contrast {
                        amount: *amount,
                        pivot: *pivot,
                    },
                );
            }
            CompiledOp::LiftGammaGain {
                lift,
                inv_gamma,
                gain,
            } => {
                for v in values.iter_mut() {
                    for c in 0..3 {
                        // x + lift(1 − x) written as (1 − lift)x + lift: no cancellation near x = 1.
                        v[c] = gain[c] * ((1.0 - lift[c]) * v[c] + lift[c]);
                    }
                }
                positive_powers(values, *inv_gamma);
            }
            CompiledOp::Matrix(m) => {
                for v in values {
                    *v = (*m * DVec3::from_array(*v)).to_array();
                }
            }
            CompiledOp::Tonemap(Tonemap::Hable(curve)) => {
                map_in_place(values.as_flattened_mut(), *curve);
            }
            CompiledOp::Tonemap(Tonemap::Piecewise(curve)) => {
                for v in values {
                    for c in 0..3 {
                        v[c] = curve.eval(v[c]);
                    }
                }
            }
        }
    }

    /// Bounds of the output given bounds of the input (interval arithmetic; conservative).
    pub fn bounds(&self, input: [Interval; 3]) -> [Interval; 3] {
        match self {
            CompiledOp::Saturation(amount) => linear_bounds(&saturation_matrix(*amount), input),
            CompiledOp::Matrix(m) => linear_bounds(m, input),
            CompiledOp::Tonemap(curve) => input.map(|i| {
                let (lo, hi) = curve.range_on(i.lo, i.hi);
                Interval { lo, hi }
            }),
            _ => {
                let mut out = input;
                for c in 0..3 {
                    out[c] = per_channel_interval(self, c, input[c]);
                }
                out
            }
        }
    }
}

/// `v[c] = v[c]^power[c]` where `v[c] > 0` and `power[c] != 1` (other values pass through),
/// a channel at a time over blocks of the slice copied out, so that the powers run in stages.
fn positive_powers(values: &mut [[f64; 3]], power: [f64; 3]) {
    let mut channel = [0.0f64; 256];
    for block in values.chunks_mut(channel.len()) {
        let channel = &mut channel[..block.len()];
        for c in (0..3).filter(|&c| power[c] != 1.0) {
            for (x, v) in channel.iter_mut().zip(block.iter()) {
                *x = v[c];
            }
            map_powers_in_place(channel, PositivePower(power[c]));
            for (x, v) in channel.iter().zip(block.iter_mut()) {
                v[c] = *x;
            }
        }
    }
}

/// `y^a` for `y > 0`, else `y`.
#[derive(Clone, Copy)]
struct PositivePower(f64);

impl PowerMap for PositivePower {
    #[inline(always)]
    fn base(self, y: f64) -> f64 {
        if y > 0.0 {
            y
        } else {
            1.0
        }
    }
    #[inline(always)]
    fn exponent(self) -> f64 {
        self.0
    }
    #[inline(always)]
    fn finish(self, y: f64, power: f64) -> f64 {
        if y > 0.0 {
            power
        } else {
            y
        }
    }
}

/// `pivot · max(0, x/pivot)^amount`, branch-free.
#[derive(Clone, Copy)]
struct Contrast {
    amount: f64,
    pivot: f64,
}

impl PowerMap for Contrast {
    #[inline(always)]
    fn base(self, v: f64) -> f64 {
        if v > 0.0 {
            v / self.pivot
        } else {
            1.0
        }
    }
    #[inline(always)]
    fn exponent(self) -> f64 {
        self.amount
    }
    #[inline(always)]
    fn finish(self, v: f64, power: f64) -> f64 {
        let raised = self.pivot * power;
        if v > 0.0 {
            raised
        } else {
            0.0
        }
    }
}

/// Per-channel ops other than the tonemap are non-decreasing for valid parameters.
fn per_channel_interval(op: &CompiledOp, channel: usize, i: Interval) -> Interval {
    let at = |x: f64| {
        let mut rgb = [0.0; 3];
        rgb[channel] = x;
        op.apply(rgb)[channel]
    };
    i.map_monotonic(at)
}

fn saturate(rgb: [f64; 3], amount: f64) -> [f64; 3] {
    if amount == 1.0 {
        return rgb;
    }
    let luma = LUMA_709[0] * rgb[0] + LUMA_709[1] * rgb[1] + LUMA_709[2] * rgb[2];
    [0, 1, 2].map(|c| amount * (rgb[c] - luma) + luma)
}

fn saturation_matrix(amount: f64) -> DMat3 {
    let luma_rows = DMat3::from_cols(
        DVec3::splat(LUMA_709[0]),
        DVec3::splat(LUMA_709[1]),
        DVec3::splat(LUMA_709[2]),
    );
    DMat3::IDENTITY * amount + luma_rows * (1.0 - amount)
}

fn linear_bounds(m: &DMat3, input: [Interval; 3]) -> [Interval; 3] {
    let rows = m.transpose();
    [rows.x_axis, rows.y_axis, rows.z_axis].map(|row| {
        let mut out = Interval { lo: 0.0, hi: 0.0 };
        for (w, i) in row.to_array().iter().zip(input) {
            let (a, b) = (w * i.lo, w * i.hi);
            out.lo += a.min(b);
            out.hi += a.max(b);
        }
        out
    })
}

/// CIE daylight chromaticity for a correlated colour temperature (CIE 15:2004, eq. 3.3/3.4).
pub fn daylight_xy(kelvin: f64) -> (f64, f64) {
    let t = kelvin;
    let x = if t <= 7000.0 {
        -4.6070e9 / t.powi(3) + 2.9678e6 / t.powi(2) + 0.09911e3 / t + 0.244063
    } else {
        -2.0064e9 / t.powi(3) + 1.9018e6 / t.powi(2) + 0.24748e3 / t + 0.237040
    };
    (x, -3.0 * x * x + 2.870 * x - 0.275)
}

/// Bradford chromatic adaptation from daylight at `kelvin` to D65, as a linear BT.709 matrix.
pub fn white_balance_matrix(kelvin: f64) -> DMat3 {
    let bradford = DMat3::from_cols_array(&[
        0.8951, -0.7502, 0.0389, 0.2664, 1.7135, -0.0685, -0.1614, 0.0367, 1.0296,
    ]);
    let (x, y) = daylight_xy(kelvin);
    let source = DVec3::new(x / y, 1.0, (1.0 - x - y) / y);
    let d65 = DVec3::new(0.3127 / 0.3290, 1.0, (1.0 - 0.3127 - 0.3290) / 0.3290);
    let gains = (bradford * d65) / (bradford * source);
    let adapt = bradford.inverse() * DMat3::from_diagonal(gains) * bradford;
    let to_xyz = bt709_to_xyz();
    to_xyz.inverse() * adapt * to_xyz
}

#[cfg(test)]
mod tests {
    use super::*;

    fn everything() -> [Interval; 3] {
        [Interval { lo: 0.0, hi: 5.0 }; 3]
    }

    /// The compiled ops of one recipe op, as one op (a CDL with saturation compiles to two).
    struct Compiled(Vec<CompiledOp>);

    impl Compiled {
        fn apply(&self, rgb: [f64; 3]) -> [f64; 3] {
            self.0.iter().fold(rgb, |v, op| op.apply(v))
        }
        fn bounds(&self, input: [Interval; 3]) -> [Interval; 3] {
            self.0.iter().fold(input, |b, op| op.bounds(b))
        }
    }

    fn compile(json: &str) -> Compiled {
        let op: Op = serde_json::from_str(json).expect("parse");
        Compiled(op.compile(everything()).expect("valid").0)
    }

    #[test]
    fn cdl_skips_the_power_for_non_positive_values() {
        let cdl = compile(r#"{"op":"cdl","slope":[1,1,1],"offset":[-0.5,0,0.1],"power":[2,2,2]}"#);
        let out = cdl.apply([0.25, 0.5, 0.2]);
        assert_eq!(out[0], -0.25);
        assert_eq!(out[1], 0.25);
        assert!((out[2] - 0.09).abs() < 1e-15);
    }

    #[test]
    fn cdl_and_lift_gamma_gain_slices_equal_their_formulas_per_value() {
        use crate::color::fastmath::pow_positive;
        // More values than one block of the staged powers, with a power of 1 in one channel
        // and values on both sides of 0.
        let values: Vec<[f64; 3]> = (0..700)
            .map(|i| {
                let t = f64::from(i) / 350.0 - 0.4;
                [t, 1.7 * t, 0.3 - t]
            })
            .collect();
        let powered = |y: f64, a: f64| {
            if y > 0.0 && a != 1.0 {
                pow_positive(y, a)
            } else {
                y
            }
        };
        let check = |op: &CompiledOp, f: &dyn Fn(usize, f64) -> f64| {
            let mut slice = values.clone();
            op.apply_slice(&mut slice);
            for (got, v) in slice.iter().zip(&values) {
                for c in 0..3 {
                    assert_eq!(got[c], f(c, v[c]), "{op:?} at {v:?}");
                }
            }
        };
        let (slope, offset, power) = ([1.1, 0.9, 1.0], [0.01, -0.02, 0.0], [1.3, 1.0, 0.8]);
        check(
            &CompiledOp::Cdl {
                slope,
                offset,
                power,
            },
            &|c, v| powered(slope[c] * v + offset[c], power[c]),
        );
        let (lift, inv_gamma, gain) = ([0.02, 0.0, -0.01], [1.0, 0.9, 1.2], [1.0, 1.1, 0.95]);
        check(
            &CompiledOp::LiftGammaGain {
                lift,
                inv_gamma,
                gain,
            },
            &|c, v| powered(gain[c] * ((1.0 - lift[c]) * v + lift[c]), inv_gamma[c]),
        );
    }

    #[test]
    fn saturation_keeps_luma_and_zero_is_grey() {
        let grey = compile(r#"{"op":"saturation","amount":0}"#).apply([0.9, 0.1, 0.4]);
        let luma = 0.2126 * 0.9 + 0.7152 * 0.1 + 0.0722 * 0.4;
        for c in grey {
            assert!((c - luma).abs() < 1e-15);
        }
    }

    #[test]
    fn contrast_is_fixed_at_the_pivot() {
        let op = compile(r#"{"op":"contrast","amount":1.4,"pivot":0.18}"#);
        assert!((op.apply([0.18; 3])[0] - 0.18).abs() < 1e-16);
        assert_eq!(op.apply([-1.0; 3])[0], 0.0);
    }

    #[test]
    fn lift_gamma_gain_defaults_are_identity_and_lift_raises_black() {
        let id = compile(r#"{"op":"lift_gamma_gain"}"#);
        assert_eq!(id.apply([0.3, 0.6, 2.0]), [0.3, 0.6, 2.0]);
        let lifted = compile(r#"{"op":"lift_gamma_gain","lift":[0.1,0.1,0.1]}"#);
        assert!((lifted.apply([0.0; 3])[0] - 0.1).abs() < 1e-16);
        assert!((lifted.apply([1.0; 3])[0] - 1.0).abs() < 1e-16);
    }

    #[test]
    fn white_balance_at_d65_is_nearly_identity_and_warm_light_is_cooled() {
        let near = white_balance_matrix(6504.0);
        assert!((near - DMat3::IDENTITY)
            .to_cols_array()
            .iter()
            .all(|v| v.abs() < 2e-3));
        let warm = white_balance_matrix(4000.0) * DVec3::ONE;
        assert!(
            warm.z > warm.x,
            "adapting a 4000 K white to D65 adds blue: {warm:?}"
        );
    }

    #[test]
    fn invalid_parameters_name_the_field() {
        let op: Op = serde_json::from_str(r#"{"op":"cdl","power":[1,0,1]}"#).expect("parse");
        let (field, _) = op.compile(everything()).expect_err("zero power");
        assert_eq!(field, "power[1]");
    }

    #[test]
    fn unknown_ops_and_fields_are_rejected() {
        let err = serde_json::from_str::<Op>(r#"{"op":"blur","radius":2}"#).expect_err("op");
        assert!(err.to_string().contains("blur"), "{err}");
        let err = serde_json::from_str::<Op>(r#"{"op":"exposure","stops":1,"gain":2}"#)
            .expect_err("field");
        assert!(err.to_string().contains("gain"), "{err}");
    }

    #[test]
    fn bounds_contain_every_sampled_output() {
        let ops = [
            compile(
                r#"{"op":"cdl","slope":[1.1,1,0.9],"offset":[0.01,0,-0.01],"power":[1,1.1,0.95],"saturation":1.3}"#,
            ),
            compile(r#"{"op":"saturation","amount":1.6}"#),
            compile(r#"{"op":"white_balance","temperature":4500}"#),
        ];
        for op in ops {
            let bounds = op.bounds(everything());
            let mut rng = fastrand::Rng::with_seed(7);
            for _ in 0..10_000 {
                let rgb = [rng.f64() * 5.0, rng.f64() * 5.0, rng.f64() * 5.0];
                let out = op.apply(rgb);
                for c in 0..3 {
                    assert!(out[c] >= bounds[c].lo - 1e-12 && out[c] <= bounds[c].hi + 1e-12);
                }
            }
        }
    }
}
