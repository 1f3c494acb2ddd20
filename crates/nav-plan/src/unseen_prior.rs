//! A learned guess of where the free-space assumption is wrong: for each cell of the scan
//! memory that no scan has seen, the probability that a route through it is a false
//! shortcut (the cell lies behind a wall or in a dead end, so that the true way to it is
//! much longer than the memory's), from what the memory shows round the cell.
//!
//! The features of an unseen cell come from eight rays (the four axes and the diagonals)
//! cast from it through the memory on a grid of [`FEATURE_CELL_M`] cells, each looking
//! [`REACH_M`] far: in how many directions a wall lies within reach, in how many the first
//! cell a scan has seen is a wall or is free, how many of the four lines through the cell
//! are walled at both ends, the mean distance to a wall, and the nearest seen cell; and,
//! along the ray nearest the direction toward the goal and along the one toward the robot,
//! whether a wall lies within reach and whether the first seen cell is a wall or free. A
//! logistic model over them ([`UnseenPrior`]) was fitted on the training buildings
//! (`scripts/fit_unseen_prior.py` over the rows of the `unseen_prior_data` example of
//! `bench`); the planner on the memory multiplies the cost of an unseen cell by `1 + cost *
//! p`.

use serde::{Deserialize, Serialize};

use crate::explored::ExploredMap;
use crate::planner::MAX_ENTRY_COST;

/// Side of the cells the features are computed on (m): the walls of the layout families lie
/// on a lattice of this step.
pub const FEATURE_CELL_M: f32 = 0.5;
/// How far each of the eight rays looks (m).
pub const REACH_M: f32 = 8.0;
/// Features per unseen cell.
pub const FEATURES: usize = 13;
/// Names of the features, in order (for the data files and the fit).
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "walls_within_reach",
    "wall_seen_first",
    "free_seen_first",
    "lines_walled_both_ends",
    "mean_wall_distance",
    "nearest_seen",
    "lines_seen_wall_both_ends",
    "goalward_wall",
    "goalward_wall_seen_first",
    "goalward_free_seen_first",
    "robotward_wall",
    "robotward_wall_seen_first",
    "robotward_free_seen_first",
];

/// The eight ray directions on the feature grid; `d` and `d + 4` are opposite.
const DIRECTIONS: [(i32, i32); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// A logistic model of the chance that an unseen cell is a false shortcut, and what the
/// planner makes of it. Read from TOML as `[memory.unseen_prior]`; unknown keys are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnseenPrior {
    /// An unseen cell costs `1 + cost * p` times its length, `p` the model's probability
    /// (from 0 to `MAX_ENTRY_COST - 1`).
    pub cost: f32,
    /// The model's weights, one per feature of [`FEATURE_NAMES`].
    pub weights: [f32; FEATURES],
    /// The model's intercept.
    pub bias: f32,
}

/// Why an [`UnseenPrior`] cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnseenPriorError {
    /// `cost` outside its range.
    #[error(
        "scan memory field `unseen_prior.cost` is {0}: it must be a number from 0 to {max}",
        max = MAX_ENTRY_COST - 1.0
    )]
    Cost(f32),
    /// A weight or the intercept is not finite.
    #[error(
        "scan memory field `unseen_prior.{field}` holds {value}: the model's numbers must be finite"
    )]
    NotFinite {
        /// `weights` or `bias`.
        field: &'static str,
        /// The value.
        value: f32,
    },
}

