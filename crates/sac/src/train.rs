//! A generic training loop and an evaluation helper, for the examples and tests.
//!
//! Callers with their own loop (several environments, hierarchical agents) use
//! [`Sac::act_batch`], [`ReplayBuffer::push`] and [`Sac::update`] directly; this loop shows
//! the schedule the configuration describes.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::agent::Sac;
use crate::buffer::ReplayBuffer;
use crate::envs::Env;
use crate::error::Result;
use crate::policy::{Mode, Policy};

/// The RNG that resets episode `episode` of a run seeded with `seed` (one stream per episode,
/// so a resumed run resets its episodes exactly as a straight one).
pub fn episode_rng(seed: u64, episode: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(episode);
    rng
}

/// Steps one environment for a SAC agent, episode after episode.
#[derive(Debug)]
pub struct Trainer<E: Env> {
    env: E,
    seed: u64,
    obs: Option<Vec<f32>>,
    episode_return: f32,
}

impl<E: Env> Trainer<E> {
    /// A trainer for `env`, whose episode resets derive from `seed`.
    pub fn new(env: E, seed: u64) -> Self {
        Self {
            env,
            seed,
            obs: None,
            episode_return: 0.0,
        }
    }

    /// Run `steps` environment steps, continuing the agent's counters: uniformly random
    /// actions for the first `learning_starts` steps, then the stochastic policy;
    /// `updates_per_step` updates every `train_every` steps once more than
    /// `learning_starts` steps are stored. `on_episode` gets each finished episode's return.
    pub fn run(
        &mut self,
        agent: &mut Sac,
        buffer: &mut ReplayBuffer,
        steps: u64,
        mut on_episode: impl FnMut(f32),
    ) -> Result<()> {
        let config = agent.config().clone();
        for _ in 0..steps {
            let obs = match self.obs.take() {
                Some(obs) => obs,
                None => {
                    let counters = agent.counters_mut();
                    let mut rng = episode_rng(self.seed, counters.episodes);
                    counters.episodes += 1;
                    self.episode_return = 0.0;
                    self.env.reset(&mut rng)
                }
            };
            let action = if agent.counters().env_steps < config.learning_starts as u64 {
                agent.random_actions(1)
            } else {
                agent.act_batch(&obs, 1, Mode::Stochastic)?
            };
            let step = self.env.step(&action);
            buffer.push(&obs, &action, step.reward, &step.obs, step.terminated)?;
            self.episode_return += step.reward;
            if step.terminated || step.truncated {
                on_episode(self.episode_return);
            } else {
                self.obs = Some(step.obs);
            }
            let counters = agent.counters_mut();
            counters.env_steps += 1;
            let t = counters.env_steps;
            if t > config.learning_starts as u64 && t.is_multiple_of(config.train_every as u64) {
                for _ in 0..config.updates_per_step {
                    agent.update(buffer)?;
                }
            }
        }
        Ok(())
    }
}

/// Returns of `episodes` deterministic episodes; episode `i` resets with
/// [`episode_rng`]`(seed, i)`.
pub fn evaluate<E: Env>(
    policy: &Policy,
    env: &mut E,
    episodes: u64,
    seed: u64,
) -> Result<Vec<f32>> {
    let mut returns = Vec::new();
    for episode in 0..episodes {
        let mut obs = env.reset(&mut episode_rng(seed, episode));
        let mut total = 0.0;
        loop {
            let action = policy.act_batch(&obs, 1)?;
            let step = env.step(&action);
            total += step.reward;
            if step.terminated || step.truncated {
                break;
            }
            obs = step.obs;
        }
        returns.push(total);
    }
    Ok(returns)
}
