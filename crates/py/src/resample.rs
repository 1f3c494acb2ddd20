//! A real sensor's scan (any beam count, field of view and direction of rotation) resampled
//! to the full-turn layout a policy was trained on, with invalid returns read as ROS drivers
//! send them (REP 117): NaN is no return, `+inf` is nothing within range, `-inf` is an
//! object too close to measure; a finite value below `range_min` is an invalid reading
//! (many drivers send 0 for no return) and one above `range_max` is beyond range.

use std::f32::consts::{PI, TAU};

/// A sensor's scan as a `sensor_msgs/LaserScan` carries it.
#[derive(Debug, Clone, Copy)]
pub struct SensorScan<'a> {
    /// Ranges in metres.
    pub ranges: &'a [f32],
    /// Angle of the first beam (rad, counter-clockwise from the robot's heading).
    pub angle_min: f32,
    /// Angle between beams (negative for a clockwise sensor).
    pub angle_increment: f32,
    /// Smallest valid range.
    pub range_min: f32,
    /// Largest valid range.
    pub range_max: f32,
}

/// What the resampled scan reports where the sensor saw nothing: the simulator's no-return
/// range (what the policy saw in training), and the range of a too-close object.
#[derive(Debug, Clone, Copy)]
pub struct Fill {
    /// No return, beyond range, or outside the sensor's field of view.
    pub no_return: f32,
}

impl SensorScan<'_> {
    /// Checks the scan's description; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.ranges.is_empty() {
            return Err("ranges: the scan has no beams".into());
        }
        if !self.angle_min.is_finite() {
            return Err(format!("angle_min: {} is not finite", self.angle_min));
        }
        if !(self.angle_increment.is_finite() && self.angle_increment != 0.0) {
            return Err(format!(
                "angle_increment: {} must be finite and not 0",
                self.angle_increment
            ));
        }
        if self.ranges.len() as f32 * self.angle_increment.abs() > TAU * 1.01 {
            return Err(format!(
                "angle_increment: {} beams of {} rad cover more than a full turn",
                self.ranges.len(),
                self.angle_increment
            ));
        }
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return Err(format!(
                "range_min: {} must be finite and >= 0",
                self.range_min
            ));
        }
        if !(self.range_max.is_finite() && self.range_max > self.range_min) {
            return Err(format!(
                "range_max: {} must be finite and above range_min {}",
                self.range_max, self.range_min
            ));
        }
        Ok(())
    }

    /// The range beam `j` reports, with invalid returns replaced (see the module docs).
    fn cleaned(&self, j: usize, fill: Fill) -> f32 {
        let r = self.ranges[j];
        if r == f32::NEG_INFINITY {
            self.range_min
        } else if r.is_finite() && (self.range_min..=self.range_max).contains(&r) {
            r
        } else {
            fill.no_return
        }
    }

    /// The sensor beam nearest to the robot-frame angle `angle`, if it lies within half a
    /// beam spacing of it (inside the field of view).
    fn beam_at(&self, angle: f32) -> Option<usize> {
        let step = self.angle_increment.abs();
        let offset = (angle - self.angle_min) * self.angle_increment.signum();
        let offset = offset.rem_euclid(TAU);
        let n = self.ranges.len();
        // The offset is in [0, 2 pi); the nearest beam is either just above it or, for a
        // field of view that closes the turn, the first beam one turn later.
        [offset / step, (offset - TAU) / step]
            .into_iter()
            .map(|f| (f, f.round()))
            .find(|&(f, j)| j >= 0.0 && (j as usize) < n && (f - j).abs() <= 0.5 + 1e-3)
            .map(|(_, j)| j as usize)
    }
}