impl UnseenPrior {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), UnseenPriorError> {
        if !(0.0..=MAX_ENTRY_COST - 1.0).contains(&self.cost) {
            return Err(UnseenPriorError::Cost(self.cost));
        }
        if let Some(&value) = self.weights.iter().find(|w| !w.is_finite()) {
            return Err(UnseenPriorError::NotFinite {
                field: "weights",
                value,
            });
        }
        if !self.bias.is_finite() {
            return Err(UnseenPriorError::NotFinite {
                field: "bias",
                value: self.bias,
            });
        }
        Ok(())
    }

    /// The model's probability that a cell with `features` is a false shortcut, in [0, 1].
    pub fn probability(&self, features: &[f32; FEATURES]) -> f32 {
        let z: f32 = self.bias
            + self
                .weights
                .iter()
                .zip(features)
                .map(|(w, x)| w * x)
                .sum::<f32>();
        // Clamped so that a large logit gives 0 or 1, never NaN.
        1.0 / (1.0 + (-z.clamp(-30.0, 30.0)).exp())
    }

    /// The factor by which an unseen cell with `features` costs more on a route.
    pub fn cost_factor(&self, features: &[f32; FEATURES]) -> f32 {
        1.0 + self.cost * self.probability(features)
    }
}

/// What the memory holds at a feature cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Known {
    Unseen,
    Free,
    Wall,
}

/// The rays of every unseen cell of a memory, on a grid of [`FEATURE_CELL_M`] cells with the
/// memory's origin, from which [`FeatureGrid::at`] gives a cell's features.
#[derive(Debug, Clone)]
pub struct FeatureGrid {
    width: usize,
    height: usize,
    origin: [f32; 2],
    /// The eight rays per cell; `None` where a scan has seen the cell.
    rays: Vec<Option<[Ray; 8]>>,
    /// What the memory holds per feature cell.
    known: Vec<Known>,
}

impl FeatureGrid {
    /// The features of `map`'s unseen cells. A feature cell is a wall where any memory cell
    /// in it is one, seen where any is seen.
    pub fn of(map: &ExploredMap) -> Self {
        let (mw, mh) = map.size();
        let res = map.resolution();
        let origin = map.origin();
        let width = ((mw as f32 * res) / FEATURE_CELL_M).ceil().max(1.0) as usize;
        let height = ((mh as f32 * res) / FEATURE_CELL_M).ceil().max(1.0) as usize;
        let mut known = vec![Known::Unseen; width * height];
        for iy in 0..mh {
            for ix in 0..mw {
                let Some(cell) = map.cell_state(ix, iy) else {
                    continue;
                };
                let fx = (((ix as f32 + 0.5) * res) / FEATURE_CELL_M) as usize;
                let fy = (((iy as f32 + 0.5) * res) / FEATURE_CELL_M) as usize;
                let k = fy.min(height - 1) * width + fx.min(width - 1);
                known[k] = match (known[k], cell) {
                    (Known::Wall, _) | (_, true) => Known::Wall,
                    _ => Known::Free,
                };
            }
        }
        let rays = rays_of(&known, width, height);
        Self {
            width,
            height,
            origin,
            rays,
            known,
        }
    }

    /// What the memory holds in the square of `2 half + 1` feature cells a side round the
    /// cell at `p`, row by row, turned by quarter turns so that `goal` lies within 45 degrees
    /// of the first axis: 0 unseen, 1 free, 2 wall, 3 outside the memory (for offline fits of
    /// a wider view than the rays).
    pub fn window(&self, p: [f32; 2], goal: [f32; 2], half: usize) -> Vec<u8> {
        let half = half as i64;
        let fx = ((p[0] - self.origin[0]) / FEATURE_CELL_M).floor() as i64;
        let fy = ((p[1] - self.origin[1]) / FEATURE_CELL_M).floor() as i64;
        let bearing = (goal[1] - p[1]).atan2(goal[0] - p[0]);
        let quarter = ((bearing / std::f32::consts::FRAC_PI_2).round() as i64).rem_euclid(4);
        let mut out = Vec::with_capacity(((2 * half + 1) * (2 * half + 1)) as usize);
        for v in -half..=half {
            for u in -half..=half {
                // (u, v) in the goal's frame, turned back to the memory's.
                let (dx, dy) = match quarter {
                    0 => (u, v),
                    1 => (-v, u),
                    2 => (-u, -v),
                    _ => (v, -u),
                };
                let (x, y) = (fx + dx, fy + dy);
                let inside = x >= 0 && y >= 0 && x < self.width as i64 && y < self.height as i64;
                out.push(if inside {
                    match self.known[y as usize * self.width + x as usize] {
                        Known::Unseen => 0,
                        Known::Free => 1,
                        Known::Wall => 2,
                    }
                } else {
                    3
                });
            }
        }
        out
    }

