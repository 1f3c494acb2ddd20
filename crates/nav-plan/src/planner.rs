//! Global path planning on a coarse, inflated copy of an occupancy grid.
//!
//! The fine grid is downsampled to square cells of [`PlannerConfig::cell`] metres (0.25 m, as
//! the reference costmap): a coarse cell is *occupied* when any occupied fine cell overlaps it or
//! when it reaches outside the map, so coarse occupancy always covers the fine walls. A coarse
//! cell is *free* when no occupied coarse cell lies within [`PlannerConfig::inflation`] metres of
//! its centre (distance from the centre to the nearest point of the occupied cell's square).
//! Paths are found by A* (8-connected, no corner cutting) over free cells and thinned to one
//! waypoint every [`PlannerConfig::waypoint_every`] cells. The search runs over flat per-thread
//! arrays and pops cells in the same order as the `pathfinding` crate's `astar` (a test checks
//! that both return the same paths), at about 1.6x its speed. Connectivity is precomputed as
//! components of free cells, so [`CoarsePlanner::connected`] is a constant-time look-up.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::grid::OccupancyGrid;

/// Settings of the coarse planner; `Default` gives the reference values (A* weight aside).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Side of a coarse cell in metres (reference: 0.25).
    pub cell: f32,
    /// Clearance in metres that a free cell centre keeps from every obstacle (reference: 0.75).
    pub inflation: f32,
    /// Keep one waypoint every this many cells of an A* path (reference: 2).
    pub waypoint_every: usize,
    /// Weight on the A* heuristic: 1 finds shortest paths (as the reference); above 1 searches
    /// fewer cells for paths at most this many times longer than the shortest (weighted A*).
    /// Default 2: on indoor training maps it cuts the A* time by about 40 % for paths about 1 %
    /// longer (`examples/crowdbench.rs`); pedestrians need no shortest paths.
    pub heuristic_weight: f32,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            cell: 0.25,
            inflation: 0.75,
            waypoint_every: 2,
            heuristic_weight: 2.0,
        }
    }
}

/// A planner setting that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    /// `cell` is not a positive finite number.
    #[error("planner field `cell` is {0} m: it must be a positive finite number")]
    BadCell(f32),
    /// `inflation` is negative or not finite.
    #[error("planner field `inflation` is {0} m: it must be a finite number >= 0")]
    BadInflation(f32),
    /// `waypoint_every` is zero.
    #[error("planner field `waypoint_every` is 0: it must be at least 1")]
    BadWaypointEvery,
    /// `heuristic_weight` is outside [1, 10].
    #[error("planner field `heuristic_weight` is {0}: it must lie in [1, 10]")]
    BadHeuristicWeight(f32),
    /// `inflation` spans more than [`MAX_INFLATION_CELLS`] coarse cells.
    #[error(
        "planner field `inflation` is {inflation} m: it may span at most {MAX_INFLATION_CELLS} cells of {cell} m"
    )]
    InflationTooWide {
        /// The inflation in metres.
        inflation: f32,
        /// The coarse cell in metres.
        cell: f32,
    },
    /// The map would need more than [`MAX_PLANNER_CELLS`] coarse cells.
    #[error(
        "a map of {:.1} x {:.1} m needs {width:.0} x {height:.0} planner cells of {cell} m, more than the limit of {MAX_PLANNER_CELLS}",
        extent[0], extent[1]
    )]
    TooManyCells {
        /// The map's width and height in metres.
        extent: [f32; 2],
        /// The coarse cell in metres.
        cell: f32,
        /// Coarse cells along x it would need.
        width: f64,
        /// Coarse cells along y it would need.
        height: f64,
    },
}

/// Most coarse cells a planner may have: 4 Mi, a 512 m square at the default 0.25 m cell.
/// Building one at the limit peaks at about 70 MiB (17 bytes a cell, measured), and each
/// thread's A* buffers take 12 bytes a cell more; A* costs stay far below `u32::MAX`. The
/// shipped scenario maps need at most 0.2 Mi cells.
pub const MAX_PLANNER_CELLS: usize = 1 << 22;

/// Largest inflation, in coarse cells: the free-space test visits every cell this close to a
/// wall cell's neighbours, so its time grows with the square of this.
pub const MAX_INFLATION_CELLS: f32 = 64.0;

/// The coarse grid size for `extent` metres in cells of `cell` metres, or why there is none
/// within [`MAX_PLANNER_CELLS`]; computed without allocating anything.
fn coarse_size(extent: [f32; 2], cell: f32) -> Result<(usize, usize), PlannerError> {
    let along = |len: f32| (len / cell - 1e-4).ceil().max(1.0);
    let (width, height) = (along(extent[0]), along(extent[1]));
    let cells = f64::from(width) * f64::from(height);
    if cells.is_finite() && cells <= MAX_PLANNER_CELLS as f64 {
        Ok((width as usize, height as usize))
    } else {
        Err(PlannerError::TooManyCells {
            extent,
            cell,
            width: f64::from(width),
            height: f64::from(height),
        })
    }
}

impl PlannerConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), PlannerError> {
        if !(self.cell.is_finite() && self.cell > 0.0) {
            return Err(PlannerError::BadCell(self.cell));
        }
        if !(self.inflation.is_finite() && self.inflation >= 0.0) {
            return Err(PlannerError::BadInflation(self.inflation));
        }
        if self.inflation > MAX_INFLATION_CELLS * self.cell {
            return Err(PlannerError::InflationTooWide {
                inflation: self.inflation,
                cell: self.cell,
            });
        }
        if self.waypoint_every == 0 {
            return Err(PlannerError::BadWaypointEvery);
        }
        if !(self.heuristic_weight.is_finite() && (1.0..=10.0).contains(&self.heuristic_weight)) {
            return Err(PlannerError::BadHeuristicWeight(self.heuristic_weight));
        }
        Ok(())
    }
}

/// No free cell: the component label of blocked cells.
const BLOCKED: u32 = u32::MAX;
/// A* step costs (straight, diagonal) in thousandths of a cell.
const STRAIGHT: u32 = 1000;
const DIAGONAL: u32 = 1414;

/// The cost of the A* move `(dx, dy)`: [`DIAGONAL`] when both are non-zero, else [`STRAIGHT`].
fn move_cost(dx: i64, dy: i64) -> u32 {
    if dx != 0 && dy != 0 {
        DIAGONAL
    } else {
        STRAIGHT
    }
}

/// The entry cost of a cell that costs its length, in thousandths.
const UNIT_ENTRY_COST: u16 = 1000;
/// Entry costs are capped at this many times a cell's length.
pub const MAX_ENTRY_COST: f32 = 10.0;

