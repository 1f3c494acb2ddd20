//! The shipped policies for Python: a `.policy` file with its model card (`act` on encoded
//! observations, the weights for export), and a deployable navigator (the EC-HRL / HRL
//! hierarchy, the low level under fixed weights, or a flat baseline) that acts on the
//! simulator's observations or on a real sensor's scan.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use bench::learned::LearnedFactory;
use bench::runner::{Controller, ControllerFactory};
use bench::shield::ShieldConfig;
use hrl::config::TrainConfig;
use hrl::controller::{BaselineController, LowLevelController, Navigator};
use hrl::model::ModelCard;
use hrl::weights::{SkillWeights, WEIGHT_COUNT};
use nav_cli::methods::{Driver, Guide, LOW_LEVEL_FILE, Method, MethodOptions};
use nav_sim::env::{Observation, ScanHistory};
use nav_sim::lidar::LaserScan;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::resample::{Fill, SensorScan, resample};
use crate::{array2, value_error};

/// The CPU device policies run on.
fn device() -> PyResult<sac::Device> {
    sac::DeviceChoice::Flex.device().map_err(value_error)
}

/// The LiDAR range the policy at `path` was trained with (its "no return" range), from
/// the training config in its model card.
fn trained_range_max(card: &ModelCard, path: &Path) -> PyResult<f32> {
    let config = TrainConfig::from_toml_str(&card.provenance.config).map_err(|e| {
        value_error(format!(
            "{}: the model card's training config: {e}",
            ModelCard::path_beside(path).display()
        ))
    })?;
    Ok(config.env.lidar.range_max)
}

/// A simulator-layout observation: `beams` ranges over the full turn from `-pi`.
fn observation(ranges: Vec<f32>, range_max: f32, state: [f32; 2], goal: [f32; 2]) -> Observation {
    let mut scan = LaserScan::empty(ranges.len(), range_max);
    scan.ranges = ranges;
    Observation {
        scan,
        velocity: state,
        goal,
        odometry: [0.0; 3],
        history: Vec::new(),
    }
}

/// One parameter tensor for Python: module path, shape, values (flat).
type PyNamedTensor<'py> = (String, Vec<usize>, Bound<'py, PyArray1<f32>>);

/// A policy file and its model card.
#[pyclass(module = "ec_hrl_nav._native")]
pub struct NativePolicy {
    path: PathBuf,
    card: ModelCard,
    policy: Arc<sac::Policy>,
}

#[pymethods]
impl NativePolicy {
    /// Loads `path` with the model card beside it (`x.policy` -> `x.card.json`).
    #[new]
    fn new(path: PathBuf) -> PyResult<Self> {
        // The card is checked against the policy's inputs and actions.
        let (card, policy) = ModelCard::load_policy(&path, &device()?).map_err(value_error)?;
        Ok(Self {
            path,
            card,
            policy: Arc::new(policy),
        })
    }

    /// The training stage (`low_level`, `ec_hrl`, `hrl`, `long`, `gring`).
    #[getter]
    fn stage(&self) -> &'static str {
        self.card.stage.name()
    }

    /// The model card as JSON.
    #[getter]
    fn card_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.card).map_err(value_error)
    }

    /// The observation layout as JSON (segments with their encoders).
    #[getter]
    fn layout_json(&self) -> PyResult<String> {
        serde_json::to_string(self.policy.layout()).map_err(value_error)
    }

    /// Length of an encoded observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.policy.layout().raw_dim()
    }

    /// The action bounds `(low, high)`.
    #[getter]
    fn bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let b = self.policy.bounds();
        (b.low.clone(), b.high.clone())
    }

    /// Deterministic actions `n x act_dim` for encoded observations `n x observation_len`.
    fn act<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = observations.shape()[0];
        let obs = observations.as_slice().map_err(value_error)?;
        let policy = &self.policy;
        let actions = py
            .detach(|| policy.act_batch(obs, n))
            .map_err(|e| value_error(format!("{}: {e}", self.path.display())))?;
        array2(py, n, self.policy.bounds().dim(), actions)
    }

    /// The actor's parameters: `(name, shape, values)` per tensor.
    fn tensors<'py>(&self, py: Python<'py>) -> PyResult<Vec<PyNamedTensor<'py>>> {
        let tensors = self.policy.tensors().map_err(value_error)?;
        Ok(tensors
            .into_iter()
            .map(|t| (t.name, t.shape, PyArray1::from_vec(py, t.values)))
            .collect())
    }

    /// The encoded observation of a hierarchy level's policy for a simulator observation
    /// (`weights` for the low level only). Flat baselines encode a scan history: use a
    /// navigator for them.
    #[pyo3(signature = (scan, state, goal, weights = None))]
    fn encode<'py>(
        &self,
        py: Python<'py>,
        scan: PyReadonlyArray1<'py, f32>,
        state: [f32; 2],
        goal: [f32; 2],
        weights: Option<[f32; WEIGHT_COUNT]>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let hrl::config::StageKind::Level(level) = self.card.stage.kind() else {
            return Err(value_error(format!(
                "{} is a flat {} policy: it encodes a scan history, use a Navigator",
                self.path.display(),
                self.card.stage.name()
            )));
        };
        let encoder = self.card.encoder(level).map_err(value_error)?;
        let range_max = trained_range_max(&self.card, &self.path)?;
        let obs = observation(
            scan.as_slice().map_err(value_error)?.to_vec(),
            range_max,
            state,
            goal,
        );
        let weights = weights.map(SkillWeights::clamped);
        let mut out = Vec::with_capacity(encoder.len());
        encoder
            .encode_into(&obs, weights.as_ref(), &mut out)
            .map_err(value_error)?;
        Ok(PyArray1::from_vec(py, out))
    }
}

