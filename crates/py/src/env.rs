//! One simulator world for Python: `reset(seed)` and `step(v, w)` on `nav_sim::env::NavEnv`,
//! with the Eq. 4 reward under the episode's skill weights and the EC features on request.

use std::path::PathBuf;

use hrl::weights::{SkillWeights, WEIGHT_COUNT};
use nav_sim::env::{NavEnv, Observation};
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use nav_record::{Episode, Frame, period_ns};

use crate::frame::{FrameScene, render_frame};
use crate::source::EnvSpec;
use crate::value_error;

/// An observation as numpy arrays: scan, state `(v, w)`, goal `(distance, angle)`, EC
/// features (or `None`).
type PyObservation<'py> = (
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
fn observation_arrays<'py>(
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

/// One step as Gymnasium's `step` returns it: observation dict, reward, terminated,
/// truncated, info dict.
pub type PyStep<'py> = (Bound<'py, PyDict>, f32, bool, bool, Bound<'py, PyDict>);

/// The observation dict of the single env: `scan`, `state`, `goal`, `weights` and, on
/// request, `ec`, each a new array (Gymnasium's users keep what they are handed).
fn observation_dict<'py>(
    py: Python<'py>,
    obs: &Observation,
    ec: Option<Vec<f32>>,
    weights: &SkillWeights,
) -> PyResult<Bound<'py, PyDict>> {
    let (scan, state, goal, ec) = observation_arrays(py, obs, ec);
    let dict = PyDict::new(py);
    dict.set_item(intern!(py, "scan"), scan)?;
    dict.set_item(intern!(py, "state"), state)?;
    dict.set_item(intern!(py, "goal"), goal)?;
    dict.set_item(intern!(py, "weights"), PyArray1::from_slice(py, &weights.0))?;
    if let Some(ec) = ec {
        dict.set_item(intern!(py, "ec"), ec)?;
    }
    Ok(dict)
}

/// The command `(v, w)` of an action: a float32 array of shape (2,) is read as it is,
/// anything else goes through `numpy.asarray(action, dtype=float32)` first; another shape is
/// a `ValueError` that names it.
fn action_pair(action: &Bound<'_, PyAny>) -> PyResult<[f32; 2]> {
    let converted;
    let array = match action.cast::<PyArray1<f32>>() {
        Ok(array) => array,
        Err(_) => {
            let py = action.py();
            let asarray = py
                .import(intern!(py, "numpy"))?
                .getattr(intern!(py, "asarray"))?;
            let any = asarray.call1((action, intern!(py, "float32")))?;
            let untyped = any.cast::<PyUntypedArray>()?;
            if untyped.ndim() != 1 {
                return Err(shape_error(untyped.shape()));
            }
            converted = any.cast_into::<PyArray1<f32>>()?;
            &converted
        }
    };
    match (array.len(), array.get_owned(0), array.get_owned(1)) {
        (2, Some(v), Some(w)) => Ok([v, w]),
        _ => Err(shape_error(array.shape())),
    }
}

/// The error for an action of `shape`, written as numpy writes shapes.
fn shape_error(shape: &[usize]) -> PyErr {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let tuple = match dims.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", dims.join(", ")),
    };
    value_error(format!("action: expected shape (2,) (v, w), got {tuple}"))
}

/// The single environment behind `ec_hrl_nav.NavEnv`.
#[pyclass(module = "ec_hrl_nav._native")]
pub struct NativeEnv {
    spec: EnvSpec,
    env: NavEnv,
    weights: SkillWeights,
    /// Where every episode is recorded (`None`: nowhere).
    record_dir: Option<PathBuf>,
    /// The running episode's recording.
    recording: Option<Episode>,
}

impl NativeEnv {
    /// Records the current state with the command `command` given for it, when recording.
    fn record(&mut self, observation: &Observation, command: [f32; 2]) -> PyResult<()> {
        let Some(episode) = &mut self.recording else {
            return Ok(());
        };
        let pose = self.env.robot_pose().unwrap_or([0.0; 3]);
        let pedestrians: Vec<([f32; 2], f32)> = self
            .env
            .pedestrians()
            .iter()
            .map(|p| (p.position, p.radius))
            .collect();
        let frame = Frame {
            time_ns: period_ns(self.env.config().dt) * episode.steps() as u64,
            pose,
            velocity: observation.velocity,
            command,
            scan: &observation.scan,
            pedestrians: &pedestrians,
        };
        episode.record(&frame).map_err(value_error)
    }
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
            record_dir: None,
            recording: None,
        })
    }

    /// `(v_min, v_max, w_max, beams, range_max)`.
    #[getter]
    fn limits(&self) -> (f32, f32, f32, usize, f32) {
        self.spec.limits()
    }

    /// The scenario's name or `training_maps`.
    #[getter]
    fn source_name(&self) -> String {
        self.spec.source_name()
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

    /// Starts the episode of `seed`; returns its first observation dict.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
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
        self.finish_recording()?;
        if let Some(dir) = &self.record_dir {
            self.recording =
                Some(Episode::new(&dir.join(format!("episode-{seed}.mcap"))).map_err(value_error)?);
            self.record(&obs, [0.0, 0.0])?;
        }
        observation_dict(py, &obs, ec, &self.weights)
    }

    /// Records every episode from the next reset on as `dir/episode-SEED.mcap` (ROS 2
    /// messages, `nav_record`), or (`None`) stops recording after the running episode.
    #[pyo3(signature = (dir = None))]
    fn record_to(&mut self, dir: Option<PathBuf>) {
        self.record_dir = dir;
    }

    /// Writes the running episode's recording, if any; returns its path.
    fn finish_recording(&mut self) -> PyResult<Option<PathBuf>> {
        match self.recording.take() {
            Some(episode) => episode
                .finish()
                .map(Some)
                .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string())),
            None => Ok(None),
        }
    }

    /// Applies the action `(v, w)` (anything numpy makes a float32 array of shape (2,) of)
    /// for one control period (clipped to the limits; non-finite counts as 0); returns
    /// `(observation, reward, terminated, truncated, info)` with the six unweighted reward
    /// terms and the episode's counters in `info`.
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<PyStep<'py>> {
        let [v, w] = action_pair(action)?;
        let env = &mut self.env;
        let spec = &self.spec;
        let (step, ec) = py
            .detach(|| -> Result<_, String> {
                let step = env.step([v, w]).map_err(|e| e.to_string())?;
                let ec = spec.ec_of(&step.observation.scan.ranges)?;
                Ok((step, ec))
            })
            .map_err(value_error)?;
        let obs = observation_dict(py, &step.observation, ec, &self.weights)?;
        let info = PyDict::new(py);
        let terms = terms_array(&step.reward);
        let keys = [
            intern!(py, "success"),
            intern!(py, "collision"),
            intern!(py, "progress"),
            intern!(py, "speed"),
            intern!(py, "smoothness"),
            intern!(py, "safety"),
        ];
        for (key, term) in keys.into_iter().zip(terms) {
            info.set_item(key, term)?;
        }
        let i = step.info;
        info.set_item(intern!(py, "crashed"), i.crashed)?;
        info.set_item(intern!(py, "reached_goal"), i.reached_goal)?;
        info.set_item(intern!(py, "crashes"), i.crashes)?;
        info.set_item(intern!(py, "path_length"), i.path_length)?;
        info.set_item(intern!(py, "steps"), i.steps)?;
        let reward = step.reward.weighted(self.weights.0);
        self.record(&step.observation, [v, w])?;
        Ok((obs, reward, step.terminated, step.truncated, info))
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