/// The coarse inflated grid with its free-space components, ready for A* queries.
#[derive(Debug, Clone)]
pub struct CoarsePlanner {
    cfg: PlannerConfig,
    origin: [f32; 2],
    width: usize,
    height: usize,
    /// Coarse cell overlaps an occupied fine cell or the outside of the map.
    occupied: Vec<bool>,
    /// Chessboard distance, in cells, to the nearest occupied coarse cell (1 next to one).
    clearance: Vec<u16>,
    /// Index of an occupied coarse cell near-nearest to each cell's centre ([`BLOCKED`] when
    /// the grid has none), by two raster passes of nearest-site propagation.
    nearest_wall: Vec<u32>,
    /// Component label of each free cell, [`BLOCKED`] for cells that are not free.
    component: Vec<u32>,
    /// Free cells grouped by component: cells of component `c` are
    /// `component_cells[component_start[c]..component_start[c + 1]]`.
    component_cells: Vec<u32>,
    component_start: Vec<u32>,
    /// A* moves allowed from each cell, one bit per entry of [`MOVES`].
    moves: Vec<u8>,
    /// What entering each cell costs on a route, in thousandths of its length
    /// ([`UNIT_ENTRY_COST`] for every cell when empty); see [`CoarsePlanner::with_entry_costs`].
    entry_cost: Vec<u16>,
}

impl CoarsePlanner {
    /// Builds the coarse grid for `grid`, validating `cfg` first and checking that the grid
    /// stays within [`MAX_PLANNER_CELLS`] before allocating it.
    pub fn try_new(grid: &OccupancyGrid, cfg: &PlannerConfig) -> Result<Self, PlannerError> {
        cfg.validate()?;
        let size = coarse_size(grid.extent(), cfg.cell)?;
        Ok(Self::build(grid, *cfg, size))
    }

    /// Builds the coarse grid for `grid`. A config that fails [`PlannerConfig::validate`] is
    /// replaced field by field with safe values (cell: the grid resolution, inflation: 0,
    /// waypoint_every: 1, heuristic_weight: clamped to [1, 10], or 1 when not finite); a cell
    /// that would give more than [`MAX_PLANNER_CELLS`] cells is doubled until the grid fits,
    /// and the inflation is then capped at [`MAX_INFLATION_CELLS`] cells. Use
    /// [`CoarsePlanner::try_new`] to get an error instead.
    pub fn new(grid: &OccupancyGrid, cfg: &PlannerConfig) -> Self {
        let mut cell = if cfg.cell.is_finite() && cfg.cell > 0.0 {
            cfg.cell
        } else {
            grid.resolution()
        };
        // A grid's extent is finite, so doubling ends within the exponent range of f32.
        let size = loop {
            match coarse_size(grid.extent(), cell) {
                Ok(size) => break size,
                Err(_) => cell *= 2.0,
            }
        };
        let safe = PlannerConfig {
            cell,
            inflation: if cfg.inflation.is_finite() && cfg.inflation >= 0.0 {
                cfg.inflation.min(MAX_INFLATION_CELLS * cell)
            } else {
                0.0
            },
            waypoint_every: cfg.waypoint_every.max(1),
            heuristic_weight: if cfg.heuristic_weight.is_finite() {
                cfg.heuristic_weight.clamp(1.0, 10.0)
            } else {
                1.0
            },
        };
        Self::build(grid, safe, size)
    }

    /// Builds the coarse grid of `width x height` cells (from [`coarse_size`]) for `grid`.
    fn build(grid: &OccupancyGrid, cfg: PlannerConfig, (width, height): (usize, usize)) -> Self {
        let occupied = coarse_occupancy(grid, cfg.cell, width, height);
        let clearance = chessboard_clearance(&occupied, width, height);
        let nearest_wall = nearest_sites(&occupied, width, height);
        let mut planner = Self {
            cfg,
            origin: grid.origin(),
            width,
            height,
            occupied,
            clearance,
            nearest_wall,
            component: Vec::new(),
            component_cells: Vec::new(),
            component_start: Vec::new(),
            moves: Vec::new(),
            entry_cost: Vec::new(),
        };
        let free = planner.inflated_free();
        planner.label_components(&free);
        planner.moves = planner.allowed_moves();
        planner
    }

    /// This planner with routes that weigh each cell by `cost_at(self, centre)`: a path
    /// entering the cell pays its step times that factor, so [`CoarsePlanner::path`] prefers
    /// cheap cells where the detour is worth it. Factors are clamped to [1,
    /// [`MAX_ENTRY_COST`]] (1 where not a number), so the A* heuristic, a path's length at unit
    /// cost, stays admissible. `cost_at` may ask this planner about the cell (e.g.
    /// [`CoarsePlanner::wall_distance`]).
    /// Which cells are free, and the lengths of [`CoarsePlanner::path_lengths_from`], do not
    /// change.
    pub fn with_entry_costs(mut self, cost_at: impl Fn(&Self, [f32; 2]) -> f32) -> Self {
        let costs = (0..self.width * self.height)
            .map(|i| {
                let factor = cost_at(&self, self.centre_of(i as u32));
                let factor = if factor.is_nan() {
                    1.0
                } else {
                    factor.clamp(1.0, MAX_ENTRY_COST)
                };
                (factor * f32::from(UNIT_ENTRY_COST)).round() as u16
            })
            .collect();
        self.entry_cost = costs;
        self
    }

    /// The settings this planner was built with (after any replacement done by `new`).
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// Coarse cells along x and y.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Waypoints in metres from `from` to `to`, one every `waypoint_every` cells of the A* path
    /// and ending exactly at `to`; `None` when either end is not free or they are not connected.
    pub fn path(&self, from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        let mut out = Vec::new();
        self.path_into(from, to, &mut out).then_some(out)
    }

    /// Like [`CoarsePlanner::path`], but writes the waypoints into `out` (cleared first) and
    /// returns whether a path exists; `out` is left empty when none does.
    pub fn path_into(&self, from: [f32; 2], to: [f32; 2], out: &mut Vec<[f32; 2]>) -> bool {
        out.clear();
        if !self.connected(from, to) {
            return false;
        }
        let (Some(start), Some(goal)) = (self.index_of(from), self.index_of(to)) else {
            return false;
        };
        if let Some(cells) = self.astar_cells(start, goal) {
            let every = self.cfg.waypoint_every;
            let last = cells.len() - 1;
            out.extend(
                (every..last)
                    .step_by(every)
                    .map(|k| self.centre_of(cells[k])),
            );
        }
        out.push(to);
        true
    }

    /// Whether `from` and `to` are both free and in the same free component.
    pub fn connected(&self, from: [f32; 2], to: [f32; 2]) -> bool {
        match (self.component_at(from), self.component_at(to)) {
            (Some(a), Some(b)) => a == b,
            _ => false,
        }
    }

    /// Whether `p` lies in a free cell of the inflated coarse grid.
    pub fn is_free(&self, p: [f32; 2]) -> bool {
        self.component_at(p).is_some()
    }