/// A deployable controller: observation (or a sensor's scan) in, `(v, w)` out.
#[pyclass(module = "ec_hrl_nav._native")]
pub struct NativeNavigator {
    /// The method's controller for the running run, as `nav-eval` builds it (behind a
    /// mutex only to make the class `Sync`: every use goes through `&mut self`).
    controller: Mutex<Box<dyn Controller<Observation>>>,
    /// A fresh controller of the same method, for `reset`.
    factory: Box<dyn ControllerFactory<Observation>>,
    beams: usize,
    range_max: f32,
    /// Scans its policies read (`ObservationConfig::scans_needed`, the most of its cards).
    scans: usize,
    /// Whether every action needs the odometry pose (more than one scan, or a scan memory).
    needs_odometry: bool,
    /// The run's earlier scans and odometry, for policies that read more than one scan.
    history: ScanHistory,
}

/// Seconds between two actions of a navigator: the control period the policies were
/// trained at (`EnvConfig::dt`).
const CONTROL_PERIOD_S: f32 = 0.2;

/// What a navigator's policies read, from their model cards: beams and trained range of
/// the first (the one that reads the scan's ranges), scans of all.
struct Reads {
    beams: usize,
    range_max: f32,
    scans: usize,
}

impl Reads {
    /// What the policies at `paths` read (the first gives the scan layout).
    fn of(paths: &[&Path]) -> PyResult<Self> {
        let (card, range_max) = card_and_range(paths[0])?;
        let mut scans = card.observation.scans_needed();
        for path in &paths[1..] {
            let other = ModelCard::load_beside(path).map_err(value_error)?;
            scans = scans.max(other.observation.scans_needed());
        }
        Ok(Self {
            beams: card.beams,
            range_max,
            scans,
        })
    }
}

impl NativeNavigator {
    /// A navigator of `factory`'s controllers over policies that read what `reads` says;
    /// `places_scans`: it puts its scans in the odometry frame (a scan memory, the tracker
    /// of the safety filter), which needs the odometry of each.
    fn new(
        factory: Box<dyn ControllerFactory<Observation>>,
        reads: Reads,
        places_scans: bool,
    ) -> Self {
        Self {
            controller: Mutex::new(fresh_controller(factory.as_ref())),
            factory,
            beams: reads.beams,
            range_max: reads.range_max,
            scans: reads.scans,
            needs_odometry: places_scans || reads.scans > 1,
            history: ScanHistory::new(reads.scans, CONTROL_PERIOD_S),
        }
    }

    /// The observation of `ranges`, `state` and `goal` with the run's earlier scans, which
    /// the scan joins, taken at `odometry` (needed by a policy that reads more than one
    /// scan, and by a scan memory).
    fn observe(
        &mut self,
        ranges: Vec<f32>,
        state: [f32; 2],
        goal: [f32; 2],
        odometry: Option<[f32; 3]>,
    ) -> PyResult<Observation> {
        let mut obs = observation(ranges, self.range_max, state, goal);
        if !self.needs_odometry {
            return Ok(obs);
        }
        let pose = odometry.ok_or_else(|| {
            value_error(format!(
                "odometry: this navigator reads {} scans{} and the robot's motion between \
                 them: pass odometry=(x, y, heading) with every scan",
                self.scans,
                if self.scans == 1 {
                    " into its memory or its tracker of what moves"
                } else {
                    ""
                }
            ))
        })?;
        if let Some(x) = pose.iter().find(|x| !x.is_finite()) {
            return Err(value_error(format!("odometry: {x} is not finite")));
        }
        obs.odometry = pose;
        if self.scans > 1 {
            if self.history.is_empty() {
                self.history.restart(&obs.scan.ranges, pose);
            }
            obs.history = self.history.past_scans();
            self.history.push(&obs.scan.ranges, pose);
        }
        Ok(obs)
    }

