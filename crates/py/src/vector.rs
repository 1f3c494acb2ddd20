//! Many worlds for Python: `nav_sim::vec_env::VecEnv` with batched numpy arrays in and out.
//!
//! Worlds whose action is masked out stay as they are for one call: the Python wrapper uses
//! that for Gymnasium's next-step autoreset (a world that finished is reset by the
//! simulator at once; the wrapper hands out the reset observation one call later).

use std::path::PathBuf;

use hrl::weights::{SkillWeights, WEIGHT_COUNT};
use nav_sim::env::Observation;
use nav_sim::vec_env::VecEnv;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::env::terms_array;
use crate::source::EnvSpec;
use crate::{array2, value_error};

/// The reset seed of world `world`'s episode `episode` under `base_seed`, as the vectorised
/// environment uses it.
#[pyfunction]
pub fn episode_seed(base_seed: u64, world: usize, episode: u64) -> u64 {
    nav_sim::vec_env::episode_seed(base_seed, world, episode)
}

/// A batch of observations, row-major: scans, states, goals, EC features (empty without).
#[derive(Debug, Default)]
struct ObsBatch {
    scan: Vec<f32>,
    state: Vec<f32>,
    goal: Vec<f32>,
    ec: Vec<f32>,
}

impl ObsBatch {
    /// Appends `obs`, or zeros for a world without one.
    fn push(&mut self, spec: &EnvSpec, obs: Option<&Observation>) -> Result<(), String> {
        let beams = spec.config.lidar.beams;
        match obs {
            Some(obs) => {
                self.scan.extend_from_slice(&obs.scan.ranges);
                self.state.extend_from_slice(&obs.velocity);
                self.goal.extend_from_slice(&obs.goal);
                if let Some(ec) = spec.ec_of(&obs.scan.ranges)? {
                    self.ec.extend(ec);
                }
            }
            None => {
                self.scan.extend(std::iter::repeat_n(0.0, beams));
                self.state.extend([0.0; 2]);
                self.goal.extend([0.0; 2]);
                if let Some(ec) = &spec.ec {
                    self.ec.extend(std::iter::repeat_n(0.0, ec.feature_len()));
                }
            }
        }
        Ok(())
    }

    fn arrays<'py>(self, py: Python<'py>, n: usize) -> PyResult<BatchArrays<'py>> {
        let beams = self.scan.len() / n.max(1);
        let ec = if self.ec.is_empty() {
            None
        } else {
            let len = self.ec.len() / n.max(1);
            Some(array2(py, n, len, self.ec)?)
        };
        Ok((
            array2(py, n, beams, self.scan)?,
            array2(py, n, 2, self.state)?,
            array2(py, n, 2, self.goal)?,
            ec,
        ))
    }
}

/// Batched observation arrays: scans `n x beams`, states `n x 2`, goals `n x 2`, EC
/// features `n x 72` or `None`.
type BatchArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<f32>>,
    Option<Bound<'py, PyArray2<f32>>>,
);

/// What one stepped world reports, in flat arrays of one entry per world.
#[derive(Debug, Default)]
struct StepBatch {
    obs: ObsBatch,
    reset: ObsBatch,
    terms: Vec<f32>,
    reward: Vec<f32>,
    flags: Vec<bool>,
    crashes: Vec<u64>,
    path_length: Vec<f32>,
    steps: Vec<u64>,
}

/// Results of a batched step: observations, reset observations, reward terms `n x 6`,
/// weighted rewards, flags `n x 5` (stepped, terminated, truncated, crashed, reached goal,
/// reset), crashes, path lengths, steps, and the skill weights `n x 5` in force afterwards.
type PyVecStep<'py> = (
    BatchArrays<'py>,
    BatchArrays<'py>,
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray2<bool>>,
    (
        Bound<'py, PyArray1<u64>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<u64>>,
    ),
    Bound<'py, PyArray2<f32>>,
);

/// Columns of the flags array of a batched step.
const FLAGS: usize = 6;

