//! The nav-sim scenarios as [`TestScenario`]s, and nav-sim observations as DWA input.

use crate::dwa::{DwaInput, ScanView};
use crate::dwa_controller::ScanObservation;
use crate::protocol::Protocol;
use crate::runner::{Action, EvalEnv, PedestrianTruth, StepReport};
use crate::scenario::{ScenarioLayout, TestScenario};
use nav_plan::route::PlannedRoute;
use nav_sim::config::{CrashProtocol, EnvConfig};
use nav_sim::env::{EnvError, EnvSource, NavEnv, Observation};
use nav_sim::lidar::LaserScan;
use nav_sim::scenario::{Scenario, ScenarioError};
use nav_sim::walls::{WallBox, merge_wall_boxes};
use std::path::Path;
use std::sync::Arc;

impl ScanObservation for Observation {
    fn dwa_input(&self) -> DwaInput<'_> {
        DwaInput {
            scan: ScanView {
                ranges: &self.scan.ranges,
                angle_min: self.scan.angle_min,
                angle_increment: self.scan.angle_increment,
                range_max: self.scan.range_max,
            },
            goal_distance: self.goal[0],
            goal_angle: self.goal[1],
            v: self.velocity[0],
            w: self.velocity[1],
        }
    }
}

/// The crash rule of nav-sim that implements `protocol`.
pub fn crash_protocol(protocol: Protocol) -> CrashProtocol {
    match protocol {
        Protocol::Paper => CrashProtocol::RestorePose,
        Protocol::Strict => CrashProtocol::EndEpisode,
    }
}

/// A simulator of `source` under `config`, crashes handled as `protocol` says.
pub fn protocol_env(
    config: &EnvConfig,
    protocol: Protocol,
    source: EnvSource,
) -> Result<ScenarioEnv, EnvError> {
    let config = EnvConfig {
        crash: crash_protocol(protocol),
        ..config.clone()
    };
    Ok(ScenarioEnv::new(NavEnv::new(config, source)?))
}

/// A loaded nav-sim scenario with the environment settings its runs use.
#[derive(Debug, Clone)]
pub struct NavScenario {
    scenario: Arc<Scenario>,
    config: EnvConfig,
    walls: Vec<WallBox>,
}

impl NavScenario {
    /// Loads the scenario file `file` (and its map) under `config`; the crash rule of `config`
    /// is replaced per evaluation by the protocol's.
    pub fn load(file: &Path, config: EnvConfig) -> Result<Self, ScenarioError> {
        let scenario = Scenario::load(file, &config)?;
        let walls = merge_wall_boxes(&scenario.world.grid);
        Ok(Self {
            scenario: Arc::new(scenario),
            config,
            walls,
        })
    }

    /// The scenario as loaded.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
}

impl TestScenario for NavScenario {
    type Env = ScenarioEnv;
    type Error = EnvError;

    fn make_env(&self, protocol: Protocol) -> Result<ScenarioEnv, EnvError> {
        protocol_env(
            &self.config,
            protocol,
            EnvSource::Scenario(self.scenario.clone()),
        )
    }

    fn layout(&self) -> ScenarioLayout<'_> {
        let grid = &self.scenario.world.grid;
        let (origin, extent) = (grid.origin(), grid.extent());
        ScenarioLayout {
            walls: &self.walls,
            extent: [origin, [origin[0] + extent[0], origin[1] + extent[1]]],
            start: self.scenario.start,
            goal: self.scenario.goal,
            goal_radius: self.scenario.goal_radius,
        }
    }
}

/// A nav-sim environment seen through [`EvalEnv`].
#[derive(Debug, Clone)]
pub struct ScenarioEnv {
    env: NavEnv,
    observation: Observation,
}

impl ScenarioEnv {
    /// Wraps `env` (a scenario or the randomised training maps); call `reset` before use.
    pub fn new(env: NavEnv) -> Self {
        let lidar = &env.config().lidar;
        let observation = Observation {
            scan: LaserScan::empty(lidar.beams, lidar.range_max),
            velocity: [0.0; 2],
            goal: [0.0; 2],
            odometry: [0.0; 3],
            history: Vec::new(),
        };
        Self { env, observation }
    }

