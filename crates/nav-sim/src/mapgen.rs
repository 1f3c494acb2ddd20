//! Randomised training maps (the paper's Fig. 4): half indoor random-tree corridors, half
//! outdoor fields with small square obstacles, each with a robot start and goal.
//!
//! - Indoor: a `size` x `size` m block of wall in which a random tree grows from the centre.
//!   Each growth iteration draws a point, joins it to the nearest tree node (L1 distance) by an
//!   L-shaped pair of straight corridors (which bend first is a coin flip) and adds it to the
//!   tree; corridors are carved `corridor_width` metres wide. Width and iteration count are
//!   drawn once per map. This follows the random-tree generator of the reference (after
//!   arena-rosnav), in metres instead of 0.5 m blocks.
//! - Outdoor: a walled `size` x `size` m field with `obstacles` squares of side drawn in
//!   `obstacle_side`, at random places, kept apart from each other and from the border wall by
//!   at least one cell (the reference lets them overlap; apart, each is a separate obstacle).
//!
//! The robot start and goal are `goal_distance` apart, both have `robot_clearance` metres of
//! free space around them, and they are connected on a [`CoarsePlanner`] grid inflated by the
//! same clearance, by a path at most `max_detour` times their straight distance (the
//! reference's test against convoluted goals). Everything is drawn from the one `rng`, and every
//! search is bounded: a map that yields no start and goal is redrawn at most `map_tries` times,
//! then [`generate`] returns an error.
//!
//! The grid resolution is a config value, 0.1 m by default: the LiDAR casts against this grid
//! every step and the grid is rebuilt every episode, so a coarser grid makes both cheaper
//! (a quarter of the cells of the reference's 0.05 m), while corridor widths of 3 to 4 m and
//! obstacles of 0.3 to 1.0 m are still drawn to within a cell.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::family::LayoutFamily;
use nav_plan::grid::{GridError, OccupancyGrid};
use nav_plan::planner::{CoarsePlanner, PlannerConfig, disc_clear, dist, path_length};

/// Indoor (random-tree corridors) map settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IndoorConfig {
    /// Side of the square map in metres (reference: 50).
    pub size: f32,
    /// Range `[low, high]` of the corridor width in metres, drawn per map (reference: 3 to 4).
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub corridor_width: [f32; 2],
    /// Range `[low, high]` of tree growth iterations, drawn per map (reference: 80 to 150).
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub iterations: [usize; 2],
}

impl Default for IndoorConfig {
    fn default() -> Self {
        Self {
            size: 50.0,
            corridor_width: [3.0, 4.0],
            iterations: [80, 150],
        }
    }
}

/// Outdoor (walled field with square obstacles) map settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutdoorConfig {
    /// Side of the square map in metres, border wall included (reference: 20).
    pub size: f32,
    /// Thickness of the border wall in metres (reference: 0.25).
    pub wall_thickness: f32,
    /// Number of square obstacles (reference: 10).
    pub obstacles: usize,
    /// Range `[low, high]` of the obstacle side in metres (reference: 0.3 to 1.0).
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub obstacle_side: [f32; 2],
}

impl Default for OutdoorConfig {
    fn default() -> Self {
        Self {
            size: 20.0,
            wall_thickness: 0.25,
            obstacles: 10,
            obstacle_side: [0.3, 1.0],
        }
    }
}

/// Training map settings; `Default` gives the reference values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingMapConfig {
    /// Probability that a map is indoor (reference: 0.5).
    pub indoor_ratio: f32,
    /// Grid resolution in metres per cell.
    pub resolution: f32,
    /// Indoor map settings.
    pub indoor: IndoorConfig,
    /// Outdoor map settings.
    pub outdoor: OutdoorConfig,
    /// Range `[low, high]` of the pedestrian count, inclusive (reference: 5 to 15).
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub pedestrians: [usize; 2],
    /// Range `[low, high]` of the straight start-goal distance in metres (reference: 10 to 20).
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub goal_distance: [f32; 2],
    /// Free radius in metres around start and goal, also the inflation of the connectivity grid
    /// (the robot's footprint fits in a circle of about 0.8 m around its centre of rotation).
    pub robot_clearance: f32,
    /// Longest allowed path, as a multiple of the straight start-goal distance (reference: 2).
    pub max_detour: f32,
    /// Cell of the connectivity grid in metres (reference: 0.25).
    pub planner_cell: f32,
    /// Start-goal pairs drawn on one map before it is redrawn.
    pub start_goal_tries: usize,
    /// Maps drawn before [`generate`] gives up.
    pub map_tries: usize,
}

