//! Benchmark suites: files of layout-family entries (`configs/suites/*.toml`), the layouts
//! they draw, the runs of a method over all of them, and per-family statistics with SPL.
//!
//! A suite file:
//!
//! ```toml
//! name = "test"
//! set = "test"                 # validation or test: held-out seeds (nav_sim::layouts::LayoutSet)
//! goal_radius = 1.0            # optional, metres
//! steps_per_route_metre = 25.0 # optional: step limit = this x the shortest route's length,
//! min_steps = 300              # optional: but at least this
//!
//! [[entry]]
//! family = "office"
//! seeds = [0, 1, 2]
//! distance_m = [10.0, 25.0]    # straight start-goal distance
//! detour = [1.0, 2.0]          # shortest route over straight distance
//!
//! [crowd]                       # optional: a crowd unlike the training's
//! robot_blind_share = 1.0       # share of pedestrians that ignore the robot
//! crossing_share = 0.5          # share whose first walk crosses the robot's line
//! pedestrian_factor = 2.5       # each layout's pedestrian count times this
//! ```
//!
//! Run `k` on layout `j` starts from the episode seed
//! [`episode_seed`]`(`[`episode_seed`]`(seed, j), k)`, the same for every method.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nav_sim::config::EnvConfig;
use nav_sim::env::{EnvError, EnvSource, Observation};
use nav_sim::layouts::{Difficulty, Layout, LayoutFamily, LayoutSeed, LayoutSet, LayoutWorld};
use nav_sim::scenario::{MAX_GOAL_RADIUS_M, MAX_SCENARIO_PEDESTRIANS, MAX_SCENARIO_STEPS};
use nav_sim::walls::{WallBox, merge_wall_boxes};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::navsim::{ScenarioEnv, protocol_env};
use crate::protocol::Protocol;
use crate::runner::{
    ControllerFactory, EvalConfig, EvalError, RunRecord, episode_seed, run_observed,
};
use crate::scenario::{ScenarioLayout, TestScenario};
use crate::stats::{StatsError, Summary, spl, summarize};

/// Most layouts one suite may hold.
pub const MAX_LAYOUTS: usize = 10_000;
/// The name of the row over every family.
pub const ALL_FAMILIES: &str = "all";

fn default_goal_radius() -> f32 {
    1.0
}

fn default_steps_per_route_metre() -> f32 {
    25.0
}

fn default_min_steps() -> usize {
    300
}

/// The largest step budget per metre of route a suite may set.
pub const MAX_STEPS_PER_ROUTE_METRE: f32 = 1000.0;

/// The most layouts a suite may hold (each is drawn and kept in memory).
pub const MAX_SUITE_LAYOUTS: usize = 1000;

/// A suite file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    name: String,
    set: LayoutSet,
    #[serde(default = "default_goal_radius")]
    goal_radius: f32,
    #[serde(default = "default_steps_per_route_metre")]
    steps_per_route_metre: f32,
    #[serde(default = "default_min_steps")]
    min_steps: usize,
    #[serde(default)]
    entry: Vec<EntryFile>,
    #[serde(default)]
    crowd: Option<SuiteCrowd>,
}

/// The most a suite may multiply its layouts' pedestrian counts by.
pub const MAX_PEDESTRIAN_FACTOR: f32 = 5.0;

/// The `[crowd]` table of a suite file: how its crowds differ from the training's.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteCrowd {
    robot_blind_share: Option<f32>,
    crossing_share: Option<f32>,
    #[serde(default = "one")]
    pedestrian_factor: f32,
}

fn one() -> f32 {
    1.0
}

impl SuiteCrowd {
    /// `config` with this crowd's shares, checked; the message names the field.
    fn apply(&self, config: &EnvConfig) -> Result<EnvConfig, String> {
        let f = self.pedestrian_factor;
        if !(f.is_finite() && (0.0..=MAX_PEDESTRIAN_FACTOR).contains(&f)) {
            return Err(format!(
                "field `crowd.pedestrian_factor` is {f}: it must lie in [0, {MAX_PEDESTRIAN_FACTOR}]"
            ));
        }
        let mut config = config.clone();
        if let Some(share) = self.robot_blind_share {
            config.crowd.robot_blind_share = share;
        }
        if let Some(share) = self.crossing_share {
            config.crowd.crossing_share = share;
        }
        config
            .crowd
            .validate()
            .map_err(|e| format!("table `crowd`: {e}"))?;
        Ok(config)
    }
}

