//! A branch-free base-2 logarithm for positive normal `f32`, written so that loops over
//! arrays of it vectorise.

/// 2 / ln 2: turns the series of ln((1 + s) / (1 - s)) / 2 into a base-2 logarithm.
const TWO_OVER_LN_2: f32 = 2.0 * core::f32::consts::LOG2_E;

/// Bits of sqrt(1/2): the mantissa is reduced into [sqrt(1/2), sqrt(2)).
const SQRT_HALF_BITS: u32 = 0x3f35_04f3;

/// log2(x) for a positive normal `x`, within about 2 units in the last place.
///
/// With x = 2^e m and m in [sqrt(1/2), sqrt(2)), log2 x = e + (2 / ln 2) atanh(s) where
/// s = (m - 1) / (m + 1) lies in [-0.172, 0.172]; five odd terms of the atanh series leave
/// a relative error below 3e-9. Zero, subnormal and negative inputs give finite but
/// meaningless values; callers keep their arguments normal.
#[inline(always)]
pub(crate) fn log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let exponent = (bits.wrapping_sub(SQRT_HALF_BITS) as i32) >> 23;
    let mantissa = f32::from_bits(bits.wrapping_sub((exponent as u32) << 23));
    let s = (mantissa - 1.0) / (mantissa + 1.0);
    let s2 = s * s;
    let series = 1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))));
    exponent as f32 + TWO_OVER_LN_2 * s * series
}

#[cfg(test)]
mod tests {
    use super::*;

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