    /// The features of the unseen cell at `p` on a route of a robot at `robot` to `goal`;
    /// `None` where a scan has seen the cell or outside the memory.
    pub fn at(&self, p: [f32; 2], robot: [f32; 2], goal: [f32; 2]) -> Option<[f32; FEATURES]> {
        let fx = (p[0] - self.origin[0]) / FEATURE_CELL_M;
        let fy = (p[1] - self.origin[1]) / FEATURE_CELL_M;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        if ix >= self.width || iy >= self.height {
            return None;
        }
        let rays = self.rays[iy * self.width + ix].as_ref()?;
        Some(features(rays, p, robot, goal))
    }
}

/// Along one direction, per cell: steps to the first wall and to the first seen cell (and
/// whether that one is a wall), each `None` beyond reach.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Ray {
    wall: Option<u16>,
    seen: Option<(u16, bool)>,
}

/// The rays of the unseen cells of `known` (`width` x `height` feature cells).
fn rays_of(known: &[Known], width: usize, height: usize) -> Vec<Option<[Ray; 8]>> {
    let mut rays = vec![[Ray::default(); 8]; known.len()];
    for (d, &(dx, dy)) in DIRECTIONS.iter().enumerate() {
        let step_m = FEATURE_CELL_M * ((dx * dx + dy * dy) as f32).sqrt();
        let reach = (REACH_M / step_m).floor() as u16;
        // Visit each cell after its neighbour along the direction.
        let ys: Vec<usize> = if dy > 0 {
            (0..height).rev().collect()
        } else {
            (0..height).collect()
        };
        let xs: Vec<usize> = if dx > 0 {
            (0..width).rev().collect()
        } else {
            (0..width).collect()
        };
        for &y in &ys {
            for &x in &xs {
                let (nx, ny) = (x as i64 + i64::from(dx), y as i64 + i64::from(dy));
                if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                    continue;
                }
                let n = ny as usize * width + nx as usize;
                let next = rays[n][d];
                let ray = &mut rays[y * width + x][d];
                ray.wall = match known[n] {
                    Known::Wall => Some(1),
                    _ => next.wall.map(|s| s + 1).filter(|&s| s <= reach),
                };
                ray.seen = match known[n] {
                    Known::Wall => Some((1, true)),
                    Known::Free => Some((1, false)),
                    Known::Unseen => next
                        .seen
                        .map(|(s, wall)| (s + 1, wall))
                        .filter(|&(s, _)| s <= reach),
                };
            }
        }
    }
    known
        .iter()
        .zip(rays)
        .map(|(&k, rays)| (k == Known::Unseen).then_some(rays))
        .collect()
}

/// Metres of `steps` steps along direction `d`.
fn distance(d: usize, steps: u16) -> f32 {
    let (dx, dy) = DIRECTIONS[d];
    f32::from(steps) * FEATURE_CELL_M * ((dx * dx + dy * dy) as f32).sqrt()
}

/// The direction of [`DIRECTIONS`] nearest the one from `from` to `to` (the first where they
/// coincide).
fn nearest_direction(from: [f32; 2], to: [f32; 2]) -> usize {
    let angle = (to[1] - from[1]).atan2(to[0] - from[0]);
    let sector = (angle / std::f32::consts::FRAC_PI_4).round() as i64;
    sector.rem_euclid(8) as usize
}