/// One `[[entry]]` of a suite file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryFile {
    family: String,
    seeds: Vec<u64>,
    #[serde(deserialize_with = "nav_sim::arrays::exact")]
    distance_m: [f32; 2],
    #[serde(deserialize_with = "nav_sim::arrays::exact")]
    detour: [f32; 2],
}

/// Why a suite could not be loaded: the file, the entry (counted from 1) and the problem.
#[derive(Debug, thiserror::Error)]
#[error("{}: {}{problem}", file.display(), entry.map(|e| format!("entry {e}: ")).unwrap_or_default())]
pub struct SuiteError {
    /// The suite file.
    pub file: PathBuf,
    /// The `[[entry]]`, counted from 1, when the problem is in one.
    pub entry: Option<usize>,
    /// What is wrong.
    pub problem: String,
}

/// One layout of a suite with the environment settings its runs use.
#[derive(Debug, Clone)]
pub struct SuiteLayout {
    world: Arc<LayoutWorld>,
    config: EnvConfig,
    walls: Vec<WallBox>,
}

impl SuiteLayout {
    /// The layout, its world, goal radius and step limit.
    pub fn layout_world(&self) -> &LayoutWorld {
        &self.world
    }

    /// The generated layout.
    pub fn generated(&self) -> &Layout {
        &self.world.layout
    }
}

impl TestScenario for SuiteLayout {
    type Env = ScenarioEnv;
    type Error = EnvError;

    fn make_env(&self, protocol: Protocol) -> Result<ScenarioEnv, EnvError> {
        protocol_env(
            &self.config,
            protocol,
            EnvSource::Layout(self.world.clone()),
        )
    }

    fn layout(&self) -> ScenarioLayout<'_> {
        let map = &self.world.layout.map;
        let extent = map.grid.extent();
        ScenarioLayout {
            walls: &self.walls,
            extent: [[0.0, 0.0], extent],
            start: map.start,
            goal: map.goal,
            goal_radius: self.world.goal_radius,
        }
    }
}

/// A loaded suite: its layouts in file order (entries, then seeds).
#[derive(Debug, Clone)]
pub struct Suite {
    /// The suite's name.
    pub name: String,
    /// The file it came from.
    pub file: PathBuf,
    /// The held-out set its seeds belong to.
    pub set: LayoutSet,
    /// Its layouts.
    pub layouts: Vec<SuiteLayout>,
}

impl Suite {
    /// Reads, checks and draws the suite in `file`; its runs use `config`, whose crash rule
    /// is replaced per evaluation by the protocol's.
    pub fn load(file: &Path, config: &EnvConfig) -> Result<Self, SuiteError> {
        let text = std::fs::read_to_string(file).map_err(|e| SuiteError {
            file: file.to_path_buf(),
            entry: None,
            problem: e.to_string(),
        })?;
        Self::from_toml(&text, file, config)
    }

    /// Checks and draws the suite written in `text`, read from `file` (named in errors).
    pub fn from_toml(text: &str, file: &Path, config: &EnvConfig) -> Result<Self, SuiteError> {
        Self::draw(text, file, config, false)
    }

    /// The suite written in `text` with every layout drawn from the `training` set instead
    /// (the same families, difficulties, seed indices and crowd): for fitting models
    /// offline on buildings like the suite's without reading a held-out one; never for an
    /// evaluation.
    pub fn training_twin(text: &str, file: &Path, config: &EnvConfig) -> Result<Self, SuiteError> {
        Self::draw(text, file, config, true)
    }

