//! Many environments stepped in parallel with rayon, with automatic resets.
//!
//! World `i`'s episode `e` is reset with the seed [`episode_seed`]`(base_seed, i, e)`, so
//! the results depend only on the base seed and the actions, never on the number of threads.
//! The rayon pool in use is the caller's (`ThreadPool::install`).

use rayon::prelude::*;

use crate::config::EnvConfig;
use crate::env::{EnvError, EnvSource, NavEnv, Observation, Step};

/// The reset seed of world `world`'s episode `episode` (a SplitMix64 mix of the three).
pub fn episode_seed(base_seed: u64, world: usize, episode: u64) -> u64 {
    let mut z = base_seed
        ^ (world as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ episode.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One world's result of a vectorised step.
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// The step as the world took it (its observation is the episode's last when it ended).
    pub step: Step,
    /// When the episode ended: the first observation of the next one, already reset.
    pub reset_observation: Option<Observation>,
    /// The robot's pose `(x, y, heading)` right after the step (before any reset).
    pub pose: [f32; 3],
}

/// `N` independent worlds.
#[derive(Debug)]
pub struct VecEnv {
    envs: Vec<NavEnv>,
    episodes: Vec<u64>,
    base_seed: u64,
}

impl VecEnv {
    /// `n` worlds over the same source and config.
    pub fn new(
        config: &EnvConfig,
        source: &EnvSource,
        n: usize,
        base_seed: u64,
    ) -> Result<Self, EnvError> {
        let envs = (0..n)
            .map(|_| NavEnv::new(config.clone(), source.clone()))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            envs,
            episodes: vec![0; n],
            base_seed,
        })
    }

    /// Number of worlds.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are no worlds.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The worlds, for reading poses and pedestrians.
    pub fn envs(&self) -> &[NavEnv] {
        &self.envs
    }

    /// Resets every world to its first episode.
    pub fn reset(&mut self) -> Result<Vec<Observation>, EnvError> {
        let base = self.base_seed;
        self.episodes.iter_mut().for_each(|e| *e = 0);
        self.envs
            .par_iter_mut()
            .enumerate()
            .map(|(i, env)| env.reset(episode_seed(base, i, 0)))
            .collect()
    }

    /// Steps world `i` with `actions[i]`; a world whose episode ends is reset at once.
    /// `actions` must have one entry per world (extra entries are ignored, missing worlds are
    /// not stepped).
    pub fn step(&mut self, actions: &[[f32; 2]]) -> Result<Vec<VecStep>, EnvError> {
        let base = self.base_seed;
        self.envs
            .par_iter_mut()
            .zip(self.episodes.par_iter_mut())
            .zip(actions.par_iter())
            // One task per world: steps cost from a few microseconds (a crash) to
            // milliseconds (a reset), and rayon's default halves leave one thread idle, and
            // then asleep, while the other finishes.
            .with_max_len(1)
            .enumerate()
            .map(|(i, ((env, episode), &action))| {
                let step = env.step(action)?;
                let pose = env.robot_pose().ok_or(EnvError::NotReset)?;
                let reset_observation = if step.terminated || step.truncated {
                    *episode += 1;
                    Some(env.reset(episode_seed(base, i, *episode))?)
                } else {
                    None
                };
                Ok(VecStep {
                    step,
                    reset_observation,
                    pose,
                })
            })
            .collect()
    }
}
