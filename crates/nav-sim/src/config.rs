//! The environment's settings, one typed struct read from TOML.

use serde::{Deserialize, Serialize};

use crate::crowd::{CrowdConfig, RouteEnd};
use crate::footprint::Footprint;
use crate::layouts::TrainingBuildings;
use crate::lidar::LidarConfig;
use crate::mapgen::TrainingMapConfig;
use nav_plan::planner::PlannerConfig;

/// What a crash does to the episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrashProtocol {
    /// The episode ends at the first crash (`terminated`).
    EndEpisode,
    /// The robot is put back at its pose before the step and the episode goes on (the
    /// reference code, and by its tables the paper).
    #[default]
    RestorePose,
}

/// Speed limits of the unicycle robot; actions are clipped to them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotLimits {
    /// Largest forward speed in m/s.
    pub v_max: f32,
    /// Smallest forward speed in m/s: 0 (the default and the paper's action space: no
    /// reversing) or a negative limit of at least `-v_max` for a robot that may back up
    /// (a deviation from the paper).
    #[serde(default)]
    pub v_min: f32,
    /// Largest turn rate magnitude in rad/s.
    pub w_max: f32,
}

impl Default for RobotLimits {
    fn default() -> Self {
        Self {
            v_max: 0.5,
            v_min: 0.0,
            w_max: 0.64,
        }
    }
}

impl RobotLimits {
    /// Checks that `v_min` lies in `[-v_max, 0]`; the message says why not.
    pub fn check_v_min(&self) -> Result<(), String> {
        if self.v_min.is_finite() && self.v_min <= 0.0 && self.v_min >= -self.v_max {
            Ok(())
        } else {
            Err(format!(
                "{} must lie in [-v_max, 0] = [{}, 0]",
                self.v_min, -self.v_max
            ))
        }
    }
}

/// Most scans an observation carries ([`EnvConfig::scan_history`]).
pub const MAX_SCAN_HISTORY: usize = 8;

/// Settings of the reward terms (Eq. 4 of the paper, with the reference's scale).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Every term is multiplied by this (reference: 15).
    pub scale: f32,
    /// The safety zone is the footprint grown by this many metres (reference z = 0.5).
    pub safety_margin: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            scale: 15.0,
            safety_margin: 0.5,
        }
    }
}

/// Everything an environment needs besides its map source. `Default` gives the reference
/// setup.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Control period in seconds.
    pub dt: f32,
    /// Speed limits.
    pub robot: RobotLimits,
    /// The robot's outline.
    pub footprint: Footprint,
    /// The LiDAR and its noise.
    pub lidar: LidarConfig,
    /// Scans in an observation: the current one and `scan_history - 1` earlier ones with
    /// the odometry they were taken at ([`crate::env::Observation::history`]; default 2, so
    /// that the motion between two scans can be measured; at most [`MAX_SCAN_HISTORY`]).
    pub scan_history: usize,
    /// What a crash does.
    pub crash: CrashProtocol,
    /// Goal radius on training maps, in metres (scenarios carry their own, 1.0 m).
    pub goal_radius: f32,
    /// Step limit on training maps (scenarios carry their own).
    pub max_steps: usize,
    /// Reward scale and safety zone.
    pub reward: RewardConfig,
    /// The pedestrians' path planner.
    pub planner: PlannerConfig,
    /// The pedestrian model.
    pub crowd: CrowdConfig,
    /// What scenario pedestrians do at the end of their route.
    pub route_end: RouteEnd,
    /// Wandering pedestrians start at least this far (m) from the robot's start and goal.
    pub pedestrian_keep_clear: f32,
    /// The randomised training maps.
    pub training_maps: TrainingMapConfig,
    /// Buildings of the layout families among the training maps (off by default).
    pub training_buildings: TrainingBuildings,
    /// When set, the goal input of the observation is a point ahead on the A* route from the
    /// start instead of the goal, and the progress reward counts the route still to go (a
    /// deviation from the paper: local controllers for a global planner; off by default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route_goal: Option<RouteGoal>,
}

/// The goal input of a local controller under a global planner ([`nav_plan::route`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteGoal {
    /// How far ahead on the route the steered-for point lies at most, in metres.
    pub lookahead_m: f32,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            dt: 0.2,
            robot: RobotLimits::default(),
            footprint: Footprint::default(),
            lidar: LidarConfig::default(),
            scan_history: 2,
            crash: CrashProtocol::default(),
            goal_radius: 0.5,
            max_steps: 1000,
            reward: RewardConfig::default(),
            planner: PlannerConfig::default(),
            crowd: CrowdConfig::default(),
            route_end: RouteEnd::default(),
            pedestrian_keep_clear: 1.5,
            training_maps: TrainingMapConfig::default(),
            training_buildings: TrainingBuildings::default(),
            route_goal: None,
        }
    }
}

/// A setting that cannot be used; names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("env config field `{field}`: {problem}")]
pub struct ConfigError {
    /// The field, dotted (`robot.v_max`).
    pub field: String,
    /// What is wrong with it.
    pub problem: String,
}

impl EnvConfig {
    /// Checks every field the simulator uses; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &str, problem: String| ConfigError {
            field: field.into(),
            problem,
        };
        let positive = |field: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("{v} must be a positive finite number")))
            }
        };
        positive("dt", self.dt)?;
        positive("robot.v_max", self.robot.v_max)?;
        positive("robot.w_max", self.robot.w_max)?;
        self.robot
            .check_v_min()
            .map_err(|p| bad("robot.v_min", p))?;
        if !(1..=MAX_SCAN_HISTORY).contains(&self.scan_history) {
            return Err(bad(
                "scan_history",
                format!("{} must be from 1 to {MAX_SCAN_HISTORY}", self.scan_history),
            ));
        }
        positive("lidar.range_max", self.lidar.range_max)?;
        positive("goal_radius", self.goal_radius)?;
        positive("reward.scale", self.reward.scale)?;
        positive("reward.safety_margin", self.reward.safety_margin)?;
        if let Some(route_goal) = &self.route_goal {
            positive("route_goal.lookahead_m", route_goal.lookahead_m)?;
        }
        if !(self.lidar.noise_sigma_max.is_finite() && self.lidar.noise_sigma_max >= 0.0) {
            return Err(bad(
                "lidar.noise_sigma_max",
                format!("{} must be finite and >= 0", self.lidar.noise_sigma_max),
            ));
        }
        if !(self.pedestrian_keep_clear.is_finite() && self.pedestrian_keep_clear >= 0.0) {
            return Err(bad(
                "pedestrian_keep_clear",
                format!("{} must be finite and >= 0", self.pedestrian_keep_clear),
            ));
        }
        if self.lidar.beams == 0 {
            return Err(bad("lidar.beams", "must be at least 1".into()));
        }
        if self.max_steps == 0 {
            return Err(bad("max_steps", "must be at least 1".into()));
        }
        self.footprint.validate().map_err(|p| bad("footprint", p))?;
        self.planner
            .validate()
            .map_err(|e| bad("planner", e.to_string()))?;
        self.crowd
            .validate()
            .map_err(|e| bad("crowd", e.to_string()))?;
        self.training_maps
            .validate()
            .map_err(|e| bad("training_maps", e.to_string()))?;
        self.training_buildings
            .validate()
            .map_err(|e| bad("training_buildings", e))?;
        Ok(())
    }
}
