//! The temporal metric: how the structure around each direction changed between two
//! consecutive scans once the robot's own motion is taken out, so that what moves by
//! itself (a pedestrian) stands out.
//!
//! The previous scan is moved into the current robot frame and drawn into a z-buffer over
//! the current beams: every valid previous return P_j becomes the point
//! Q_j = R(-dtheta) (P_j - (dx, dy)) and lands on the beam nearest to its direction, and
//! each beam keeps the nearest point that landed on it as its predicted range r^_b. An
//! invalid previous return is a point at infinity in its beam's direction: it only turns
//! with the robot and predicts `range_max`. Beams on which nothing lands have no
//! prediction and count as unchanged.
//!
//! A point lands up to half a beam away from its beam's direction, so a beam's change is
//! how far r^_b lies outside the ranges the current scan reads on the beam and its two
//! neighbours: on a static surface the true range half a beam away lies between them, and
//! the rounding costs nothing, even where the surface is seen at a grazing angle.

use core::iter;

use crate::config::EcConfig;
use crate::error::EcError;
use crate::metrics::{check_per_beam, split_features};
use crate::scan::{ScanView, ValidScan};
use crate::step_angles::StepAngles;

/// The robot's motion between two scans: the current pose expressed in the previous
/// pose's frame, and the time between the scans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoMotion {
    /// Displacement along the previous frame's x axis (forward), in the unit of the ranges.
    pub dx: f32,
    /// Displacement along the previous frame's y axis (to the left).
    pub dy: f32,
    /// Turn in radians, counter-clockwise.
    pub dtheta: f32,
    /// Time between the scans in seconds; must be finite and above zero.
    pub dt: f32,
}

impl EgoMotion {
    /// A robot that stood still for `dt` seconds.
    pub const fn stationary(dt: f32) -> Self {
        Self {
            dx: 0.0,
            dy: 0.0,
            dtheta: 0.0,
            dt,
        }
    }

    /// The motion between two world poses `[x, y, heading]` taken `dt` seconds apart: the
    /// current pose in the previous pose's frame, with the turn wrapped into [-pi, pi].
    pub fn between_poses(previous: [f32; 3], current: [f32; 3], dt: f32) -> Self {
        let [x, y, heading] = previous.map(f64::from);
        let (sin, cos) = libm::sincos(heading);
        let (east, north) = (f64::from(current[0]) - x, f64::from(current[1]) - y);
        let turn = libm::remainder(f64::from(current[2]) - heading, core::f64::consts::TAU);
        Self {
            dx: (cos * east + sin * north) as f32,
            dy: (cos * north - sin * east) as f32,
            dtheta: turn as f32,
            dt,
        }
    }

    /// Checks that the motion is finite and `dt` above zero.
    fn check(&self) -> Result<(), EcError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(EcError::InvalidTimeStep { value: self.dt });
        }
        for (component, value) in [("dx", self.dx), ("dy", self.dy), ("dtheta", self.dtheta)] {
            if !value.is_finite() {
                return Err(EcError::NonFiniteMotion { component, value });
            }
        }
        Ok(())
    }
}

/// Settings of the temporal features: the directions and neighbourhoods of an
/// [`EcConfig`], the speed cap of the motion rate and the range change that marks a beam
/// as moving.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemporalConfig {
    ec_config: EcConfig,
    max_speed: f32,
    moving_threshold: f32,
}

impl TemporalConfig {
    /// Default speed cap of the motion rate: 5 m/s, above a running pedestrian.
    pub const DEFAULT_MAX_SPEED: f32 = 5.0;

    /// Default moving threshold: 0.25 m, that is 0.1 m of motion plus 0.15 m for noise
    /// (about two standard deviations of the difference of two ranges that each carry
    /// 0.05 m of noise).
    pub const DEFAULT_MOVING_THRESHOLD: f32 = 0.25;

