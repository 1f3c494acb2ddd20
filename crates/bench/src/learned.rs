//! The trained agents (EC-HRL, HRL, the low level, LONG, GRING) as evaluation controllers.

use hrl::controller::BaselineController;
use hrl::controller::Navigator;
use hrl::error::HrlError;
use nav_sim::env::Observation;

use crate::runner::{Action, Controller, ControllerError, ControllerFactory};
use nav_sim::route::{LookaheadError, PlannedRoute, RouteFollower};

/// A loaded policy that drives the robot from observations alone: [`Navigator`] (the
/// hierarchy, or the low level under fixed weights) or [`BaselineController`] (LONG, GRING).
pub trait LearnedDriver: Clone + Sync + 'static {
    /// Forgets the state of the previous run.
    fn reset(&mut self);
    /// The command `(v, w)` for the run's newest observation.
    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError>;
    /// The skill weights behind the last command, for a hierarchy.
    fn skill_weights(&self) -> Option<[f32; 5]>;
}

impl LearnedDriver for Navigator {
    fn reset(&mut self) {
        Navigator::reset(self);
    }

    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError> {
        Navigator::act(self, observation)
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        Some(self.weights().0)
    }
}

impl LearnedDriver for BaselineController {
    fn reset(&mut self) {
        BaselineController::reset(self);
    }

    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError> {
        BaselineController::act(self, observation)
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        None
    }
}

/// Makes controllers that share one loaded driver (its policies are shared; each controller
/// keeps its own run state).
#[derive(Debug, Clone)]
pub struct LearnedFactory<D> {
    prototype: D,
    /// Set when the controllers steer along each run's route.
    follower: Option<RouteFollower>,
}

impl<D: LearnedDriver> LearnedFactory<D> {
    /// Wraps a loaded driver; its controllers see the observations as they are.
    pub fn new(prototype: D) -> Self {
        Self {
            prototype,
            follower: None,
        }
    }

    /// Wraps a loaded driver as a local controller under a global planner: its controllers
    /// see, in place of the goal, the point `lookahead_m` ahead on each run's route (the goal
    /// itself once that is near, or where a run has no route).
    pub fn following_routes(prototype: D, lookahead_m: f32) -> Result<Self, LookaheadError> {
        Ok(Self {
            prototype,
            follower: Some(RouteFollower::new(lookahead_m)?),
        })
    }
}

impl<D: LearnedDriver> ControllerFactory<Observation> for LearnedFactory<D> {
    fn make(&self) -> Box<dyn Controller<Observation>> {
        Box::new(LearnedController {
            driver: self.prototype.clone(),
            follower: self.follower.clone(),
            steered: None,
        })
    }
}

/// One run's driver.
struct LearnedController<D> {
    driver: D,
    follower: Option<RouteFollower>,
    /// The observation with its goal replaced by the route's point, when following routes.
    steered: Option<Observation>,
}

impl<D: LearnedDriver> Controller<Observation> for LearnedController<D> {
    fn reset(&mut self, _run_seed: u64, route: Option<&PlannedRoute>) {
        // The deployed policies are deterministic: nothing to seed.
        self.driver.reset();
        if let Some(follower) = &mut self.follower {
            follower.reset(route);
        }
    }

    fn act(
        &mut self,
        observation: &Observation,
        pose: [f32; 3],
    ) -> Result<Action, ControllerError> {
        let seen = match &mut self.follower {
            None => observation,
            Some(follower) => {
                let (distance, angle) =
                    follower.steer_for((observation.goal[0], observation.goal[1]), pose);
                let steered = self.steered.get_or_insert_with(|| observation.clone());
                steered.clone_from(observation);
                steered.goal = [distance, angle];
                &*steered
            }
        };
        let [v, w] = self.driver.act(seen)?;
        Ok(Action { v, w })
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        self.driver.skill_weights()
    }
}
