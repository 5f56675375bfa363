//! The IEC 61966-2-1 sRGB transfer curve, extended past 1 so that the 0–2 LUT domain of the talk is
//! well defined. Negative values use the linear segment, so both directions are finite.

use super::fastmath::{map_powers_in_place, pow_positive, PowerMap};

const LINEAR_CUTOFF_ENCODED: f64 = 0.04045;
const LINEAR_CUTOFF_LINEAR: f64 = 0.003_130_8;

/// sRGB-encoded value to linear light: `u/12.92` below 0.04045, `((u+0.055)/1.055)^2.4` above.
pub fn decode(u: f64) -> f64 {
    if u <= LINEAR_CUTOFF_ENCODED {
        u / 12.92
    } else {
        ((u + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light to sRGB-encoded: `12.92x` below 0.0031308, `1.055 x^(1/2.4) - 0.055` above.
/// Branch-free (both sides are computed, one is kept) so that slices of it vectorise.
#[inline(always)]
pub fn encode(x: f64) -> f64 {
    encode_finish(x, pow_positive(encode_base(x), ENCODE_EXPONENT))
}

/// The exponent of the encode's power, for callers that evaluate the power in stages.
pub const ENCODE_EXPONENT: f64 = 1.0 / 2.4;

/// The base of the encode's power: `x` above the linear segment, else 1 (any finite positive
/// value would do; its power is discarded).
#[inline(always)]
pub fn encode_base(x: f64) -> f64 {
    if x > LINEAR_CUTOFF_LINEAR {
        x
    } else {
        1.0
    }
}

/// The encode from `x` and `encode_base(x)^ENCODE_EXPONENT`.
#[inline(always)]
pub fn encode_finish(x: f64, power: f64) -> f64 {
    let linear = x * 12.92;
    let curve = 1.055 * power - 0.055;
    if x > LINEAR_CUTOFF_LINEAR {
        curve
    } else {
        linear
    }
}

/// f32 encode for the apply path (`--encode-input srgb`).
pub fn encode_f32(x: f32) -> f32 {
    fast_path!(super::fastmath::has_avx2_fma() => encode_f32_fma(x); encode_f32_generic(x))
}

/// The power's `mul_add`s as instructions rather than libm calls (the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn encode_f32_fma(x: f32) -> f32 {
    encode_f32_generic(x)
}

#[inline(always)]
fn encode_f32_generic(x: f32) -> f32 {
    if x.is_nan() {
        return 0.0;
    }
    encode(f64::from(x)) as f32
}

/// [`encode_f32`] of every value, with the powers in stages over blocks (see
/// [`map_powers_in_place`]): the same bits, about four times as fast.
pub fn encode_f32_slice(values: &mut [f32]) {
    let mut wide = [0.0f64; 256];
    for block in values.chunks_mut(wide.len()) {
        let wide = &mut wide[..block.len()];
        for (w, v) in wide.iter_mut().zip(block.iter()) {
            *w = f64::from(*v);
        }
        map_powers_in_place(wide, EncodeF32);
        for (v, w) in block.iter_mut().zip(wide.iter()) {
            *v = *w as f32;
        }
    }
}

/// [`encode`], with NaN to 0 as in [`encode_f32`]; +∞ comes out huge in f64, so ∞ in f32.
#[derive(Clone, Copy)]
struct EncodeF32;

impl PowerMap for EncodeF32 {
    #[inline(always)]
    fn base(self, x: f64) -> f64 {
        encode_base(x)
    }
    #[inline(always)]
    fn exponent(self) -> f64 {
        ENCODE_EXPONENT
    }
    #[inline(always)]
    fn finish(self, x: f64, power: f64) -> f64 {
        if x.is_nan() {
            0.0
        } else {
            encode_finish(x, power)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slice_encode_equals_the_scalar_one_bit_for_bit() {
        let mut rng = fastrand::Rng::with_seed(11);
        let mut values: Vec<f32> = (0..1000).map(|_| rng.f32() * 6.0 - 1.0).collect();
        values.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            1e-40,
            0.003_130_8,
            1.0,
            f32::MAX,
        ]);
        let expected: Vec<u32> = values.iter().map(|v| encode_f32(*v).to_bits()).collect();
        encode_f32_slice(&mut values);
        let got: Vec<u32> = values.iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, expected);
    }

    #[test]
    fn encode_inverts_decode_across_the_extended_domain() {
        for i in 0..=2000 {
            let u = f64::from(i) / 1000.0;
            let back = encode(decode(u));
            assert!((back - u).abs() < 1e-12, "u={u} back={back}");
        }
    }

    #[test]
    fn encode_matches_the_powf_formula() {
        for i in 4..=100_000 {
            let x = f64::from(i) * 1e-3;
            let exact = 1.055 * x.powf(1.0 / 2.4) - 0.055;
            assert!(
                (encode(x) - exact).abs() <= 8.0 * f64::EPSILON * exact,
                "x={x}"
            );
        }
        assert_eq!(
            encode(0.001),
            0.001 * 12.92,
            "the linear segment below the cutoff"
        );
    }

    #[test]
    fn curve_is_continuous_at_the_cutoff() {
        let below = decode(LINEAR_CUTOFF_ENCODED);
        let above = ((LINEAR_CUTOFF_ENCODED + 0.055) / 1.055).powf(2.4);
        assert!((below - above).abs() < 1e-7);
        assert_eq!(decode(0.0), 0.0);
        assert_eq!(encode(0.0), 0.0);
        assert!(
            (decode(2.0) - 4.9538).abs() < 1e-3,
            "2.0 sRGB is about 4.95 linear"
        );
    }
}
