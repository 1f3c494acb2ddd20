//! A laser scan, laid out as ROS `sensor_msgs/LaserScan`.

/// A scan in the robot frame, laid out like ROS `sensor_msgs/LaserScan`: beam `i` points at
/// `angle_min + i * angle_increment` radians, counter-clockwise from the robot's heading.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScan {
    /// Angle of beam 0 in the robot frame (`-pi`: beam `beams / 2` looks straight ahead).
    pub angle_min: f32,
    /// Angle between neighbouring beams.
    pub angle_increment: f32,
    /// Range reported by beams that hit nothing.
    pub range_max: f32,
    /// Ranges in metres, in `[0, range_max]`.
    pub ranges: Vec<f32>,
}

impl LaserScan {
    /// A scan of `beams` beams over 360 degrees, all at `range_max`.
    pub fn empty(beams: usize, range_max: f32) -> Self {
        Self {
            angle_min: -std::f32::consts::PI,
            angle_increment: std::f32::consts::TAU / beams.max(1) as f32,
            range_max,
            ranges: vec![range_max; beams],
        }
    }

    /// Robot-frame angle of beam `i`.
    pub fn angle(&self, i: usize) -> f32 {
        self.angle_min + i as f32 * self.angle_increment
    }
}
