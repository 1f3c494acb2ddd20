//! What the evaluation needs to know about a test scenario: how to build its simulator and
//! what to draw under the trajectories.

use crate::protocol::Protocol;
use crate::runner::EvalEnv;
use nav_sim::walls::WallBox;

/// The fixed layout of a scenario, for figures.
#[derive(Debug, Clone, Copy)]
pub struct ScenarioLayout<'a> {
    /// Wall boxes of the map.
    pub walls: &'a [WallBox],
    /// Bottom-left and top-right corners of the map in metres.
    pub extent: [[f32; 2]; 2],
    /// Robot start position.
    pub start: [f32; 2],
    /// Goal position.
    pub goal: [f32; 2],
    /// Goal radius in metres.
    pub goal_radius: f32,
}

/// A test scenario: a map, a start, a goal and pedestrians, simulated under a crash protocol.
pub trait TestScenario: Sync {
    /// Its simulator.
    type Env: EvalEnv;
    /// Why a simulator could not be built.
    type Error: std::error::Error + Send + Sync + 'static;
    /// A fresh simulator of the scenario under `protocol`.
    fn make_env(&self, protocol: Protocol) -> Result<Self::Env, Self::Error>;
    /// The layout to draw.
    fn layout(&self) -> ScenarioLayout<'_>;
}