impl Default for TrainingMapConfig {
    fn default() -> Self {
        Self {
            indoor_ratio: 0.5,
            resolution: 0.1,
            indoor: IndoorConfig::default(),
            outdoor: OutdoorConfig::default(),
            pedestrians: [5, 15],
            goal_distance: [10.0, 20.0],
            robot_clearance: 0.8,
            max_detour: 2.0,
            planner_cell: 0.25,
            start_goal_tries: 200,
            map_tries: 20,
        }
    }
}

/// Which family a training map belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapKind {
    /// Random-tree corridors.
    Indoor,
    /// A walled field with square obstacles.
    Outdoor,
    /// A building of one of the layout families (`layouts`).
    Building(LayoutFamily),
}

/// One generated training episode layout.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingMap {
    /// Indoor or outdoor.
    pub kind: MapKind,
    /// The occupancy grid, origin at (0, 0).
    pub grid: OccupancyGrid,
    /// Robot start in metres.
    pub start: [f32; 2],
    /// Robot start heading in radians, in [-pi, pi).
    pub start_heading: f32,
    /// Robot goal in metres.
    pub goal: [f32; 2],
    /// How many pedestrians the episode should have.
    pub pedestrians: usize,
}

/// Why no training map came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapGenError {
    /// A config field is out of range.
    #[error("training map field `{field}` {problem}")]
    BadConfig {
        /// The field's name, dotted for nested tables.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// No usable start and goal on any of the maps drawn.
    #[error(
        "gave up after {maps} {kind:?} maps: found no start and goal {}-{} m apart with {clearance} m clearance and a path at most {detour} times as long",
        distance[0],
        distance[1]
    )]
    Exhausted {
        /// The kind of map drawn.
        kind: MapKind,
        /// Maps drawn.
        maps: usize,
        /// The distance range asked for.
        distance: [f32; 2],
        /// The clearance asked for.
        clearance: f32,
        /// The detour ratio allowed.
        detour: f32,
    },
    /// The grid could not be built.
    #[error(transparent)]
    Grid(#[from] GridError),
}

/// Largest map side in cells, so that a bad config cannot ask for an enormous grid.
const MAX_CELLS_PER_SIDE: f32 = 20_000.0;
/// Free margin in metres between the border and the edge of any indoor corridor.
const INDOOR_MARGIN: f32 = 0.5;
/// Tries at placing one outdoor obstacle.
const OBSTACLE_TRIES: usize = 1000;

impl TrainingMapConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), MapGenError> {
        let bad =
            |field: &'static str, problem: String| Err(MapGenError::BadConfig { field, problem });
        let positive = [
            ("resolution", self.resolution),
            ("indoor.size", self.indoor.size),
            ("outdoor.size", self.outdoor.size),
            ("planner_cell", self.planner_cell),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(
                    field,
                    format!("is {v}: it must be a positive finite number"),
                );
            }
        }
        for (field, size) in [
            ("indoor.size", self.indoor.size),
            ("outdoor.size", self.outdoor.size),
        ] {
            if size / self.resolution > MAX_CELLS_PER_SIDE {
                return bad(
                    field,
                    format!(
                        "is {size} m: over {MAX_CELLS_PER_SIDE} cells of {} m per side",
                        self.resolution
                    ),
                );
            }
        }
        let ranges = [
            ("indoor.corridor_width", self.indoor.corridor_width, 1e-6),
            ("outdoor.obstacle_side", self.outdoor.obstacle_side, 1e-6),
            ("goal_distance", self.goal_distance, 0.0),
        ];
        for (field, [lo, hi], least) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo >= least && lo <= hi) {
                return bad(
                    field,
                    format!("is [{lo}, {hi}]: it must be finite with {least} <= low <= high"),
                );
            }
        }
        let counts = [
            ("indoor.iterations", self.indoor.iterations),
            ("pedestrians", self.pedestrians),
        ];
        for (field, [lo, hi]) in counts {
            if lo > hi {
                return bad(field, format!("is [{lo}, {hi}]: low must not exceed high"));
            }
        }
        if !(0.0..=1.0).contains(&self.indoor_ratio) {
            return bad(
                "indoor_ratio",
                format!("is {}: it must lie in [0, 1]", self.indoor_ratio),
            );
        }
        let non_negative = [
            ("robot_clearance", self.robot_clearance),
            ("outdoor.wall_thickness", self.outdoor.wall_thickness),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("is {v}: it must be a finite number >= 0"));
            }
        }
        if !(self.max_detour.is_finite() && self.max_detour >= 1.0) {
            return bad(
                "max_detour",
                format!("is {}: it must be a finite number >= 1", self.max_detour),
            );
        }
        if self.indoor.size <= self.indoor.corridor_width[1] + 2.0 * INDOOR_MARGIN {
            return bad(
                "indoor.size",
                format!(
                    "is {} m: it must exceed the widest corridor plus {} m",
                    self.indoor.size,
                    2.0 * INDOOR_MARGIN
                ),
            );
        }
        for (field, v) in [
            ("start_goal_tries", self.start_goal_tries),
            ("map_tries", self.map_tries),
        ] {
            if v == 0 {
                return bad(field, "is 0: it must be at least 1".to_string());
            }
        }
        Ok(())
    }
}