    fn act_on(&mut self, py: Python<'_>, obs: Observation) -> PyResult<[f32; 2]> {
        let controller = self.controller.get_mut().map_err(value_error)?;
        let pose = obs.odometry;
        let action = py
            .detach(|| controller.act(&obs, pose))
            .map_err(value_error)?;
        Ok([action.v, action.w])
    }

    /// A sensor's scan resampled to the policy's beams (no return: the trained range).
    fn resampled(
        &self,
        ranges: &[f32],
        angle_min: f32,
        angle_increment: f32,
        range_min: f32,
        range_max: f32,
    ) -> PyResult<Vec<f32>> {
        let sensor = SensorScan {
            ranges,
            angle_min,
            angle_increment,
            range_min,
            range_max,
        };
        let fill = Fill {
            no_return: self.range_max,
        };
        resample(&sensor, self.beams, fill).map_err(value_error)
    }
}

/// A new controller of `factory`, ready for a run (a deployed robot has no map route).
fn fresh_controller(
    factory: &dyn ControllerFactory<Observation>,
) -> Box<dyn Controller<Observation>> {
    let mut controller = factory.make();
    controller.reset(0, None);
    controller
}

/// The model card beside `path` and the range its policy was trained with.
fn card_and_range(path: &Path) -> PyResult<(ModelCard, f32)> {
    let card = ModelCard::load_beside(path).map_err(value_error)?;
    let range = trained_range_max(&card, path)?;
    Ok((card, range))
}

#[pymethods]
impl NativeNavigator {
    /// EC-HRL or HRL: the high-level policy `high` choosing the weights of the low level `low`.
    #[staticmethod]
    fn hierarchy(high: PathBuf, low: PathBuf) -> PyResult<Self> {
        let reads = Reads::of(&[&low, &high])?;
        let navigator = Navigator::load_hierarchy(&high, &low, &device()?).map_err(value_error)?;
        Ok(Self::new(
            Box::new(LearnedFactory::new(navigator)),
            reads,
            false,
        ))
    }

    /// The low level alone under fixed skill weights (each clipped to `[0, 0.2]`).
    #[staticmethod]
    fn low_level(low: PathBuf, weights: [f32; WEIGHT_COUNT]) -> PyResult<Self> {
        let reads = Reads::of(&[&low])?;
        let controller = LowLevelController::load(&low, &device()?).map_err(value_error)?;
        let navigator = Navigator::with_fixed_weights(controller, SkillWeights::clamped(weights));
        Ok(Self::new(
            Box::new(LearnedFactory::new(navigator)),
            reads,
            false,
        ))
    }

    /// A flat baseline (LONG or GRING).
    #[staticmethod]
    fn baseline(path: PathBuf) -> PyResult<Self> {
        let mut reads = Reads::of(&[&path])?;
        // LONG and GRING keep their own stack of scans.
        reads.scans = 1;
        let controller = BaselineController::load(&path, &device()?).map_err(value_error)?;
        Ok(Self::new(
            Box::new(LearnedFactory::new(controller)),
            reads,
            false,
        ))
    }

    /// A learned method of `nav-eval` by its name (`ec-hrl`, `hrl-memory`, ...) from the
    /// models folder `models`, set up as `nav-eval` sets it up by default; `weights` are
    /// the fixed skill weights of the `low-level*` methods; `shield`: its commands pass the
    /// safety filter against the walkers of the scan (`[shield]` of an evaluation config,
    /// default settings). Methods that follow the map's A* route need the map and are not
    /// available here.
    #[staticmethod]
    #[pyo3(signature = (name, models, weights, shield = false))]
    fn method(
        name: &str,
        models: PathBuf,
        weights: [f32; WEIGHT_COUNT],
        shield: bool,
    ) -> PyResult<Self> {
        let method = <Method as clap::ValueEnum>::from_str(name, false)
            .map_err(|_| value_error(format!("method: {name:?} is not a method of nav-eval")))?;
        let spec = method.driver.spec();
        let Some((file, _)) = spec.model else {
            return Err(value_error(format!(
                "method: {name} has no policy (a model-free method)"
            )));
        };
        if method.guide == Guide::Route {
            return Err(value_error(format!(
                "method: {name} follows the A* route on the map, which a navigator does not have \
                 (use its -memory or plain form)"
            )));
        }
        let policy = models.join(file);
        let low = models.join(LOW_LEVEL_FILE);
        let reads = match method.driver {
            Driver::Long | Driver::Gring => Reads {
                scans: 1,
                ..Reads::of(&[&policy])?
            },
            _ if spec.over_low_level => Reads::of(&[&low, &policy])?,
            _ => Reads::of(&[&policy])?,
        };
        let options = MethodOptions {
            low_level_weights: SkillWeights::clamped(weights),
            shield: shield.then(ShieldConfig::default),
            ..MethodOptions::default()
        };
        let factory = method.load(&models, &options).map_err(value_error)?;
        Ok(Self::new(
            factory,
            reads,
            method.guide == Guide::Memory || shield,
        ))
    }

