//! The trained hierarchical agents (EC-HRL, HRL) as evaluation controllers.

use hrl::controller::Navigator;
use nav_sim::env::Observation;

use crate::runner::{Action, Controller, ControllerFactory};

/// Makes controllers that share one loaded [`Navigator`] (its policies are shared; each
/// controller keeps its own hold state).
#[derive(Debug, Clone)]
pub struct NavigatorFactory {
    prototype: Navigator,
}

impl NavigatorFactory {
    /// Wraps a loaded navigator.
    pub fn new(prototype: Navigator) -> Self {
        Self { prototype }
    }
}

impl ControllerFactory<Observation> for NavigatorFactory {
    fn make(&self) -> Box<dyn Controller<Observation>> {
        Box::new(NavigatorController(self.prototype.clone()))
    }
}

/// One run's navigator.
struct NavigatorController(Navigator);

impl Controller<Observation> for NavigatorController {
    fn reset(&mut self, _run_seed: u64, _route: Option<&[[f32; 2]]>) {
        // The deployed policies are deterministic: nothing to seed.
        self.0.reset();
    }

    fn act(&mut self, observation: &Observation, _pose: [f32; 3]) -> Action {
        // The policies' layouts were checked against their model cards when loaded, so an
        // error here can only come from a malformed observation; the robot then stands still.
        match self.0.act(observation) {
            Ok([v, w]) => Action { v, w },
            Err(_) => Action { v: 0.0, w: 0.0 },
        }
    }
}