/// Draws one training map with its robot start, goal and pedestrian count.
pub fn generate(cfg: &TrainingMapConfig, rng: &mut ChaCha8Rng) -> Result<TrainingMap, MapGenError> {
    cfg.validate()?;
    let kind = if rng.random::<f32>() < cfg.indoor_ratio {
        MapKind::Indoor
    } else {
        MapKind::Outdoor
    };
    let planner_cfg = PlannerConfig {
        cell: cfg.planner_cell,
        inflation: cfg.robot_clearance,
        waypoint_every: 1,
        heuristic_weight: 1.0,
    };
    for _ in 0..cfg.map_tries {
        let grid = if kind == MapKind::Indoor {
            indoor_grid(&cfg.indoor, cfg.resolution, rng)?
        } else {
            match outdoor_grid(&cfg.outdoor, cfg.resolution, rng)? {
                Some(grid) => grid,
                None => continue,
            }
        };
        let planner = CoarsePlanner::new(&grid, &planner_cfg);
        if let Some((start, goal)) = start_and_goal(cfg, &grid, &planner, rng) {
            let start_heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let [lo, hi] = cfg.pedestrians;
            let pedestrians = rng.random_range(lo..=hi);
            return Ok(TrainingMap {
                kind,
                grid,
                start,
                start_heading,
                goal,
                pedestrians,
            });
        }
    }
    Err(MapGenError::Exhausted {
        kind,
        maps: cfg.map_tries,
        distance: cfg.goal_distance,
        clearance: cfg.robot_clearance,
        detour: cfg.max_detour,
    })
}

/// A uniform draw from `[lo, hi]` (just `lo` when the range is a point).
pub(crate) fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f32; 2]) -> f32 {
    if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        lo
    }
}

/// Row-major cells of a rectangular map with its origin at (0, 0), and a way to set rectangles
/// of them (shared with the layout families of `layouts`).
pub(crate) struct Canvas {
    width: usize,
    height: usize,
    resolution: f32,
    cells: Vec<bool>,
}

impl Canvas {
    /// A `width_m` x `height_m` map of cells of `resolution` metres, all `occupied` or all free.
    pub(crate) fn new(width_m: f32, height_m: f32, resolution: f32, occupied: bool) -> Self {
        let (width, height) = (
            cells_per_side(width_m, resolution),
            cells_per_side(height_m, resolution),
        );
        Self {
            width,
            height,
            resolution,
            cells: vec![occupied; width * height],
        }
    }