/// The features of the unseen cell at `p` with `rays`, on a route from `robot` to `goal`.
fn features(rays: &[Ray; 8], p: [f32; 2], robot: [f32; 2], goal: [f32; 2]) -> [f32; FEATURES] {
    let bit = |b: bool| f32::from(u8::from(b));
    let seen_wall = |r: &Ray| r.seen.is_some_and(|(_, w)| w);
    let seen_free = |r: &Ray| r.seen.is_some_and(|(_, w)| !w);
    let mut f = [0.0_f32; FEATURES];
    let mut nearest = REACH_M;
    for (d, ray) in rays.iter().enumerate() {
        f[0] += bit(ray.wall.is_some());
        f[4] += ray.wall.map_or(REACH_M, |s| distance(d, s).min(REACH_M));
        f[1] += bit(seen_wall(ray));
        f[2] += bit(seen_free(ray));
        if let Some((s, _)) = ray.seen {
            nearest = nearest.min(distance(d, s));
        }
    }
    for d in 0..4 {
        let (a, b) = (&rays[d], &rays[d + 4]);
        f[3] += bit(a.wall.is_some() && b.wall.is_some());
        f[6] += bit(seen_wall(a) && seen_wall(b));
    }
    let goalward = &rays[nearest_direction(p, goal)];
    let robotward = &rays[nearest_direction(p, robot)];
    [
        f[0] / 8.0,
        f[1] / 8.0,
        f[2] / 8.0,
        f[3] / 4.0,
        f[4] / (8.0 * REACH_M),
        nearest / REACH_M,
        f[6] / 4.0,
        bit(goalward.wall.is_some()),
        bit(seen_wall(goalward)),
        bit(seen_free(goalward)),
        bit(robotward.wall.is_some()),
        bit(seen_wall(robotward)),
        bit(seen_free(robotward)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior(cost: f32) -> UnseenPrior {
        UnseenPrior {
            cost,
            weights: [0.0; FEATURES],
            bias: 0.0,
        }
    }

    #[test]
    fn bad_fields_are_rejected_by_name() {
        assert!(prior(2.0).validate().is_ok());
        let err = prior(-1.0).validate().unwrap_err().to_string();
        assert!(err.contains("unseen_prior.cost"), "{err}");
        let mut nan = prior(1.0);
        nan.weights[3] = f32::NAN;
        let err = nan.validate().unwrap_err().to_string();
        assert!(err.contains("unseen_prior.weights"), "{err}");
        let mut inf = prior(1.0);
        inf.bias = f32::INFINITY;
        assert!(inf.validate().unwrap_err().to_string().contains("bias"));
        let toml_err = toml::from_str::<UnseenPrior>("cost = 1.0\nbias = 0.0\nweight = []\n")
            .unwrap_err()
            .to_string();
        assert!(toml_err.contains("unknown field"), "{toml_err}");
    }

    #[test]
    fn the_probability_follows_the_logit_and_never_overflows() {
        let mut p = prior(4.0);
        assert!((p.probability(&[0.0; FEATURES]) - 0.5).abs() < 1e-6);
        assert!((p.cost_factor(&[0.0; FEATURES]) - 3.0).abs() < 1e-6);
        p.weights[0] = 1e6;
        assert_eq!(p.probability(&[1.0; FEATURES]), 1.0);
        assert!(p.probability(&[-1.0; FEATURES]) < 1e-12);
    }

    /// The features of a 9 x 9 feature grid, unseen but for the cells given, with the robot
    /// far along -x and the goal far along +x.
    fn grid_with(cells: &[((usize, usize), Known)]) -> Vec<Option<[f32; FEATURES]>> {
        let mut known = vec![Known::Unseen; 81];
        for &((x, y), k) in cells {
            known[y * 9 + x] = k;
        }
        let rays = rays_of(&known, 9, 9);
        (0..81)
            .map(|i| {
                let p = [(i % 9) as f32, (i / 9) as f32];
                let (robot, goal) = ([-100.0, p[1]], [100.0, p[1]]);
                rays[i].as_ref().map(|r| features(r, p, robot, goal))
            })
            .collect()
    }

    #[test]
    fn a_cell_walled_on_both_sides_and_seen_free_ahead_has_the_features_of_a_corridor() {
        // Walls two cells above and below the centre (4, 4), seen free floor to its left.
        let f = grid_with(&[
            ((4, 6), Known::Wall),
            ((4, 2), Known::Wall),
            ((3, 4), Known::Free),
        ]);
        let c = f[4 * 9 + 4].expect("the centre is unseen");
        assert_eq!(c[0], 2.0 / 8.0, "walls up and down");
        assert_eq!(c[1], 2.0 / 8.0, "seen first: the two walls");
        assert_eq!(c[2], 1.0 / 8.0, "seen first: the free cell to the left");
        assert_eq!(c[3], 1.0 / 4.0, "one line walled at both ends");
        assert_eq!(c[6], 1.0 / 4.0);
        assert!(
            (c[5] - FEATURE_CELL_M / REACH_M).abs() < 1e-6,
            "nearest seen: 1 cell"
        );
        let mean = (6.0 * REACH_M + 2.0 * 2.0 * FEATURE_CELL_M) / (8.0 * REACH_M);
        assert!((c[4] - mean).abs() < 1e-6, "{} against {mean}", c[4]);
        // Toward the goal (+x) nothing is known; toward the robot (-x) the free cell.
        assert_eq!(c[7..], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        // Seen cells have no features.
        assert!(f[4 * 9 + 3].is_none() && f[6 * 9 + 4].is_none());
    }

    #[test]
    fn a_wall_hides_what_lies_behind_it_from_the_seen_free_count() {
        // From (0, 4) looking +x: a wall at (2, 4) comes before free floor at (5, 4).
        let f = grid_with(&[((2, 4), Known::Wall), ((5, 4), Known::Free)]);
        let c = f[4 * 9].expect("unseen");
        assert_eq!(c[1], 1.0 / 8.0);
        assert_eq!(c[2], 0.0);
        assert_eq!(c[7..10], [1.0, 1.0, 0.0], "the wall lies toward the goal");
        // Beyond the wall, at (3, 4), the wall is first to the left and the floor to the right.
        let c = f[4 * 9 + 3].expect("unseen");
        assert_eq!((c[1], c[2]), (1.0 / 8.0, 1.0 / 8.0));
        assert_eq!(c[7..], [0.0, 0.0, 1.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn the_window_turns_with_the_goal_and_marks_the_outside() {
        // 5 x 5 feature cells, a wall east of the centre (2, 2), free floor north of it.
        let mut known = vec![Known::Unseen; 25];
        known[2 * 5 + 3] = Known::Wall;
        known[3 * 5 + 2] = Known::Free;
        let grid = FeatureGrid {
            width: 5,
            height: 5,
            origin: [0.0, 0.0],
            rays: rays_of(&known, 5, 5),
            known,
        };
        let centre = [2.5 * FEATURE_CELL_M, 2.5 * FEATURE_CELL_M];
        // Goal east: the window is the memory as it lies; ahead (index 5) is the wall.
        let east = grid.window(centre, [100.0, centre[1]], 1);
        assert_eq!(east, vec![0, 0, 0, 0, 0, 2, 0, 1, 0]);
        // Goal north: the free cell is ahead, the wall to the right (v = -1).
        let north = grid.window(centre, [centre[0], 100.0], 1);
        assert_eq!(north, vec![0, 2, 0, 0, 0, 1, 0, 0, 0]);
        // At a corner, the cells beyond the memory are 3.
        let corner = grid.window([0.1, 0.1], [100.0, 0.1], 1);
        assert_eq!(corner, vec![3, 3, 3, 3, 0, 0, 3, 0, 0]);
    }

    #[test]
    fn the_nearest_direction_rounds_the_bearing_to_the_eight_rays() {
        assert_eq!(nearest_direction([0.0, 0.0], [5.0, 0.4]), 0);
        assert_eq!(nearest_direction([0.0, 0.0], [3.0, 3.2]), 1);
        assert_eq!(nearest_direction([0.0, 0.0], [-4.0, 0.1]), 4);
        assert_eq!(nearest_direction([0.0, 0.0], [-4.0, -0.1]), 4);
        assert_eq!(nearest_direction([1.0, 1.0], [1.0, -3.0]), 6);
        assert_eq!(nearest_direction([0.0, 0.0], [2.0, -2.1]), 7);
    }
}
