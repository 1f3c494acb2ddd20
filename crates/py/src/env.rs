//! One simulator world for Python: `reset(seed)` and `step(v, w)` on `nav_sim::env::NavEnv`,
//! with the Eq. 4 reward under the episode's skill weights and the EC features on request.

use std::path::PathBuf;

use hrl::weights::{SkillWeights, WEIGHT_COUNT};
use nav_sim::env::{NavEnv, Observation};
use numpy::{PyArray1, PyArray3};
use pyo3::prelude::*;

use crate::frame::{FrameScene, render_frame};
use crate::source::EnvSpec;
use crate::value_error;

/// An observation as numpy arrays: scan, state `(v, w)`, goal `(distance, angle)`, EC
/// features (or `None`).
pub type PyObservation<'py> = (
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
    Option<Bound<'py, PyArray1<f32>>>,
);

/// The reward terms of a step in the order the Python side names them: success, then the
/// five weighted ones (collision, progress, speed, smoothness, safety).
pub fn terms_array(t: &nav_sim::reward::RewardTerms) -> [f32; 6] {
    [
        t.success,
        t.collision,
        t.progress,
        t.speed,
        t.smoothness,
        t.safety,
    ]
}

/// `obs` (and its EC features) as numpy arrays.
pub fn observation_arrays<'py>(
    py: Python<'py>,
    obs: &Observation,
    ec: Option<Vec<f32>>,
) -> PyObservation<'py> {
    (
        PyArray1::from_slice(py, &obs.scan.ranges[..]),
        PyArray1::from_slice(py, &obs.velocity[..]),
        PyArray1::from_slice(py, &obs.goal[..]),
        ec.map(|ec| PyArray1::from_vec(py, ec)),
    )
}

/// One step's results: observation, the six reward terms, the weighted reward,
/// terminated, truncated, crashed, reached goal, crashes, path length, steps.
pub type PyStep<'py> = (
    PyObservation<'py>,
    [f32; 6],
    f32,
    (bool, bool, bool, bool),
    (usize, f32, usize),
);

/// The single environment behind `ec_hrl_nav.NavEnv`.
#[pyclass(module = "ec_hrl_nav._native")]
pub struct NativeEnv {
    spec: EnvSpec,
    env: NavEnv,
    weights: SkillWeights,
}

#[pymethods]
impl NativeEnv {
    /// Builds the world; every argument is checked and an error names the problem.
    #[new]
    #[pyo3(signature = (config_json = None, config_path = None, scenario = None, weights = None, ec_features = false))]
    fn new(
        config_json: Option<&str>,
        config_path: Option<PathBuf>,
        scenario: Option<PathBuf>,
        weights: Option<[f32; WEIGHT_COUNT]>,
        ec_features: bool,
    ) -> PyResult<Self> {
        let spec = EnvSpec::new(config_json, config_path, scenario, weights, ec_features)
            .map_err(value_error)?;
        let env = NavEnv::new(spec.config.clone(), spec.source.clone()).map_err(value_error)?;
        Ok(Self {
            weights: spec.weights.for_episode(0),
            spec,
            env,
        })
    }

    /// `(v_max, w_max, beams, range_max)`.
    #[getter]
    fn limits(&self) -> (f32, f32, usize, f32) {
        self.spec.limits()
    }

    /// The scenario's name or `training_maps`.
    #[getter]
    fn source_name(&self) -> String {
        self.spec.source_name()
    }

    /// The episode's skill weights.
    #[getter]
    fn weights(&self) -> [f32; WEIGHT_COUNT] {
        self.weights.0
    }

    /// The robot's pose `(x, y, heading)`, `None` before the first reset.
    #[getter]
    fn pose(&self) -> Option<[f32; 3]> {
        self.env.robot_pose()
    }

    /// The episode's range noise standard deviation (m).
    #[getter]
    fn noise_sigma(&self) -> Option<f32> {
        self.env.noise_sigma()
    }

    /// Starts the episode of `seed`; returns its first observation.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<PyObservation<'py>> {
        let env = &mut self.env;
        let spec = &self.spec;
        let (obs, ec) = py
            .detach(|| -> Result<_, String> {
                let obs = env.reset(seed).map_err(|e| e.to_string())?;
                let ec = spec.ec_of(&obs.scan.ranges)?;
                Ok((obs, ec))
            })
            .map_err(value_error)?;
        self.weights = self.spec.weights.for_episode(seed);
        Ok(observation_arrays(py, &obs, ec))
    }

    /// Applies `(v, w)` for one control period (clipped to the limits; non-finite counts as 0).
    fn step<'py>(&mut self, py: Python<'py>, v: f32, w: f32) -> PyResult<PyStep<'py>> {
        let env = &mut self.env;
        let spec = &self.spec;
        let (step, ec) = py
            .detach(|| -> Result<_, String> {
                let step = env.step([v, w]).map_err(|e| e.to_string())?;
                let ec = spec.ec_of(&step.observation.scan.ranges)?;
                Ok((step, ec))
            })
            .map_err(value_error)?;
        let info = step.info;
        Ok((
            observation_arrays(py, &step.observation, ec),
            terms_array(&step.reward),
            step.reward.weighted(self.weights.0),
            (
                step.terminated,
                step.truncated,
                info.crashed,
                info.reached_goal,
            ),
            (info.crashes, info.path_length, info.steps),
        ))
    }

    /// An RGB picture of the world (`height x width x 3`, uint8): walls, goal, pedestrians,
    /// the robot's footprint; the longer side is at most
    /// `max_side` pixels.
    #[pyo3(signature = (pixels_per_metre = 20.0, max_side = 800))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        pixels_per_metre: f32,
        max_side: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (Some(world), Some(pose), Some(goal), Some(goal_radius)) = (
            self.env.world(),
            self.env.robot_pose(),
            self.env.goal(),
            self.env.goal_radius(),
        ) else {
            return Err(value_error("render called before reset"));
        };
        let scene = FrameScene {
            grid: &world.grid,
            pose,
            footprint: &self.spec.config.footprint,
            goal: (goal, goal_radius),
            pedestrians: self.env.pedestrians(),
        };
        let (height, width, pixels) =
            py.detach(|| render_frame(&scene, pixels_per_metre, max_side));
        let array = numpy::ndarray::Array3::from_shape_vec((height, width, 3), pixels)
            .map_err(value_error)?;
        Ok(PyArray3::from_owned_array(py, array))
    }
}