/// The vectorised environment behind `ec_hrl_nav.NavVectorEnv`.
#[pyclass(module = "ec_hrl_nav._native")]
pub struct NativeVecEnv {
    spec: EnvSpec,
    envs: VecEnv,
    worlds: usize,
    threads: usize,
    base_seed: u64,
    episodes: Vec<u64>,
    weights: Vec<SkillWeights>,
}

impl NativeVecEnv {
    fn weights_flat(&self) -> Vec<f32> {
        self.weights.iter().flat_map(|w| w.0).collect()
    }
}

#[pymethods]
impl NativeVecEnv {
    /// `worlds` worlds stepped on `threads` threads; every argument is checked.
    #[new]
    #[pyo3(signature = (worlds, threads = 1, config_json = None, config_path = None, scenario = None, weights = None, ec_features = false))]
    fn new(
        worlds: usize,
        threads: usize,
        config_json: Option<&str>,
        config_path: Option<PathBuf>,
        scenario: Option<PathBuf>,
        weights: Option<[f32; WEIGHT_COUNT]>,
        ec_features: bool,
    ) -> PyResult<Self> {
        if worlds == 0 {
            return Err(value_error("num_envs: need at least one world"));
        }
        if threads == 0 {
            return Err(value_error("threads: need at least one thread"));
        }
        let spec = EnvSpec::new(config_json, config_path, scenario, weights, ec_features)
            .map_err(value_error)?;
        let envs =
            VecEnv::new(&spec.config, &spec.source, worlds, 0, threads).map_err(value_error)?;
        Ok(Self {
            weights: vec![spec.weights.for_episode(0); worlds],
            spec,
            envs,
            worlds,
            threads,
            base_seed: 0,
            episodes: vec![0; worlds],
        })
    }

    /// `(v_min, v_max, w_max, beams, range_max)`.
    #[getter]
    fn limits(&self) -> (f32, f32, f32, usize, f32) {
        self.spec.limits()
    }

    /// Threads that step the worlds.
    #[getter]
    fn threads(&self) -> usize {
        self.envs.threads()
    }

