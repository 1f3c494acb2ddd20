//! Sines and versines of multiples of the angle between beams, without cancellation.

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
        let (sin_half, cos_half) = libm::sincos(0.5 * f64::from(angle));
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
            }
        }
    }
}
