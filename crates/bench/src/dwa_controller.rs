//! DWA as a [`Controller`] of any observation that carries a scan, the goal and the current
//! speeds.

use crate::dwa::{Dwa, DwaConfig, DwaConfigError, DwaInput};
use crate::runner::{Action, Controller, ControllerFactory};

/// An observation DWA can read.
pub trait ScanObservation {
    /// The scan, the goal in the robot frame and the current speeds.
    fn dwa_input(&self) -> DwaInput<'_>;
}

/// DWA driving a robot; keeps no state between steps apart from its buffers.
#[derive(Debug, Clone)]
pub struct DwaController {
    dwa: Dwa,
}

impl DwaController {
    /// A controller with checked settings.
    pub fn new(config: DwaConfig) -> Result<Self, DwaConfigError> {
        Ok(Self {
            dwa: Dwa::new(config)?,
        })
    }
}

impl<O: ScanObservation + ?Sized> Controller<O> for DwaController {
    fn reset(&mut self, _run_seed: u64) {}

    fn act(&mut self, observation: &O) -> Action {
        let choice = self.dwa.choose(&observation.dwa_input());
        Action {
            v: choice.v,
            w: choice.w,
        }
    }
}

/// Makes [`DwaController`]s with one checked configuration.
#[derive(Debug, Clone)]
pub struct DwaFactory {
    prototype: DwaController,
}

impl DwaFactory {
    /// A factory for controllers with `config`.
    pub fn new(config: DwaConfig) -> Result<Self, DwaConfigError> {
        Ok(Self {
            prototype: DwaController::new(config)?,
        })
    }
}

impl<O: ScanObservation + ?Sized> ControllerFactory<O> for DwaFactory {
    fn make(&self) -> Box<dyn Controller<O>> {
        Box::new(self.prototype.clone())
    }
}
