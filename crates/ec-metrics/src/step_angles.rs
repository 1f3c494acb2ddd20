//! Sines and versines of multiples of the angle between beams, without cancellation.

/// Multiples m = 1..=`TABLED` of the angle that [`OffsetAngles`] keeps ready; wider
/// neighbourhoods compute the rest on demand.
const TABLED: usize = 8;

/// 1 - cos and sin of m * `angle_increment` for the offsets m = 1..=k of a neighbourhood,
/// as `f32`, computed once per scan.
#[derive(Debug, Clone, Copy)]
pub(crate) struct OffsetAngles {
    increment: f32,
    /// [versine, sine] of m * increment at index m - 1.
    table: [[f32; 2]; TABLED],
    /// log2(2k + 1): the entropy bound of a window that is not cut.
    pub(crate) full_window_log2: f32,
}

impl OffsetAngles {
    /// The multiples m = 1..=`half_width` of `increment` (radians).
    pub(crate) fn new(increment: f32, half_width: usize) -> Self {
        let step = StepAngles::new(increment);
        let mut angle = StepAngles::ZERO;
        let mut table = [[0.0; 2]; TABLED];
        for entry in table.iter_mut().take(half_width) {
            angle = angle.plus(&step);
            *entry = [angle.versine() as f32, angle.sin as f32];
        }
        Self {
            increment,
            table,
            full_window_log2: crate::fast_math::log2((2 * half_width + 1) as f32),
        }
    }

    /// 1 - cos and sin of `m` times the increment, for m in 1..=`half_width`.
    #[inline(always)]
    pub(crate) fn versine_sin(&self, m: usize) -> (f32, f32) {
        match self.table.get(m.wrapping_sub(1)) {
            Some(&[versine, sin]) => (versine, sin),
            None => {
                let angle = StepAngles::of(m as f64 * f64::from(self.increment));
                (angle.versine() as f32, angle.sin as f32)
            }
        }
    }
}

/// Sine and cosine of half an angle, from which the angle's sine and its versine
/// 1 - cos = 2 sin^2(angle / 2) follow without cancellation for small angles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepAngles {
    sin_half: f64,
    cos_half: f64,
    /// Sine of the angle.
    pub(crate) sin: f64,
}

impl StepAngles {
    /// The angle zero.
    pub(crate) const ZERO: Self = Self {
        sin_half: 0.0,
        cos_half: 1.0,
        sin: 0.0,
    };

    /// The angle `angle` (radians).
    pub(crate) fn new(angle: f32) -> Self {
        Self::of(f64::from(angle))
    }

    /// The angle `angle` (radians), given in `f64`.
    pub(crate) fn of(angle: f64) -> Self {
        let (sin_half, cos_half) = libm::sincos(0.5 * angle);
        Self {
            sin_half,
            cos_half,
            sin: 2.0 * sin_half * cos_half,
        }
    }

    /// The sum of two angles, by the angle-sum rule on the half angles.
    pub(crate) fn plus(self, other: &Self) -> Self {
        let sin_half = self.sin_half * other.cos_half + self.cos_half * other.sin_half;
        let cos_half = self.cos_half * other.cos_half - self.sin_half * other.sin_half;
        Self {
            sin_half,
            cos_half,
            sin: 2.0 * sin_half * cos_half,
        }
    }

    /// 1 - cos of the angle.
    pub(crate) fn versine(self) -> f64 {
        2.0 * self.sin_half * self.sin_half
    }

    /// Cosine of the angle.
    pub(crate) fn cos(self) -> f64 {
        self.cos_half * self.cos_half - self.sin_half * self.sin_half
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multiples_match_libm() {
        for increment in [0.0123_f32, -0.0123, 0.5, 2.0, -3.0] {
            let step = StepAngles::new(increment);
            let mut angle = StepAngles::ZERO;
            for m in 1..=20 {
                angle = angle.plus(&step);
                let exact = m as f64 * f64::from(increment);
                assert!((angle.sin - libm::sin(exact)).abs() < 1e-13, "sin({exact})");
                let versine = 1.0 - libm::cos(exact);
                assert!(
                    (angle.versine() - versine).abs() <= 1e-13 * versine.max(1e-3),
                    "1 - cos({exact})"
                );
                assert!(
                    (angle.cos() - libm::cos(exact)).abs() < 1e-13,
                    "cos({exact})"
                );
            }
        }
    }

    #[test]
    fn tabled_and_computed_multiples_agree() {
        for increment in [0.0123_f32, -0.5] {
            let wide = OffsetAngles::new(increment, TABLED + 3);
            let narrow = OffsetAngles::new(increment, 2);
            for m in 1..=TABLED + 3 {
                let exact = m as f64 * f64::from(increment);
                let (versine, sin) = wide.versine_sin(m);
                assert!(
                    (f64::from(sin) - libm::sin(exact)).abs() < 1e-6,
                    "sin({exact})"
                );
                let expected = 1.0 - libm::cos(exact);
                assert!(
                    (f64::from(versine) - expected).abs() <= 1e-6 * expected,
                    "1 - cos({exact})"
                );
                if m <= 2 {
                    assert_eq!(narrow.versine_sin(m), (versine, sin));
                }
            }
        }
    }
}
