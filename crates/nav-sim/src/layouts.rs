//! Layout families: seeded building floors unlike the training maps, each with a robot start,
//! a goal and a pedestrian count, for held-out evaluation and, through [`TrainingBuildings`],
//! as training maps.
//!
//! Six families, each drawn from a [`LayoutSeed`] under a [`Difficulty`]:
//! - [`LayoutFamily::Office`]: rooms on both sides of parallel corridors joined by a spine,
//!   each room with a door into a corridor and some with a door into the next room.
//! - [`LayoutFamily::Warehouse`]: long parallel racks with aisles between them, cross aisles
//!   through them, and some rows running into the side wall at one end (an aisle that can only
//!   be entered from its far end).
//! - [`LayoutFamily::DeadEnd`]: a serpentine of long lanes; the route must first lead farther
//!   from the goal than the start is (a U-turn), which this family checks on every layout.
//! - [`LayoutFamily::Hall`]: an open hall with a grid of pillars and some furniture.
//! - [`LayoutFamily::Maze`]: a maze of corridors (depth-first, with a few extra openings).
//! - [`LayoutFamily::Narrow`]: a chain of chambers joined by narrow passages, some cluttered.
//!
//! Every wall lies on a 0.5 m lattice, so that openings line up with the 0.25 m cells of the
//! planners. The robot (1.0 m by 0.8 m, turning about a point 0.3 m behind its front) needs
//! 0.8 m of clearance around its centre on the connectivity grid, as on the training maps:
//! the narrowest opening a route passes is 2.0 m (doors and narrow passages), where 1 m doors
//! of human buildings would be closed to it.
//!
//! The difficulty sets the straight start-goal distance (at most [`MAX_DISTANCE_M`]) and the
//! detour, the ratio of the shortest route (A* on the connectivity grid) to that distance;
//! map sides grow with the distance, from 20 m to 100 m. A drawn map that has no such start
//! and goal is redrawn at most [`MAP_TRIES`] times; then [`LayoutFamily::generate`] returns
//! [`LayoutError::Unconnectable`] naming the layout.
//!
//! Seeds: the random stream of a layout is keyed by its set ([`LayoutSet`]: training,
//! validation or test), its family and its index, written into the ChaCha8 key itself, so
//! no index of the training set can ever draw a validation or test layout.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use crate::family::LayoutFamily;
use crate::mapgen::{Canvas, MapKind, TrainingMap, TrainingMapConfig};
use crate::world::StaticWorld;
use nav_plan::grid::GridError;
use nav_plan::planner::{CoarsePlanner, PlannerConfig, disc_clear, dist, path_length};

/// Longest straight start-goal distance a difficulty may ask for, in metres.
pub const MAX_DISTANCE_M: f32 = 60.0;
/// Shortest straight start-goal distance a difficulty may ask for, in metres.
pub const MIN_DISTANCE_M: f32 = 5.0;
/// Largest route-to-straight-line ratio a difficulty may ask for.
pub const MAX_DETOUR: f32 = 5.0;
/// Maps drawn for one layout before [`LayoutFamily::generate`] gives up.
pub const MAP_TRIES: usize = 8;
/// Starts tried on one map.
const START_TRIES: usize = 6;
/// Goals tried for one start.
const GOAL_TRIES: usize = 8;
/// The wall lattice and the thickness of walls, in metres.
const WALL: f32 = 0.5;
/// Width of doors and narrow passages: the narrowest the connectivity grid lets through.
const DOOR: f32 = 2.0;
/// Smallest and largest map side in metres.
const SIDE: [f32; 2] = [20.0, 100.0];
/// A dead end's route gets at least this much farther from the goal than its start is (m).
const AWAY_M: f32 = 2.0;
/// Extra clearance at the start (m), so that the footprint is clear at every heading.
const START_MARGIN: f32 = 0.2;

/// Which set a layout belongs to; part of its random key, so the sets never share a layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayoutSet {
    /// Layouts that training may draw.
    Training,
    /// Held-out layouts for tuning.
    Validation,
    /// Held-out layouts for the final measurement.
    Test,
}

impl LayoutSet {
    /// Its name in files (`training`, `validation`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Training => "training",
            Self::Validation => "validation",
            Self::Test => "test",
        }
    }
}

/// The seed of one layout: its set and its index within the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct LayoutSeed {
    /// The set.
    pub set: LayoutSet,
    /// Index within the set.
    pub index: u64,
}

