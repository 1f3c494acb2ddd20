//! The robot's footprint (a rectangle or a circle in the robot frame) and its safety zone,
//! the footprint grown by a margin.

use serde::{Deserialize, Serialize};

/// The robot's outline in the robot frame (x forward, y left, origin at the sensor).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "snake_case")]
pub enum Footprint {
    /// An axis-aligned rectangle `[x_min, x_max] x [y_min, y_max]` that contains the origin.
    Rectangle {
        /// Rear edge (m).
        x_min: f32,
        /// Front edge (m).
        x_max: f32,
        /// Right edge (m).
        y_min: f32,
        /// Left edge (m).
        y_max: f32,
    },
    /// A disc of this radius (m) centred on the origin.
    Circle {
        /// Radius in metres.
        radius: f32,
    },
}

impl Default for Footprint {
    /// The reference robot: x in [-0.7, 0.3] m, y in [-0.4, 0.4] m.
    fn default() -> Self {
        Self::Rectangle {
            x_min: -0.7,
            x_max: 0.3,
            y_min: -0.4,
            y_max: 0.4,
        }
    }
}

impl Footprint {
    /// The outline as a polygon in the robot frame, counter-clockwise: a rectangle's four
    /// corners, or a circle as `segments` points (at least 3).
    pub fn outline(&self, segments: usize) -> Vec<[f32; 2]> {
        match *self {
            Self::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => vec![
                [x_min, y_min],
                [x_max, y_min],
                [x_max, y_max],
                [x_min, y_max],
            ],
            Self::Circle { radius } => {
                let n = segments.max(3);
                (0..n)
                    .map(|k| {
                        let a = k as f32 * std::f32::consts::TAU / n as f32;
                        [radius * a.cos(), radius * a.sin()]
                    })
                    .collect()
            }
        }
    }

    /// Checks that the footprint is finite, non-empty and contains the origin; the error says
    /// which field is wrong.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Self::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => {
                let all = [x_min, x_max, y_min, y_max];
                if !all.iter().all(|v| v.is_finite()) {
                    return Err("footprint: rectangle bounds must be finite".into());
                }
                if !(x_min < 0.0 && x_max > 0.0 && y_min < 0.0 && y_max > 0.0) {
                    return Err(format!(
                        "footprint: rectangle [{x_min}, {x_max}] x [{y_min}, {y_max}] must contain the origin strictly"
                    ));
                }
                Ok(())
            }
            Self::Circle { radius } if radius.is_finite() && radius > 0.0 => Ok(()),
            Self::Circle { radius } => Err(format!("footprint: radius {radius} must be positive")),
        }
    }

    /// Radius of the smallest origin-centred disc that holds the footprint.
    pub fn bounding_radius(&self) -> f32 {
        match *self {
            Self::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => {
                let x = x_min.abs().max(x_max.abs());
                let y = y_min.abs().max(y_max.abs());
                x.hypot(y)
            }
            Self::Circle { radius } => radius,
        }
    }

    /// Distance from `p` (robot frame) to the footprint; 0 inside.
    pub fn distance(&self, p: [f32; 2]) -> f32 {
        match *self {
            Self::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => {
                let dx = (x_min - p[0]).max(p[0] - x_max).max(0.0);
                let dy = (y_min - p[1]).max(p[1] - y_max).max(0.0);
                dx.hypot(dy)
            }
            Self::Circle { radius } => (p[0].hypot(p[1]) - radius).max(0.0),
        }
    }

    /// Distance from the origin along the unit vector `dir` to the boundary of the footprint
    /// grown by `margin` metres (a Minkowski sum with a disc: rounded corners).
    pub fn reach(&self, dir: [f32; 2], margin: f32) -> f32 {
        if let Self::Circle { radius } = *self {
            return radius + margin;
        }
        // The distance to the footprint grows monotonically along a ray from an inside point.
        let (mut lo, mut hi) = (0.0f32, self.bounding_radius() + margin + 1.0);
        for _ in 0..48 {
            let mid = 0.5 * (lo + hi);
            let inside = self.distance([dir[0] * mid, dir[1] * mid]) <= margin;
            if inside {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}
