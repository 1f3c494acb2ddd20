//! Memory of the robot's own scans for runs without a map: an occupancy grid built online
//! from the LiDAR at the robot's pose, with space not yet seen taken as free (the free-space
//! assumption of navigation in unknown terrain), and routes to the goal planned on it and
//! planned again as walls come into view.
//!
//! Every scan adds evidence to the cell each return falls in and takes evidence from the
//! cells its beam passed through (short of the return), so a pedestrian's trace fades once
//! the beams see past where it stood. Nothing of the true map is read: only the scan, the
//! robot's pose (odometry) and the goal's direction and distance, which the robot's
//! observation holds anyway.

use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize};

use crate::grid::OccupancyGrid;
use crate::planner::{
    CoarsePlanner, MAX_ENTRY_COST, PlannerConfig, PlannerError, path_length, point_from_robot,
};
use crate::route::{LookaheadError, PlannedRoute, RouteFollower};
use crate::scan::LaserScan;
use crate::unseen_prior::{FeatureGrid, UnseenPrior, UnseenPriorError};

/// Settings of the scan memory and of the routes planned on it. Read from TOML, missing fields
/// take [`ExplorerConfig::default`]'s values (those of a `planner` table too) and unknown keys
/// are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorerConfig {
    /// Side of a memory cell (m).
    pub resolution_m: f32,
    /// The memory covers the box around the start and the goal widened by this on each side (m).
    pub margin_m: f32,
    /// Beams clear the cells they crossed up to this far from the robot (m).
    pub clear_reach_m: f32,
    /// Cells within this of a return are not cleared by its beam (m), so that a beam grazing
    /// a wall does not erase the wall's cells.
    pub clear_short_m: f32,
    /// The route planner on the memory; its inflation is the clearance routes keep.
    #[serde(deserialize_with = "planner_over_memory_default")]
    pub planner: PlannerConfig,
    /// A route through a cell no scan has seen costs this many times its length (1: unseen
    /// space is as good as space seen free, the plain free-space assumption; at most
    /// [`MAX_ENTRY_COST`]).
    pub unseen_cost: f32,
    /// Cells nearer than this to a wall in the memory cost more on a route (m; 0: off), so
    /// that routes keep to the middle of doors and corridors and swing wide round wall ends,
    /// where the footprint's tail (0.7 m behind the robot's origin) would otherwise cut the
    /// corner. At most [`MAX_CLEARANCE_M`].
    pub clearance_m: f32,
    /// The extra cost of a cell at a wall, falling linearly to 0 at `clearance_m`: a cell at
    /// distance d costs `1 + clearance_cost * (1 - d / clearance_m)` times its length (times
    /// `unseen_cost` where unseen; capped at [`MAX_ENTRY_COST`]). From 0 to `MAX_ENTRY_COST - 1`.
    pub clearance_cost: f32,
    /// Where the memory leaves no way at the planner's inflation (a door that a scan's noise
    /// narrowed), plan again keeping only this clearance (m; 0: off, else below the
    /// planner's inflation).
    pub fallback_inflation_m: f32,
    /// A new route every this many steps.
    pub replan_every: u32,
    /// A new route longer than what is left of the current one by more than this is a detour
    /// (m).
    pub detour_m: f32,
    /// A detour is taken only once this many plans in a row have proposed one (0: at once);
    /// until then the current route stays, since what blocks it may be people walking by.
    pub detour_patience: u32,
    /// A learned guess of which unseen cells are false shortcuts, whose cost it raises
    /// ([`UnseenPrior`]; none: every unseen cell costs `unseen_cost`).
    pub unseen_prior: Option<UnseenPrior>,
}

impl Default for ExplorerConfig {
    fn default() -> Self {
        Self {
            resolution_m: 0.1,
            margin_m: 30.0,
            clear_reach_m: 10.0,
            clear_short_m: 0.3,
            // Less than the map planner's 0.75 m: a scan's noise thickens the walls it draws,
            // which would close 2 m doors under 0.75 m.
            planner: PlannerConfig {
                inflation: 0.5,
                heuristic_weight: 1.0,
                ..PlannerConfig::default()
            },
            replan_every: 10,
            detour_m: 10.0,
            detour_patience: 3,
            unseen_cost: 1.0,
            clearance_m: 0.0,
            clearance_cost: 0.0,
            fallback_inflation_m: 0.0,
            unseen_prior: None,
        }
    }
}

/// Reads a `planner` table of the memory over the memory's own default planner, not over
/// [`PlannerConfig::default`] (the map planner's).
fn planner_over_memory_default<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<PlannerConfig, D::Error> {
    /// The fields of [`PlannerConfig`], each optional.
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Given {
        cell: Option<f32>,
        inflation: Option<f32>,
        waypoint_every: Option<usize>,
        heuristic_weight: Option<f32>,
    }
    let given = Given::deserialize(deserializer)?;
    let base = ExplorerConfig::default().planner;
    Ok(PlannerConfig {
        cell: given.cell.unwrap_or(base.cell),
        inflation: given.inflation.unwrap_or(base.inflation),
        waypoint_every: given.waypoint_every.unwrap_or(base.waypoint_every),
        heuristic_weight: given.heuristic_weight.unwrap_or(base.heuristic_weight),
    })
}