impl LayoutSeed {
    /// The random stream of `family`'s layout of this seed: the set, the family and the index
    /// are written into the ChaCha8 key, so different seeds never share a stream.
    pub fn rng(self, family: LayoutFamily) -> ChaCha8Rng {
        let mut key = [0u8; 32];
        key[..16].copy_from_slice(b"nav-sim layout\0\0");
        key[16] = self.set as u8 + 1;
        key[17] = family as u8 + 1;
        key[24..].copy_from_slice(&self.index.to_le_bytes());
        ChaCha8Rng::from_seed(key)
    }
}

/// How hard a layout's task is: the straight start-goal distance and the detour of the
/// shortest route, as ranges `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Difficulty {
    /// Straight start-goal distance in metres, within
    /// [`MIN_DISTANCE_M`]..=[`MAX_DISTANCE_M`].
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub distance_m: [f32; 2],
    /// Route length over straight distance, within the family's
    /// [`LayoutFamily::detour_limits`].
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub detour: [f32; 2],
}

/// Why no layout came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    /// The difficulty cannot be met by the family.
    #[error("{family} layouts: impossible difficulty: {problem}")]
    Difficulty {
        /// The family asked for.
        family: LayoutFamily,
        /// What is wrong.
        problem: String,
    },
    /// No start and goal met the difficulty on any map drawn.
    #[error(
        "layout {name}: no start and goal {}-{} m apart with a route {}-{} times as long on any of {maps} maps drawn",
        difficulty.distance_m[0],
        difficulty.distance_m[1],
        difficulty.detour[0],
        difficulty.detour[1]
    )]
    Unconnectable {
        /// The layout's name ([`Layout::name`]).
        name: String,
        /// Maps drawn.
        maps: usize,
        /// The difficulty asked for.
        difficulty: Difficulty,
    },
    /// The grid could not be built.
    #[error(transparent)]
    Grid(#[from] GridError),
}

/// One generated layout: a map with start, goal and pedestrian count, and its route.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The family.
    pub family: LayoutFamily,
    /// The seed it was drawn from.
    pub seed: LayoutSeed,
    /// The difficulty asked for.
    pub difficulty: Difficulty,
    /// The map, start, goal and pedestrian count, as a training episode takes them
    /// (kind [`MapKind::Building`]).
    pub map: TrainingMap,
    /// Straight start-goal distance in metres.
    pub straight_m: f32,
    /// Length of the shortest route (A* on the connectivity grid) in metres.
    pub route_m: f32,
}

impl Layout {
    /// The layout's name: family, set and index (`office-test-7`).
    pub fn name(&self) -> String {
        layout_name(self.family, self.seed)
    }
}

fn layout_name(family: LayoutFamily, seed: LayoutSeed) -> String {
    format!("{family}-{}-{}", seed.set.name(), seed.index)
}

/// A layout with its precomputed world, ready for episodes (`EnvSource::Layout`): every
/// episode runs on the same map from the same start to the same goal, with wandering
/// pedestrians drawn from the episode seed.
#[derive(Debug)]
pub struct LayoutWorld {
    /// The layout.
    pub layout: Layout,
    /// Its map, precomputed.
    pub world: Arc<StaticWorld>,
    /// Goal reached within this distance (m).
    pub goal_radius: f32,
    /// Step limit of an episode.
    pub max_steps: usize,
}

impl LayoutWorld {
    /// Precomputes the world of `layout` with the pedestrians' `planner`.
    pub fn new(
        layout: Layout,
        planner: &PlannerConfig,
        goal_radius: f32,
        max_steps: usize,
    ) -> Self {
        let world = Arc::new(StaticWorld::new(layout.map.grid.clone(), planner));
        Self {
            layout,
            world,
            goal_radius,
            max_steps,
        }
    }
}

impl LayoutFamily {
    /// The detours `[low, high]` the family can give: a difficulty's detour range must
    /// overlap it.
    pub fn detour_limits(self) -> [f32; 2] {
        match self {
            Self::Office | Self::Warehouse | Self::Narrow => [1.0, 3.0],
            Self::DeadEnd => [1.5, MAX_DETOUR],
            Self::Hall => [1.0, 1.6],
            Self::Maze => [1.0, MAX_DETOUR],
        }
    }

    /// Range `[low, high]` of the pedestrian count, inclusive.
    pub fn pedestrians(self) -> [usize; 2] {
        match self {
            Self::Office | Self::Warehouse => [3, 8],
            Self::DeadEnd => [2, 6],
            Self::Hall => [6, 14],
            Self::Maze | Self::Narrow => [2, 5],
        }
    }