    /// The skill weights of every world's current episode, `worlds x 5`.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        array2(py, self.worlds, WEIGHT_COUNT, self.weights_flat())
    }

    /// Robot poses `worlds x 3` (zeros before the first reset).
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let poses = (0..self.worlds)
            .flat_map(|w| self.envs.robot_pose(w).unwrap_or([0.0; 3]))
            .collect();
        array2(py, self.worlds, 3, poses)
    }

    /// Resets every world to episode 0 of `base_seed` (world `i`'s seed is
    /// `episode_seed(base_seed, i, 0)`).
    fn reset<'py>(&mut self, py: Python<'py>, base_seed: u64) -> PyResult<BatchArrays<'py>> {
        if base_seed != self.base_seed {
            self.envs = VecEnv::new(
                &self.spec.config,
                &self.spec.source,
                self.worlds,
                base_seed,
                self.threads,
            )
            .map_err(value_error)?;
            self.base_seed = base_seed;
        }
        let envs = &mut self.envs;
        let spec = &self.spec;
        let batch = py
            .detach(|| -> Result<ObsBatch, String> {
                let observations = envs.reset().map_err(|e| e.to_string())?;
                let mut batch = ObsBatch::default();
                for obs in &observations {
                    batch.push(spec, Some(obs))?;
                }
                Ok(batch)
            })
            .map_err(value_error)?;
        self.episodes.fill(0);
        self.weights = (0..self.worlds)
            .map(|w| spec.weights.for_episode(episode_seed(base_seed, w, 0)))
            .collect();
        batch.arrays(py, self.worlds)
    }

    /// Starts the next episode of every world `i` with `mask[i]` (its seed
    /// `episode_seed(base_seed, i, e + 1)` after episode `e`); the others are left as they are
    /// and have zero rows in the arrays.
    fn reset_some<'py>(
        &mut self,
        py: Python<'py>,
        mask: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<BatchArrays<'py>> {
        let n = self.worlds;
        if mask.shape() != [n] {
            return Err(value_error(format!(
                "reset_mask: shape {:?}, expected ({n},)",
                mask.shape()
            )));
        }
        let mask = mask.as_slice().map_err(value_error)?;
        let (envs, spec) = (&mut self.envs, &self.spec);
        let batch = py
            .detach(|| -> Result<ObsBatch, String> {
                let observations = envs.reset_some(mask).map_err(|e| e.to_string())?;
                let mut batch = ObsBatch::default();
                for obs in &observations {
                    batch.push(spec, obs.as_ref())?;
                }
                Ok(batch)
            })
            .map_err(value_error)?;
        for (world, _) in mask.iter().enumerate().filter(|(_, on)| **on) {
            self.episodes[world] += 1;
            self.weights[world] =
                spec.weights
                    .for_episode(episode_seed(self.base_seed, world, self.episodes[world]));
        }
        batch.arrays(py, n)
    }

    /// Steps world `i` with `actions[i]` where `active[i]`; a finished episode is reset at
    /// once (its first observation is in the reset arrays, its flag set).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
        active: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<PyVecStep<'py>> {
        let n = self.worlds;
        if actions.shape() != [n, 2] {
            return Err(value_error(format!(
                "actions: shape {:?}, expected ({n}, 2)",
                actions.shape()
            )));
        }
        if active.shape() != [n] {
            return Err(value_error(format!(
                "active: shape {:?}, expected ({n},)",
                active.shape()
            )));
        }
        let actions = actions.as_slice().map_err(value_error)?;
        let active = active.as_slice().map_err(value_error)?;
        let commands: Vec<Option<[f32; 2]>> = actions
            .chunks_exact(2)
            .zip(active)
            .map(|(a, &on)| on.then_some([a[0], a[1]]))
            .collect();
        let (envs, spec) = (&mut self.envs, &self.spec);
        let (episodes, weights, base_seed) =
            (&mut self.episodes, &mut self.weights, self.base_seed);
        let batch = py
            .detach(|| -> Result<StepBatch, String> {
                let steps = envs.step_some(&commands).map_err(|e| e.to_string())?;
                let mut b = StepBatch::default();
                for (world, step) in steps.iter().enumerate() {
                    let Some(s) = step else {
                        b.obs.push(spec, None)?;
                        b.reset.push(spec, None)?;
                        b.terms.extend([0.0; 6]);
                        b.reward.push(0.0);
                        b.flags.extend([false; FLAGS]);
                        b.crashes.push(0);
                        b.path_length.push(0.0);
                        b.steps.push(0);
                        continue;
                    };
                    let info = &s.step.info;
                    b.obs.push(spec, Some(&s.step.observation))?;
                    b.reset.push(spec, s.reset_observation.as_ref())?;
                    b.terms.extend(terms_array(&s.step.reward));
                    b.reward.push(s.step.reward.weighted(weights[world].0));
                    b.flags.extend([
                        true,
                        s.step.terminated,
                        s.step.truncated,
                        info.crashed,
                        info.reached_goal,
                        s.reset_observation.is_some(),
                    ]);
                    b.crashes.push(info.crashes as u64);
                    b.path_length.push(info.path_length);
                    b.steps.push(info.steps as u64);
                    if s.reset_observation.is_some() {
                        episodes[world] += 1;
                        weights[world] = spec.weights.for_episode(episode_seed(
                            base_seed,
                            world,
                            episodes[world],
                        ));
                    }
                }
                Ok(b)
            })
            .map_err(value_error)?;
        let weights = self.weights_flat();
        Ok((
            batch.obs.arrays(py, n)?,
            batch.reset.arrays(py, n)?,
            array2(py, n, 6, batch.terms)?,
            PyArray1::from_vec(py, batch.reward),
            array2(py, n, FLAGS, batch.flags)?,
            (
                PyArray1::from_vec(py, batch.crashes),
                PyArray1::from_vec(py, batch.path_length),
                PyArray1::from_vec(py, batch.steps),
            ),
            array2(py, n, WEIGHT_COUNT, weights)?,
        ))
    }
}
