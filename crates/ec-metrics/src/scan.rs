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
            range_max: self.range_max,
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
    pub(crate) range_max: f32,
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

    /// `raw` where it is a valid return (finite, above zero, at most `range_max`).
    pub(crate) fn valid_range(&self, raw: f32) -> Option<f32> {
        (raw > 0.0 && raw <= self.range_max).then_some(raw)
    }

    /// The beam that the direction `angle` (radians, in the scan's frame) falls on:
    /// b = floor(((angle - `angle_min`) / `angle_increment` + 1/2) mod T), where
    /// T = 2 pi / |`angle_increment`| is the number of beams in a full turn, so that b is
    /// the nearest beam. On a full turn b = B is beam 0; on a partial field of view
    /// b >= B is `None` (the direction lies more than half a beam outside the scan).
    pub(crate) fn beam_at(&self, angle: f64) -> Option<usize> {
        let step = f64::from(self.angle_increment);
        let turn = core::f64::consts::TAU / step.abs();
        let position = (angle - f64::from(self.angle_min)) / step + 0.5;
        // Within a turn of [0, T), one addition or subtraction gives what fmod gives, for
        // less.
        let position = if (0.0..turn).contains(&position) {
            position
        } else if (-turn..0.0).contains(&position) {
            position + turn
        } else if (turn..2.0 * turn).contains(&position) {
            position - turn
        } else {
            let reduced = libm::fmod(position, turn);
            if reduced < 0.0 {
                reduced + turn
            } else {
                reduced
            }
        };
        // Finite and at least zero, so the cast rounds down (and saturates at worst).
        let beam = position as usize;
        match (beam < self.ranges.len(), self.window.topology()) {
            (true, _) => Some(beam),
            (false, Topology::Closed) => Some(0),
            (false, Topology::Open) => None,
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
            assert_eq!(valid.valid_range(*raw), None, "range {raw}");
        }
        assert_eq!(valid.valid_range(ranges[7]), Some(8.0));
        assert_eq!(valid.relative(ranges[6]), 0.25);
        assert_eq!(valid.relative(ranges[7]), 1.0);
    }

    #[test]
    fn directions_fall_on_the_nearest_beam() {
        let ranges = [1.0_f32; 8];
        let quarter = core::f64::consts::FRAC_PI_4;
        let full = scan(&ranges, 5.0).validate().unwrap();
        assert_eq!(full.beam_at(0.0), Some(0));
        assert_eq!(full.beam_at(1.4 * quarter), Some(1));
        assert_eq!(full.beam_at(1.6 * quarter), Some(2));
        assert_eq!(full.beam_at(-0.4 * quarter), Some(0));
        assert_eq!(full.beam_at(-0.6 * quarter), Some(7));
        assert_eq!(full.beam_at(7.6 * quarter), Some(0));
        assert_eq!(
            full.beam_at(9.0 * quarter + 1e3 * core::f64::consts::TAU),
            Some(1)
        );
        // Eight beams 10 degrees apart, clockwise from 20 degrees: 20, 10, .., -50.
        let degree = core::f64::consts::PI / 180.0;
        let partial = ScanView {
            ranges: &ranges,
            angle_min: (20.0 * degree) as f32,
            angle_increment: (-10.0 * degree) as f32,
            range_max: 5.0,
        }
        .validate()
        .unwrap();
        assert_eq!(partial.beam_at(24.0 * degree), Some(0));
        assert_eq!(partial.beam_at(26.0 * degree), None);
        assert_eq!(partial.beam_at(-14.0 * degree), Some(3));
        assert_eq!(partial.beam_at(-54.0 * degree), Some(7));
        assert_eq!(partial.beam_at(-56.0 * degree), None);
        assert_eq!(partial.beam_at(180.0 * degree), None);
        assert_eq!(partial.beam_at((24.0 - 360.0) * degree), Some(0));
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