    /// Checks `difficulty` against the limits and the family's detours.
    pub fn check(self, difficulty: &Difficulty) -> Result<(), LayoutError> {
        let problem = |problem: String| {
            Err(LayoutError::Difficulty {
                family: self,
                problem,
            })
        };
        let [lo, hi] = difficulty.distance_m;
        if !(lo.is_finite() && hi.is_finite() && MIN_DISTANCE_M <= lo && lo <= hi) {
            return problem(format!(
                "distance_m [{lo}, {hi}] must be finite with {MIN_DISTANCE_M} <= low <= high"
            ));
        }
        if hi > MAX_DISTANCE_M {
            return problem(format!(
                "distance_m [{lo}, {hi}] reaches beyond {MAX_DISTANCE_M} m"
            ));
        }
        let [dlo, dhi] = difficulty.detour;
        if !(dlo.is_finite() && dhi.is_finite() && 1.0 <= dlo && dlo <= dhi && dhi <= MAX_DETOUR) {
            return problem(format!(
                "detour [{dlo}, {dhi}] must be finite with 1 <= low <= high <= {MAX_DETOUR}"
            ));
        }
        let [flo, fhi] = self.detour_limits();
        if dhi < flo || dlo > fhi {
            return problem(format!(
                "detour [{dlo}, {dhi}] lies outside the [{flo}, {fhi}] that {self} layouts give"
            ));
        }
        Ok(())
    }

    /// Draws the layout of `seed` under `difficulty`: the same seed and difficulty give the
    /// same layout. Errors when the difficulty is impossible, or when no map of [`MAP_TRIES`]
    /// has a start and goal that meet it.
    pub fn generate(
        self,
        seed: LayoutSeed,
        difficulty: &Difficulty,
    ) -> Result<Layout, LayoutError> {
        self.check(difficulty)?;
        let mut rng = seed.rng(self);
        place(
            self,
            seed,
            difficulty,
            MAP_TRIES,
            &mut rng,
            &mut |rng: &mut ChaCha8Rng| self.draw(rng, difficulty),
        )
    }

    /// One map of the family, sized for the difficulty's longest distance.
    fn draw(self, rng: &mut ChaCha8Rng, difficulty: &Difficulty) -> Canvas {
        let far = difficulty.distance_m[1];
        match self {
            Self::Office => office(rng, far),
            Self::Warehouse => warehouse(rng, far),
            Self::DeadEnd => dead_end(rng, far),
            Self::Hall => hall(rng, far),
            Self::Maze => maze(rng, far),
            Self::Narrow => narrow(rng, far),
        }
    }
}

/// Buildings of the layout families as training maps: a share of the training episodes runs
/// on a fresh layout of the `training` set (never a validation or test layout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingBuildings {
    /// Probability that a training episode runs in a building (0, the paper's setup, turns
    /// buildings off and leaves the training maps' random streams as they were).
    pub ratio: f32,
    /// The families drawn from, uniformly.
    pub families: Vec<LayoutFamily>,
    /// Straight start-goal distance range in metres.
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub distance_m: [f32; 2],
    /// Detour range; each family uses its overlap with [`LayoutFamily::detour_limits`].
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub detour: [f32; 2],
}

impl Default for TrainingBuildings {
    fn default() -> Self {
        Self {
            ratio: 0.0,
            families: LayoutFamily::ALL.to_vec(),
            distance_m: [10.0, 25.0],
            detour: [1.0, 2.5],
        }
    }
}

/// Layouts of the training set drawn before [`TrainingBuildings::draw`] gives up.
const TRAINING_LAYOUT_TRIES: usize = 4;

impl TrainingBuildings {
    /// Checks the settings; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.ratio) {
            return Err(format!("ratio = {}: must lie in [0, 1]", self.ratio));
        }
        if self.ratio > 0.0 && self.families.is_empty() {
            return Err("families: empty, but ratio is above 0".into());
        }
        for &family in &self.families {
            family
                .check(&self.difficulty(family))
                .map_err(|e| format!("distance_m / detour: {e}"))?;
        }
        Ok(())
    }

    /// The difficulty `family` is drawn under: the distance, and the detour clipped to what
    /// the family gives.
    fn difficulty(&self, family: LayoutFamily) -> Difficulty {
        let [flo, fhi] = family.detour_limits();
        let [lo, hi] = self.detour;
        Difficulty {
            distance_m: self.distance_m,
            detour: [lo.max(flo).min(fhi), hi.min(fhi).max(flo)],
        }
    }

    /// Draws a training building from `rng`: a family, then layouts of the training set
    /// until one meets the difficulty (at most [`TRAINING_LAYOUT_TRIES`]).
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> Result<Layout, LayoutError> {
        let family = self.families[rng.random_range(0..self.families.len())];
        let difficulty = self.difficulty(family);
        let mut tries = 1;
        loop {
            let seed = LayoutSeed {
                set: LayoutSet::Training,
                index: rng.random(),
            };
            match family.generate(seed, &difficulty) {
                Err(LayoutError::Unconnectable { .. }) if tries < TRAINING_LAYOUT_TRIES => {
                    tries += 1;
                }
                result => return result,
            }
        }
    }
}