/// The most steps between two plans of the memory.
pub const MAX_REPLAN_EVERY: u32 = 10_000;

/// The largest `clearance_m` (m).
pub const MAX_CLEARANCE_M: f32 = 5.0;

/// The most plans in a row a detour may wait for.
pub const MAX_DETOUR_PATIENCE: u32 = 1000;

/// Explorer settings that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExplorerError {
    /// The follower's lookahead.
    #[error(transparent)]
    Lookahead(#[from] LookaheadError),
    /// The route planner's settings.
    #[error("scan memory: {0}")]
    Planner(#[from] PlannerError),
    /// A length that is not a finite number in its range.
    #[error(
        "scan memory field `{field}` is {value}: it must be a finite number {range} and at most {max} m"
    )]
    Length {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f32,
        /// What it must be.
        range: &'static str,
        /// The largest value.
        max: f32,
    },
    /// The robot's pose or the goal is not a finite number.
    #[error("scan memory: the robot's pose {robot:?} or the goal {goal:?} is not finite")]
    NotFinite {
        /// The robot's position.
        robot: [f32; 2],
        /// The goal.
        goal: [f32; 2],
    },
    /// The memory round start and goal would need more than [`MAX_SIDE_CELLS`] cells a side.
    #[error(
        "scan memory: the box of start and goal widened by `margin_m` is {width_m:.1} x {height_m:.1} m, more than {MAX_SIDE_CELLS} cells of `resolution_m` = {resolution_m} m a side: raise `resolution_m` or lower `margin_m`"
    )]
    TooLarge {
        /// Its width (m).
        width_m: f32,
        /// Its height (m).
        height_m: f32,
        /// The memory's cell side (m).
        resolution_m: f32,
    },
    /// `replan_every` is not in 1..=MAX_REPLAN_EVERY.
    #[error(
        "scan memory field `replan_every` is {0}: it must be from 1 to {MAX_REPLAN_EVERY} steps"
    )]
    ReplanEvery(u32),
    /// `detour_patience` is above MAX_DETOUR_PATIENCE.
    #[error(
        "scan memory field `detour_patience` is {0}: it must be at most {MAX_DETOUR_PATIENCE} plans"
    )]
    DetourPatience(u32),
    /// `unseen_cost` is not a number in [1, MAX_ENTRY_COST].
    #[error(
        "scan memory field `unseen_cost` is {0}: it must be a number from 1 to {MAX_ENTRY_COST}"
    )]
    UnseenCost(f32),
    /// `clearance_cost` is not a number from 0 to MAX_ENTRY_COST - 1.
    #[error(
        "scan memory field `clearance_cost` is {0}: it must be a number from 0 to {max}",
        max = MAX_ENTRY_COST - 1.0
    )]
    ClearanceCost(f32),
    /// The learned prior of unseen cells.
    #[error(transparent)]
    UnseenPrior(#[from] UnseenPriorError),
    /// `fallback_inflation_m` is not 0 or a number from 0 to below the planner's inflation.
    #[error(
        "scan memory field `fallback_inflation_m` is {value}: it must be 0 (off) or a number above 0 and below the planner's inflation, {inflation} m"
    )]
    FallbackInflation {
        /// The value given.
        value: f32,
        /// The planner's inflation.
        inflation: f32,
    },
}

impl ExplorerConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ExplorerError> {
        // Field, value, whether 0 is allowed, the largest value (m).
        let lengths = [
            ("resolution_m", self.resolution_m, false, 1.0),
            ("margin_m", self.margin_m, true, 200.0),
            ("clear_reach_m", self.clear_reach_m, true, 100.0),
            ("clear_short_m", self.clear_short_m, true, 10.0),
            ("detour_m", self.detour_m, true, 1000.0),
            ("clearance_m", self.clearance_m, true, MAX_CLEARANCE_M),
        ];
        for (field, value, zero, max) in lengths {
            let low_ok = if zero { value >= 0.0 } else { value > 0.0 };
            if !(value.is_finite() && low_ok && value <= max) {
                return Err(ExplorerError::Length {
                    field,
                    value,
                    range: if zero { ">= 0" } else { "above 0" },
                    max,
                });
            }
        }
        if !(1..=MAX_REPLAN_EVERY).contains(&self.replan_every) {
            return Err(ExplorerError::ReplanEvery(self.replan_every));
        }
        if self.detour_patience > MAX_DETOUR_PATIENCE {
            return Err(ExplorerError::DetourPatience(self.detour_patience));
        }
        if !(1.0..=MAX_ENTRY_COST).contains(&self.unseen_cost) {
            return Err(ExplorerError::UnseenCost(self.unseen_cost));
        }
        if !(0.0..=MAX_ENTRY_COST - 1.0).contains(&self.clearance_cost) {
            return Err(ExplorerError::ClearanceCost(self.clearance_cost));
        }
        let fallback = self.fallback_inflation_m;
        if !(fallback == 0.0 || (fallback > 0.0 && fallback < self.planner.inflation)) {
            return Err(ExplorerError::FallbackInflation {
                value: fallback,
                inflation: self.planner.inflation,
            });
        }
        if let Some(prior) = &self.unseen_prior {
            prior.validate()?;
        }
        Ok(self.planner.validate()?)
    }
}

