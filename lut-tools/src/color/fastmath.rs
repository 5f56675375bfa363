//! Branch-free f64 `ln`, `exp` and `x^a`, written so that the compiler vectorises them across a
//! slice, and [`map_in_place`] and [`map_powers_in_place`], which run such functions over a slice
//! with AVX2 and FMA when the CPU has them.
//!
//! Baking spends most of its time in powers (contrast, the sRGB encode): libm's `ln`/`exp` are
//! calls that keep the loop scalar. These use only f64 arithmetic and 64-bit integer shifts and
//! masks (no integer↔float conversions, which AVX2 lacks for 64-bit lanes):
//! - `ln`: `x = 2^e·m` with `m` in [√½, √2); `ln m = 2·atanh(f)`, `f = (m−1)/(m+1)`, as the odd
//!   series `2f + f·(Lg1·f² + … + Lg7·f¹⁴)` with fdlibm's minimax coefficients (|f| ≤ 0.172).
//! - Both series are summed by Estrin's scheme (at most 16 terms).
//! - `exp`: `y = k·ln2 + r` with `|r| ≤ ln2/2` (Cody–Waite split of ln 2); `e^r` by its Taylor
//!   series to `r¹⁴`; `2^k` put together in the exponent bits.
//!
//! Both are within 2 ulps of libm over the tested ranges; `x^a` within `(4 + 2|a ln x|)` ulps.
//!
//! Multiply-adds are fused (`mul_add`): one instruction in the AVX2+FMA builds, libm's correctly
//! rounded `fma` elsewhere, so the bits never depend on the CPU. Fusing shortens the series'
//! dependency chains, and [`map_powers_in_place`] runs a power in stages so that many of those
//! chains overlap: together a 65³ bake took a third less time on a Zen 3.

const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 2^52: adding it to a non-negative integer below 2^52 puts the integer in the low mantissa bits.
const TWO_52: f64 = 4_503_599_627_370_496.0;
const ROUNDER: f64 = 1.5 * TWO_52;
const MANTISSA: u64 = 0x000f_ffff_ffff_ffff;
const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;

/// The atanh series past its first term, as fdlibm's `e_log.c` fits it (Lg1..Lg7, a minimax
/// polynomial in `f²` for `|f| ≤ 0.1716`, error below 2^-58.45): `ln m = 2f + f·Σ Lgₖ·f²ᵏ`.
const LN_SERIES: [f64; 7] = [
    6.666_666_666_666_735e-1,
    3.999_999_999_940_942e-1,
    2.857_142_874_366_239e-1,
    2.222_219_843_214_978_4e-1,
    1.818_357_216_161_805e-1,
    1.531_383_769_920_937_3e-1,
    1.479_819_860_511_658_6e-1,
];

/// `1/n!`: the exp series.
const EXP_SERIES: [f64; 15] = {
    let mut c = [1.0; 15];
    let mut n = 1;
    while n < 15 {
        c[n] = c[n - 1] / n as f64;
        n += 1;
    }
    c
};

/// `Σ c[k]·x^k` by Estrin's scheme: pairs, then pairs of pairs, with powers `x², x⁴, x⁸`. The
/// dependency chain is four steps deep instead of the N of Horner's rule, which is what limits
/// these series in a vector loop.
#[inline(always)]
fn estrin<const N: usize>(c: &[f64; N], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    // The bounds are constants after inlining, so terms past the series are never computed.
    let pair = |k: usize| match (k + 1 < N, k < N) {
        (true, _) => c[k + 1].mul_add(x, c[k]),
        (false, true) => c[k],
        _ => 0.0,
    };
    let quad = |k: usize| {
        if k + 2 < N {
            pair(k + 2).mul_add(x2, pair(k))
        } else {
            pair(k)
        }
    };
    let octet = |k: usize| {
        if k + 4 < N {
            quad(k + 4).mul_add(x4, quad(k))
        } else {
            quad(k)
        }
    };
    if N > 8 {
        octet(8).mul_add(x8, octet(0))
    } else {
        octet(0)
    }
}

