//! How a scenario's crowd behaves: the `[crowd]` table of a scenario file.
//!
//! ```toml
//! [crowd]
//! ignores_robot = true   # pedestrians feel no force from the robot (default false)
//! density = 2.0          # pedestrians per route, rounded over the scenario (default 1)
//! ```
//!
//! - **`ignores_robot`**: the robot's repulsion ([`CrowdConfig::robot_strength`]) is set to 0,
//!   so pedestrians neither step aside nor slow down for the robot (as the non-reactive
//!   pedestrians of many crowd-navigation benchmarks); walls and other pedestrians still
//!   push them.
//! - **`density`**: the scenario gets `round(density * routes)` pedestrians. Pedestrian `k`
//!   walks route `k mod routes`; the first of each route starts at the route's start, the
//!   `c`-th of `m` on the same route at the waypoint a fraction `c / m` along the route's
//!   planner path, and all go to the route's goal. A density below 1 keeps the first routes.
//!
//! Without a `[crowd]` table a scenario is what it was before: the same routes in the same
//! order, so the same episodes.

use serde::Deserialize;

use crate::crowd::CrowdConfig;
use nav_plan::planner::CoarsePlanner;

/// Most pedestrian routes a scenario may have (the shipped ones have at most 9; a step's
/// cost grows with the square of the count).
pub const MAX_SCENARIO_PEDESTRIANS: usize = 1000;

/// A pedestrian's route: start and goal, in metres.
pub type Route = ([f32; 2], [f32; 2]);

/// The `[crowd]` table of a scenario file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdBehaviour {
    /// Pedestrians feel no force from the robot.
    pub ignores_robot: bool,
    /// Pedestrians per route (see the module documentation).
    pub density: f32,
}

impl Default for CrowdBehaviour {
    fn default() -> Self {
        Self {
            ignores_robot: false,
            density: 1.0,
        }
    }
}

impl CrowdBehaviour {
    /// The pedestrian model `base` with this behaviour applied.
    pub fn applied_to(&self, base: &CrowdConfig) -> CrowdConfig {
        let mut cfg = base.clone();
        if self.ignores_robot {
            cfg.robot_strength = 0.0;
        }
        cfg
    }

    /// The routes of the scenario's pedestrians for `routes` as written: `(field, problem)`
    /// when the density is unusable. Routes must be connected on `planner` (checked before).
    pub fn expand_routes(
        &self,
        routes: &[Route],
        planner: &CoarsePlanner,
    ) -> Result<Vec<Route>, (&'static str, String)> {
        let d = self.density;
        if !(d.is_finite() && d >= 0.0) {
            return Err((
                "crowd.density",
                format!("is {d}: it must be a finite number >= 0"),
            ));
        }
        let total = (f64::from(d) * routes.len() as f64).round() as usize;
        if total > MAX_SCENARIO_PEDESTRIANS {
            return Err((
                "crowd.density",
                format!(
                    "{d} times {} routes is {total} pedestrians, more than {MAX_SCENARIO_PEDESTRIANS}",
                    routes.len()
                ),
            ));
        }
        if total <= routes.len() {
            return Ok(routes[..total].to_vec());
        }
        let n = routes.len();
        let mut expanded = Vec::with_capacity(total);
        for k in 0..total {
            let (r, copy) = (k % n, k / n);
            let (start, goal) = routes[r];
            if copy == 0 {
                expanded.push((start, goal));
                continue;
            }
            let copies = (total - r).div_ceil(n);
            let mut path = vec![start];
            path.extend(planner.path(start, goal).unwrap_or_default());
            let at = along(&path, copy as f32 / copies as f32);
            expanded.push((at, goal));
        }
        Ok(expanded)
    }
}

/// The point of `path` (waypoints, at least one) closest to the fraction `t` of its length.
fn along(path: &[[f32; 2]], t: f32) -> [f32; 2] {
    let lengths: Vec<f32> = path
        .windows(2)
        .scan(0.0f32, |acc, w| {
            *acc += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            Some(*acc)
        })
        .collect();
    let total = lengths.last().copied().unwrap_or(0.0);
    let target = t * total;
    let mut best = (0usize, target.abs());
    for (i, &l) in lengths.iter().enumerate() {
        let gap = (l - target).abs();
        if gap < best.1 {
            best = (i + 1, gap);
        }
    }
    path[best.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_point_along_a_path_is_the_nearest_waypoint() {
        let path = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0]];
        assert_eq!(along(&path, 0.0), [0.0, 0.0]);
        assert_eq!(along(&path, 0.5), [2.0, 0.0]);
        assert_eq!(along(&path, 0.3), [1.0, 0.0]);
        assert_eq!(along(&path, 1.0), [2.0, 2.0]);
        assert_eq!(along(&[[3.0, 4.0]], 0.7), [3.0, 4.0]);
    }

    #[test]
    fn ignoring_the_robot_turns_off_its_repulsion_only() {
        let base = CrowdConfig::default();
        let off = CrowdBehaviour {
            ignores_robot: true,
            density: 1.0,
        }
        .applied_to(&base);
        assert_eq!(off.robot_strength, 0.0);
        assert_eq!(off.pedestrian_strength, base.pedestrian_strength);
        assert_eq!(CrowdBehaviour::default().applied_to(&base), base);
    }
}