/// The connectivity grid of the layouts: the training maps' cell and robot clearance,
/// shortest paths.
fn connectivity() -> (PlannerConfig, f32, f32) {
    let maps = TrainingMapConfig::default();
    let planner = PlannerConfig {
        cell: maps.planner_cell,
        inflation: maps.robot_clearance,
        waypoint_every: 1,
        heuristic_weight: 1.0,
    };
    (planner, maps.robot_clearance, maps.resolution)
}

/// Draws maps with `draw` until one has a start and goal that meet `difficulty`, at most
/// `maps` times.
fn place(
    family: LayoutFamily,
    seed: LayoutSeed,
    difficulty: &Difficulty,
    maps: usize,
    rng: &mut ChaCha8Rng,
    draw: &mut dyn FnMut(&mut ChaCha8Rng) -> Canvas,
) -> Result<Layout, LayoutError> {
    let (planner_cfg, clearance, _) = connectivity();
    for _ in 0..maps {
        let grid = draw(rng).into_grid()?;
        let planner = CoarsePlanner::new(&grid, &planner_cfg);
        let found = (0..START_TRIES).find_map(|_| {
            let start = planner.random_free_point(rng, None)?;
            if !disc_clear(&grid, start, clearance + START_MARGIN) {
                return None;
            }
            let (goal, route_m) = goal_for(family, difficulty, &grid, &planner, start, rng)?;
            Some((start, goal, route_m))
        });
        if let Some((start, goal, route_m)) = found {
            let start_heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let [lo, hi] = family.pedestrians();
            let pedestrians = rng.random_range(lo..=hi);
            return Ok(Layout {
                family,
                seed,
                difficulty: *difficulty,
                map: TrainingMap {
                    kind: MapKind::Building(family),
                    grid,
                    start,
                    start_heading,
                    goal,
                    pedestrians,
                },
                straight_m: dist(start, goal),
                route_m,
            });
        }
    }
    Err(LayoutError::Unconnectable {
        name: layout_name(family, seed),
        maps,
        difficulty: *difficulty,
    })
}

/// A goal for `start` that meets the difficulty (and, for dead ends, whose route first leads
/// away from it), with its route length; from one search over every cell.
fn goal_for(
    family: LayoutFamily,
    difficulty: &Difficulty,
    grid: &nav_plan::grid::OccupancyGrid,
    planner: &CoarsePlanner,
    start: [f32; 2],
    rng: &mut ChaCha8Rng,
) -> Option<([f32; 2], f32)> {
    let [lo, hi] = difficulty.distance_m;
    let [dlo, dhi] = difficulty.detour;
    let candidates: Vec<[f32; 2]> = planner
        .path_lengths_from(start)?
        .into_iter()
        .filter(|&(p, length)| {
            let straight = dist(start, p);
            (lo..=hi).contains(&straight) && (dlo * straight..=dhi * straight).contains(&length)
        })
        .map(|(p, _)| p)
        .collect();
    if candidates.is_empty() {
        return None;
    }
    let clearance = planner.config().inflation;
    (0..GOAL_TRIES).find_map(|_| {
        let goal = candidates[rng.random_range(0..candidates.len())];
        if !disc_clear(grid, goal, clearance) {
            return None;
        }
        let route = planner.path(start, goal)?;
        let route_m = path_length(start, &route);
        let straight = dist(start, goal);
        // The search and A* agree on lengths; the check guards the route actually reported.
        let detour_ok = route_m + 1e-3 >= dlo * straight && route_m <= dhi * straight + 1e-3;
        let away = family != LayoutFamily::DeadEnd
            || route.iter().any(|&p| dist(p, goal) > straight + AWAY_M);
        (detour_ok && away).then_some((goal, route_m))
    })
}

