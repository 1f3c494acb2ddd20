//! Test scenarios: a fixed map, the robot's start and goal, and pedestrian routes, read from
//! TOML (`configs/scenarios/*.toml`) and checked against the map on load.
//!
//! The map path in a scenario file is relative to the scenario file's folder. The map's
//! resolution is the YAML resolution times `resolution_factor`, and its origin is moved to
//! (0, 0), as the reference does; all points are in that frame.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::collision::MovingBodies;
use crate::config::EnvConfig;
use crate::crowd_behaviour::CrowdBehaviour;
use crate::ros_map::{MapFrame, load_ros_map};
use crate::world::StaticWorld;

/// The robot's part of a scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSpec {
    start: [f32; 2],
    heading: f32,
    goal: [f32; 2],
}

/// One pedestrian route of a scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteSpec {
    start: [f32; 2],
    goal: [f32; 2],
}

fn default_goal_radius() -> f32 {
    1.0
}

fn default_max_steps() -> usize {
    1000
}

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    map: PathBuf,
    resolution_factor: f32,
    #[serde(default = "default_goal_radius")]
    goal_radius: f32,
    #[serde(default = "default_max_steps")]
    max_steps: usize,
    robot: RobotSpec,
    #[serde(default)]
    pedestrians: Vec<RouteSpec>,
    #[serde(default)]
    crowd: CrowdBehaviour,
}

/// A loaded, validated scenario with its map ready for episodes.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Short name (`corridor`).
    pub name: String,
    /// The scenario file it came from.
    pub file: PathBuf,
    /// The ROS map's YAML file.
    pub map: PathBuf,
    /// Factor applied to the map's YAML resolution.
    pub resolution_factor: f32,
    /// Robot start (m).
    pub start: [f32; 2],
    /// Robot start heading (rad).
    pub start_heading: f32,
    /// Robot goal (m).
    pub goal: [f32; 2],
    /// Goal reached within this distance (m).
    pub goal_radius: f32,
    /// Step limit.
    pub max_steps: usize,
    /// Pedestrian routes, start to goal (as many as the crowd's density asks for).
    pub routes: Vec<([f32; 2], [f32; 2])>,
    /// How the crowd behaves (the file's `[crowd]` table).
    pub crowd: CrowdBehaviour,
    /// The map and its precomputed structures.
    pub world: Arc<StaticWorld>,
}

/// Why a scenario could not be loaded; names the scenario file and the field.
#[derive(Debug, thiserror::Error)]
#[error("{}: field `{field}`: {problem}", file.display())]
pub struct ScenarioError {
    /// The scenario file.
    pub file: PathBuf,
    /// The field (`robot.start`, `pedestrians[2].goal`, `map`, ...).
    pub field: String,
    /// What is wrong.
    pub problem: String,
}

impl Scenario {
    /// Reads, loads the map of and validates the scenario in `file`: every point must be free
    /// on the pedestrians' inflated planner grid, the robot must fit at its start, and every
    /// route (the robot's too) must be connected.
    pub fn load(file: &Path, config: &EnvConfig) -> Result<Self, ScenarioError> {
        let err = |field: &str, problem: String| ScenarioError {
            file: file.to_path_buf(),
            field: field.to_string(),
            problem,
        };
        let text = std::fs::read_to_string(file).map_err(|e| err("(file)", e.to_string()))?;
        let spec: ScenarioFile =
            toml::from_str(&text).map_err(|e| err("(toml)", e.message().to_string()))?;
        if !(spec.resolution_factor.is_finite() && spec.resolution_factor > 0.0) {
            return Err(err(
                "resolution_factor",
                format!("{} must be a positive number", spec.resolution_factor),
            ));
        }
        if !(spec.goal_radius.is_finite() && spec.goal_radius > 0.0) {
            return Err(err(
                "goal_radius",
                format!("{} must be a positive number", spec.goal_radius),
            ));
        }
        if spec.max_steps == 0 {
            return Err(err("max_steps", "must be at least 1".into()));
        }
        let map = file.parent().unwrap_or(Path::new("")).join(&spec.map);
        let frame = MapFrame {
            resolution_factor: spec.resolution_factor,
            origin_at_zero: true,
            unknown_is_occupied: true,
        };
        let grid = load_ros_map(&map, &frame).map_err(|e| err("map", e.to_string()))?;
        let world = StaticWorld::new(grid, &config.planner);
        let routes: Vec<_> = spec.pedestrians.iter().map(|r| (r.start, r.goal)).collect();
        let scenario = Self {
            name: spec.name,
            file: file.to_path_buf(),
            map,
            resolution_factor: spec.resolution_factor,
            start: spec.robot.start,
            start_heading: spec.robot.heading,
            goal: spec.robot.goal,
            goal_radius: spec.goal_radius,
            max_steps: spec.max_steps,
            routes,
            crowd: spec.crowd,
            world: Arc::new(world),
        };
        scenario.validate(config)?;
        let routes = spec
            .crowd
            .expand_routes(&scenario.routes, &scenario.world.planner)
            .map_err(|(field, problem)| err(field, problem))?;
        Ok(Self { routes, ..scenario })
    }

    fn validate(&self, config: &EnvConfig) -> Result<(), ScenarioError> {
        let err = |field: String, problem: String| ScenarioError {
            file: self.file.clone(),
            field,
            problem,
        };
        let planner = &self.world.planner;
        let free = |field: String, p: [f32; 2]| {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(err(field, format!("({}, {}) is not finite", p[0], p[1])));
            }
            if planner.is_free(p) {
                Ok(())
            } else {
                Err(err(
                    field,
                    format!(
                        "({}, {}) is not in free space (walls inflated by {} m)",
                        p[0], p[1], config.planner.inflation
                    ),
                ))
            }
        };
        let connected = |field: String, a: [f32; 2], b: [f32; 2]| {
            if planner.connected(a, b) {
                Ok(())
            } else {
                Err(err(
                    field,
                    format!(
                        "no free path from ({}, {}) to ({}, {})",
                        a[0], a[1], b[0], b[1]
                    ),
                ))
            }
        };
        if !self.start_heading.is_finite() {
            return Err(err("robot.heading".into(), "is not finite".into()));
        }
        free("robot.start".into(), self.start)?;
        free("robot.goal".into(), self.goal)?;
        let mut bodies = MovingBodies::new(&config.footprint, &[]);
        bodies.set_robot([self.start[0], self.start[1], self.start_heading]);
        if bodies.robot_hits_walls(&self.world.walls) {
            return Err(err(
                "robot.start".into(),
                format!(
                    "({}, {}) heading {}: the footprint overlaps a wall",
                    self.start[0], self.start[1], self.start_heading
                ),
            ));
        }
        connected("robot.goal".into(), self.start, self.goal)?;
        for (i, &(a, b)) in self.routes.iter().enumerate() {
            free(format!("pedestrians[{i}].start"), a)?;
            free(format!("pedestrians[{i}].goal"), b)?;
            connected(format!("pedestrians[{i}].goal"), a, b)?;
        }
        Ok(())
    }
}