    /// Whether every coarse cell that the straight segment from `a` to `b` touches is free
    /// (a corner crossed exactly counts both cells beside it): a robot centre driving along the
    /// segment keeps the inflation's clearance from every wall. False when a point is not
    /// finite or the segment leaves the map.
    pub fn segment_free(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        let free = |ix: i64, iy: i64| {
            self.index(ix, iy)
                .is_some_and(|i| self.component[i] != BLOCKED)
        };
        if !(a.iter().chain(&b).all(|c| c.is_finite())) {
            return false;
        }
        let (ca, cb) = (self.cell_of(a), self.cell_of(b));
        if !free(ca.0, ca.1) {
            return false;
        }
        // Amanatides-Woo traversal in cell units: along each axis, the step direction, the
        // parameter length of one cell and the parameter at which the first border is crossed.
        let axis = |k: usize, start: i64| {
            let from = (a[k] - self.origin[k]) / self.cfg.cell;
            let d = (b[k] - self.origin[k]) / self.cfg.cell - from;
            let step: i64 = if d > 0.0 { 1 } else { -1 };
            let delta = if d == 0.0 {
                f32::INFINITY
            } else {
                1.0 / d.abs()
            };
            let first = if d > 0.0 {
                (start as f32 + 1.0 - from) / d
            } else if d < 0.0 {
                (from - start as f32) / -d
            } else {
                f32::INFINITY
            };
            (step, delta, first)
        };
        let (sx, dx, mut tx) = axis(0, ca.0);
        let (sy, dy, mut ty) = axis(1, ca.1);
        let (mut ix, mut iy) = ca;
        let mut moves = (cb.0 - ca.0).abs() + (cb.1 - ca.1).abs();
        while moves > 0 {
            if tx < ty {
                ix += sx;
                tx += dx;
                moves -= 1;
            } else if ty < tx {
                iy += sy;
                ty += dy;
                moves -= 1;
            } else {
                if !(free(ix + sx, iy) && free(ix, iy + sy)) {
                    return false;
                }
                ix += sx;
                iy += sy;
                tx += dx;
                ty += dy;
                moves -= 2;
            }
            if !free(ix, iy) {
                return false;
            }
        }
        free(cb.0, cb.1)
    }

    /// The free component that contains `p`, if `p` is free.
    pub fn component_at(&self, p: [f32; 2]) -> Option<u32> {
        let label = self.component[self.index_of(p)?];
        (label != BLOCKED).then_some(label)
    }

    /// The centre of a uniformly drawn free cell; within the component of `near` when given
    /// (`None` when `near` is not free), anywhere free otherwise (`None` when nothing is free).
    pub fn random_free_point(
        &self,
        rng: &mut ChaCha8Rng,
        near: Option<[f32; 2]>,
    ) -> Option<[f32; 2]> {
        let cells = match near {
            Some(p) => {
                let c = self.component_at(p)? as usize;
                &self.component_cells
                    [self.component_start[c] as usize..self.component_start[c + 1] as usize]
            }
            None => &self.component_cells[..],
        };
        if cells.is_empty() {
            return None;
        }
        Some(self.centre_of(cells[rng.random_range(0..cells.len())]))
    }