/// A multiple of the wall lattice drawn from `[lo, hi]` (`lo` rounded up when the range holds
/// none).
fn lattice(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> f32 {
    let (a, b) = ((lo / WALL).ceil() as i64, (hi / WALL).floor() as i64);
    if b <= a {
        a as f32 * WALL
    } else {
        rng.random_range(a..=b) as f32 * WALL
    }
}

/// A map side drawn from `[lo, hi]` metres, kept within [`SIDE`].
fn side(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> f32 {
    let lo = lo.clamp(SIDE[0], SIDE[1]);
    lattice(rng, lo, hi.clamp(lo, SIDE[1]))
}

/// A free `width` x `height` map inside a border wall.
fn walled(width: f32, height: f32) -> Canvas {
    let mut canvas = Canvas::new(width, height, connectivity().2, true);
    canvas.fill([WALL, WALL], [width - WALL, height - WALL], false);
    canvas
}

/// Solid wall, to carve rooms and corridors from.
fn solid(width: f32, height: f32) -> Canvas {
    Canvas::new(width, height, connectivity().2, true)
}

fn carve(canvas: &mut Canvas, x: [f32; 2], y: [f32; 2]) {
    canvas.fill([x[0], y[0]], [x[1], y[1]], false);
}

fn block(canvas: &mut Canvas, x: [f32; 2], y: [f32; 2]) {
    canvas.fill([x[0], y[0]], [x[1], y[1]], true);
}

/// Rooms in strips between corridors; a spine joins the corridors.
fn office(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let width = side(rng, far * 0.9 + 8.0, far * 1.2 + 14.0);
    let corridor = lattice(rng, 2.5, 3.5);
    let depth = lattice(rng, 4.0, 6.5);
    let strip = depth + WALL;
    let height_of = |k: usize| WALL + (k + 1) as f32 * strip + k as f32 * (corridor + WALL);
    let mut corridors = (1..=6).find(|&k| height_of(k) >= SIDE[0]).unwrap_or(6);
    corridors += rng.random_range(0..=1usize);
    while corridors > 1 && height_of(corridors) > SIDE[1] {
        corridors -= 1;
    }
    let height = height_of(corridors);
    let mut canvas = solid(width, height);
    let spine_left = corridors > 1 && rng.random::<bool>();
    let spine_right = corridors > 1 && (!spine_left || rng.random::<f32>() < 0.3);
    let corridor_y = |k: usize| WALL + (k + 1) as f32 * strip + k as f32 * (corridor + WALL);
    for k in 0..corridors {
        let y = corridor_y(k);
        carve(&mut canvas, [WALL, width - WALL], [y, y + corridor]);
    }
    let (first, last) = (corridor_y(0), corridor_y(corridors - 1) + corridor);
    if spine_left {
        carve(&mut canvas, [WALL, WALL + corridor], [first, last]);
    }
    if spine_right {
        carve(
            &mut canvas,
            [width - WALL - corridor, width - WALL],
            [first, last],
        );
    }
    let x_lo = if spine_left {
        2.0 * WALL + corridor
    } else {
        WALL
    };
    let x_hi = width
        - if spine_right {
            2.0 * WALL + corridor
        } else {
            WALL
        };
    for j in 0..=corridors {
        let y = if j == 0 {
            WALL
        } else {
            corridor_y(j - 1) + corridor + WALL
        };
        let mut x = x_lo;
        while x + 4.0 <= x_hi {
            let mut room = lattice(rng, 4.0, 7.0);
            if x_hi - (x + room) < 4.0 + WALL {
                room = x_hi - x;
            }
            carve(&mut canvas, [x, x + room], [y, y + depth]);
            let up = j == 0 || (j < corridors && rng.random::<bool>());
            let door = lattice(rng, x, x + room - DOOR);
            let wall_y = if up {
                [y + depth, y + depth + WALL]
            } else {
                [y - WALL, y]
            };
            carve(&mut canvas, [door, door + DOOR], wall_y);
            if x + room < x_hi && rng.random::<f32>() < 0.3 {
                let side_door = lattice(rng, y, y + depth - DOOR);
                carve(
                    &mut canvas,
                    [x + room, x + room + WALL],
                    [side_door, side_door + DOOR],
                );
            }
            x += room + WALL;
        }
    }
    canvas
}

/// Parallel racks with aisles; some rows run into a side wall; cross aisles cut through.
fn warehouse(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let width = side(rng, far + 10.0, far * 1.3 + 16.0);
    let height = side(rng, far * 0.6 + 8.0, far * 0.9 + 12.0);
    let mut canvas = walled(width, height);
    let end = lattice(rng, 3.0, 4.5);
    let rack = lattice(rng, 1.0, 1.5);
    let aisle = lattice(rng, 2.5, 3.5);
    let mut y = WALL + aisle;
    while y + rack + aisle <= height - WALL {
        let (mut x0, mut x1) = (WALL + end, width - WALL - end);
        match rng.random_range(0..10u32) {
            0 | 1 => x0 = WALL,
            2 | 3 => x1 = width - WALL,
            _ => {}
        }
        block(&mut canvas, [x0, x1], [y, y + rack]);
        y += rack + aisle;
    }
    let crossings = rng.random_range(0..=2u32);
    for _ in 0..crossings {
        let cross = lattice(rng, 3.0, 4.0);
        let x = lattice(rng, WALL + end + 4.0, width - WALL - end - 4.0 - cross);
        carve(&mut canvas, [x, x + cross], [WALL, height - WALL]);
    }
    canvas
}

/// A serpentine: lanes joined alternately at the right and the left end.
fn dead_end(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let lane = lattice(rng, 3.0, 4.0);
    let length = lattice(
        rng,
        (far * 0.6).max(SIDE[0]),
        (far * 1.1 + 6.0).clamp(SIDE[0], 96.0),
    );
    let lanes = rng.random_range(3..=6usize);
    let opening = lattice(rng, 2.5, 3.5);
    let width = length + 2.0 * WALL;
    let height = 2.0 * WALL + lanes as f32 * lane + (lanes - 1) as f32 * WALL;
    let mut canvas = walled(width, height);
    for j in 0..lanes - 1 {
        let y = WALL + (j + 1) as f32 * lane + j as f32 * WALL;
        let x = if j % 2 == 0 {
            [WALL, width - WALL - opening]
        } else {
            [WALL + opening, width - WALL]
        };
        block(&mut canvas, x, [y, y + WALL]);
    }
    canvas
}

/// An open hall: a jittered grid of pillars, some missing, and a few pieces of furniture.
fn hall(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let width = side(rng, far * 0.85 + 6.0, far * 1.1 + 10.0);
    let height = side(rng, far * 0.55 + 6.0, far * 0.9 + 10.0);
    let mut canvas = walled(width, height);
    let spacing = lattice(rng, 4.0, 7.0);
    let pillar = lattice(rng, 0.5, 1.0);
    let mut y = WALL + spacing / 2.0;
    while y + pillar < height - WALL - 2.0 {
        let mut x = WALL + spacing / 2.0;
        while x + pillar < width - WALL - 2.0 {
            if rng.random::<f32>() >= 0.15 {
                let px = lattice(rng, x - WALL, x + WALL);
                let py = lattice(rng, y - WALL, y + WALL);
                block(&mut canvas, [px, px + pillar], [py, py + pillar]);
            }
            x += spacing;
        }
        y += spacing;
    }
    for _ in 0..rng.random_range(0..=5u32) {
        let (w, h) = (lattice(rng, 1.0, 3.0), lattice(rng, 0.5, 1.5));
        let x = lattice(rng, 3.0, width - 3.0 - w);
        let y = lattice(rng, 3.0, height - 3.0 - h);
        block(&mut canvas, [x, x + w], [y, y + h]);
    }
    canvas
}

/// A depth-first maze of square cells with a few walls knocked out.
fn maze(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let cell = lattice(rng, 3.0, 3.5);
    let count = |len: f32| ((len / cell).round() as usize).clamp(4, 28);
    let nx = count(side(rng, far * 0.9 + 6.0, far * 1.1 + 8.0));
    let ny = count(side(rng, far * 0.6 + 6.0, far * 0.9 + 8.0));
    let mut canvas = solid(nx as f32 * cell + WALL, ny as f32 * cell + WALL);
    let interior = |i: usize, j: usize| {
        (
            [i as f32 * cell + WALL, (i + 1) as f32 * cell],
            [j as f32 * cell + WALL, (j + 1) as f32 * cell],
        )
    };
    // Knocks out the wall between cell (i, j) and its neighbour east (`east`) or north.
    let open = |canvas: &mut Canvas, i: usize, j: usize, east: bool| {
        let (x, y) = interior(i, j);
        if east {
            carve(canvas, [x[1], x[1] + WALL], y);
        } else {
            carve(canvas, x, [y[1], y[1] + WALL]);
        }
    };
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = interior(i, j);
            carve(&mut canvas, x, y);
        }
    }
    let mut visited = vec![false; nx * ny];
    let first = (rng.random_range(0..nx), rng.random_range(0..ny));
    visited[first.1 * nx + first.0] = true;
    let mut stack = vec![first];
    while let Some(&(i, j)) = stack.last() {
        let mut next = Vec::with_capacity(4);
        if i + 1 < nx && !visited[j * nx + i + 1] {
            next.push((i + 1, j));
        }
        if i > 0 && !visited[j * nx + i - 1] {
            next.push((i - 1, j));
        }
        if j + 1 < ny && !visited[(j + 1) * nx + i] {
            next.push((i, j + 1));
        }
        if j > 0 && !visited[(j - 1) * nx + i] {
            next.push((i, j - 1));
        }
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (a, b) = next[rng.random_range(0..next.len())];
        visited[b * nx + a] = true;
        open(&mut canvas, i.min(a), j.min(b), b == j);
        stack.push((a, b));
    }
    let braid = rng.random_range(0.05..0.2f32);
    for j in 0..ny {
        for i in 0..nx {
            if i + 1 < nx && rng.random::<f32>() < braid {
                open(&mut canvas, i, j, true);
            }
            if j + 1 < ny && rng.random::<f32>() < braid {
                open(&mut canvas, i, j, false);
            }
        }
    }
    canvas
}