    /// Beams of the scan the policies read.
    #[getter]
    fn beams(&self) -> usize {
        self.beams
    }

    /// The LiDAR range the policies were trained with: what "no return" reads as.
    #[getter]
    fn range_max(&self) -> f32 {
        self.range_max
    }

    /// The skill weights chosen at the last `act` (`None` for a flat baseline).
    #[getter]
    fn weights(&self) -> Option<[f32; WEIGHT_COUNT]> {
        self.controller.lock().ok()?.skill_weights()
    }

    /// Scans its policies read: above 1, `act` and `act_scan` need the odometry pose of
    /// every scan.
    #[getter]
    fn scans(&self) -> usize {
        self.scans
    }

    /// Forgets the run's state (hold counter, scan history, scan memory): call at the start
    /// of a run.
    fn reset(&mut self) {
        self.history = ScanHistory::new(self.scans, CONTROL_PERIOD_S);
        self.controller = Mutex::new(fresh_controller(self.factory.as_ref()));
    }

    /// Whether every action needs the odometry pose of its scan (policies that read more
    /// than one scan, or a scan memory).
    #[getter]
    fn needs_odometry(&self) -> bool {
        self.needs_odometry
    }

    /// `(v, w)` for a simulator-layout observation: `beams` ranges over the full turn from
    /// `-pi`, the applied `(v, w)`, the goal `(distance, angle)` in the robot frame, and
    /// (for policies that read earlier scans) the odometry pose `(x, y, heading)` of the
    /// scan; called every 0.2 s, the control period the policies were trained at.
    #[pyo3(signature = (scan, state, goal, odometry = None))]
    fn act(
        &mut self,
        py: Python<'_>,
        scan: PyReadonlyArray1<'_, f32>,
        state: [f32; 2],
        goal: [f32; 2],
        odometry: Option<[f32; 3]>,
    ) -> PyResult<[f32; 2]> {
        let ranges = scan.as_slice().map_err(value_error)?.to_vec();
        if ranges.len() != self.beams {
            return Err(value_error(format!(
                "scan: {} ranges, the policy reads {} (use act_scan for a sensor's own layout)",
                ranges.len(),
                self.beams
            )));
        }
        let obs = self.observe(ranges, state, goal, odometry)?;
        self.act_on(py, obs)
    }

    /// `(v, w)` for a real sensor's scan (any beams and field of view, resampled to the
    /// policy's layout), the odometry's speed and turn rate, the goal `(x, y)` in the
    /// robot frame (m, x forward, y left) and, for policies that read earlier scans, the
    /// odometry pose `(x, y, heading)` of the scan.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (ranges, angle_min, angle_increment, range_min, range_max, speed, turn_rate, goal, odometry = None))]
    fn act_scan(
        &mut self,
        py: Python<'_>,
        ranges: PyReadonlyArray1<'_, f32>,
        angle_min: f32,
        angle_increment: f32,
        range_min: f32,
        range_max: f32,
        speed: f32,
        turn_rate: f32,
        goal: [f32; 2],
        odometry: Option<[f32; 3]>,
    ) -> PyResult<[f32; 2]> {
        for (name, x) in [
            ("speed", speed),
            ("turn_rate", turn_rate),
            ("goal x", goal[0]),
            ("goal y", goal[1]),
        ] {
            if !x.is_finite() {
                return Err(value_error(format!("{name}: {x} is not finite")));
            }
        }
        let resampled = self.resampled(
            ranges.as_slice().map_err(value_error)?,
            angle_min,
            angle_increment,
            range_min,
            range_max,
        )?;
        let goal = [goal[0].hypot(goal[1]), goal[1].atan2(goal[0])];
        let obs = self.observe(resampled, [speed, turn_rate], goal, odometry)?;
        self.act_on(py, obs)
    }

    /// The scan `act_scan` would feed the policy, for inspection and tests.
    fn resample_scan<'py>(
        &self,
        py: Python<'py>,
        ranges: PyReadonlyArray1<'py, f32>,
        angle_min: f32,
        angle_increment: f32,
        range_min: f32,
        range_max: f32,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let out = self.resampled(
            ranges.as_slice().map_err(value_error)?,
            angle_min,
            angle_increment,
            range_min,
            range_max,
        )?;
        Ok(PyArray1::from_vec(py, out))
    }
}