    /// The length in metres of the shortest A* path (the same moves and costs) from `from`'s
    /// cell to each free cell it can reach, with that cell's centre; `None` when `from` is not
    /// free. A Dijkstra search over the whole component: one call answers for every goal.
    pub fn path_lengths_from(&self, from: [f32; 2]) -> Option<Vec<([f32; 2], f32)>> {
        use std::cmp::Reverse;
        let start = self
            .index_of(from)
            .filter(|&i| self.component[i] != BLOCKED)?;
        let w = self.width as u32;
        let mut cost = vec![u32::MAX; self.moves.len()];
        let mut open = std::collections::BinaryHeap::new();
        cost[start] = 0;
        open.push(Reverse((0u32, start as u32)));
        while let Some(Reverse((c, cell))) = open.pop() {
            if c > cost[cell as usize] {
                continue;
            }
            let bits = self.moves[cell as usize];
            let (x, y) = (cell % w, cell / w);
            for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                if bits & (1 << k) == 0 {
                    continue;
                }
                let next = y.wrapping_add_signed(dy as i32) * w + x.wrapping_add_signed(dx as i32);
                let step = move_cost(dx, dy);
                if c + step < cost[next as usize] {
                    cost[next as usize] = c + step;
                    open.push(Reverse((c + step, next)));
                }
            }
        }
        let metres = self.cfg.cell / STRAIGHT as f32;
        Some(
            cost.iter()
                .enumerate()
                .filter(|&(_, &c)| c != u32::MAX)
                .map(|(i, &c)| (self.centre_of(i as u32), c as f32 * metres))
                .collect(),
        )
    }

    /// The centre of the free cell nearest to `p` within `max_distance` metres (`p`'s own cell
    /// centre when that is free); `None` when there is none.
    pub fn nearest_free_point(&self, p: [f32; 2], max_distance: f32) -> Option<[f32; 2]> {
        let (cx, cy) = self.cell_of(p);
        let rings = (max_distance / self.cfg.cell).ceil().max(0.0) as i64 + 1;
        let mut best: Option<(f32, [f32; 2])> = None;
        for ring in 0..=rings {
            for (ix, iy) in ring_cells(cx, cy, ring) {
                let Some(i) = self.index(ix, iy) else {
                    continue;
                };
                if self.component[i] == BLOCKED {
                    continue;
                }
                let c = self.centre_of(i as u32);
                let d = dist(c, p);
                if d <= max_distance && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, c));
                }
            }
            // Cells of later rings are at least (ring - 1) cells farther: stop once they cannot win.
            if let Some((bd, _)) = best
                && (ring as f32) * self.cfg.cell > bd + self.cfg.cell
            {
                break;
            }
        }
        best.map(|(_, c)| c)
    }

    /// A lower bound, in metres, on the distance from `p` to every occupied fine cell (and to the
    /// outside of the map), from the coarse grid alone; 0 when `p` is in an occupied coarse cell.
    #[inline]
    pub fn wall_clearance_bound(&self, p: [f32; 2]) -> f32 {
        match self.index_of(p) {
            Some(i) => (self.clearance[i] as f32 - 1.0).max(0.0) * self.cfg.cell,
            None => 0.0,
        }
    }

    /// About how far `p` lies from the nearest wall (an occupied coarse cell or the map's
    /// border), in metres: the distance to [`CoarsePlanner::nearby_wall_point`], so within
    /// half a cell's diagonal of the true one; 0 outside the map.
    pub fn wall_distance(&self, p: [f32; 2]) -> f32 {
        self.nearby_wall_point(p).map_or(0.0, |q| dist(p, q))
    }

    /// The point nearest to `p` on the occupied coarse cells within `reach` cells (chessboard)
    /// of `p`'s cell, or `None` when all of them are free. Occupied coarse cells cover the fine
    /// walls, so the true wall is never closer than the returned point.
    pub fn nearest_coarse_wall(&self, p: [f32; 2], reach: i64) -> Option<[f32; 2]> {
        let (cx, cy) = self.cell_of(p);
        let mut best: Option<(f32, [f32; 2])> = None;
        for iy in cy - reach..=cy + reach {
            for ix in cx - reach..=cx + reach {
                if !self.is_occupied_cell(ix, iy) {
                    continue;
                }
                let lo = [
                    self.origin[0] + ix as f32 * self.cfg.cell,
                    self.origin[1] + iy as f32 * self.cfg.cell,
                ];
                let q = [
                    p[0].clamp(lo[0], lo[0] + self.cfg.cell),
                    p[1].clamp(lo[1], lo[1] + self.cfg.cell),
                ];
                let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                if best.is_none_or(|(bd, _)| d2 < bd) {
                    best = Some((d2, q));
                }
            }
        }
        best.map(|(_, q)| q)
    }

    /// A nearby wall point for a repulsive force, in constant time: the nearer of the map's
    /// border and the point of the occupied coarse cell found nearest to the centre of `p`'s
    /// cell (so it may miss the true nearest by up to half a cell diagonal). `None` when `p` is
    /// outside the map or not finite.
    #[inline]
    pub fn nearby_wall_point(&self, p: [f32; 2]) -> Option<[f32; 2]> {
        let i = self.index_of(p)?;
        let c = self.cfg.cell;
        let hi = [
            self.origin[0] + self.width as f32 * c,
            self.origin[1] + self.height as f32 * c,
        ];
        // Nearest point on the border of the map.
        let gaps = [
            (p[0] - self.origin[0], [self.origin[0], p[1]]),
            (hi[0] - p[0], [hi[0], p[1]]),
            (p[1] - self.origin[1], [p[0], self.origin[1]]),
            (hi[1] - p[1], [p[0], hi[1]]),
        ];
        let (best_d2, mut best) = gaps
            .iter()
            .map(|&(g, q)| (g * g, q))
            .fold((f32::INFINITY, p), |a, b| if b.0 < a.0 { b } else { a });
        let site = self.nearest_wall[i];
        if site != BLOCKED {
            let (ix, iy) = (site as usize % self.width, site as usize / self.width);
            let lo = [
                self.origin[0] + ix as f32 * c,
                self.origin[1] + iy as f32 * c,
            ];
            let q = [p[0].clamp(lo[0], lo[0] + c), p[1].clamp(lo[1], lo[1] + c)];
            let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if d2 < best_d2 {
                best = q;
            }
        }
        Some(best)
    }

    /// Whether no occupied coarse cell comes within `radius` of `p`: a conservative test (the
    /// coarse cells cover the fine walls) that needs no fine grid.
    pub fn disc_clear_coarse(&self, p: [f32; 2], radius: f32) -> bool {
        let reach = (radius / self.cfg.cell).ceil() as i64 + 1;
        self.nearest_coarse_wall(p, reach)
            .is_none_or(|q| dist(p, q) >= radius)
    }

    fn is_occupied_cell(&self, ix: i64, iy: i64) -> bool {
        self.index(ix, iy).is_none_or(|i| self.occupied[i])
    }

    fn cell_of(&self, p: [f32; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.cfg.cell).floor() as i64,
            ((p[1] - self.origin[1]) / self.cfg.cell).floor() as i64,
        )
    }

    fn index(&self, ix: i64, iy: i64) -> Option<usize> {
        (ix >= 0 && iy >= 0 && (ix as usize) < self.width && (iy as usize) < self.height)
            .then(|| iy as usize * self.width + ix as usize)
    }

    fn index_of(&self, p: [f32; 2]) -> Option<usize> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (ix, iy) = self.cell_of(p);
        self.index(ix, iy)
    }

    fn centre_of(&self, i: u32) -> [f32; 2] {
        let (ix, iy) = (i as usize % self.width, i as usize / self.width);
        [
            self.origin[0] + (ix as f32 + 0.5) * self.cfg.cell,
            self.origin[1] + (iy as f32 + 0.5) * self.cfg.cell,
        ]
    }

    /// Free cells: no occupied coarse cell within `inflation` of the centre.
    fn inflated_free(&self) -> Vec<bool> {
        let r = self.cfg.inflation / self.cfg.cell; // in cells
        let reach = (r + 0.5).ceil() as i64;
        // Offsets whose square is nearer than `inflation` to the centre of cell (0, 0).
        let kernel: Vec<(i64, i64)> = (-reach..=reach)
            .flat_map(|dy| (-reach..=reach).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| {
                let gx = (dx.abs() as f32 - 0.5).max(0.0);
                let gy = (dy.abs() as f32 - 0.5).max(0.0);
                gx * gx + gy * gy < r * r
            })
            .collect();
        let mut free = vec![false; self.width * self.height];
        for iy in 0..self.height {
            for ix in 0..self.width {
                let i = iy * self.width + ix;
                let k = self.clearance[i] as f32;
                // The nearest occupied square is at least (k - 0.5) cells away.
                if k - 0.5 >= r {
                    free[i] = true;
                } else if !self.occupied[i] {
                    free[i] = !kernel
                        .iter()
                        .any(|&(dx, dy)| self.is_occupied_cell(ix as i64 + dx, iy as i64 + dy));
                }
            }
        }
        free
    }

    /// Labels 4-connected components of free cells (diagonal steps need both side cells free,
    /// so 8-connected A* reaches exactly these) and groups the cells by component.
    fn label_components(&mut self, free: &[bool]) {
        let n = self.width * self.height;
        self.component = vec![BLOCKED; n];
        let mut sizes: Vec<u32> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        for seed in 0..n {
            if !free[seed] || self.component[seed] != BLOCKED {
                continue;
            }
            let label = sizes.len() as u32;
            let mut size = 0u32;
            self.component[seed] = label;
            stack.push(seed);
            while let Some(i) = stack.pop() {
                size += 1;
                let (ix, iy) = ((i % self.width) as i64, (i / self.width) as i64);
                for (nx, ny) in [(ix + 1, iy), (ix - 1, iy), (ix, iy + 1), (ix, iy - 1)] {
                    if let Some(j) = self.index(nx, ny)
                        && free[j]
                        && self.component[j] == BLOCKED
                    {
                        self.component[j] = label;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        self.component_start = Vec::with_capacity(sizes.len() + 1);
        let mut acc = 0u32;
        self.component_start.push(0);
        for s in &sizes {
            acc += s;
            self.component_start.push(acc);
        }
        let mut next: Vec<u32> = self.component_start[..sizes.len()].to_vec();
        self.component_cells = vec![0; acc as usize];
        for (i, &label) in self.component.iter().enumerate() {
            if label != BLOCKED {
                self.component_cells[next[label as usize] as usize] = i as u32;
                next[label as usize] += 1;
            }
        }
    }

    /// Which of the [`MOVES`] are allowed from each cell, as bits: both cells free and, for a
    /// diagonal, both side cells free too (no corner cutting).
    fn allowed_moves(&self) -> Vec<u8> {
        let free = |ix: i64, iy: i64| {
            self.index(ix, iy)
                .is_some_and(|j| self.component[j] != BLOCKED)
        };
        (0..self.width * self.height)
            .map(|i| {
                let (ix, iy) = ((i % self.width) as i64, (i / self.width) as i64);
                if !free(ix, iy) {
                    return 0;
                }
                MOVES.iter().enumerate().fold(0u8, |bits, (k, &(dx, dy))| {
                    let ok = free(ix + dx, iy + dy)
                        && (dx == 0 || dy == 0 || (free(ix + dx, iy) && free(ix, iy + dy)));
                    if ok { bits | 1 << k } else { bits }
                })
            })
            .collect()
    }

    /// A* over free cells, from cell `start` to cell `goal` (both free and connected).
    fn astar_cells(&self, start: usize, goal: usize) -> Option<Vec<u32>> {
        let w = self.width as u32;
        let (gx, gy) = (goal as u32 % w, goal as u32 / w);
        let weight = (self.cfg.heuristic_weight * 1024.0) as u64;
        // The heuristic of the cell at (x, y), from coordinates rather than the index so that
        // a search divides once per expanded cell, not once per neighbour.
        let heuristic = |x: u32, y: u32| {
            let (dx, dy) = (x.abs_diff(gx) as u64, y.abs_diff(gy) as u64);
            let octile = STRAIGHT as u64 * dx.max(dy) + (DIAGONAL - STRAIGHT) as u64 * dx.min(dy);
            ((octile * weight) >> 10) as u32
        };
        SEARCH.with_borrow_mut(|search| {
            search.begin(self.moves.len(), start as u32);
            let goal = goal as u32;
            while let Some(OpenEntry { cost, cell, .. }) = search.open.pop() {
                if cell == goal {
                    return Some(search.path_to(goal));
                }
                // A cell is pushed again when a cheaper way to it is found; skip stale entries.
                if cost > search.cost(cell) {
                    continue;
                }
                let bits = self.moves[cell as usize];
                let (x, y) = (cell % w, cell / w);
                for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                    if bits & (1 << k) == 0 {
                        continue;
                    }
                    // An allowed move stays on the grid, so these neither wrap nor overflow.
                    let (nx, ny) = (
                        x.wrapping_add_signed(dx as i32),
                        y.wrapping_add_signed(dy as i32),
                    );
                    let next = ny * w + nx;
                    let step = move_cost(dx, dy);
                    let new_cost = cost.saturating_add(match self.entry_cost.get(next as usize) {
                        Some(&entry) => step * u32::from(entry) / u32::from(UNIT_ENTRY_COST),
                        None => step,
                    });
                    if search.improve(next, cell, new_cost) {
                        search.open.push(OpenEntry {
                            estimated: new_cost.saturating_add(heuristic(nx, ny)),
                            cost: new_cost,
                            cell: next,
                        });
                    }
                }
            }
            None
        })
    }
}

std::thread_local! {
    /// Each thread's A* buffers, kept between queries so that a query allocates nothing.
    static SEARCH: core::cell::RefCell<Search> = core::cell::RefCell::new(Search::default());
}

/// The state of one A* search over a grid's cells, in one flat array: a cell's record is
/// valid only where its stamp is the current search's, so nothing is cleared between searches.
#[derive(Default)]
struct Search {
    /// Stamp of the current search (never 0, the stamp of cells no search has seen).
    stamp: u32,
    cells: Vec<CellRecord>,
    open: std::collections::BinaryHeap<OpenEntry>,
}

/// What a search knows of one cell, kept together so that a visit touches one cache line.
#[derive(Clone, Copy, Default)]
struct CellRecord {
    /// The search that wrote `cost` and `parent`.
    stamp: u32,
    /// Cheapest cost found so far to the cell.
    cost: u32,
    /// The cell it was reached from ([`BLOCKED`] for the start).
    parent: u32,
}

impl Search {
    /// Starts a search from `start` over a grid of `cells` cells.
    fn begin(&mut self, cells: usize, start: u32) {
        if self.cells.len() < cells || self.stamp == u32::MAX {
            self.cells = vec![CellRecord::default(); cells.max(self.cells.len())];
            self.stamp = 0;
        }
        self.stamp += 1;
        self.open.clear();
        self.cells[start as usize] = CellRecord {
            stamp: self.stamp,
            cost: 0,
            parent: BLOCKED,
        };
        self.open.push(OpenEntry {
            estimated: 0,
            cost: 0,
            cell: start,
        });
    }

    /// The cheapest cost found so far to `cell`, which the search has seen.
    fn cost(&self, cell: u32) -> u32 {
        self.cells[cell as usize].cost
    }

    /// Records that `cell` is reached from `from` at `cost` unless it was already reached at
    /// no more; returns whether it was recorded.
    fn improve(&mut self, cell: u32, from: u32, cost: u32) -> bool {
        let record = &mut self.cells[cell as usize];
        if record.stamp == self.stamp && record.cost <= cost {
            return false;
        }
        *record = CellRecord {
            stamp: self.stamp,
            cost,
            parent: from,
        };
        true
    }

    /// The cells from the start to `goal`, following the parents back.
    fn path_to(&self, goal: u32) -> Vec<u32> {
        let mut path = vec![goal];
        let mut cell = goal;
        while self.cells[cell as usize].parent != BLOCKED {
            cell = self.cells[cell as usize].parent;
            path.push(cell);
        }
        path.reverse();
        path
    }
}

/// An entry of the A* open list. The heap pops the smallest estimate first and, among equal
/// estimates, the largest cost so far (the deepest cell); the cell itself takes no part in
/// the order, so ties between cells go by the heap's own order of pushes and pops.
struct OpenEntry {
    /// Cost so far plus the heuristic.
    estimated: u32,
    /// Cost so far.
    cost: u32,
    cell: u32,
}

impl PartialEq for OpenEntry {
    fn eq(&self, other: &Self) -> bool {
        self.estimated == other.estimated && self.cost == other.cost
    }
}

impl Eq for OpenEntry {}

impl PartialOrd for OpenEntry {
    fn partial_cmp(&self, other: &Self) -> Option<core::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OpenEntry {
    fn cmp(&self, other: &Self) -> core::cmp::Ordering {
        other
            .estimated
            .cmp(&self.estimated)
            .then(self.cost.cmp(&other.cost))
    }
}

/// The eight A* moves (dx, dy) on the coarse grid; bit k of a cell's move mask allows move k.
const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Length in metres of the polyline from `from` through `waypoints` (a planner path, which
/// ends at its goal).
pub fn path_length(from: [f32; 2], waypoints: &[[f32; 2]]) -> f32 {
    std::iter::once(from)
        .chain(waypoints.iter().copied())
        .zip(waypoints.iter().copied())
        .map(|(a, b)| dist(a, b))
        .sum()
}

/// Whether the disc of `radius` around `centre` overlaps no occupied cell of `grid` (cells
/// outside the grid count as occupied). A cell overlaps when its square comes strictly closer
/// than `radius` to the centre.
pub fn disc_clear(grid: &OccupancyGrid, centre: [f32; 2], radius: f32) -> bool {
    if !(centre[0].is_finite() && centre[1].is_finite() && radius.is_finite()) {
        return false;
    }
    let r = radius.max(0.0);
    let (x0, y0) = grid.cell_of(centre[0] - r, centre[1] - r);
    let (x1, y1) = grid.cell_of(centre[0] + r, centre[1] + r);
    let res = grid.resolution();
    let origin = grid.origin();
    for iy in y0..=y1 {
        let lo_y = origin[1] + iy as f32 * res;
        let gy = (lo_y - centre[1]).max(centre[1] - (lo_y + res)).max(0.0);
        for ix in x0..=x1 {
            if !grid.is_occupied(ix, iy) {
                continue;
            }
            let lo_x = origin[0] + ix as f32 * res;
            let gx = (lo_x - centre[0]).max(centre[0] - (lo_x + res)).max(0.0);
            if gx * gx + gy * gy < r * r {
                return false;
            }
        }
    }
    true
}

/// The point `distance` metres away at `angle` radians from the heading of a robot at `pose`
/// (x, y, heading), in `pose`'s frame: a goal or steering point of the robot frame put in
/// the world or odometry frame.
#[inline]
pub fn point_from_robot(pose: [f32; 3], (distance, angle): (f32, f32)) -> [f32; 2] {
    let (sin, cos) = (pose[2] + angle).sin_cos();
    [pose[0] + distance * cos, pose[1] + distance * sin]
}

/// Euclidean distance between two points.
#[inline]
pub fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The cells on the square ring at chessboard distance `ring` around `(cx, cy)`.
fn ring_cells(cx: i64, cy: i64, ring: i64) -> impl Iterator<Item = (i64, i64)> {
    (-ring..=ring).flat_map(move |dy| {
        (-ring..=ring)
            .filter(move |dx| ring == 0 || dy.abs() == ring || dx.abs() == ring)
            .map(move |dx| (cx + dx, cy + dy))
    })
}

/// Coarse cells that overlap an occupied fine cell or reach outside the fine grid.
fn coarse_occupancy(grid: &OccupancyGrid, cell: f32, width: usize, height: usize) -> Vec<bool> {
    let res = grid.resolution();
    // Coarse index range [first, last] covered by each fine column (row).
    let span = |n: usize, coarse: usize| -> Vec<(usize, usize)> {
        (0..n)
            .map(|i| {
                let lo = i as f32 * res / cell;
                let hi = (i + 1) as f32 * res / cell;
                let first = (lo.floor() as usize).min(coarse - 1);
                let last = ((hi - 1e-4).ceil() as usize)
                    .saturating_sub(1)
                    .clamp(first, coarse - 1);
                (first, last)
            })
            .collect()
    };
    let cols = span(grid.width(), width);
    let rows = span(grid.height(), height);
    let mut occupied = vec![false; width * height];
    let cells = grid.cells();
    for (iy, &(ry0, ry1)) in rows.iter().enumerate() {
        let row = &cells[iy * grid.width()..(iy + 1) * grid.width()];
        for (ix, _) in row.iter().enumerate().filter(|&(_, &o)| o) {
            let (cx0, cx1) = cols[ix];
            for cy in ry0..=ry1 {
                occupied[cy * width + cx0..=cy * width + cx1].fill(true);
            }
        }
    }
    // Coarse cells that stick out of the fine grid include outside space, which is occupied.
    let extent = grid.extent();
    if width as f32 * cell > extent[0] + 1e-4 * cell {
        for cy in 0..height {
            occupied[cy * width + width - 1] = true;
        }
    }
    if height as f32 * cell > extent[1] + 1e-4 * cell {
        occupied[(height - 1) * width..].fill(true);
    }
    occupied
}

/// For each cell, an occupied cell near-nearest to its centre (distance to the occupied
/// cell's square, in cells), found by propagating nearest sites in a forward and a backward
/// raster pass over 8 neighbours; [`BLOCKED`] when no cell is occupied.
fn nearest_sites(occupied: &[bool], width: usize, height: usize) -> Vec<u32> {
    const NONE: [i32; 2] = [i32::MIN, i32::MIN];
    let mut site: Vec<[i32; 2]> = (0..occupied.len())
        .map(|i| {
            if occupied[i] {
                [(i % width) as i32, (i / width) as i32]
            } else {
                NONE
            }
        })
        .collect();
    // Squared gap from the centre of (x, y) to the square of site s, in half cells.
    let gap2 = |x: i32, y: i32, s: [i32; 2]| -> i64 {
        let gx = (2 * (x - s[0]).abs() - 1).max(0) as i64;
        let gy = (2 * (y - s[1]).abs() - 1).max(0) as i64;
        gx * gx + gy * gy
    };
    let (w, h) = (width as i32, height as i32);
    let relax = |site: &mut Vec<[i32; 2]>, x: i32, y: i32, offsets: &[(i32, i32)]| {
        let i = (y * w + x) as usize;
        let mut best = site[i];
        let mut best_gap = if best == NONE {
            i64::MAX
        } else {
            gap2(x, y, best)
        };
        for &(dx, dy) in offsets {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let s = site[(ny * w + nx) as usize];
            if s != NONE {
                let g = gap2(x, y, s);
                if g < best_gap {
                    (best, best_gap) = (s, g);
                }
            }
        }
        site[i] = best;
    };
    let forward = [(-1, 0), (-1, -1), (0, -1), (1, -1)];
    let backward = [(1, 0), (1, 1), (0, 1), (-1, 1)];
    for y in 0..h {
        for x in 0..w {
            relax(&mut site, x, y, &forward);
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            relax(&mut site, x, y, &backward);
        }
    }
    site.iter()
        .map(|&s| {
            if s == NONE {
                BLOCKED
            } else {
                (s[1] * w + s[0]) as u32
            }
        })
        .collect()
}

/// Chessboard distance in cells from each cell to the nearest occupied cell, the outside of the
/// grid counting as occupied (so border cells get at most 1). Exact, by two raster passes.
fn chessboard_clearance(occupied: &[bool], width: usize, height: usize) -> Vec<u16> {
    let mut d: Vec<u16> = occupied
        .iter()
        .map(|&o| if o { 0 } else { u16::MAX })
        .collect();
    let at = |d: &[u16], ix: i64, iy: i64| -> u16 {
        if ix < 0 || iy < 0 || ix >= width as i64 || iy >= height as i64 {
            0
        } else {
            d[iy as usize * width + ix as usize]
        }
    };
    for iy in 0..height as i64 {
        for ix in 0..width as i64 {
            let i = iy as usize * width + ix as usize;
            let m = [(-1, 0), (-1, -1), (0, -1), (1, -1)]
                .iter()
                .map(|&(dx, dy)| at(&d, ix + dx, iy + dy))
                .min()
                .unwrap_or(0);
            d[i] = d[i].min(m.saturating_add(1));
        }
    }
    for iy in (0..height as i64).rev() {
        for ix in (0..width as i64).rev() {
            let i = iy as usize * width + ix as usize;
            let m = [(1, 0), (1, 1), (0, 1), (-1, 1)]
                .iter()
                .map(|&(dx, dy)| at(&d, ix + dx, iy + dy))
                .min()
                .unwrap_or(0);
            d[i] = d[i].min(m.saturating_add(1));
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A 10 x 6 m room at 0.05 m with a wall across x = 5 m that has a gap in y in [gap.0, gap.1].
    fn room_with_wall(gap: Option<(f32, f32)>) -> OccupancyGrid {
        let mut g = OccupancyGrid::new_free(200, 120, 0.05, [0.0, 0.0]).unwrap();
        for iy in 0..120 {
            let y = (iy as f32 + 0.5) * 0.05;
            if gap.is_some_and(|(a, b)| y > a && y < b) {
                continue;
            }
            for ix in 98..102 {
                g.set_occupied(ix, iy, true);
            }
        }
        g
    }

    /// A 16 x 12 m room with walls around it and `seed`'s random boxes inside: a cluttered
    /// map with corridors, dead ends and gaps of every width.
    fn cluttered(seed: u64) -> OccupancyGrid {
        let (w, h) = (320i64, 240i64);
        let mut g = OccupancyGrid::new_free(w as usize, h as usize, 0.05, [0.0, 0.0]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for i in 0..w {
            for j in [0, h - 1] {
                g.set_occupied(i, j, true);
            }
        }
        for j in 0..h {
            for i in [0, w - 1] {
                g.set_occupied(i, j, true);
            }
        }
        for _ in 0..14 {
            let (x, y) = (rng.random_range(0..w), rng.random_range(0..h));
            let (bw, bh) = (rng.random_range(4..60), rng.random_range(4..60));
            for i in x..(x + bw).min(w) {
                for j in y..(y + bh).min(h) {
                    g.set_occupied(i, j, true);
                }
            }
        }
        g
    }

    /// The point a fraction `t` of the way from `a` to `b`.
    fn lerp(a: [f32; 2], b: [f32; 2], t: f32) -> [f32; 2] {
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The `pathfinding` crate's A* over the same cells, moves, costs and heuristic.
    fn crate_astar(p: &CoarsePlanner, start: usize, goal: usize) -> Option<Vec<u32>> {
        let w = p.width as i64;
        let (gx, gy) = ((goal as i64) % w, (goal as i64) / w);
        let weight = (p.cfg.heuristic_weight * 1024.0) as u64;
        let successors = |&i: &u32| {
            let bits = p.moves[i as usize];
            MOVES
                .into_iter()
                .enumerate()
                .filter(move |&(k, _)| bits & (1 << k) != 0)
                .map(move |(_, (dx, dy))| ((i as i64 + dy * w + dx) as u32, move_cost(dx, dy)))
        };
        let heuristic = |&i: &u32| {
            let (dx, dy) = (
                ((i as i64) % w - gx).unsigned_abs(),
                ((i as i64) / w - gy).unsigned_abs(),
            );
            let octile = STRAIGHT as u64 * dx.max(dy) + (DIAGONAL - STRAIGHT) as u64 * dx.min(dy);
            ((octile * weight) >> 10) as u32
        };
        pathfinding::directed::astar::astar(&(start as u32), successors, heuristic, |&i| {
            i == goal as u32
        })
        .map(|(cells, _)| cells)
    }

    #[test]
    fn astar_finds_the_same_cells_as_the_pathfinding_crate() {
        let mut queries = 0;
        for (seed, weight) in [(0, 1.0), (1, 2.0), (2, 2.0), (3, 1.0), (4, 3.5), (5, 2.0)] {
            let grid = cluttered(seed);
            let cfg = PlannerConfig {
                heuristic_weight: weight,
                ..PlannerConfig::default()
            };
            let p = CoarsePlanner::new(&grid, &cfg);
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
            for _ in 0..40 {
                let a = p.random_free_point(&mut rng, None).unwrap();
                let b = p.random_free_point(&mut rng, Some(a)).unwrap();
                let (start, goal) = (p.index_of(a).unwrap(), p.index_of(b).unwrap());
                let ours = p.astar_cells(start, goal);
                assert!(ours.as_ref().is_some_and(|c| c.len() > 1 || start == goal));
                assert_eq!(
                    ours,
                    crate_astar(&p, start, goal),
                    "seed {seed}, {a:?} -> {b:?}"
                );
                queries += 1;
            }
        }
        assert_eq!(queries, 240);
    }

    #[test]
    fn a_free_segment_touches_free_cells_only_and_a_wall_blocks_one() {
        let g = room_with_wall(Some((2.0, 4.0)));
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        // Through the gap, straight and slanted; across the wall; to outside the map.
        assert!(p.segment_free([2.0, 3.0], [8.0, 3.0]));
        assert!(p.segment_free([3.0, 2.6], [7.0, 3.4]));
        assert!(!p.segment_free([2.0, 1.5], [8.0, 1.5]));
        assert!(!p.segment_free([3.0, 3.0], [12.0, 3.0]));
        assert!(!p.segment_free([3.0, 3.0], [f32::NAN, 3.0]));
        // Wherever it says free, points sampled densely along the segment are all free; and
        // it does not refuse many segments whose samples are all free (only corner grazes).
        let p = CoarsePlanner::new(&cluttered(7), &PlannerConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut said_free, mut refused_sampled_free) = (0, 0);
        for _ in 0..2000 {
            let a = p.random_free_point(&mut rng, None).unwrap();
            let b = [
                a[0] + rng.random_range(-4.0..4.0f32),
                a[1] + rng.random_range(-4.0..4.0f32),
            ];
            let sampled_free = (0..=2000).all(|k| p.is_free(lerp(a, b, k as f32 / 2000.0)));
            if p.segment_free(a, b) {
                said_free += 1;
                assert!(sampled_free, "{a:?} -> {b:?}");
            } else if sampled_free {
                refused_sampled_free += 1;
            }
        }
        assert!(said_free > 200, "{said_free}");
        assert!(
            refused_sampled_free * 50 < said_free,
            "{refused_sampled_free} of {said_free}"
        );
    }

    #[test]
    fn open_room_paths_end_at_the_goal_and_thin_waypoints() {
        let g = OccupancyGrid::new_free(200, 120, 0.05, [0.0, 0.0]).unwrap();
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        assert_eq!(p.size(), (40, 24));
        let (a, b) = ([1.3, 1.3], [8.6, 4.4]);
        let path = p.path(a, b).expect("open room is connected");
        assert_eq!(*path.last().unwrap(), b);
        for w in path.windows(2) {
            // One waypoint every 2 cells: consecutive points at most 2 diagonal cells apart.
            assert!(dist(w[0], w[1]) <= 2.0 * 0.25 * 2f32.sqrt() + 1e-4, "{w:?}");
        }
        // Near the border (outside counts as occupied) nothing is free.
        assert!(!p.is_free([0.5, 3.0]) && !p.is_free([3.0, 5.6]));
        assert!(p.is_free([0.9, 3.0]));
        assert!(p.path([0.2, 0.2], b).is_none());
    }

    #[test]
    fn paths_keep_the_inflation_clearance_from_walls() {
        let g = room_with_wall(Some((2.0, 4.0)));
        let cfg = PlannerConfig::default();
        let p = CoarsePlanner::new(&g, &cfg);
        let path = p
            .path([2.0, 3.0], [8.0, 3.0])
            .expect("gap of 2 m lets a path through");
        for w in &path[..path.len() - 1] {
            assert!(p.is_free(*w));
            assert!(
                disc_clear(&g, *w, cfg.inflation),
                "waypoint {w:?} too close to a wall"
            );
        }
        // Every free cell centre keeps the inflation clearance from the fine walls.
        let (w, h) = p.size();
        for i in 0..(w * h) as u32 {
            let c = p.centre_of(i);
            if p.is_free(c) {
                assert!(disc_clear(&g, c, cfg.inflation), "free cell at {c:?}");
            }
        }
    }

    #[test]
    fn entry_costs_send_the_path_round_dear_cells_and_unit_costs_change_nothing() {
        let open = OccupancyGrid::new_free(200, 120, 0.05, [0.0, 0.0]).unwrap();
        let cfg = PlannerConfig {
            inflation: 0.3,
            heuristic_weight: 1.0,
            ..PlannerConfig::default()
        };
        let (from, to) = ([1.0, 3.0], [9.0, 3.0]);
        let plain = CoarsePlanner::new(&open, &cfg);
        let straight = plain.path(from, to).unwrap();
        assert!(straight.iter().all(|w| (w[1] - 3.0).abs() < 0.2));
        let unit = CoarsePlanner::new(&open, &cfg).with_entry_costs(|_, _| f32::NAN);
        assert_eq!(unit.path(from, to).unwrap(), straight);
        // A dear band across the middle, cheap only near the top wall: the path goes round.
        let band = |p: [f32; 2]| {
            if (4.0..6.0).contains(&p[0]) && p[1] < 4.5 {
                8.0
            } else {
                1.0
            }
        };
        let round = CoarsePlanner::new(&open, &cfg).with_entry_costs(|_, p| band(p));
        let path = round.path(from, to).unwrap();
        assert!(
            path.iter()
                .filter(|w| (4.0..6.0).contains(&w[0]))
                .all(|w| w[1] >= 4.5),
            "{path:?}"
        );
        assert!(path_length(from, &path) > path_length(from, &straight) + 1.0);
        // Entry costs leave the free space and the path lengths as they were.
        assert_eq!(round.path_lengths_from(from), plain.path_lengths_from(from));
    }

    #[test]
    fn walls_and_narrow_gaps_disconnect() {
        let closed = CoarsePlanner::new(&room_with_wall(None), &PlannerConfig::default());
        assert!(!closed.connected([2.0, 3.0], [8.0, 3.0]));
        assert!(closed.connected([2.0, 3.0], [3.0, 4.0]));
        assert!(closed.path([2.0, 3.0], [8.0, 3.0]).is_none());
        // A 1.2 m gap is narrower than twice the 0.75 m inflation: still disconnected.
        let narrow =
            CoarsePlanner::new(&room_with_wall(Some((2.4, 3.6))), &PlannerConfig::default());
        assert!(!narrow.connected([2.0, 3.0], [8.0, 3.0]));
        // With less inflation it opens.
        let thin = PlannerConfig {
            inflation: 0.3,
            ..PlannerConfig::default()
        };
        let opened = CoarsePlanner::new(&room_with_wall(Some((2.4, 3.6))), &thin);
        assert!(opened.connected([2.0, 3.0], [8.0, 3.0]));
    }

    #[test]
    fn sampling_and_nearest_free_stay_in_free_space() {
        let g = room_with_wall(None);
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let q = p.random_free_point(&mut rng, Some([2.0, 3.0])).unwrap();
            assert!(p.connected(q, [2.0, 3.0]), "{q:?} left the left half");
        }
        assert!(p.random_free_point(&mut rng, Some([5.0, 3.0])).is_none());
        let near = p.nearest_free_point([4.6, 3.0], 1.0).unwrap();
        assert!(p.is_free(near) && dist(near, [4.6, 3.0]) <= 1.0);
        assert!(p.nearest_free_point([5.0, 3.0], 0.3).is_none());
    }

    #[test]
    fn clearance_bound_and_coarse_walls_never_overestimate() {
        let g = room_with_wall(Some((2.0, 4.0)));
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..2000 {
            let q = [
                rng.random_range(0.0..10.0f32),
                rng.random_range(0.0..6.0f32),
            ];
            let bound = p.wall_clearance_bound(q);
            assert!(disc_clear(&g, q, bound), "bound {bound} at {q:?}");
            if p.disc_clear_coarse(q, 0.25) {
                assert!(disc_clear(&g, q, 0.25), "coarse test wrong at {q:?}");
            }
        }
    }

    #[test]
    fn bad_configs_are_errors_and_new_sanitises() {
        let g = OccupancyGrid::new_free(20, 20, 0.1, [0.0, 0.0]).unwrap();
        let bad = PlannerConfig {
            cell: f32::NAN,
            ..PlannerConfig::default()
        };
        assert!(matches!(
            CoarsePlanner::try_new(&g, &bad),
            Err(PlannerError::BadCell(_))
        ));
        let p = CoarsePlanner::new(&g, &bad);
        assert_eq!(p.config().cell, 0.1);
        let zero = PlannerConfig {
            waypoint_every: 0,
            ..PlannerConfig::default()
        };
        assert_eq!(zero.validate(), Err(PlannerError::BadWaypointEvery));
        assert!(toml::from_str::<PlannerConfig>("cell = 0.5\nbogus = 1").is_err());
        let parsed: PlannerConfig = toml::from_str("inflation = 0.5").unwrap();
        assert_eq!(parsed.cell, 0.25);
    }

    #[test]
    fn planner_memory_is_bounded_before_anything_is_built() {
        // 800 x 800 pixels of 1e30 m: finite, but 3.2e33 planner cells along each side.
        let huge = OccupancyGrid::new_free(800, 800, 1e30, [0.0, 0.0]).unwrap();
        let cfg = PlannerConfig::default();
        let Err(PlannerError::TooManyCells { width, height, .. }) =
            CoarsePlanner::try_new(&huge, &cfg)
        else {
            panic!("a grid of 1e33 cells was accepted");
        };
        assert!(width > 1e33 && height > 1e33);
        // `new` doubles the cell until the grid fits.
        let p = CoarsePlanner::new(&huge, &cfg);
        let (w, h) = p.size();
        assert!(
            w * h <= MAX_PLANNER_CELLS && w * h > MAX_PLANNER_CELLS / 4,
            "{w} x {h}"
        );
        // Exactly at the limit is fine: 2048 x 2048 cells of 0.25 m.
        let edge = OccupancyGrid::new_free(512, 512, 1.0, [0.0, 0.0]).unwrap();
        assert_eq!(
            CoarsePlanner::try_new(&edge, &cfg).unwrap().size(),
            (2048, 2048)
        );
        let over = OccupancyGrid::new_free(513, 512, 1.0, [0.0, 0.0]).unwrap();
        assert!(CoarsePlanner::try_new(&over, &cfg).is_err());
    }

    #[test]
    fn inflation_is_bounded_in_cells() {
        let g = OccupancyGrid::new_free(20, 20, 0.1, [0.0, 0.0]).unwrap();
        let wide = PlannerConfig {
            inflation: 1e6,
            ..PlannerConfig::default()
        };
        assert_eq!(
            wide.validate(),
            Err(PlannerError::InflationTooWide {
                inflation: 1e6,
                cell: 0.25
            })
        );
        let p = CoarsePlanner::new(&g, &wide);
        assert_eq!(p.config().inflation, MAX_INFLATION_CELLS * 0.25);
        assert!(!p.is_free([1.0, 1.0]));
    }
}