#[inline(always)]
fn select(condition: bool, a: f64, b: f64) -> f64 {
    if condition {
        a
    } else {
        b
    }
}

/// Natural log of a finite `x > 0` (subnormals included).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let tiny = x < f64::MIN_POSITIVE;
    let x = select(tiny, x * TWO_52 * 4.0, x);
    let bits = x.to_bits();
    // The biased exponent, read as a float through the 2^52 trick.
    let biased = f64::from_bits((bits >> 52) | TWO_52.to_bits()) - TWO_52;
    let m = f64::from_bits((bits & MANTISSA) | ONE_BITS);
    let high = m > std::f64::consts::SQRT_2;
    let m = select(high, m * 0.5, m);
    let e = biased - 1023.0 + select(high, 1.0, 0.0) - select(tiny, 54.0, 0.0);
    let f = (m - 1.0) / (m + 1.0);
    let s = f * f;
    let tail = s * estrin(&LN_SERIES, s);
    e.mul_add(LN2_HI, f.mul_add(2.0 + tail, e * LN2_LO))
}

/// `e^y`, for `y` clamped to [−708, 709] (results below 1e-307 come out as about 1e-308).
#[inline(always)]
pub fn exp(y: f64) -> f64 {
    let y = y.clamp(-708.0, 709.0);
    // Round to the nearest integer by adding and removing 1.5·2^52 (no libm call).
    let k = y.mul_add(std::f64::consts::LOG2_E, ROUNDER) - ROUNDER;
    let r = k.mul_add(-LN2_LO, k.mul_add(-LN2_HI, y));
    let p = estrin(&EXP_SERIES, r);
    // k + 1023 is in 1..=2046 here; through the 2^52 trick it lands in the low bits, and a shift
    // by 52 moves it into the exponent field.
    let scale = f64::from_bits((k + 1023.0 + TWO_52).to_bits() << 52);
    p * scale
}

/// `x^a` for finite `x > 0`.
#[inline(always)]
pub fn pow_positive(x: f64, a: f64) -> f64 {
    exp(a * ln(x))
}

/// A function of one value, for [`map_in_place`]. A trait rather than a closure so that the
/// function is inlined (and vectorised) inside the AVX2 build.
pub trait Map: Copy {
    fn map(self, v: f64) -> f64;
}

/// `*v = f.map(*v)` for every value, compiled with AVX2 where the CPU has it. Both builds run
/// the same IEEE operations, so results do not depend on the CPU.
pub fn map_in_place(values: &mut [f64], f: impl Map) {
    fast_path!(has_avx2_fma() => map_avx2(values, f); map_generic(values, f))
}

/// Whether the CPU runs the AVX2+FMA builds of the f64 paths. Elsewhere `mul_add` is libm's
/// `fma`: slower, the same bits.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// A function of one value around one power, `finish(v, base(v)^exponent)`, for
/// [`map_powers_in_place`].
pub trait PowerMap: Copy {
    /// The power's base: positive (`ln` takes +∞ as 2^1024, so its power is finite but huge).
    fn base(self, v: f64) -> f64;
    fn exponent(self) -> f64;
    fn finish(self, v: f64, power: f64) -> f64;
}

/// `*v = f.finish(*v, pow_positive(f.base(*v), f.exponent()))` for every value, in stages (`ln`, then `exp`, then `finish`) over blocks
/// that stay in L1. Each stage's loop body is short, so the CPU overlaps many values' dependency
/// chains; one loop of whole powers kept only one or two in flight.
pub fn map_powers_in_place(values: &mut [f64], f: impl PowerMap) {
    fast_path!(has_avx2_fma() => powers_avx2(values, f); powers_generic(values, f))
}