/// Chambers in a row, each wall between two of them pierced by one narrow passage; some
/// chambers hold boxes.
fn narrow(rng: &mut ChaCha8Rng, far: f32) -> Canvas {
    let target = side(rng, far + 6.0, far * 1.2 + 10.0);
    let height = lattice(rng, 12.0, 22.0);
    let (mut chambers, mut passages) = (Vec::new(), Vec::new());
    let mut x = WALL;
    loop {
        let chamber = lattice(rng, 6.0, 11.0);
        chambers.push([x, x + chamber]);
        x += chamber;
        if x + WALL >= target {
            break;
        }
        let thickness = lattice(rng, 0.5, 2.0);
        let gap = lattice(rng, DOOR, 2.5);
        let py = lattice(rng, WALL, height - WALL - gap);
        passages.push(([x, x + thickness], [py, py + gap]));
        x += thickness;
    }
    let width = x + WALL;
    let mut canvas = solid(width, height);
    for &c in &chambers {
        carve(&mut canvas, c, [WALL, height - WALL]);
    }
    for &(px, py) in &passages {
        carve(&mut canvas, px, py);
    }
    for c in &chambers {
        for _ in 0..rng.random_range(0..=2u32) {
            let (w, h) = (lattice(rng, 1.0, 2.0), lattice(rng, 1.0, 2.0));
            if c[1] - c[0] < w + 4.0 {
                continue;
            }
            let bx = lattice(rng, c[0] + 2.0, c[1] - 2.0 - w);
            let by = lattice(rng, WALL + 2.0, height - WALL - 2.0 - h);
            block(&mut canvas, [bx, bx + w], [by, by + h]);
        }
    }
    canvas
}