    /// Sets cells whose centres lie in `[x0, x1] x [y0, y1]` (metres) to `occupied`.
    pub(crate) fn fill(&mut self, [x0, y0]: [f32; 2], [x1, y1]: [f32; 2], occupied: bool) {
        let range = |lo: f32, hi: f32, n: usize| {
            let first = (lo / self.resolution - 0.5).ceil().max(0.0) as usize;
            let last = ((hi / self.resolution - 0.5).floor() as i64).min(n as i64 - 1);
            (first, last)
        };
        let (cx0, cx1) = range(x0, x1, self.width);
        let (cy0, cy1) = range(y0, y1, self.height);
        if cx1 < cx0 as i64 || cy1 < cy0 as i64 {
            return;
        }
        for cy in cy0..=cy1 as usize {
            self.cells[cy * self.width + cx0..=cy * self.width + cx1 as usize].fill(occupied);
        }
    }

    /// The finished occupancy grid.
    pub(crate) fn into_grid(self) -> Result<OccupancyGrid, GridError> {
        OccupancyGrid::from_cells(
            self.width,
            self.height,
            self.resolution,
            [0.0, 0.0],
            self.cells,
        )
    }
}

fn cells_per_side(size: f32, resolution: f32) -> usize {
    ((size / resolution).round() as usize).max(1)
}

/// Random-tree corridors carved out of solid wall.
fn indoor_grid(
    cfg: &IndoorConfig,
    resolution: f32,
    rng: &mut ChaCha8Rng,
) -> Result<OccupancyGrid, GridError> {
    let mut canvas = Canvas::new(cfg.size, cfg.size, resolution, true);
    let width = uniform(rng, cfg.corridor_width);
    let [lo, hi] = cfg.iterations;
    let iterations = rng.random_range(lo..=hi);
    let half = width / 2.0;
    let margin = half + INDOOR_MARGIN;
    let mut nodes: Vec<[f32; 2]> = vec![[cfg.size / 2.0, cfg.size / 2.0]];
    canvas.fill(
        [nodes[0][0] - half, nodes[0][1] - half],
        [nodes[0][0] + half, nodes[0][1] + half],
        false,
    );
    for _ in 0..iterations {
        let q = [
            rng.random_range(margin..cfg.size - margin),
            rng.random_range(margin..cfg.size - margin),
        ];
        let near = *nodes
            .iter()
            .min_by(|a, b| {
                let la = (a[0] - q[0]).abs() + (a[1] - q[1]).abs();
                let lb = (b[0] - q[0]).abs() + (b[1] - q[1]).abs();
                la.total_cmp(&lb)
            })
            .unwrap_or(&q);
        let elbow = if rng.random::<bool>() {
            [q[0], near[1]]
        } else {
            [near[0], q[1]]
        };
        for (a, b) in [(near, elbow), (elbow, q)] {
            canvas.fill(
                [a[0].min(b[0]) - half, a[1].min(b[1]) - half],
                [a[0].max(b[0]) + half, a[1].max(b[1]) + half],
                false,
            );
        }
        nodes.push(q);
    }
    canvas.into_grid()
}

/// A walled field with separate square obstacles; `None` when they do not fit.
fn outdoor_grid(
    cfg: &OutdoorConfig,
    resolution: f32,
    rng: &mut ChaCha8Rng,
) -> Result<Option<OccupancyGrid>, GridError> {
    let n = cells_per_side(cfg.size, resolution);
    let wall = ((cfg.wall_thickness / resolution).ceil() as usize).min(n);
    let mut cells = vec![false; n * n];
    for iy in 0..n {
        for ix in 0..n {
            if ix < wall || iy < wall || ix >= n - wall || iy >= n - wall {
                cells[iy * n + ix] = true;
            }
        }
    }
    // Obstacles as cell squares (x, y, side), one free cell at least between any two of them
    // and between them and the wall.
    let mut placed: Vec<(usize, usize, usize)> = Vec::with_capacity(cfg.obstacles);
    for _ in 0..cfg.obstacles {
        let side = ((uniform(rng, cfg.obstacle_side) / resolution).round() as usize).max(1);
        let (lo, hi) = (wall + 1, n.saturating_sub(wall + 1 + side));
        if hi < lo {
            return Ok(None);
        }
        let spot = (0..OBSTACLE_TRIES).find_map(|_| {
            let (x, y) = (rng.random_range(lo..=hi), rng.random_range(lo..=hi));
            let apart = placed
                .iter()
                .all(|&(ox, oy, os)| x > ox + os || ox > x + side || y > oy + os || oy > y + side);
            apart.then_some((x, y))
        });
        let Some((x, y)) = spot else {
            return Ok(None);
        };
        for iy in y..y + side {
            cells[iy * n + x..iy * n + x + side].fill(true);
        }
        placed.push((x, y, side));
    }
    OccupancyGrid::from_cells(n, n, resolution, [0.0, 0.0], cells).map(Some)
}

