//! A branch-free base-2 logarithm and square root for `f32`, written so that loops over
//! arrays of them vectorise.

/// Bits of sqrt(1/2): the mantissa is reduced into [sqrt(1/2), sqrt(2)).
const SQRT_HALF_BITS: u32 = 0x3f35_04f3;

/// Coefficients a_0 .. a_2 of log2((1 + s) / (1 - s)) / s ~ sum a_n s^(2n) on
/// |s| <= 3 - 2 sqrt(2): a minimax fit of the relative error (iteratively reweighted least
/// squares, coefficients rounded to `f32`), which stays below 1.6e-7, about one unit in the
/// last place (the series (2 / ln 2) (1 + s^2 / 3 + s^4 / 5 + ...) needs five terms for the
/// same).
const COEFFICIENTS: [f32; 3] = [2.885_390_5, 0.961_588_4, 0.595_778_8];

/// log2(x) for a positive normal `x`, within about 3 units in the last place (tested against
/// libm over the whole normal range).
///
/// With x = 2^e m and m in [sqrt(1/2), sqrt(2)), log2 x = e + log2((1 + s) / (1 - s)) where
/// s = (m - 1) / (m + 1) lies in [-0.172, 0.172], and the odd function of s is a
/// polynomial of degree 5. Zero, subnormal and negative inputs give finite but
/// meaningless values; callers keep their arguments normal.
#[inline(always)]
pub(crate) fn log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let exponent = (bits.wrapping_sub(SQRT_HALF_BITS) as i32) >> 23;
    let mantissa = f32::from_bits(bits.wrapping_sub((exponent as u32) << 23));
    let s = (mantissa - 1.0) / (mantissa + 1.0);
    let s2 = s * s;
    let [a0, a1, a2] = COEFFICIENTS;
    exponent as f32 + s * (a0 + s2 * (a1 + s2 * a2))
}

/// Bits whose shift by one approximates 1 / sqrt(x) to within 3.5 % (the classic
/// inverse-square-root constant, refined by Lomont).
#[cfg(any(test, target_feature = "avx"))]
const INVERSE_SQRT_MAGIC: u32 = 0x5f37_5a86;

/// Inputs below this are scaled by 2^100 first, so that the initial guess is taken from a
/// normal number.
#[cfg(any(test, target_feature = "avx"))]
const TINY: f32 = 1.0e-30;

/// sqrt(x) for a finite `x >= 0`.
///
/// libm's `sqrtf` is the SSE instruction `sqrtss` in inline assembly: correctly rounded and
/// the fastest choice in a baseline x86-64 build, but code built for AVX pays the
/// processor's penalty for mixing the two encodings on every call (ten times slower
/// features, measured), so AVX builds take [`newton_sqrt`] instead.
#[inline(always)]
pub(crate) fn sqrt(x: f32) -> f32 {
    #[cfg(target_feature = "avx")]
    {
        newton_sqrt(x)
    }
    #[cfg(not(target_feature = "avx"))]
    {
        libm::sqrtf(x)
    }
}

/// sqrt(x) for a finite `x >= 0`, within about 2 units in the last place; 0 for 0; plain
/// arithmetic that vectorises in any encoding.
///
/// 1 / sqrt(x) from the bits, three Newton steps r (3 - x r^2) / 2 (the relative error
/// goes 3.5e-2, 1.8e-3, 5e-6, 4e-11 before rounding), then sqrt(x) = x / sqrt(x).
#[cfg(any(test, target_feature = "avx"))]
#[inline(always)]
pub(crate) fn newton_sqrt(x: f32) -> f32 {
    let tiny = x < TINY;
    let scaled = if tiny {
        x * f32::from_bits(0x7180_0000)
    } else {
        x
    };
    let half = 0.5 * scaled;
    let mut inverse = f32::from_bits(INVERSE_SQRT_MAGIC.wrapping_sub(scaled.to_bits() >> 1));
    for _ in 0..3 {
        inverse *= 1.5 - half * inverse * inverse;
    }
    let root = scaled * inverse;
    let root = if tiny {
        root * f32::from_bits(0x2680_0000)
    } else {
        root
    };
    if x > 0.0 { root } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_root_is_close_to_libm_from_zero_to_large() {
        assert_eq!(newton_sqrt(0.0), 0.0);
        // Every 9973rd float from the smallest subnormal up to 1e30.
        for bits in (1..1.0e30_f32.to_bits()).step_by(9973) {
            let x = f32::from_bits(bits);
            let expected = libm::sqrt(f64::from(x));
            let got = f64::from(newton_sqrt(x));
            assert!(
                ((got - expected) / expected).abs() <= 3.0 * f64::from(f32::EPSILON),
                "sqrt({x}) = {got}, expected {expected}"
            );
        }
    }

    #[test]
    fn squares_give_their_roots_back() {
        for k in 1..10_000 {
            let root = k as f32 * 0.01;
            let got = newton_sqrt(root * root);
            assert!(
                (got - root).abs() <= 2.0 * f32::EPSILON * root,
                "sqrt({root}^2) = {got}"
            );
        }
    }

    #[test]
    fn powers_of_two_are_exact() {
        for e in -126..=127 {
            let x = libm::exp2f(e as f32);
            assert_eq!(log2(x), e as f32, "2^{e}");
        }
    }

    #[test]
    fn close_to_libm_over_the_normal_range() {
        let mut x = f32::MIN_POSITIVE;
        while x < f32::MAX / 1.01 {
            let expected = libm::log2(f64::from(x));
            let got = f64::from(log2(x));
            let tolerance = 3.0 * f64::from(f32::EPSILON) * expected.abs().max(1.0);
            assert!(
                (got - expected).abs() <= tolerance,
                "log2({x}) = {got}, expected {expected}"
            );
            x *= 1.000_37;
        }
    }

    #[test]
    fn relative_error_is_small_near_one() {
        for k in 1..2000 {
            let x = 1.0 - k as f32 * f32::EPSILON;
            let expected = libm::log2(f64::from(x));
            let got = f64::from(log2(x));
            assert!(((got - expected) / expected).abs() < 1e-6, "log2({x})");
        }
    }

    #[test]
    fn degenerate_inputs_stay_finite() {
        for x in [0.0, 1e-45, -1.0, f32::MIN_POSITIVE / 2.0] {
            assert!(log2(x).is_finite(), "log2({x})");
        }
    }
}
