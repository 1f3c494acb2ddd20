//! Gymnasium's Pendulum-v1, from its published dynamics.
//!
//! State `(theta, theta_dot)`, `theta = 0` upright. Torque `u` in `[-2, 2]`;
//! `theta_dot' = clip(theta_dot + (3 g / (2 l) sin theta + 3 / (m l^2) u) dt, -8, 8)`,
//! `theta' = theta + theta_dot' dt`, with `g = 10`, `m = l = 1`, `dt = 0.05`. Reward
//! `-(norm(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)` with `theta` wrapped to `[-pi, pi)`;
//! observation `(cos theta, sin theta, theta_dot)`; start uniform in `[-pi, pi] x [-1, 1]`;
//! truncated after 200 steps, never terminated.

use std::f32::consts::PI;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::{Env, Step};

const MAX_SPEED: f32 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f32 = 0.05;
const G: f32 = 10.0;
const M: f32 = 1.0;
const L: f32 = 1.0;
/// Episode length of Pendulum-v1.
pub const EPISODE_STEPS: usize = 200;

/// The pendulum swing-up task.
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    theta: f32,
    theta_dot: f32,
    steps: usize,
}

impl Pendulum {
    /// A pendulum (call [`Env::reset`] before stepping).
    pub fn new() -> Self {
        Self::default()
    }

    fn obs(&self) -> Vec<f32> {
        vec![self.theta.cos(), self.theta.sin(), self.theta_dot]
    }
}

/// Angle wrapped to `[-pi, pi)`.
fn angle_normalize(x: f32) -> f32 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

impl Env for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }

    fn action_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        (vec![-MAX_TORQUE], vec![MAX_TORQUE])
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.theta = rng.random_range(-PI..=PI);
        self.theta_dot = rng.random_range(-1.0..=1.0);
        self.steps = 0;
        self.obs()
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let u = action[0].clamp(-MAX_TORQUE, MAX_TORQUE);
        let th = self.theta;
        let cost = angle_normalize(th).powi(2) + 0.1 * self.theta_dot.powi(2) + 0.001 * u * u;
        let new_dot =
            self.theta_dot + (3.0 * G / (2.0 * L) * th.sin() + 3.0 / (M * L * L) * u) * DT;
        self.theta_dot = new_dot.clamp(-MAX_SPEED, MAX_SPEED);
        self.theta = th + self.theta_dot * DT;
        self.steps += 1;
        Step {
            obs: self.obs(),
            reward: -cost,
            terminated: false,
            truncated: self.steps >= EPISODE_STEPS,
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn follows_the_published_dynamics() {
        let mut p = Pendulum {
            theta: 0.5,
            theta_dot: -0.3,
            steps: 0,
        };
        let s = p.step(&[5.0]); // clipped to 2
        let cost = 0.25 + 0.1 * 0.09 + 0.001 * 4.0;
        assert!((s.reward + cost).abs() < 1e-6);
        let dot = -0.3 + (15.0 * 0.5f32.sin() + 3.0 * 2.0) * 0.05;
        assert!((p.theta_dot - dot).abs() < 1e-6);
        assert!((p.theta - (0.5 + dot * 0.05)).abs() < 1e-6);
        assert_eq!(s.obs, vec![p.theta.cos(), p.theta.sin(), p.theta_dot]);
        assert!((angle_normalize(3.5 * PI) + 0.5 * PI).abs() < 1e-5);
    }

    #[test]
    fn truncates_after_200_steps() {
        let mut p = Pendulum::new();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let obs = p.reset(&mut rng);
        assert!(obs[2].abs() <= 1.0);
        for i in 1..=EPISODE_STEPS {
            let s = p.step(&[0.0]);
            assert!(!s.terminated);
            assert_eq!(s.truncated, i == EPISODE_STEPS);
            assert!(s.obs[2].abs() <= MAX_SPEED);
        }
    }
}