/// `scan` resampled to `beams` beams over the full turn from `-pi`, counter-clockwise (the
/// simulator's and the policies' layout). Each target beam takes the nearest return of the
/// sensor beams that fall into its sector (so thin obstacles survive a coarser target), or,
/// when none falls there, the sensor beam nearest its direction; outside the sensor's field
/// of view it reports `fill.no_return`.
pub fn resample(scan: &SensorScan, beams: usize, fill: Fill) -> Result<Vec<f32>, String> {
    scan.validate()?;
    if beams == 0 {
        return Err("the policy's scan has no beams".into());
    }
    let target_step = TAU / beams as f32;
    let mut out = vec![f32::INFINITY; beams];
    for j in 0..scan.ranges.len() {
        let angle = scan.angle_min + j as f32 * scan.angle_increment;
        let k = ((angle + PI).rem_euclid(TAU) / target_step).round() as usize % beams;
        out[k] = out[k].min(scan.cleaned(j, fill));
    }
    for (k, r) in out.iter_mut().enumerate() {
        if r.is_infinite() {
            let angle = -PI + k as f32 * target_step;
            *r = scan
                .beam_at(angle)
                .map_or(fill.no_return, |j| scan.cleaned(j, fill));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILL: Fill = Fill { no_return: 25.0 };

    fn scan(ranges: &[f32], angle_min: f32, angle_increment: f32) -> SensorScan<'_> {
        SensorScan {
            ranges,
            angle_min,
            angle_increment,
            range_min: 0.1,
            range_max: 12.0,
        }
    }

    #[test]
    fn the_policy_layout_comes_back_unchanged() {
        let ranges: Vec<f32> = (0..512).map(|i| 0.5 + (i % 17) as f32 * 0.3).collect();
        let same = resample(&scan(&ranges, -PI, TAU / 512.0), 512, FILL).unwrap();
        assert_eq!(same, ranges);
    }

    #[test]
    fn a_coarser_sensor_fills_every_direction_and_keeps_the_nearest_return() {
        // 360 beams from 0, counter-clockwise; an obstacle at 1 m straight ahead (beam 0).
        let mut ranges = vec![5.0; 360];
        ranges[0] = 1.0;
        let out = resample(&scan(&ranges, 0.0, TAU / 360.0), 512, FILL).unwrap();
        assert!(out.iter().all(|&r| r == 5.0 || r == 1.0));
        assert_eq!(out[256], 1.0, "beam 256 of the policy looks straight ahead");
        // A finer sensor: 1440 beams; one thin return survives the min-pooling.
        let mut fine = vec![5.0; 1440];
        fine[720] = 0.7; // behind the robot (angle pi)
        let out = resample(&scan(&fine, 0.0, TAU / 1440.0), 512, FILL).unwrap();
        assert_eq!(out[0], 0.7);
        assert_eq!(out.iter().filter(|&&r| r == 0.7).count(), 1);
    }

    #[test]
    fn invalid_returns_follow_rep_117_and_the_field_of_view_is_respected() {
        // A 180-degree clockwise sensor, front half only: from +pi/2 down to -pi/2.
        let mut ranges = vec![3.0; 181];
        ranges[90] = f32::NAN; // straight ahead: no return
        ranges[0] = f32::NEG_INFINITY; // left: too close
        ranges[180] = f32::INFINITY; // right: nothing in range
        ranges[45] = 0.0; // invalid reading
        ranges[135] = 40.0; // beyond range_max
        let step = -PI / 180.0;
        let out = resample(&scan(&ranges, PI / 2.0, step), 512, FILL).unwrap();
        assert_eq!(out[256], 25.0, "NaN ahead is no return");
        assert_eq!(out[384], 0.1, "-inf on the left is range_min");
        assert_eq!(out[128], 25.0, "+inf on the right is no return");
        assert_eq!(out[320], 25.0, "0 is an invalid reading");
        assert_eq!(out[192], 25.0, "beyond range_max is no return");
        assert_eq!(out[300], 3.0);
        assert_eq!(
            out[0], 25.0,
            "behind the robot is outside the field of view"
        );
        assert!(out.iter().all(|r| r.is_finite()));
    }

    #[test]
    fn bad_descriptions_name_the_field() {
        let r = [1.0; 10];
        let err = |s: SensorScan| resample(&s, 512, FILL).unwrap_err();
        assert!(err(scan(&[], 0.0, 0.1)).starts_with("ranges"));
        assert!(err(scan(&r, f32::NAN, 0.1)).starts_with("angle_min"));
        assert!(err(scan(&r, 0.0, 0.0)).starts_with("angle_increment"));
        assert!(err(scan(&r, 0.0, 1.0)).starts_with("angle_increment"));
        let mut s = scan(&r, 0.0, 0.1);
        s.range_max = 0.05;
        assert!(err(s).starts_with("range_max"));
    }
}