#[cfg(test)]
mod tests {
    use super::*;
    use nav_plan::grid::OccupancyGrid;

    fn seed(set: LayoutSet, index: u64) -> LayoutSeed {
        LayoutSeed { set, index }
    }

    fn difficulty(distance_m: [f32; 2], detour: [f32; 2]) -> Difficulty {
        Difficulty { distance_m, detour }
    }

    /// A difficulty every family can meet.
    fn moderate(family: LayoutFamily) -> Difficulty {
        match family {
            LayoutFamily::DeadEnd => difficulty([8.0, 20.0], [1.5, 4.0]),
            LayoutFamily::Hall => difficulty([10.0, 20.0], [1.0, 1.3]),
            _ => difficulty([10.0, 20.0], [1.0, 2.5]),
        }
    }

    #[test]
    fn every_family_meets_its_difficulty_with_a_connected_start_and_goal() {
        let (planner_cfg, clearance, _) = connectivity();
        for family in LayoutFamily::ALL {
            let d = moderate(family);
            for index in 0..3 {
                let layout = family
                    .generate(seed(LayoutSet::Test, index), &d)
                    .unwrap_or_else(|e| panic!("{e}"));
                let map = &layout.map;
                let name = layout.name();
                assert_eq!(map.kind, MapKind::Building(family));
                let [w, h] = map.grid.extent();
                assert!(
                    w.max(h) >= SIDE[0] && w.max(h) <= SIDE[1],
                    "{name}: {w} x {h}"
                );
                let straight = dist(map.start, map.goal);
                assert!(
                    (d.distance_m[0]..=d.distance_m[1]).contains(&straight),
                    "{name}"
                );
                assert_eq!(straight, layout.straight_m);
                let ratio = layout.route_m / straight;
                assert!(
                    ratio >= d.detour[0] - 1e-3 && ratio <= d.detour[1] + 1e-3,
                    "{name}: detour {ratio}"
                );
                assert!(disc_clear(&map.grid, map.start, clearance + START_MARGIN));
                assert!(disc_clear(&map.grid, map.goal, clearance));
                let planner = CoarsePlanner::new(&map.grid, &planner_cfg);
                let route = planner.path(map.start, map.goal).expect("connected");
                assert!((path_length(map.start, &route) - layout.route_m).abs() < 1e-3);
                let [lo, hi] = family.pedestrians();
                assert!((lo..=hi).contains(&map.pedestrians), "{name}");
                if family == LayoutFamily::DeadEnd {
                    assert!(route.iter().any(|&p| dist(p, map.goal) > straight + AWAY_M));
                }
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_layout_and_the_sets_differ() {
        for family in LayoutFamily::ALL {
            let d = moderate(family);
            let a = family.generate(seed(LayoutSet::Test, 4), &d).unwrap();
            assert_eq!(a, family.generate(seed(LayoutSet::Test, 4), &d).unwrap());
            let b = family.generate(seed(LayoutSet::Training, 4), &d).unwrap();
            assert_ne!(
                a.map, b.map,
                "{family}: training index 4 drew the test layout"
            );
            let c = family.generate(seed(LayoutSet::Test, 5), &d).unwrap();
            assert_ne!(a.map, c.map, "{family}");
        }
    }

    #[test]
    fn the_random_keys_of_sets_families_and_indices_are_distinct() {
        use rand::Rng;
        let mut firsts = std::collections::HashSet::new();
        for set in [LayoutSet::Training, LayoutSet::Validation, LayoutSet::Test] {
            for family in LayoutFamily::ALL {
                for index in [0, 1, u64::MAX] {
                    assert!(firsts.insert(seed(set, index).rng(family).next_u64()));
                }
            }
        }
    }

    #[test]
    fn longer_distances_give_larger_maps() {
        for family in LayoutFamily::ALL {
            let near = difficulty([6.0, 10.0], moderate(family).detour);
            let far = difficulty([32.0, 40.0], moderate(family).detour);
            let area = |d: &Difficulty| {
                let l = family.generate(seed(LayoutSet::Validation, 1), d).unwrap();
                let [w, h] = l.map.grid.extent();
                assert!(l.straight_m >= d.distance_m[0] && l.straight_m <= d.distance_m[1]);
                w * h
            };
            assert!(area(&far) > area(&near), "{family}");
        }
    }

    #[test]
    fn impossible_difficulties_are_rejected_naming_the_problem() {
        let cases = [
            (
                LayoutFamily::Office,
                difficulty([10.0, 65.0], [1.0, 2.0]),
                "beyond 60",
            ),
            (
                LayoutFamily::Office,
                difficulty([20.0, 10.0], [1.0, 2.0]),
                "low <= high",
            ),
            (
                LayoutFamily::Maze,
                difficulty([2.0, 10.0], [1.0, 2.0]),
                "5 <= low",
            ),
            (
                LayoutFamily::Maze,
                difficulty([10.0, 20.0], [0.5, 2.0]),
                "1 <= low",
            ),
            (
                LayoutFamily::Maze,
                difficulty([10.0, f32::NAN], [1.0, 2.0]),
                "finite",
            ),
            (
                LayoutFamily::Hall,
                difficulty([10.0, 20.0], [2.0, 3.0]),
                "hall layouts",
            ),
            (
                LayoutFamily::DeadEnd,
                difficulty([10.0, 20.0], [1.0, 1.2]),
                "dead_end",
            ),
        ];
        for (family, d, expected) in cases {
            let e = family
                .generate(seed(LayoutSet::Test, 0), &d)
                .expect_err("rejected");
            let text = e.to_string();
            assert!(matches!(e, LayoutError::Difficulty { .. }), "{text}");
            assert!(text.contains(expected), "{text}");
        }
    }

    #[test]
    fn a_map_without_a_connected_pair_is_redrawn_a_bounded_number_of_times() {
        // Two sealed rooms 10 m apart: no start reaches a goal 8-9 m away.
        let mut draws = 0;
        let mut sealed = |_: &mut ChaCha8Rng| {
            draws += 1;
            let mut canvas = walled(24.0, 8.0);
            block(&mut canvas, [7.0, 17.0], [0.0, 8.0]);
            canvas
        };
        let d = difficulty([8.0, 9.0], [1.0, 3.0]);
        let s = seed(LayoutSet::Test, 3);
        let e = place(
            LayoutFamily::Narrow,
            s,
            &d,
            4,
            &mut s.rng(LayoutFamily::Narrow),
            &mut sealed,
        )
        .expect_err("unconnectable");
        assert_eq!(draws, 4);
        let text = e.to_string();
        assert!(
            text.contains("narrow-test-3") && text.contains("4 maps"),
            "{text}"
        );
        let grid: OccupancyGrid = walled(24.0, 8.0).into_grid().unwrap();
        assert_eq!(grid.extent(), [24.0, 8.0]);
    }
}
