//! The trained agents (EC-HRL, HRL, the low level, LONG, GRING) as evaluation controllers.

use hrl::controller::BaselineController;
use hrl::controller::Navigator;
use hrl::error::HrlError;
use nav_sim::env::Observation;

use crate::runner::{Action, Controller, ControllerError, ControllerFactory};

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
}

impl<D: LearnedDriver> LearnedFactory<D> {
    /// Wraps a loaded driver.
    pub fn new(prototype: D) -> Self {
        Self { prototype }
    }
}

impl<D: LearnedDriver> ControllerFactory<Observation> for LearnedFactory<D> {
    fn make(&self) -> Box<dyn Controller<Observation>> {
        Box::new(LearnedController(self.prototype.clone()))
    }
}

/// One run's driver.
struct LearnedController<D>(D);

impl<D: LearnedDriver> Controller<Observation> for LearnedController<D> {
    fn reset(&mut self, _run_seed: u64, _route: Option<&[[f32; 2]]>) {
        // The deployed policies are deterministic: nothing to seed.
        self.0.reset();
    }

    fn act(
        &mut self,
        observation: &Observation,
        _pose: [f32; 3],
    ) -> Result<Action, ControllerError> {
        let [v, w] = self.0.act(observation)?;
        Ok(Action { v, w })
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        self.0.skill_weights()
    }
}
