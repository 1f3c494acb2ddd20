//! DWA as a [`Controller`] of any observation that carries a scan, the goal and the current
//! speeds: on its own, or steering along the route a global planner found on the map.

use crate::dwa::{Dwa, DwaConfig, DwaConfigError, DwaInput};
use crate::runner::{Action, Controller, ControllerError, ControllerFactory};

/// An observation DWA can read.
pub trait ScanObservation {
    /// The scan, the goal in the robot frame and the current speeds.
    fn dwa_input(&self) -> DwaInput<'_>;
}

/// DWA driving a robot, towards the goal or, when following routes, towards a point a little
/// way along the run's route (the usual pairing of a global and a local planner).
#[derive(Debug, Clone)]
pub struct DwaController {
    dwa: Dwa,
    /// How far ahead on the route the steered-for point lies, when following routes.
    lookahead_m: Option<f32>,
    /// The run's route (empty when there is none or routes are not followed).
    route: Vec<[f32; 2]>,
    /// Index of the route's waypoint steered for.
    next: usize,
}

impl DwaController {
    /// A controller with checked settings; it follows the run's route when `lookahead_m` is
    /// given.
    fn new(config: DwaConfig, lookahead_m: Option<f32>) -> Result<Self, DwaConfigError> {
        if let Some(lookahead) = lookahead_m
            && !(lookahead.is_finite() && lookahead > 0.0)
        {
            return Err(DwaConfigError {
                field: "lookahead_m",
                value: lookahead.to_string(),
                problem: "must be a finite number of metres above 0",
            });
        }
        Ok(Self {
            dwa: Dwa::new(config)?,
            lookahead_m,
            route: Vec::new(),
            next: 0,
        })
    }

    /// The goal DWA steers for, `(distance, angle)` in the robot frame at `pose`: the first
    /// waypoint of the route farther than the lookahead (waypoints passed stay passed), the
    /// observation's goal once that is the route's last.
    fn steer_for(&mut self, input: &DwaInput<'_>, pose: [f32; 3]) -> (f32, f32) {
        let Some(lookahead) = self.lookahead_m else {
            return (input.goal_distance, input.goal_angle);
        };
        let distance = |p: [f32; 2]| (p[0] - pose[0]).hypot(p[1] - pose[1]);
        while self.next + 1 < self.route.len() && distance(self.route[self.next]) < lookahead {
            self.next += 1;
        }
        if self.next + 1 >= self.route.len() {
            return (input.goal_distance, input.goal_angle);
        }
        let [x, y] = self.route[self.next];
        let angle = (y - pose[1]).atan2(x - pose[0]) - pose[2];
        (distance([x, y]), angle.sin().atan2(angle.cos()))
    }
}

impl<O: ScanObservation + ?Sized> Controller<O> for DwaController {
    fn reset(&mut self, _run_seed: u64, route: Option<&[[f32; 2]]>) {
        self.route.clear();
        if self.lookahead_m.is_some() {
            self.route.extend_from_slice(route.unwrap_or_default());
        }
        self.next = 0;
    }

    fn act(&mut self, observation: &O, pose: [f32; 3]) -> Result<Action, ControllerError> {
        let mut input = observation.dwa_input();
        (input.goal_distance, input.goal_angle) = self.steer_for(&input, pose);
        let choice = self.dwa.choose(&input);
        Ok(Action {
            v: choice.v,
            w: choice.w,
        })
    }
}

/// Makes [`DwaController`]s with one checked configuration.
#[derive(Debug, Clone)]
pub struct DwaFactory {
    prototype: DwaController,
}

impl DwaFactory {
    /// A factory for controllers with `config` that steer for the goal.
    pub fn new(config: DwaConfig) -> Result<Self, DwaConfigError> {
        Ok(Self {
            prototype: DwaController::new(config, None)?,
        })
    }

    /// A factory for controllers with `config` that steer for the point `lookahead_m` ahead
    /// on each run's route (the goal where a run has no route).
    pub fn following_routes(config: DwaConfig, lookahead_m: f32) -> Result<Self, DwaConfigError> {
        Ok(Self {
            prototype: DwaController::new(config, Some(lookahead_m))?,
        })
    }
}

