//! Small benchmark environments (not navigation), and the interface the training helper uses.

mod pendulum;

pub use pendulum::Pendulum;

use rand_chacha::ChaCha8Rng;

/// What one environment step returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The next observation.
    pub obs: Vec<f32>,
    /// The reward of the transition.
    pub reward: f32,
    /// The episode ended in a terminal state (no bootstrapping past it).
    pub terminated: bool,
    /// The episode was cut by a time limit (bootstrapping continues).
    pub truncated: bool,
}

/// A continuous-action environment with Gymnasium's reset/step semantics.
pub trait Env {
    /// Observation length.
    fn obs_dim(&self) -> usize;
    /// Lower and upper action bounds.
    fn action_bounds(&self) -> (Vec<f32>, Vec<f32>);
    /// Start an episode; returns the first observation.
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32>;
    /// Apply an action (clipped to the bounds by the environment).
    fn step(&mut self, action: &[f32]) -> Step;
}