/// Evidence a return adds to its cell.
const HIT: u8 = 2;
/// Evidence a beam passing through takes from a cell.
const PASS: u8 = 1;
/// Evidence saturates here, so a cell seen many times still clears after a few passes.
const MAX_EVIDENCE: u8 = 6;
/// A cell with at least this much evidence is a wall.
const OCCUPIED_AT: u8 = 2;
/// The most cells a side of the memory may have: at the default 0.1 m, 200 m, so start and
/// goal up to 140 m apart along x or y with the default 30 m margin (4 Mi cells, 8 MiB).
pub const MAX_SIDE_CELLS: usize = 2000;
/// Start and goal are moved to a free route cell at most this far away (m).
const SNAP_M: f32 = 1.0;

/// The walls the robot's scans have shown so far, as evidence per cell.
#[derive(Debug, Clone)]
pub struct ExploredMap {
    width: usize,
    height: usize,
    resolution: f32,
    origin: [f32; 2],
    evidence: Vec<u8>,
    /// Whether a beam has crossed or ended in the cell.
    seen: Vec<bool>,
}

impl ExploredMap {
    /// An empty memory covering the box around `a` and `b` widened by `cfg.margin_m` (a
    /// checked config), or why there is none: a point that is not finite, or a box of more
    /// than [`MAX_SIDE_CELLS`] cells a side (nothing is allocated then).
    pub fn around(a: [f32; 2], b: [f32; 2], cfg: &ExplorerConfig) -> Result<Self, ExplorerError> {
        if !a.iter().chain(&b).all(|v| v.is_finite()) {
            return Err(ExplorerError::NotFinite { robot: a, goal: b });
        }
        let origin = [a[0].min(b[0]) - cfg.margin_m, a[1].min(b[1]) - cfg.margin_m];
        let extent = [
            (a[0] - b[0]).abs() + 2.0 * cfg.margin_m,
            (a[1] - b[1]).abs() + 2.0 * cfg.margin_m,
        ];
        let resolution = cfg.resolution_m;
        let cells = |side: f32| (side / resolution).ceil().max(1.0);
        let (width, height) = (cells(extent[0]), cells(extent[1]));
        if !(width <= MAX_SIDE_CELLS as f32 && height <= MAX_SIDE_CELLS as f32) {
            return Err(ExplorerError::TooLarge {
                width_m: extent[0],
                height_m: extent[1],
                resolution_m: resolution,
            });
        }
        let (width, height) = (width as usize, height as usize);
        Ok(Self {
            width,
            height,
            resolution,
            origin,
            evidence: vec![0; width * height],
            seen: vec![false; width * height],
        })
    }

    /// Adds `scan`, taken at `pose` (x, y, heading), to the memory. Ranges that are not finite
    /// are skipped; a beam at the scan's top range adds no wall.
    pub fn integrate(&mut self, pose: [f32; 3], scan: &LaserScan, cfg: &ExplorerConfig) {
        if !pose.iter().all(|v| v.is_finite()) {
            return;
        }
        let step = self.resolution;
        for (i, &range) in scan.ranges.iter().enumerate() {
            if !(range.is_finite() && range >= 0.0) {
                continue;
            }
            let angle = pose[2] + scan.angle(i);
            let (sin, cos) = angle.sin_cos();
            let clear_to = (range - cfg.clear_short_m).min(cfg.clear_reach_m);
            let mut s = 0.0;
            while s < clear_to {
                if let Some(k) = self.index_at([pose[0] + s * cos, pose[1] + s * sin]) {
                    self.evidence[k] = self.evidence[k].saturating_sub(PASS);
                    self.seen[k] = true;
                }
                s += step;
            }
            if range < scan.range_max * 0.999
                && let Some(k) = self.index_at([pose[0] + range * cos, pose[1] + range * sin])
            {
                self.evidence[k] = (self.evidence[k] + HIT).min(MAX_EVIDENCE);
                self.seen[k] = true;
            }
        }
    }

    /// The memory as an occupancy grid: walls where the evidence says so, free elsewhere.
    pub fn occupancy(&self) -> OccupancyGrid {
        let cells = self.evidence.iter().map(|&e| e >= OCCUPIED_AT).collect();
        OccupancyGrid::from_cells(self.width, self.height, self.resolution, self.origin, cells)
            .expect("the memory's size, resolution and origin were checked when it was made")
    }

    /// The centres of the cells taken for walls.
    pub fn wall_centres(&self) -> Vec<[f32; 2]> {
        let r = self.resolution;
        (0..self.evidence.len())
            .filter(|&k| self.evidence[k] >= OCCUPIED_AT)
            .map(|k| {
                let (ix, iy) = (k % self.width, k / self.width);
                [
                    self.origin[0] + (ix as f32 + 0.5) * r,
                    self.origin[1] + (iy as f32 + 0.5) * r,
                ]
            })
            .collect()
    }