    /// An environment over the randomised training maps under `config`: run `k` of an
    /// evaluation is the training map drawn from its episode seed.
    pub fn training_maps(config: EnvConfig) -> Result<Self, EnvError> {
        Ok(Self::new(NavEnv::new(config, EnvSource::TrainingMaps)?))
    }

    /// The gap between the footprint and the nearest return of the current scan, in metres:
    /// the smallest range minus the footprint's extent along that beam.
    pub fn clearance_m(&self) -> f32 {
        self.observation
            .scan
            .ranges
            .iter()
            .zip(self.env.crash_thresholds())
            .map(|(r, t)| r - t)
            .fold(f32::INFINITY, f32::min)
    }

    /// The gap in metres between the robot's footprint and the nearest pedestrian's disc
    /// (0 where they overlap); `None` without pedestrians or before the first reset.
    pub fn pedestrian_gap_m(&self) -> Option<f32> {
        let [x, y, heading] = self.env.robot_pose()?;
        let (sin, cos) = heading.sin_cos();
        let footprint = &self.env.config().footprint;
        self.env
            .pedestrians()
            .iter()
            .map(|p| {
                // The pedestrian's centre in the robot frame.
                let (dx, dy) = (p.position[0] - x, p.position[1] - y);
                let local = [cos * dx + sin * dy, -sin * dx + cos * dy];
                (footprint.distance(local) - p.radius).max(0.0)
            })
            .reduce(f32::min)
    }

    /// The wrapped environment (pedestrians, noise level, ...).
    pub fn env(&self) -> &NavEnv {
        &self.env
    }
}

impl EvalEnv for ScenarioEnv {
    type Observation = Observation;
    type Error = EnvError;

    fn reset(&mut self, seed: u64) -> Result<(), EnvError> {
        self.observation = self.env.reset(seed)?;
        Ok(())
    }

    fn observation(&self) -> &Observation {
        &self.observation
    }

    fn step(&mut self, action: Action) -> Result<StepReport, EnvError> {
        let step = self.env.step([action.v, action.w])?;
        self.observation = step.observation;
        let pedestrian_crash = step.info.crashed && step.info.pedestrian_crash;
        Ok(StepReport {
            crashed: step.info.crashed,
            reached_goal: step.info.reached_goal,
            done: step.terminated || step.truncated,
            clearance_m: self.clearance_m(),
            pedestrian_crash,
            robot_drove_in: pedestrian_crash && step.info.robot_drove_into_pedestrian,
            pedestrian_gap_m: if pedestrian_crash {
                Some(0.0)
            } else {
                self.pedestrian_gap_m()
            },
            velocity: self.observation.velocity,
        })
    }

    fn robot_pose(&self) -> [f32; 3] {
        self.env.robot_pose().unwrap_or([0.0; 3])
    }

    fn strict_fork(&self) -> Self {
        let mut fork = self.clone();
        fork.env
            .set_crash_protocol(crash_protocol(Protocol::Strict));
        fork
    }

    /// The pedestrians' planner's path (A* on the coarse grid with walls inflated by its
    /// margin), from the robot's start to the goal.
    fn route(&self) -> Option<PlannedRoute> {
        let [x, y, _] = self.env.robot_pose()?;
        let world = self.env.shared_world()?;
        Some(PlannedRoute {
            start: [x, y],
            waypoints: world.planner.path([x, y], self.env.goal()?)?,
            map: world,
        })
    }

    fn dt(&self) -> f32 {
        self.env.config().dt
    }

    fn pedestrian_truth(&self, steps_ahead: usize) -> Option<PedestrianTruth> {
        let pedestrians = self.env.pedestrians();
        Some(PedestrianTruth {
            now: pedestrians.iter().map(|p| (p.disc(), p.velocity)).collect(),
            ahead: self.env.pedestrian_forecast(steps_ahead),
        })
    }
}

#[cfg(test)]
mod tests;