    /// [`Self::from_toml`], or [`Self::training_twin`] when `training` holds.
    fn draw(
        text: &str,
        file: &Path,
        config: &EnvConfig,
        training: bool,
    ) -> Result<Self, SuiteError> {
        let err = |entry: Option<usize>, problem: String| SuiteError {
            file: file.to_path_buf(),
            entry,
            problem,
        };
        let mut spec: SuiteFile =
            toml::from_str(text).map_err(|e| err(None, e.to_string().trim().to_string()))?;
        if spec.name.trim().is_empty() {
            return Err(err(None, "field `name` is empty".into()));
        }
        if spec.set == LayoutSet::Training {
            return Err(err(
                None,
                "field `set` is `training`: a suite must draw held-out layouts (`validation` or `test`)"
                    .into(),
            ));
        }
        if training {
            spec.set = LayoutSet::Training;
        }
        let positive = [
            ("goal_radius", spec.goal_radius, MAX_GOAL_RADIUS_M),
            (
                "steps_per_route_metre",
                spec.steps_per_route_metre,
                MAX_STEPS_PER_ROUTE_METRE,
            ),
        ];
        for (field, v, max) in positive {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(err(
                    None,
                    format!("field `{field}` is {v}: it must be above 0 and at most {max}"),
                ));
            }
        }
        if !(1..=MAX_SCENARIO_STEPS).contains(&spec.min_steps) {
            return Err(err(
                None,
                format!(
                    "field `min_steps` is {}: it must be from 1 to {MAX_SCENARIO_STEPS}",
                    spec.min_steps
                ),
            ));
        }
        let seeds: usize = spec.entry.iter().map(|e| e.seeds.len()).sum();
        if seeds > MAX_SUITE_LAYOUTS {
            return Err(err(
                None,
                format!("{seeds} layouts (seeds over all entries): at most {MAX_SUITE_LAYOUTS}"),
            ));
        }
        if spec.entry.is_empty() {
            return Err(err(None, "the suite has no [[entry]]".into()));
        }
        let mut wanted: Vec<(usize, LayoutFamily, LayoutSeed, Difficulty)> = Vec::new();
        for (k, entry) in spec.entry.iter().enumerate() {
            let n = Some(k + 1);
            let family = LayoutFamily::ALL
                .into_iter()
                .find(|f| f.name() == entry.family)
                .ok_or_else(|| {
                    let known: Vec<&str> = LayoutFamily::ALL.iter().map(|f| f.name()).collect();
                    err(
                        n,
                        format!(
                            "unknown family `{}` (known families: {})",
                            entry.family,
                            known.join(", ")
                        ),
                    )
                })?;
            if entry.seeds.is_empty() {
                return Err(err(n, format!("family `{family}`: `seeds` is empty")));
            }
            let difficulty = Difficulty {
                distance_m: entry.distance_m,
                detour: entry.detour,
            };
            family
                .check(&difficulty)
                .map_err(|e| err(n, e.to_string()))?;
            for (i, &index) in entry.seeds.iter().enumerate() {
                if entry.seeds[..i].contains(&index) {
                    return Err(err(
                        n,
                        format!("family `{family}`: seed {index} is listed twice in `seeds`"),
                    ));
                }
                if let Some(&(other, ..)) = wanted
                    .iter()
                    .find(|&&(_, f, s, _)| f == family && s.index == index)
                {
                    return Err(err(
                        n,
                        format!(
                            "family `{family}`: seed {index} is already drawn by entry {}",
                            other + 1
                        ),
                    ));
                }
                let seed = LayoutSeed {
                    set: spec.set,
                    index,
                };
                wanted.push((k, family, seed, difficulty));
            }
            if wanted.len() > MAX_LAYOUTS {
                return Err(err(
                    n,
                    format!("the suite holds over {MAX_LAYOUTS} layouts"),
                ));
            }
        }
        let layouts: Vec<_> = wanted
            .par_iter()
            .map(|&(k, family, seed, difficulty)| {
                family
                    .generate(seed, &difficulty)
                    .map_err(|e| err(Some(k + 1), e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        let (config, factor) = match &spec.crowd {
            Some(crowd) => (
                crowd.apply(config).map_err(|p| err(None, p))?,
                crowd.pedestrian_factor,
            ),
            None => (config.clone(), 1.0),
        };
        let layouts = layouts
            .into_iter()
            .map(|mut layout: Layout| {
                if factor != 1.0 {
                    let scaled = (layout.map.pedestrians as f32 * factor).round() as usize;
                    layout.map.pedestrians = scaled.min(MAX_SCENARIO_PEDESTRIANS);
                }
                let steps = (spec.steps_per_route_metre * layout.route_m).ceil() as usize;
                let world = LayoutWorld::new(
                    layout,
                    &config.planner,
                    spec.goal_radius,
                    steps.max(spec.min_steps),
                );
                let walls = merge_wall_boxes(&world.world.grid);
                SuiteLayout {
                    world: Arc::new(world),
                    config: config.clone(),
                    walls,
                }
            })
            .collect();
        Ok(Self {
            name: spec.name,
            file: file.to_path_buf(),
            set: spec.set,
            layouts,
        })
    }

    /// The families of the suite, in [`LayoutFamily::ALL`] order.
    pub fn families(&self) -> Vec<LayoutFamily> {
        LayoutFamily::ALL
            .into_iter()
            .filter(|f| self.layouts.iter().any(|l| l.generated().family == *f))
            .collect()
    }
}

/// Runs `config.runs` paired runs of `factory`'s controllers on every layout of `suite`, in
/// parallel over all runs of all layouts; records come back per layout, in run order.
/// `config.max_steps` caps each layout's own step limit.
pub fn evaluate_suite(
    suite: &Suite,
    factory: &dyn ControllerFactory<Observation>,
    config: &EvalConfig,
    on_run_done: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<RunRecord>>, EvalError> {
    if config.runs == 0 {
        return Err(EvalError::Config("the number of runs must be at least 1"));
    }
    let jobs: Vec<(usize, usize)> = (0..suite.layouts.len())
        .flat_map(|j| (0..config.runs).map(move |k| (j, k)))
        .collect();
    let records: Vec<RunRecord> = jobs
        .par_iter()
        .map(|&(j, k)| {
            let mut env = suite.layouts[j]
                .make_env(config.protocol)
                .map_err(|e| EvalError::Build(Box::new(e)))?;
            let mut controller = factory.make();
            let layout_config = EvalConfig {
                seed: episode_seed(config.seed, j),
                ..*config
            };
            let record = run_observed(
                &mut env,
                controller.as_mut(),
                &layout_config,
                k,
                &mut |_, _, _| {},
            );
            on_run_done();
            record
        })
        .collect::<Result<_, _>>()?;
    let mut per_layout: Vec<Vec<RunRecord>> =
        vec![Vec::with_capacity(config.runs); suite.layouts.len()];
    for (&(j, _), record) in jobs.iter().zip(records) {
        per_layout[j].push(record);
    }
    Ok(per_layout)
}

/// The statistics of one method on a suite, per family and over all of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuiteRow {
    /// The suite's name.
    pub suite: String,
    /// Rates, path lengths and times; `scenario` is the family's name, or `all`.
    #[serde(flatten)]
    pub summary: Summary,
    /// Layouts counted.
    pub layouts: usize,
    /// Success weighted by path length against each layout's shortest route
    /// ([`crate::stats::spl`]).
    pub spl: f64,
    /// Mean length of the layouts' shortest routes in metres.
    pub route_length_m: f64,
}

/// One row per family of `suite` (in [`LayoutFamily::ALL`] order) and a last row over every
/// layout, from `records` as [`evaluate_suite`] returns them.
pub fn summarize_suite(
    method: &str,
    suite: &Suite,
    protocol: Protocol,
    records: &[Vec<RunRecord>],
) -> Result<Vec<SuiteRow>, StatsError> {
    let row = |name: &str, pick: &dyn Fn(LayoutFamily) -> bool| -> Result<SuiteRow, StatsError> {
        let chosen: Vec<(&SuiteLayout, &Vec<RunRecord>)> = suite
            .layouts
            .iter()
            .zip(records)
            .filter(|(l, _)| pick(l.generated().family))
            .collect();
        let runs: Vec<_> = chosen
            .iter()
            .flat_map(|(l, rs)| {
                let route = f64::from(l.generated().route_m);
                rs.iter().map(move |r| (r.outcome, route))
            })
            .collect();
        let outcomes: Vec<_> = runs.iter().map(|&(o, _)| o).collect();
        let summary = summarize(method, name, protocol, &outcomes)?;
        let routes = chosen.iter().map(|(l, _)| f64::from(l.generated().route_m));
        Ok(SuiteRow {
            suite: suite.name.clone(),
            summary,
            layouts: chosen.len(),
            spl: spl(&runs).unwrap_or(0.0),
            route_length_m: routes.sum::<f64>() / chosen.len().max(1) as f64,
        })
    };
    let mut rows = Vec::new();
    for family in suite.families() {
        rows.push(row(family.name(), &|f| f == family)?);
    }
    rows.push(row(ALL_FAMILIES, &|_| true)?);
    Ok(rows)
}

#[cfg(test)]
mod tests;