    /// Side of a cell (m).
    pub fn resolution(&self) -> f32 {
        self.resolution
    }

    /// Cells along x and y.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Corner of cell (0, 0) (m).
    pub fn origin(&self) -> [f32; 2] {
        self.origin
    }

    /// What the memory holds at cell (`ix`, `iy`): `None` where no scan has seen it (or
    /// outside), else whether it is a wall.
    pub fn cell_state(&self, ix: usize, iy: usize) -> Option<bool> {
        if ix >= self.width || iy >= self.height {
            return None;
        }
        let k = iy * self.width + ix;
        self.seen[k].then(|| self.evidence[k] >= OCCUPIED_AT)
    }

    /// Whether the memory holds a wall at `p` (false outside it).
    pub fn is_wall(&self, p: [f32; 2]) -> bool {
        self.index_at(p)
            .is_some_and(|k| self.evidence[k] >= OCCUPIED_AT)
    }

    /// Whether a scan has shown the cell at `p`, as a wall or as free (false outside).
    pub fn is_seen(&self, p: [f32; 2]) -> bool {
        self.index_at(p).is_some_and(|k| self.seen[k])
    }

    fn index_at(&self, p: [f32; 2]) -> Option<usize> {
        let fx = (p[0] - self.origin[0]) / self.resolution;
        let fy = (p[1] - self.origin[1]) / self.resolution;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        (ix < self.width && iy < self.height).then_some(iy * self.width + ix)
    }
}

/// What the memory held at one moment, for drawing a run: the cells it takes for walls and
/// the route being followed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MemorySnapshot {
    /// Centres of the cells taken for walls (m).
    pub walls: Vec<[f32; 2]>,
    /// Side of a cell (m).
    pub cell_m: f32,
    /// The route being followed, from the point it was planned at (empty without one).
    pub route: Vec<[f32; 2]>,
}

/// What the explorer's planning did in one run, for diagnosing runs that fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExplorerCounts {
    /// Routes planned (every [`ExplorerConfig::replan_every`] steps).
    pub plans: u32,
    /// Plans that found no route, the last one staying.
    pub no_route: u32,
    /// Plans whose route needed the fallback inflation.
    pub fallback_routes: u32,
    /// Plans that proposed a detour and were held back by the patience.
    pub detours_waited: u32,
    /// Detours taken: the route was abandoned for one more than `detour_m` longer.
    pub detours_taken: u32,
}

/// A route source for a robot without a map: it remembers the run's scans
/// ([`ExploredMap`]), plans a route to the goal on them every few steps, and steers along it
/// with a [`RouteFollower`]; where no route is found it keeps the last one, a much longer
/// one replaces it only after [`ExplorerConfig::detour_patience`] plans, and until it has one
/// it steers for the goal.
#[derive(Debug, Clone)]
pub struct Explorer {
    cfg: ExplorerConfig,
    follower: RouteFollower,
    /// The run's memory, made at its first step.
    map: Option<ExploredMap>,
    /// Steps since the last route was planned.
    since_plan: u32,
    /// Plans in a row that proposed a detour not yet taken.
    detours_proposed: u32,
    /// The run's counts so far.
    counts: ExplorerCounts,
}

impl Explorer {
    /// An explorer whose follower steers at most `lookahead_m` ahead along its routes, with
    /// checked settings.
    pub fn new(lookahead_m: f32, cfg: ExplorerConfig) -> Result<Self, ExplorerError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            follower: RouteFollower::new(lookahead_m)?,
            map: None,
            since_plan: 0,
            detours_proposed: 0,
            counts: ExplorerCounts::default(),
        })
    }

    /// Forgets the previous run.
    pub fn reset(&mut self) {
        self.map = None;
        self.since_plan = 0;
        self.detours_proposed = 0;
        self.counts = ExplorerCounts::default();
        self.follower.reset(None);
    }

    /// What planning did in this run so far.
    pub fn counts(&self) -> ExplorerCounts {
        self.counts
    }

    /// The memory's walls and the route being followed now (none before the first step).
    pub fn snapshot(&self) -> Option<MemorySnapshot> {
        let map = self.map.as_ref()?;
        Some(MemorySnapshot {
            walls: map.wall_centres(),
            cell_m: map.resolution(),
            route: self.follower.route_points().to_vec(),
        })
    }

    /// The run's memory so far (none before its first step).
    pub fn map(&self) -> Option<&ExploredMap> {
        self.map.as_ref()
    }

    /// Adds `scan` at `pose` to the memory and returns the point to steer for, `(distance,
    /// angle)` in the robot frame, as [`RouteFollower::steer_for`] does for `goal` (the
    /// observation's, in the same frame); at the run's first step, the error of a memory
    /// that cannot be made ([`ExploredMap::around`]).
    pub fn steer_for(
        &mut self,
        goal: (f32, f32),
        scan: &LaserScan,
        pose: [f32; 3],
    ) -> Result<(f32, f32), ExplorerError> {
        let goal_world = point_from_robot(pose, goal);
        let robot = [pose[0], pose[1]];
        let map = match &mut self.map {
            Some(map) => map,
            None => {
                self.since_plan = self.cfg.replan_every;
                self.map
                    .insert(ExploredMap::around(robot, goal_world, &self.cfg)?)
            }
        };
        map.integrate(pose, scan, &self.cfg);
        if self.since_plan >= self.cfg.replan_every {
            // Where the memory leaves no way (pedestrians seen across a corridor), the last
            // route stays: it was free before they came.
            self.counts.plans += 1;
            match plan(map, robot, goal_world, &self.cfg) {
                None => self.counts.no_route += 1,
                Some((route, fallback)) => {
                    self.counts.fallback_routes += u32::from(fallback);
                    let detour = self.follower.distance_to_go(robot).is_some_and(|left| {
                        path_length(robot, &route.waypoints) > left + self.cfg.detour_m
                    });
                    if detour && self.detours_proposed < self.cfg.detour_patience {
                        self.detours_proposed += 1;
                        self.counts.detours_waited += 1;
                    } else {
                        self.counts.detours_taken += u32::from(detour);
                        self.follower.reset(Some(&route));
                        self.detours_proposed = 0;
                    }
                }
            }
            self.since_plan = 0;
        }
        self.since_plan += 1;
        Ok(self.follower.steer_for(goal, pose))
    }
}

