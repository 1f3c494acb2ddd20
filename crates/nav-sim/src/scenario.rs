//! Test scenarios: a fixed map, the robot's start and goal, and pedestrian routes, read from
//! TOML (`configs/scenarios/*.toml`) and checked against the map on load.
//!
//! The map path in a scenario file is relative to the scenario file's folder. The map's
//! resolution is the YAML resolution times `resolution_factor`, and its origin is moved to
//! (0, 0), as the reference does; all points are in that frame.
//!
//! Nothing in a file is dropped or capped silently: a point has exactly two numbers,
//! `max_steps` at most [`MAX_SCENARIO_STEPS`], at most [`MAX_SCENARIO_PEDESTRIANS`] routes,
//! and a TOML error names the line, the column and, where it can, the field.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::collision::MovingBodies;
use crate::config::EnvConfig;
use crate::crowd_behaviour::CrowdBehaviour;
pub use crate::crowd_behaviour::MAX_SCENARIO_PEDESTRIANS;
use crate::replay::{Recording, ReplayError, ReplayTable};
use crate::ros_map::{MapError, MapFrame, load_ros_map, read_text_bounded};
use crate::world::StaticWorld;
use nav_plan::planner::PlannerError;

/// The smallest and largest factors a scenario may apply to its map's resolution.
pub const MIN_RESOLUTION_FACTOR: f32 = 0.01;
/// See [`MIN_RESOLUTION_FACTOR`].
pub const MAX_RESOLUTION_FACTOR: f32 = 100.0;

/// The largest goal radius a scenario may set (m).
pub const MAX_GOAL_RADIUS_M: f32 = 5.0;

/// The largest start heading a scenario may give (rad): two turns either way.
pub const MAX_HEADING_RAD: f32 = 4.0 * std::f32::consts::PI;

/// Longest episode a scenario may ask for: the step limit of an evaluation run.
pub const MAX_SCENARIO_STEPS: usize = 100_000;

/// A step limit: a whole number in [1, [`MAX_SCENARIO_STEPS`]], so that neither a float nor
/// a number beyond the limit passes (the evaluation would otherwise cut it off silently).
fn step_limit<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    struct StepsVisitor;
    impl serde::de::Visitor<'_> for StepsVisitor {
        type Value = usize;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "a whole number of steps in [1, {MAX_SCENARIO_STEPS}]")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<usize, E> {
            usize::try_from(v)
                .ok()
                .filter(|n| (1..=MAX_SCENARIO_STEPS).contains(n))
                .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<usize, E> {
            match u64::try_from(v) {
                Ok(v) => self.visit_u64(v),
                Err(_) => Err(E::invalid_value(serde::de::Unexpected::Signed(v), &self)),
            }
        }
    }
    d.deserialize_u64(StepsVisitor)
}

/// The robot's part of a scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSpec {
    #[serde(deserialize_with = "crate::arrays::exact")]
    start: [f32; 2],
    heading: f32,
    #[serde(deserialize_with = "crate::arrays::exact")]
    goal: [f32; 2],
}

/// One pedestrian route of a scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RouteSpec {
    #[serde(deserialize_with = "crate::arrays::exact")]
    start: [f32; 2],
    #[serde(deserialize_with = "crate::arrays::exact")]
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
    #[serde(default = "default_max_steps", deserialize_with = "step_limit")]
    max_steps: usize,
    robot: RobotSpec,
    #[serde(default)]
    pedestrians: Vec<RouteSpec>,
    #[serde(default)]
    crowd: CrowdBehaviour,
    #[serde(default)]
    replay: Option<ReplayTable>,
}

/// A recorded crowd of a scenario: its `[replay]` table and the checked recording.
#[derive(Debug, Clone)]
pub struct ReplayScene {
    /// The table as written.
    pub table: ReplayTable,
    /// The recording it names, in the scenario's frame.
    pub recording: Arc<Recording>,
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
    /// A recorded crowd in place of the routes (the file's `[replay]` table,
    /// [`crate::replay`]).
    pub replay: Option<ReplayScene>,
    /// The map and its precomputed structures.
    pub world: Arc<StaticWorld>,
}

/// A TOML error as a [`ScenarioError`]: the field is the key on the error's line (dotted
/// below its table, `pedestrians[2].goal`) when there is one, and the problem names the line
/// and column.
fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> ScenarioError {
    let span = e.span().unwrap_or(0..0);
    let at = text.floor_char_boundary(span.start.min(text.len()));
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    // A span over several lines is a table (a missing field): no one key to name.
    let one_line = !text[at..text.floor_char_boundary(span.end.min(text.len()))].contains('\n');
    let field = one_line.then(|| toml_field_at(text, line)).flatten();
    ScenarioError {
        file: file.to_path_buf(),
        field: field.unwrap_or_else(|| "(toml)".into()),
        problem: format!("line {line}, column {column}: {}", e.message().trim_end()),
    }
}