    /// The paper's directions and neighbourhood ([`EcConfig::paper`]: 36 and 7) with the
    /// default speed cap and moving threshold (the paper defines no temporal metric).
    pub const fn paper() -> Self {
        Self {
            ec_config: EcConfig::paper(),
            max_speed: Self::DEFAULT_MAX_SPEED,
            moving_threshold: Self::DEFAULT_MOVING_THRESHOLD,
        }
    }

    /// Settings with the directions and neighbourhood of `ec_config`, motion rates capped
    /// at `max_speed` (range unit per second, finite and above zero), and beams whose
    /// compensated range change exceeds `moving_threshold` (range unit, finite and at
    /// least zero) counted as moving.
    pub const fn new(
        ec_config: EcConfig,
        max_speed: f32,
        moving_threshold: f32,
    ) -> Result<Self, EcError> {
        if !(max_speed.is_finite() && max_speed > 0.0) {
            return Err(EcError::InvalidMaxSpeed { value: max_speed });
        }
        if !(moving_threshold.is_finite() && moving_threshold >= 0.0) {
            return Err(EcError::InvalidMovingThreshold {
                value: moving_threshold,
            });
        }
        Ok(Self {
            ec_config,
            max_speed,
            moving_threshold,
        })
    }

    /// The directions and neighbourhood, shared with the spatial features.
    pub const fn ec_config(&self) -> &EcConfig {
        &self.ec_config
    }

    /// The speed cap of the per-beam change c_j.
    pub const fn max_speed(&self) -> f32 {
        self.max_speed
    }

    /// The range change above which a beam counts as moving.
    pub const fn moving_threshold(&self) -> f32 {
        self.moving_threshold
    }

    /// The length 2n of the temporal feature vector: n motion rates, then n moving shares.
    pub const fn feature_len(&self) -> usize {
        self.ec_config.feature_len()
    }
}

impl Default for TemporalConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Writes the 2n temporal features of two consecutive scans into `out`:
/// `[m_0 .. m_{n-1}, s_0 .. s_{n-1}]`, the motion rate (mean compensated range change per
/// second over N_i, each beam's capped at [`TemporalConfig::max_speed`]) and the moving
/// share (the share of beams of N_i whose change exceeds
/// [`TemporalConfig::moving_threshold`]) of each direction. The definitions are in the
/// crate's README.
///
/// `previous_ranges` is the previous scan, taken with the beam angles and `range_max` of
/// `current`; `motion` is the robot's motion from the previous scan to the current one.
/// `predicted` is scratch space of one number per beam: on success it holds each beam's
/// predicted range r^_j, or `f32::INFINITY` where no previous return landed. `out` must
/// hold exactly [`TemporalConfig::feature_len`] numbers. Nothing is allocated; on error
/// neither buffer is touched.
///
/// ```
/// use ec_metrics::{EgoMotion, ScanView, TemporalConfig, temporal_features};
///
/// // A round room of 4 m; a pedestrian 2 m ahead, 15 beams wide, walks 0.2 m towards
/// // the robot in 0.2 s while the robot stands still.
/// let mut previous = [4.0_f32; 512];
/// let mut ranges = [4.0_f32; 512];
/// for beam in (0..8).chain(505..512) {
///     previous[beam] = 2.0;
///     ranges[beam] = 1.8;
/// }
/// let config = TemporalConfig::paper();
/// let (mut predicted, mut features) = ([0.0_f32; 512], [0.0_f32; 72]);
/// let scan = ScanView::full_turn(&ranges, 25.0);
/// let still = EgoMotion::stationary(0.2);
/// temporal_features(&previous, &scan, &still, &config, &mut predicted, &mut features)?;
/// let (motion_rates, moving_shares) = features.split_at(36);
/// assert!((motion_rates[0] - 1.0).abs() < 1e-5); // 0.2 m in 0.2 s, on every beam of N_0
/// assert_eq!(motion_rates[1], 0.0); // the walls did not move
/// assert_eq!(moving_shares[0], 0.0); // 0.2 m stays below the 0.25 m threshold
/// # Ok::<(), ec_metrics::EcError>(())
/// ```
pub fn temporal_features(
    previous_ranges: &[f32],
    current: &ScanView<'_>,
    motion: &EgoMotion,
    config: &TemporalConfig,
    predicted: &mut [f32],
    out: &mut [f32],
) -> Result<(), EcError> {
    let scan = current.validate()?;
    let beams = current.ranges.len();
    if previous_ranges.len() != beams {
        return Err(EcError::ScanLengthMismatch {
            previous: previous_ranges.len(),
            current: beams,
        });
    }
    motion.check()?;
    config.ec_config.check_fits(beams, out.len())?;
    check_per_beam("predicted", predicted.len(), beams)?;
    predict_ranges(previous_ranges, &scan, motion, predicted);
    let half_width = config.ec_config.neighbourhood().half_width();
    let (motion_rates, moving_shares) = split_features(out);
    let directions = config.ec_config.direction_beams(beams);
    for ((motion_rate, moving_share), centre) in
        motion_rates.iter_mut().zip(moving_shares).zip(directions)
    {
        let (mut speeds, mut moving, mut count) = (0.0_f32, 0_u32, 0_u32);
        for beam in iter::once(centre).chain(scan.window.neighbours(centre, half_width)) {
            let change = range_change(&scan, beam, predicted[beam]);
            // Finite over finite and positive: at worst +inf, which the cap turns finite.
            speeds += (change / motion.dt).min(config.max_speed);
            moving += u32::from(change > config.moving_threshold);
            count += 1;
        }
        *motion_rate = speeds / count as f32;
        *moving_share = moving as f32 / count as f32;
    }
    Ok(())
}

