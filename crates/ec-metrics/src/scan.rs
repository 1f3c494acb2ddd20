//! The LaserScan-style input: ranges with their angles, and the rule for invalid returns.

use crate::error::EcError;
use crate::window::{Topology, Window};

/// A borrowed laser scan in the ROS `sensor_msgs/LaserScan` convention.
///
/// Beam j points at angle `angle_min + j * angle_increment` (radians, counter-clockwise,
/// x forward) and measured `ranges[j]`. A range that is NaN, infinite, at most zero or
/// above `range_max` is an invalid return and counts as `range_max`.
///
/// The scan is a full turn, and neighbourhoods wrap around, when its beams cover 360
/// degrees to within half a beam: `| len * |angle_increment| - 2 pi | <= |angle_increment| / 2`.
/// Any other scan is a partial field of view and neighbourhoods are cut at its ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanView<'a> {
    /// Measured ranges in metres (or any unit shared with `range_max`), one per beam.
    pub ranges: &'a [f32],
    /// Angle of the first beam in radians.
    pub angle_min: f32,
    /// Angle between consecutive beams in radians; negative for a clockwise scan.
    pub angle_increment: f32,
    /// Largest valid range; must be finite and above zero.
    pub range_max: f32,
}

impl<'a> ScanView<'a> {
    /// A full 360 degree scan starting at angle 0 with evenly spaced counter-clockwise beams.
    pub fn full_turn(ranges: &'a [f32], range_max: f32) -> Self {
        Self {
            ranges,
            angle_min: 0.0,
            angle_increment: core::f32::consts::TAU / ranges.len().max(1) as f32,
            range_max,
        }
    }

    /// Whether neighbourhoods wrap around ([`Topology::Closed`], a full turn) or are cut at
    /// the ends ([`Topology::Open`], a partial field of view).
    pub fn topology(&self) -> Topology {
        let step = f64::from(self.angle_increment).abs();
        let covered = self.ranges.len() as f64 * step;
        if (covered - core::f64::consts::TAU).abs() <= 0.5 * step {
            Topology::Closed
        } else {
            Topology::Open
        }
    }

    /// Checks the scan's fields and prepares it for the metrics.
    pub(crate) fn validate(&self) -> Result<ValidScan<'a>, EcError> {
        if self.ranges.is_empty() {
            return Err(EcError::EmptyScan);
        }
        if !(self.range_max.is_finite() && self.range_max > 0.0) {
            return Err(EcError::InvalidRangeMax {
                value: self.range_max,
            });
        }
        if !self.angle_min.is_finite() {
            return Err(EcError::InvalidAngleMin {
                value: self.angle_min,
            });
        }
        if !(self.angle_increment.is_finite() && self.angle_increment != 0.0) {
            return Err(EcError::InvalidAngleIncrement {
                value: self.angle_increment,
            });
        }
        Ok(ValidScan {
            ranges: self.ranges,
            inverse_range_max: 1.0 / self.range_max,
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            window: Window::new(self.ranges.len(), self.topology()),
        })
    }
}

/// A scan whose fields passed [`ScanView::validate`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct ValidScan<'a> {
    pub(crate) ranges: &'a [f32],
    inverse_range_max: f32,
    pub(crate) angle_min: f32,
    pub(crate) angle_increment: f32,
    pub(crate) window: Window,
}

impl ValidScan<'_> {
    /// A raw range as a fraction of `range_max`: invalid returns (NaN, infinite, at most
    /// zero, above `range_max`) count as `range_max`, and the result is kept at or above
    /// the smallest normal `f32` so that divisions and logarithms stay finite. Both metrics
    /// are unchanged when all ranges are scaled alike, so they work on these fractions.
    #[inline(always)]
    pub(crate) fn relative(&self, raw: f32) -> f32 {
        let rho = raw * self.inverse_range_max;
        // NaN, +inf and ranges above range_max fail the first test, so it is one vector
        // minimum; ranges at most zero fail the second (on the raw range: a tiny positive
        // one may underflow to zero here, and is still valid).
        let rho = if rho < 1.0 { rho } else { 1.0 };
        if raw > 0.0 {
            rho.max(f32::MIN_POSITIVE)
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(ranges: &[f32], range_max: f32) -> ScanView<'_> {
        ScanView::full_turn(ranges, range_max)
    }

    #[test]
    fn full_turns_are_closed_and_partial_scans_open() {
        let ranges = [1.0_f32; 360];
        assert_eq!(scan(&ranges, 5.0).topology(), Topology::Closed);
        let partial = ScanView {
            angle_increment: core::f32::consts::PI / 360.0,
            ..scan(&ranges, 5.0)
        };
        assert_eq!(partial.topology(), Topology::Open);
        let clockwise = ScanView {
            angle_increment: -core::f32::consts::TAU / 360.0,
            ..scan(&ranges, 5.0)
        };
        assert_eq!(clockwise.topology(), Topology::Closed);
        // ROS drivers that repeat the first beam at the end cover one beam too many.
        let repeated = ScanView {
            angle_increment: core::f32::consts::TAU / 359.0,
            ..scan(&ranges, 5.0)
        };
        assert_eq!(repeated.topology(), Topology::Open);
    }

    #[test]
    fn invalid_returns_count_as_range_max() {
        let ranges = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -1.0,
            8.5,
            2.0,
            8.0,
        ];
        let valid = scan(&ranges, 8.0).validate().unwrap();
        for raw in &ranges[..6] {
            assert_eq!(valid.relative(*raw), 1.0, "range {raw}");
        }
        assert_eq!(valid.relative(ranges[6]), 0.25);
        assert_eq!(valid.relative(ranges[7]), 1.0);
    }

    #[test]
    fn tiny_ranges_stay_normal() {
        let ranges = [1e-44_f32, 1.0, 1.0];
        let valid = scan(&ranges, 25.0).validate().unwrap();
        assert_eq!(valid.relative(ranges[0]), f32::MIN_POSITIVE);
    }

    #[test]
    fn impossible_scans_are_errors() {
        let ranges = [1.0_f32; 8];
        for range_max in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let error = scan(&ranges, range_max).validate().unwrap_err();
            assert!(
                matches!(error, EcError::InvalidRangeMax { .. }),
                "{range_max}"
            );
        }
        assert_eq!(scan(&[], 1.0).validate().unwrap_err(), EcError::EmptyScan);
        for angle_increment in [0.0, f32::NAN, f32::NEG_INFINITY] {
            let bad = ScanView {
                angle_increment,
                ..scan(&ranges, 1.0)
            };
            assert!(matches!(
                bad.validate().unwrap_err(),
                EcError::InvalidAngleIncrement { .. }
            ));
        }
        let bad = ScanView {
            angle_min: f32::NAN,
            ..scan(&ranges, 1.0)
        };
        assert!(matches!(
            bad.validate().unwrap_err(),
            EcError::InvalidAngleMin { .. }
        ));
    }
}
