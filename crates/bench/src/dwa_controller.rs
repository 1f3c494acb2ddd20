//! DWA as a [`Controller`] of any observation that carries a scan, the goal and the current
//! speeds: on its own, or steering along the route a global planner found on the map.

use crate::dwa::{Dwa, DwaConfig, DwaConfigError, DwaInput};
use crate::runner::{Action, Controller, ControllerError, ControllerFactory};
use nav_plan::route::{LookaheadError, PlannedRoute, RouteFollower};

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
    /// The route being followed, when following routes.
    follower: Option<RouteFollower>,
}

impl DwaController {
    /// A controller with checked settings; it follows the run's route when `lookahead_m` is
    /// given.
    fn new(config: DwaConfig, lookahead_m: Option<f32>) -> Result<Self, DwaConfigError> {
        let follower = lookahead_m.map(RouteFollower::new).transpose().map_err(
            |LookaheadError(lookahead)| DwaConfigError {
                field: "lookahead_m",
                value: lookahead.to_string(),
                problem: "must be a finite number of metres above 0",
            },
        )?;
        Ok(Self {
            dwa: Dwa::new(config)?,
            follower,
        })
    }
}

impl<O: ScanObservation + ?Sized> Controller<O> for DwaController {
    fn reset(&mut self, _run_seed: u64, route: Option<&PlannedRoute>) {
        if let Some(follower) = &mut self.follower {
            follower.reset(route);
        }
    }

    fn act(&mut self, observation: &O, pose: [f32; 3]) -> Result<Action, ControllerError> {
        let mut input = observation.dwa_input();
        if let Some(follower) = &mut self.follower {
            (input.goal_distance, input.goal_angle) =
                follower.steer_for((input.goal_distance, input.goal_angle), pose);
        }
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
    fn a_route_follower_turns_towards_the_route_and_a_plain_dwa_towards_the_goal() {
        // The goal is straight ahead, the route turns left at once.
        let observation = open_space((6.0, 0.0));
        let route = PlannedRoute {
            start: [0.0, 0.0],
            waypoints: vec![[0.0, 1.0], [0.0, 2.0], [0.0, 3.0], [6.0, 0.0]],
            map: std::sync::Arc::new(nav_plan::route::OpenFloor),
        };
        let mut follower =
            DwaController::new(DwaConfig::default(), Some(1.5)).expect("valid settings");
        Controller::<OpenSpace>::reset(&mut follower, 0, Some(&route));
        let along = follower
            .act(&observation, [0.0, 0.0, 0.0])
            .expect("DWA always acts");
        let mut plain = DwaController::new(DwaConfig::default(), None).expect("valid settings");
        Controller::<OpenSpace>::reset(&mut plain, 0, Some(&route));
        assert!(plain.follower.is_none());
        let straight = plain
            .act(&observation, [0.0, 0.0, 0.0])
            .expect("DWA always acts");
        assert!(along.w > straight.w + 0.1, "{along:?} {straight:?}");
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