impl<O: ScanObservation + ?Sized> ControllerFactory<O> for DwaFactory {
    fn make(&self) -> Box<dyn Controller<O>> {
        Box::new(self.prototype.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dwa::ScanView;

    /// A robot in open space: no returns, the goal given in the robot frame.
    struct OpenSpace {
        ranges: Vec<f32>,
        goal: (f32, f32),
    }

    impl ScanObservation for OpenSpace {
        fn dwa_input(&self) -> DwaInput<'_> {
            DwaInput {
                scan: ScanView {
                    ranges: &self.ranges,
                    angle_min: -std::f32::consts::PI,
                    angle_increment: std::f32::consts::TAU / self.ranges.len() as f32,
                    range_max: 25.0,
                },
                goal_distance: self.goal.0,
                goal_angle: self.goal.1,
                v: 0.3,
                w: 0.0,
            }
        }
    }

    fn open_space(goal: (f32, f32)) -> OpenSpace {
        OpenSpace {
            ranges: vec![25.0; 64],
            goal,
        }
    }

    #[test]
    fn a_route_follower_steers_for_the_first_waypoint_beyond_the_lookahead() {
        let mut controller =
            DwaController::new(DwaConfig::default(), Some(1.5)).expect("valid settings");
        // An L-shaped route: 3 m east, then 5 m north; the goal is north-east.
        let route = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [3.0, 0.0],
            [3.0, 1.0],
            [3.0, 2.0],
            [3.0, 3.0],
            [3.0, 4.0],
            [3.0, 5.0],
        ];
        Controller::<OpenSpace>::reset(&mut controller, 0, Some(&route));
        let observation = open_space((5.8, 1.03));
        let input = observation.dwa_input();
        // From the start, heading east: the waypoint 2 m ahead, straight on.
        let (distance, angle) = controller.steer_for(&input, [0.0, 0.0, 0.0]);
        assert_eq!(controller.next, 2);
        assert!((distance - 2.0).abs() < 1e-6 && angle.abs() < 1e-6);
        // At the corner, heading east: the waypoint 2 m north, to the left.
        let (distance, angle) = controller.steer_for(&input, [2.9, 0.0, 0.0]);
        assert_eq!(controller.next, 5);
        assert!((distance - 2.0).abs() < 0.01, "{distance}");
        assert!(angle > 1.5 && angle < 1.6, "{angle}");
        // Heading north further up: straight on again.
        let (_, angle) = controller.steer_for(&input, [3.0, 2.0, std::f32::consts::FRAC_PI_2]);
        assert_eq!(controller.next, 7);
        assert!(angle.abs() < 1e-6, "{angle}");
        // Near the end the observation's goal takes over, and passed waypoints stay passed.
        assert_eq!(controller.steer_for(&input, [3.0, 4.0, 0.0]), (5.8, 1.03));
        assert_eq!(controller.steer_for(&input, [0.0, 0.0, 0.0]), (5.8, 1.03));
    }

    #[test]
    fn without_a_route_or_lookahead_the_goal_is_steered_for() {
        let observation = open_space((3.0, -0.5));
        let input = observation.dwa_input();
        let mut follower =
            DwaController::new(DwaConfig::default(), Some(1.5)).expect("valid settings");
        Controller::<OpenSpace>::reset(&mut follower, 0, None);
        assert_eq!(follower.steer_for(&input, [1.0, 2.0, 0.3]), (3.0, -0.5));
        let mut plain = DwaController::new(DwaConfig::default(), None).expect("valid settings");
        Controller::<OpenSpace>::reset(&mut plain, 0, Some(&[[0.0, 0.0], [5.0, 0.0]]));
        assert!(plain.route.is_empty());
        assert_eq!(plain.steer_for(&input, [1.0, 2.0, 0.3]), (3.0, -0.5));
    }

    #[test]
    fn an_unusable_lookahead_is_an_error() {
        for lookahead in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let error = DwaFactory::following_routes(DwaConfig::default(), lookahead)
                .expect_err("rejected");
            assert_eq!(error.field, "lookahead_m");
        }
    }
}