/// The dotted name of the key set on line `line` (1-based), with the table it is in and the
/// index of an array-of-tables entry; `None` when that line sets no plain key.
fn toml_field_at(text: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    let mut entries: std::collections::HashMap<&str, usize> = Default::default();
    for raw in text.lines().take(line - 1) {
        let l = raw.trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            let name = name.trim();
            let count = entries.entry(name).or_insert(0);
            table = format!("{name}[{count}].");
            *count += 1;
        } else if let Some(name) = l.strip_prefix('[').and_then(|l| l.split(']').next()) {
            table = format!("{}.", name.trim());
        }
    }
    let key = text.lines().nth(line - 1)?.split_once('=')?.0.trim();
    let plain = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    plain.then(|| format!("{table}{key}"))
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
        let text = read_text_bounded(file).map_err(|e| err("(file)", e.to_string()))?;
        let spec: ScenarioFile = toml::from_str(&text).map_err(|e| toml_error(file, &text, &e))?;
        if spec.name.trim().is_empty() {
            return Err(err("name", "is empty".into()));
        }
        if !(spec.resolution_factor.is_finite()
            && (MIN_RESOLUTION_FACTOR..=MAX_RESOLUTION_FACTOR).contains(&spec.resolution_factor))
        {
            return Err(err(
                "resolution_factor",
                format!(
                    "{} must lie in [{MIN_RESOLUTION_FACTOR}, {MAX_RESOLUTION_FACTOR}]",
                    spec.resolution_factor
                ),
            ));
        }
        if !(spec.goal_radius.is_finite()
            && spec.goal_radius > 0.0
            && spec.goal_radius <= MAX_GOAL_RADIUS_M)
        {
            return Err(err(
                "goal_radius",
                format!(
                    "{} must be above 0 and at most {MAX_GOAL_RADIUS_M} m",
                    spec.goal_radius
                ),
            ));
        }
        if spec.pedestrians.len() > MAX_SCENARIO_PEDESTRIANS {
            return Err(err(
                "pedestrians",
                format!(
                    "{} routes, more than the limit of {MAX_SCENARIO_PEDESTRIANS}",
                    spec.pedestrians.len()
                ),
            ));
        }
        let replay = match &spec.replay {
            None => None,
            Some(_) if !spec.pedestrians.is_empty() => {
                return Err(err(
                    "replay",
                    "a scenario has either [[pedestrians]] routes or a [replay] crowd, not both"
                        .into(),
                ));
            }
            Some(table) => {
                let recording = table.load(file).map_err(|e| match e {
                    ReplayError::Field { field, problem, .. } => err(field, problem),
                    e => err("replay.file", e.to_string()),
                })?;
                let most = recording.most_present();
                if most > MAX_SCENARIO_PEDESTRIANS {
                    return Err(err(
                        "replay.file",
                        format!(
                            "{}: {most} walkers at one time, more than the limit of \
                             {MAX_SCENARIO_PEDESTRIANS}",
                            table.trajectory_path(file).display()
                        ),
                    ));
                }
                Some(ReplayScene {
                    table: table.clone(),
                    recording: Arc::new(recording),
                })
            }
        };
        let map = file.parent().unwrap_or(Path::new("")).join(&spec.map);
        let frame = MapFrame {
            resolution_factor: spec.resolution_factor,
            origin_at_zero: true,
            unknown_is_occupied: true,
        };
        // A scaled resolution that gives no grid, or one too large for the planner, is the
        // factor's doing as much as the map's: both are named.
        let grid = load_ros_map(&map, &frame).map_err(|e| match e {
            MapError::Grid { .. } => err(
                "resolution_factor",
                format!("{}: {e}", spec.resolution_factor),
            ),
            e => err("map", e.to_string()),
        })?;
        let scaled = grid.resolution();
        let world = StaticWorld::try_new(grid, &config.planner).map_err(|e| match e {
            PlannerError::TooManyCells { .. } => err(
                "resolution_factor",
                format!(
                    "{} times the `resolution` of {} gives {scaled} m a pixel: {e}",
                    spec.resolution_factor,
                    map.display()
                ),
            ),
            e => err("(env config) planner", e.to_string()),
        })?;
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
            replay,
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
        if !(self.start_heading.is_finite() && self.start_heading.abs() <= MAX_HEADING_RAD) {
            return Err(err(
                "robot.heading".into(),
                format!(
                    "{} must be a finite angle within +-{MAX_HEADING_RAD} rad",
                    self.start_heading
                ),
            ));
        }
        let gap = (self.goal[0] - self.start[0]).hypot(self.goal[1] - self.start[1]);
        if gap <= self.goal_radius {
            return Err(err(
                "robot.goal".into(),
                format!(
                    "({}, {}) is within the goal radius {} m of the start: the run would end at once",
                    self.goal[0], self.goal[1], self.goal_radius
                ),
            ));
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