#[inline(always)]
fn powers_generic(values: &mut [f64], f: impl PowerMap) {
    const STAGE: usize = 256;
    let mut logs = [0.0f64; STAGE];
    for block in values.chunks_mut(STAGE) {
        let logs = &mut logs[..block.len()];
        for (l, v) in logs.iter_mut().zip(block.iter()) {
            *l = f.exponent() * ln(f.base(*v));
        }
        for l in logs.iter_mut() {
            *l = exp(*l);
        }
        for (v, p) in block.iter_mut().zip(logs.iter()) {
            *v = f.finish(*v, *p);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn powers_avx2(values: &mut [f64], f: impl PowerMap) {
    powers_generic(values, f);
}

#[inline(always)]
fn map_generic(values: &mut [f64], f: impl Map) {
    // Sixteen values per step: four independent vectors, so that the long dependency chains of
    // the series overlap instead of waiting on each other.
    let mut chunks = values.chunks_exact_mut(16);
    for chunk in &mut chunks {
        for v in chunk.iter_mut() {
            *v = f.map(*v);
        }
    }
    for v in chunks.into_remainder() {
        *v = f.map(*v);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn map_avx2(values: &mut [f64], f: impl Map) {
    map_generic(values, f);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            ((a - b) / b).abs() / f64::EPSILON
        }
    }

    #[test]
    fn ln_is_within_two_ulps_of_libm() {
        let mut rng = fastrand::Rng::with_seed(5);
        for _ in 0..200_000 {
            let x = (rng.f64() * 2000.0 - 1000.0).exp2();
            let (ours, libm) = (ln(x), x.ln());
            assert!(
                (ours - libm).abs() <= 2.0 * f64::EPSILON * libm.abs().max(1.0),
                "ln({x}) = {ours} vs {libm}"
            );
        }
        for x in [
            1.0,
            2.0,
            0.5,
            std::f64::consts::SQRT_2,
            f64::MIN_POSITIVE,
            1e-310,
            5e-324,
            f64::MAX,
        ] {
            assert!(
                (ln(x) - x.ln()).abs() <= 2.0 * f64::EPSILON * x.ln().abs().max(1.0),
                "ln({x})"
            );
        }
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn exp_is_within_two_ulps_of_libm() {
        let mut rng = fastrand::Rng::with_seed(6);
        for _ in 0..200_000 {
            let y = rng.f64() * 1410.0 - 705.0;
            assert!(
                ulps(exp(y), y.exp()) <= 2.0,
                "exp({y}) = {} vs {}",
                exp(y),
                y.exp()
            );
        }
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-1000.0) < 1e-300 && exp(-1000.0) >= 0.0);
        assert!(exp(1000.0).is_finite());
    }

    #[test]
    fn powers_are_within_a_few_ulps_of_powf() {
        let mut rng = fastrand::Rng::with_seed(7);
        for _ in 0..200_000 {
            let x = rng.f64() * 20.0 + 1e-9;
            let a = rng.f64() * 4.0 + 0.05;
            let err = ulps(pow_positive(x, a), x.powf(a));
            assert!(err <= 4.0 + 2.0 * (a * x.ln()).abs(), "{x}^{a}: {err} ulps");
        }
    }

    #[test]
    fn map_powers_in_place_matches_the_scalar_function() {
        #[derive(Clone, Copy)]
        struct Shifted(f64);
        impl PowerMap for Shifted {
            fn base(self, v: f64) -> f64 {
                v + 0.5
            }
            fn exponent(self) -> f64 {
                self.0
            }
            fn finish(self, v: f64, power: f64) -> f64 {
                power - v
            }
        }
        // Longer than one stage block, and not a multiple of it.
        let mut values: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.013).collect();
        let expected: Vec<f64> = values
            .iter()
            .map(|v| pow_positive(v + 0.5, 2.2) - v)
            .collect();
        map_powers_in_place(&mut values, Shifted(2.2));
        assert_eq!(values, expected);
    }

    #[test]
    fn map_in_place_matches_the_scalar_function() {
        #[derive(Clone, Copy)]
        struct Power(f64);
        impl Map for Power {
            #[inline(always)]
            fn map(self, v: f64) -> f64 {
                pow_positive(v, self.0)
            }
        }
        let mut values: Vec<f64> = (1..1000).map(|i| f64::from(i) * 0.013).collect();
        let expected: Vec<f64> = values.iter().map(|v| pow_positive(*v, 1.7)).collect();
        map_in_place(&mut values, Power(1.7));
        assert_eq!(values, expected);
    }
}