/// A start and goal with clearance, the right distance apart, connected by a short enough path.
fn start_and_goal(
    cfg: &TrainingMapConfig,
    grid: &OccupancyGrid,
    planner: &CoarsePlanner,
    rng: &mut ChaCha8Rng,
) -> Option<([f32; 2], [f32; 2])> {
    let half = cfg.planner_cell / 2.0;
    let jittered = |rng: &mut ChaCha8Rng, near: Option<[f32; 2]>| {
        let c = planner.random_free_point(rng, near)?;
        let p = [
            c[0] + rng.random_range(-half..half),
            c[1] + rng.random_range(-half..half),
        ];
        (planner.is_free(p) && disc_clear(grid, p, cfg.robot_clearance)).then_some(p)
    };
    let [lo, hi] = cfg.goal_distance;
    for _ in 0..cfg.start_goal_tries {
        let Some(start) = jittered(rng, None) else {
            continue;
        };
        let Some(goal) = jittered(rng, Some(start)) else {
            continue;
        };
        let straight = dist(start, goal);
        if !(lo..=hi).contains(&straight) {
            continue;
        }
        let Some(path) = planner.path(start, goal) else {
            continue;
        };
        let length = path_length(start, &path);
        if length <= cfg.max_detour * straight {
            return Some((start, goal));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn seeded(seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed)
    }

    #[test]
    fn maps_meet_the_start_goal_rules_and_both_kinds_appear() {
        let cfg = TrainingMapConfig::default();
        let connect = PlannerConfig {
            inflation: cfg.robot_clearance,
            ..PlannerConfig::default()
        };
        let mut kinds = [0usize; 2];
        for seed in 0..12 {
            let map = generate(&cfg, &mut seeded(seed)).unwrap();
            kinds[usize::from(map.kind == MapKind::Outdoor)] += 1;
            let d = dist(map.start, map.goal);
            assert!((10.0..=20.0).contains(&d), "seed {seed}: distance {d}");
            assert!(disc_clear(&map.grid, map.start, cfg.robot_clearance));
            assert!(disc_clear(&map.grid, map.goal, cfg.robot_clearance));
            let planner = CoarsePlanner::new(&map.grid, &connect);
            assert!(planner.connected(map.start, map.goal), "seed {seed}");
            assert!((5..=15).contains(&map.pedestrians));
            assert!((-std::f32::consts::PI..std::f32::consts::PI).contains(&map.start_heading));
            let side = if map.kind == MapKind::Indoor {
                50.0
            } else {
                20.0
            };
            assert_eq!(map.grid.extent(), [side, side]);
        }
        assert!(kinds[0] > 0 && kinds[1] > 0, "kinds drawn: {kinds:?}");
    }

    #[test]
    fn same_seed_same_map() {
        let cfg = TrainingMapConfig::default();
        for seed in [7, 8] {
            assert_eq!(
                generate(&cfg, &mut seeded(seed)).unwrap(),
                generate(&cfg, &mut seeded(seed)).unwrap()
            );
        }
        assert_ne!(
            generate(&cfg, &mut seeded(7)).unwrap().grid,
            generate(&cfg, &mut seeded(8)).unwrap().grid
        );
    }

    /// 4-connected components of occupied cells, as (cell count, bounding box w, h, touches edge).
    fn occupied_components(g: &OccupancyGrid) -> Vec<(usize, usize, usize, bool)> {
        let (w, h) = (g.width(), g.height());
        let mut seen = vec![false; w * h];
        let mut out = Vec::new();
        for seed in 0..w * h {
            if seen[seed] || !g.cells()[seed] {
                continue;
            }
            seen[seed] = true;
            let mut stack = vec![seed];
            let (mut count, mut x0, mut x1, mut y0, mut y1) = (0, w, 0, h, 0);
            while let Some(i) = stack.pop() {
                count += 1;
                let (x, y) = (i % w, i / w);
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                let mut push = |j: usize| {
                    if g.cells()[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                };
                if x > 0 {
                    push(i - 1);
                }
                if x + 1 < w {
                    push(i + 1);
                }
                if y > 0 {
                    push(i - w);
                }
                if y + 1 < h {
                    push(i + w);
                }
            }
            let edge = x0 == 0 || y0 == 0 || x1 == w - 1 || y1 == h - 1;
            out.push((count, x1 - x0 + 1, y1 - y0 + 1, edge));
        }
        out
    }

    #[test]
    fn outdoor_maps_have_ten_separate_squares_of_the_right_size() {
        let cfg = TrainingMapConfig {
            indoor_ratio: 0.0,
            ..TrainingMapConfig::default()
        };
        for seed in 0..5 {
            let map = generate(&cfg, &mut seeded(seed)).unwrap();
            assert_eq!(map.kind, MapKind::Outdoor);
            let comps = occupied_components(&map.grid);
            let squares: Vec<_> = comps.iter().filter(|c| !c.3).collect();
            assert_eq!(comps.len() - squares.len(), 1, "one border wall");
            assert_eq!(squares.len(), 10, "seed {seed}: {comps:?}");
            for &&(count, w, h, _) in &squares {
                assert_eq!(w, h);
                assert_eq!(count, w * h, "filled square");
                let side = w as f32 * cfg.resolution;
                assert!((0.3 - 1e-4..=1.0 + 1e-4).contains(&side), "side {side}");
            }
        }
    }

    #[test]
    fn indoor_corridors_are_at_least_three_metres_wide() {
        let cfg = TrainingMapConfig {
            indoor_ratio: 1.0,
            ..TrainingMapConfig::default()
        };
        let map = generate(&cfg, &mut seeded(11)).unwrap();
        assert_eq!(map.kind, MapKind::Indoor);
        let g = &map.grid;
        // Every free cell lies inside some free 3 m x 3 m-ish corridor band: a free run of at
        // least 3 m through it along x or along y.
        let run = (3.0 / cfg.resolution) as usize - 1;
        let (w, h) = (g.width() as i64, g.height() as i64);
        let free_run = |x: i64, y: i64, dx: i64, dy: i64| {
            let steps = |s: i64| {
                (1..)
                    .take_while(|&k| !g.is_occupied(x + s * k * dx, y + s * k * dy))
                    .count()
            };
            1 + steps(1) + steps(-1)
        };
        let mut free = 0;
        for y in (0..h).step_by(7) {
            for x in (0..w).step_by(7) {
                if !g.is_occupied(x, y) {
                    free += 1;
                    let best = free_run(x, y, 1, 0).max(free_run(x, y, 0, 1));
                    assert!(best >= run, "cell ({x}, {y}): widest run {best}");
                }
            }
        }
        assert!(free > 100, "too few free cells: {free}");
    }

    #[test]
    fn impossible_requests_end_in_errors() {
        let far = TrainingMapConfig {
            indoor_ratio: 0.0,
            goal_distance: [40.0, 50.0],
            start_goal_tries: 5,
            map_tries: 3,
            ..TrainingMapConfig::default()
        };
        let e = generate(&far, &mut seeded(1)).unwrap_err();
        assert!(matches!(e, MapGenError::Exhausted { maps: 3, .. }), "{e}");
        let bad = TrainingMapConfig {
            goal_distance: [20.0, 10.0],
            ..TrainingMapConfig::default()
        };
        let e = generate(&bad, &mut seeded(1)).unwrap_err();
        assert!(e.to_string().contains("`goal_distance`"), "{e}");
        let crowded = TrainingMapConfig {
            indoor_ratio: 0.0,
            outdoor: OutdoorConfig {
                obstacles: 10_000,
                ..OutdoorConfig::default()
            },
            map_tries: 2,
            ..TrainingMapConfig::default()
        };
        assert!(generate(&crowded, &mut seeded(1)).is_err());
        assert!(toml::from_str::<TrainingMapConfig>("[indoor]\nsize = 40\nwidth = 3").is_err());
        let parsed: TrainingMapConfig = toml::from_str("[outdoor]\nobstacles = 4").unwrap();
        assert_eq!(parsed.outdoor.obstacles, 4);
        assert_eq!(parsed.indoor, IndoorConfig::default());
    }
}