/// The compensated change of `beam`: how far its predicted range `predicted` lies outside
/// the interval of the current ranges of the beam and its neighbours (invalid returns
/// counting as `range_max`); 0 where there is no prediction.
fn range_change(scan: &ValidScan<'_>, beam: usize, predicted: f32) -> f32 {
    if !predicted.is_finite() {
        return 0.0;
    }
    let (low, high) = iter::once(beam)
        .chain(scan.window.neighbours(beam, 1))
        .map(|beam| {
            let raw = scan.ranges[beam];
            scan.valid_range(raw).unwrap_or(scan.range_max)
        })
        .fold((f32::INFINITY, 0.0_f32), |(low, high), range| {
            (low.min(range), high.max(range))
        });
    (low - predicted).max(predicted - high).max(0.0)
}

/// Fills `predicted` with the z-buffer of the previous returns moved into the current
/// frame: for each beam the nearest point that landed on it, at most `range_max`, and
/// `f32::INFINITY` where none did.
fn predict_ranges(
    previous_ranges: &[f32],
    scan: &ValidScan<'_>,
    motion: &EgoMotion,
    predicted: &mut [f32],
) {
    predicted.fill(f32::INFINITY);
    let turn = f64::from(motion.dtheta);
    let (sin_turn, cos_turn) = libm::sincos(turn);
    // The robot's displacement R(-dtheta) (dx, dy), in the current frame.
    let (dx, dy) = (f64::from(motion.dx), f64::from(motion.dy));
    let (shift_x, shift_y) = (cos_turn * dx + sin_turn * dy, cos_turn * dy - sin_turn * dx);
    let (angle_min, step) = (f64::from(scan.angle_min), f64::from(scan.angle_increment));
    // Beam j's direction in the current frame, theta_j - dtheta, advanced by angle sums.
    let step_angle = StepAngles::new(scan.angle_increment);
    let mut direction = StepAngles::of(angle_min - turn);
    for (beam, &raw) in previous_ranges.iter().enumerate() {
        let (angle, range) = match scan.valid_range(raw) {
            Some(range) => {
                // Q_j = R(-dtheta) P_j - R(-dtheta) (dx, dy).
                let x = f64::from(range) * direction.cos() - shift_x;
                let y = f64::from(range) * direction.sin - shift_y;
                (libm::atan2(y, x), libm::sqrt(x * x + y * y))
            }
            // No return: a point at infinity, which only turns with the robot.
            None => (angle_min + beam as f64 * step - turn, f64::INFINITY),
        };
        if let Some(target) = scan.beam_at(angle) {
            let range = range.min(f64::from(scan.range_max)) as f32;
            predicted[target] = predicted[target].min(range);
        }
        direction = direction.plus(&step_angle);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_settings() {
        let config = TemporalConfig::default();
        assert_eq!(config, TemporalConfig::paper());
        assert_eq!(config.ec_config(), &EcConfig::paper());
        assert_eq!(config.max_speed(), 5.0);
        assert_eq!(config.moving_threshold(), 0.25);
        assert_eq!(config.feature_len(), 72);
    }

    #[test]
    fn impossible_settings_are_errors() {
        let ec_config = EcConfig::paper();
        for max_speed in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                TemporalConfig::new(ec_config, max_speed, 0.1),
                Err(EcError::InvalidMaxSpeed { .. })
            ));
        }
        for threshold in [-0.1, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                TemporalConfig::new(ec_config, 5.0, threshold),
                Err(EcError::InvalidMovingThreshold { .. })
            ));
        }
        assert!(TemporalConfig::new(ec_config, 1e-3, 0.0).is_ok());
    }

    #[test]
    fn poses_become_the_motion_in_the_previous_frame() {
        // Heading north (pi / 2) and moving 1 m north and 0.5 m west: 1 m forward and
        // 0.5 m to the left; the heading goes from 3 to -3 radians, a turn of 2 pi - 6.
        let half_pi = core::f32::consts::FRAC_PI_2;
        let motion = EgoMotion::between_poses([2.0, 1.0, half_pi], [1.5, 2.0, half_pi], 0.2);
        assert!((motion.dx - 1.0).abs() < 1e-6 && (motion.dy - 0.5).abs() < 1e-6);
        assert_eq!((motion.dtheta, motion.dt), (0.0, 0.2));
        let turned = EgoMotion::between_poses([0.0, 0.0, 3.0], [0.0, 0.0, -3.0], 0.1);
        let expected = core::f64::consts::TAU - 6.0;
        assert!((f64::from(turned.dtheta) - expected).abs() < 1e-6);
    }

    #[test]
    fn the_z_buffer_keeps_the_nearest_point_and_turns_empty_beams() {
        // Eight beams 45 degrees apart; the robot turns by one beam to the left.
        let previous = [1.0, 2.0, f32::NAN, 3.0, 4.0, 5.0, 6.0, 7.0];
        let ranges = [0.0_f32; 8];
        let scan = ScanView::full_turn(&ranges, 10.0).validate().unwrap();
        let turn = EgoMotion {
            dtheta: core::f32::consts::FRAC_PI_4,
            ..EgoMotion::stationary(1.0)
        };
        let mut predicted = [0.0_f32; 8];
        predict_ranges(&previous, &scan, &turn, &mut predicted);
        let expected = [2.0, 10.0, 3.0, 4.0, 5.0, 6.0, 7.0, 1.0];
        for (got, expected) in predicted.iter().zip(expected) {
            assert!((got - expected).abs() < 1e-6, "{predicted:?}");
        }
        // Moving 1.5 m forward: the point 1 m ahead lands behind, on beam 4, where it is
        // nearer than the point 4 m behind (then 5.5 m away); beam 0 gets nothing.
        let forward = EgoMotion {
            dx: 1.5,
            ..EgoMotion::stationary(1.0)
        };
        predict_ranges(&previous, &scan, &forward, &mut predicted);
        assert_eq!(predicted[0], f32::INFINITY);
        assert!((predicted[4] - 0.5).abs() < 1e-6, "{predicted:?}");
    }
}