/// A route from `robot` to `goal` on `map`, both moved to a free cell nearby where they are
/// not in one; where there is none, one planned with the fallback inflation (when set), and
/// then `true` with it; `None` when neither finds one.
fn plan(
    map: &ExploredMap,
    robot: [f32; 2],
    goal: [f32; 2],
    cfg: &ExplorerConfig,
) -> Option<(PlannedRoute, bool)> {
    let walls = map.occupancy();
    let prior = cfg
        .unseen_prior
        .as_ref()
        .map(|prior| (prior, FeatureGrid::of(map)));
    let prior = prior.as_ref().map(|(p, f)| (*p, f));
    if let Some(route) = plan_on(&walls, map, robot, goal, cfg, &cfg.planner, prior) {
        return Some((route, false));
    }
    if cfg.fallback_inflation_m <= 0.0 {
        return None;
    }
    let narrow = PlannerConfig {
        inflation: cfg.fallback_inflation_m,
        ..cfg.planner
    };
    plan_on(&walls, map, robot, goal, cfg, &narrow, prior).map(|route| (route, true))
}

/// [`plan`] on `walls` (the memory's occupancy) with the planner settings `planner`, and the
/// learned prior with the memory's features when one is set.
fn plan_on(
    walls: &OccupancyGrid,
    map: &ExploredMap,
    robot: [f32; 2],
    goal: [f32; 2],
    cfg: &ExplorerConfig,
    planner: &PlannerConfig,
    prior: Option<(&UnseenPrior, &FeatureGrid)>,
) -> Option<PlannedRoute> {
    let mut planner = CoarsePlanner::new(walls, planner);
    let keeps_clear = cfg.clearance_m > 0.0 && cfg.clearance_cost > 0.0;
    if cfg.unseen_cost > 1.0 || keeps_clear || prior.is_some() {
        planner = planner.with_entry_costs(|planner, p| {
            let unseen = if map.is_seen(p) {
                1.0
            } else {
                let guess = prior.and_then(|(prior, features)| {
                    features.at(p, robot, goal).map(|f| prior.cost_factor(&f))
                });
                cfg.unseen_cost * guess.unwrap_or(1.0)
            };
            let near = if keeps_clear {
                let closeness = 1.0 - planner.wall_distance(p) / cfg.clearance_m;
                1.0 + cfg.clearance_cost * closeness.max(0.0)
            } else {
                1.0
            };
            unseen * near
        });
    }
    let snap = |p: [f32; 2]| {
        if planner.is_free(p) {
            Some(p)
        } else {
            planner.nearest_free_point(p, SNAP_M)
        }
    };
    let (from, to) = (snap(robot)?, snap(goal)?);
    let mut waypoints = planner.path(from, to)?;
    if to != goal {
        waypoints.push(goal);
    }
    Some(PlannedRoute {
        start: robot,
        waypoints,
        map: Arc::new(planner),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_partial_toml_table_keeps_the_memory_defaults_and_unknown_keys_are_rejected() {
        let cfg: ExplorerConfig =
            toml::from_str("margin_m = 12.0\n[planner]\ncell = 0.5\n").expect("valid");
        let default = ExplorerConfig::default();
        assert_eq!(cfg.margin_m, 12.0);
        assert_eq!(cfg.planner.cell, 0.5);
        // The memory's own inflation and A* weight, not the map planner's.
        assert_eq!(cfg.planner.inflation, default.planner.inflation);
        assert_eq!(
            cfg.planner.heuristic_weight,
            default.planner.heuristic_weight
        );
        assert_eq!(cfg.detour_patience, default.detour_patience);
        for bad in ["margin = 1.0", "[planner]\ninflate = 0.3"] {
            let err = toml::from_str::<ExplorerConfig>(bad)
                .unwrap_err()
                .to_string();
            assert!(err.contains("unknown field"), "{err}");
        }
    }

    fn scan_of(ranges: Vec<f32>, range_max: f32) -> LaserScan {
        let mut scan = LaserScan::empty(ranges.len(), range_max);
        scan.ranges = ranges;
        scan
    }

    #[test]
    fn returns_become_walls_and_beams_clear_what_they_crossed() {
        let cfg = ExplorerConfig::default();
        let mut map = ExploredMap::around([0.0, 0.0], [10.0, 0.0], &cfg).expect("finite");
        // Beam 0 looks behind (angle -pi); beam 2 of 4 straight ahead.
        let mut ranges = vec![25.0; 4];
        ranges[2] = 3.0;
        let scan = scan_of(ranges, 25.0);
        map.integrate([0.0, 0.0, 0.0], &scan, &cfg);
        assert!(map.is_wall([3.05, 0.0]));
        assert!(!map.is_wall([1.5, 0.0]));
        // Crossed and hit cells are seen; cells between the beams, and beyond their reach, not.
        assert!(map.is_seen([1.5, 0.0]) && map.is_seen([3.05, 0.0]));
        assert!(!map.is_seen([3.0, 3.0]) && !map.is_seen([-12.0, 0.0]));
        // Nothing is drawn where a beam found nothing.
        assert!(!map.is_wall([-3.0, 0.0]));
        // The obstacle moves away: beams through its cell clear it.
        let mut ranges = vec![25.0; 4];
        ranges[2] = 8.0;
        let scan = scan_of(ranges, 25.0);
        for _ in 0..MAX_EVIDENCE {
            map.integrate([0.0, 0.0, 0.0], &scan, &cfg);
        }
        assert!(!map.is_wall([3.05, 0.0]));
        assert!(map.is_wall([8.05, 0.0]));
    }

    #[test]
    fn ranges_that_are_not_numbers_add_nothing() {
        let cfg = ExplorerConfig::default();
        let mut map = ExploredMap::around([0.0, 0.0], [5.0, 5.0], &cfg).expect("finite");
        let scan = scan_of(vec![f32::NAN, f32::INFINITY, -1.0, 2.0], 25.0);
        map.integrate([0.0, 0.0, 0.0], &scan, &cfg);
        let walls = map.occupancy().cells().iter().filter(|&&c| c).count();
        assert_eq!(walls, 1);
        map.integrate([f32::NAN, 0.0, 0.0], &scan, &cfg);
        assert_eq!(map.occupancy().cells().iter().filter(|&&c| c).count(), 1);
        let err = ExploredMap::around([f32::NAN, 0.0], [1.0, 1.0], &cfg).unwrap_err();
        assert!(err.to_string().contains("not finite"), "{err}");
    }

    /// A dense scan, from the origin looking along x, of a wall 2 m ahead from y = -3 to
    /// y = 1.5: a route to a goal 6 m ahead must go round its upper end.
    fn wall_ahead_scan(beams: usize) -> LaserScan {
        let mut scan = LaserScan::empty(beams, 25.0);
        for i in 0..beams {
            let a = scan.angle(i);
            let (s, c) = a.sin_cos();
            if c > 0.0 {
                let y = 2.0 * s / c;
                if (-3.0..=1.5).contains(&y) {
                    scan.ranges[i] = 2.0 / c;
                }
            }
        }
        scan
    }

    #[test]
    fn a_wall_seen_across_the_way_sends_the_route_round_it() {
        let beams = 720;
        let scan = wall_ahead_scan(beams);
        let mut explorer = Explorer::new(2.0, ExplorerConfig::default()).expect("lookahead");
        assert_eq!(explorer.snapshot(), None);
        // The goal 6 m straight ahead.
        let (_, angle) = explorer
            .steer_for((6.0, 0.0), &scan, [0.0, 0.0, 0.0])
            .expect("a memory");
        assert!(angle > 0.3, "steers left round the wall's end, got {angle}");
        let map = explorer.map().expect("made at the first step");
        assert!(map.is_wall([2.05, 0.0]));
        // The snapshot holds the wall's cells and the route round its upper end.
        let snapshot = explorer.snapshot().expect("after the first step");
        assert!(snapshot.walls.iter().all(|w| (w[0] - 2.05).abs() < 0.15));
        assert!(snapshot.walls.len() > 30, "{}", snapshot.walls.len());
        assert_eq!(snapshot.route.first(), Some(&[0.0, 0.0]));
        assert!(snapshot.route.iter().any(|p| p[1] > 1.5));
        // Without the wall the route goes straight at the goal.
        let mut open = Explorer::new(2.0, ExplorerConfig::default()).expect("lookahead");
        let (_, angle) = open
            .steer_for((6.0, 0.0), &LaserScan::empty(beams, 25.0), [0.0, 0.0, 0.0])
            .expect("a memory");
        // (within the planner cell's offset: 0.125 m at 2 m)
        assert!(angle.abs() < 0.1, "{angle}");
    }

    #[test]
    fn a_detour_waits_for_its_patience_then_is_taken() {
        let beams = 720;
        let cfg = ExplorerConfig {
            replan_every: 1,
            detour_m: 0.5,
            detour_patience: 2,
            ..ExplorerConfig::default()
        };
        let mut explorer = Explorer::new(2.0, cfg).expect("settings");
        let origin = [0.0, 0.0, 0.0];
        let goal = (6.0, 0.0);
        // First a straight route over open floor.
        let (_, angle) = explorer
            .steer_for(goal, &LaserScan::empty(beams, 25.0), origin)
            .expect("a memory");
        assert!(angle.abs() < 0.1, "{angle}");
        // Then a wall across it: two plans propose the way round and the route stays ...
        let wall = wall_ahead_scan(beams);
        for plan in 0..2 {
            let (_, angle) = explorer.steer_for(goal, &wall, origin).expect("a memory");
            assert!(angle.abs() < 0.1, "plan {plan}: {angle}");
        }
        // ... and the third takes it.
        let (_, angle) = explorer.steer_for(goal, &wall, origin).expect("a memory");
        assert!(angle > 0.3, "{angle}");
        let counts = explorer.counts();
        assert_eq!(
            counts,
            ExplorerCounts {
                plans: 4,
                no_route: 0,
                fallback_routes: 0,
                detours_waited: 2,
                detours_taken: 1,
            }
        );
        explorer.reset();
        assert_eq!(explorer.counts(), ExplorerCounts::default());
    }

    /// Where the route from (0, 0) to (10, 0) crosses x = 5, through a door `width` wide
    /// centred at y = 3 in a wall along x = 5, planned with `cfg`; `None` without a route.
    fn door_crossing(cfg: &ExplorerConfig, width: f32) -> Option<f32> {
        let mut map = ExploredMap::around([0.0, 0.0], [10.0, 0.0], cfg).expect("finite");
        // The wall runs across the whole memory (30 m on each side).
        for k in 0..=1600 {
            let y = -40.0 + k as f32 * 0.05;
            if (y - 3.0).abs() <= 0.5 * width {
                continue;
            }
            for x in [4.95, 5.05] {
                if let Some(i) = map.index_at([x, y]) {
                    map.evidence[i] = MAX_EVIDENCE;
                    map.seen[i] = true;
                }
            }
        }
        let (route, _) = plan(&map, [0.0, 0.0], [10.0, 0.0], cfg)?;
        let mut from = route.start;
        for &to in &route.waypoints {
            if from[0] < 5.0 && to[0] >= 5.0 {
                let t = (5.0 - from[0]) / (to[0] - from[0]);
                return Some(from[1] + t * (to[1] - from[1]));
            }
            from = to;
        }
        panic!("the route never crosses the wall: {:?}", route.waypoints);
    }

    #[test]
    fn a_clearance_cost_takes_the_route_through_the_middle_of_a_door() {
        let plain = ExplorerConfig::default();
        let y = door_crossing(&plain, 2.2).expect("a route");
        // The shortest route grazes the lower jamb at the inflation's distance.
        assert!(y < 2.7, "plain route crosses at y = {y}");
        let clear = ExplorerConfig {
            clearance_m: 1.1,
            clearance_cost: 3.0,
            ..plain
        };
        let y = door_crossing(&clear, 2.2).expect("a route");
        assert!(
            (y - 3.0).abs() < 0.3,
            "route keeping clear crosses at y = {y}"
        );
    }

    #[test]
    fn a_door_too_narrow_for_the_inflation_is_passed_with_the_fallback_inflation() {
        let plain = ExplorerConfig::default();
        assert_eq!(door_crossing(&plain, 1.2), None);
        let fallback = ExplorerConfig {
            fallback_inflation_m: 0.3,
            ..plain
        };
        let y = door_crossing(&fallback, 1.2).expect("a route at 0.3 m");
        assert!((y - 3.0).abs() < 0.6, "crosses at y = {y}");
        // A wall without a door stays closed.
        assert_eq!(door_crossing(&fallback, 0.0), None);
    }

    /// How far from y = 0 the route from (0, 0) to (10, 0) strays, planned with `cfg` on a
    /// memory that has seen only a U of free floor 4 m round the straight way.
    fn stray_round_the_unseen(cfg: &ExplorerConfig) -> f32 {
        let mut map = ExploredMap::around([0.0, 0.0], [10.0, 0.0], cfg).expect("finite");
        let mut see = |p: [f32; 2]| {
            if let Some(i) = map.index_at(p) {
                map.seen[i] = true;
            }
        };
        for k in 0..=400 {
            let t = k as f32 * 0.05;
            for dy in [-0.6, -0.3, 0.0, 0.3, 0.6] {
                see([0.0 + dy, t.min(4.0)]);
                see([10.0 + dy, t.min(4.0)]);
                see([t.min(10.0), 4.0 + dy]);
            }
        }
        let (route, _) = plan(&map, [0.0, 0.0], [10.0, 0.0], cfg).expect("a route");
        route
            .waypoints
            .iter()
            .map(|p| p[1].abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn a_prior_that_distrusts_the_unseen_sends_the_route_over_the_floor_seen() {
        let plain = ExplorerConfig::default();
        assert!(
            stray_round_the_unseen(&plain) < 1.0,
            "straight through the unseen"
        );
        let distrust = ExplorerConfig {
            unseen_prior: Some(UnseenPrior {
                cost: 9.0,
                weights: [0.0; crate::unseen_prior::FEATURES],
                bias: 30.0,
            }),
            ..plain
        };
        assert!(
            stray_round_the_unseen(&distrust) > 3.0,
            "round by the floor seen"
        );
        // A prior that trusts every cell (p = 0) changes nothing.
        let trust = ExplorerConfig {
            unseen_prior: Some(UnseenPrior {
                bias: -30.0,
                ..distrust.unseen_prior.expect("set")
            }),
            ..plain
        };
        assert!(stray_round_the_unseen(&trust) < 1.0);
        // Read from TOML as a table of the memory, its keys checked.
        let cfg: ExplorerConfig = toml::from_str(
            "[unseen_prior]\ncost = 2.0\nbias = 0.5\nweights = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n",
        )
        .expect("valid");
        assert_eq!(cfg.unseen_prior.map(|p| p.cost), Some(2.0));
        let short = toml::from_str::<ExplorerConfig>(
            "[unseen_prior]\ncost = 2.0\nbias = 0.5\nweights = [0, 0]\n",
        );
        assert!(short.is_err(), "a weight per feature");
        let mut bad = cfg;
        bad.unseen_prior = bad.unseen_prior.map(|p| UnseenPrior { cost: 10.0, ..p });
        let err = Explorer::new(2.0, bad).unwrap_err().to_string();
        assert!(err.contains("unseen_prior.cost"), "{err}");
    }

    #[test]
    fn a_memory_beyond_its_size_limit_is_an_error_naming_the_settings() {
        let cfg = ExplorerConfig::default();
        // Start and goal 130 m apart: with the 30 m margin on each side, 190 m fits in 2000
        // cells of 0.1 m; 150 m apart (210 m) does not.
        assert!(ExploredMap::around([0.0, 0.0], [130.0, 0.0], &cfg).is_ok());
        let Err(err) = ExploredMap::around([0.0, 0.0], [150.0, 0.0], &cfg) else {
            panic!("a memory of 210 m at 0.1 m");
        };
        let msg = err.to_string();
        assert!(
            msg.contains("210.0 x 60.0 m")
                && msg.contains("resolution_m")
                && msg.contains("margin_m"),
            "{msg}"
        );
        // A coarser memory holds it.
        let coarse = ExplorerConfig {
            resolution_m: 0.2,
            ..cfg
        };
        assert!(ExploredMap::around([0.0, 0.0], [150.0, 0.0], &coarse).is_ok());
        // The explorer's first step says so instead of steering blind.
        let mut explorer = Explorer::new(2.0, cfg).expect("settings");
        let scan = LaserScan::empty(8, 25.0);
        let err = explorer.steer_for((1000.0, 0.0), &scan, [0.0, 0.0, 0.0]);
        assert!(
            matches!(err, Err(ExplorerError::TooLarge { .. })),
            "{err:?}"
        );
        let err = explorer.steer_for((5.0, 0.0), &scan, [f32::NAN, 0.0, 0.0]);
        assert!(
            matches!(err, Err(ExplorerError::NotFinite { .. })),
            "{err:?}"
        );
    }

    #[test]
    fn unusable_settings_are_rejected_with_their_field() {
        let bad = |edit: fn(&mut ExplorerConfig)| {
            let mut cfg = ExplorerConfig::default();
            edit(&mut cfg);
            Explorer::new(2.0, cfg).unwrap_err().to_string()
        };
        assert!(bad(|c| c.resolution_m = 0.0).contains("resolution_m"));
        assert!(bad(|c| c.margin_m = f32::NAN).contains("margin_m"));
        assert!(bad(|c| c.replan_every = 0).contains("replan_every"));
        assert!(bad(|c| c.unseen_cost = 0.5).contains("unseen_cost"));
        assert!(bad(|c| c.detour_m = -1.0).contains("detour_m"));
        assert!(bad(|c| c.unseen_cost = f32::NAN).contains("unseen_cost"));
        assert!(bad(|c| c.clearance_m = 6.0).contains("clearance_m"));
        assert!(bad(|c| c.clearance_m = f32::NAN).contains("clearance_m"));
        assert!(bad(|c| c.clearance_cost = -1.0).contains("clearance_cost"));
        assert!(bad(|c| c.clearance_cost = 20.0).contains("clearance_cost"));
        assert!(bad(|c| c.fallback_inflation_m = 0.5).contains("fallback_inflation_m"));
        assert!(bad(|c| c.fallback_inflation_m = -0.1).contains("fallback_inflation_m"));
        assert!(bad(|c| c.planner.inflation = -1.0).contains("inflation"));
        // Bounds that keep a run's work proportional to what was asked.
        assert!(bad(|c| c.margin_m = 1e9).contains("at most 200"));
        assert!(bad(|c| c.resolution_m = 5.0).contains("resolution_m"));
        assert!(bad(|c| c.replan_every = u32::MAX).contains("replan_every"));
        assert!(bad(|c| c.detour_patience = u32::MAX).contains("detour_patience"));
        let err = Explorer::new(-1.0, ExplorerConfig::default()).unwrap_err();
        assert!(err.to_string().contains("lookahead"), "{err}");
    }
}
