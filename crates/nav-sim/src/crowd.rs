//! Pedestrians: discs that walk along A* waypoints and avoid each other, the walls and the
//! robot with a social-force model.
//!
//! # Model
//! Each pedestrian follows the waypoints of a [`CoarsePlanner`] path (planned once per goal,
//! never per step) and is steered by a social force in the style of Helbing and Molnár (1995),
//! with the circular interaction and anisotropy of Helbing, Farkas and Vicsek (2000):
//!
//! - driving: `(v_des - v) / tau`, with `v_des` of the preferred speed towards the current
//!   waypoint (slowing down near the last one, so pedestrians come to rest on their goal);
//! - other pedestrians and the robot: `A exp((r_ij - d_ij) / B) (w n_ij + k t_ij)`, where
//!   `w = lambda + (1 - lambda) (1 + cos phi) / 2` weighs what is ahead more than what is
//!   behind, and `t_ij` (`n_ij` turned a quarter to the left, that is towards the walker's
//!   right when the other comes head on) with weight `k` breaks the symmetry of head-on
//!   encounters: both step to their right, as people do, instead of stalling face to face;
//! - walls: `A_w exp((r - d_w) / B_w) n_w` from the nearest occupied cell of the planner's
//!   coarse grid (which covers the fine walls, so walls are never felt later than they are).
//!
//! Speeds are capped at `max_speed_factor` times the preferred speed (Helbing's 1.3), and a
//! step of `dt` is split into sub-steps of at most `max_substep` seconds.
//!
//! Why a social force rather than ORCA (the `dodgy_2d` crate): it is a few dozen lines with no
//! dependency, costs a handful of multiply-adds per pair and allocates nothing per step, and
//! walls enter as one more force from a grid look-up instead of polygon obstacles that ORCA
//! would need rebuilt from every new training map. What ORCA guarantees (no overlap), the
//! forces only make unlikely; for walls the hard rule below makes it certain.
//!
//! # Walls are never entered
//! After the forces, a move is accepted only if the disc then overlaps no occupied cell of the
//! fine grid ([`disc_clear`]); otherwise the pedestrian slides along the free axis (x or y
//! alone), or stands still. Pedestrians start clear, so they stay clear forever. The fine check
//! is skipped when the planner's coarse clearance already proves the disc clear.
//!
//! # Route ends
//! Training pedestrians ([`Crowd::wandering`]) pick a new reachable goal at least
//! `min_goal_distance` away when they arrive (as the reference does), or when they have not
//! reached a waypoint for `patience` seconds. Scenario pedestrians ([`Crowd::on_routes`]) do
//! what [`RouteEnd`] says.

use std::sync::Arc;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::lidar::Disc;
use crate::replay::Recording;
use nav_plan::grid::OccupancyGrid;
use nav_plan::planner::{CoarsePlanner, disc_clear, dist};

/// Pedestrian model settings; `Default` gives the reference values and Helbing's force constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdConfig {
    /// Disc radius in metres.
    pub radius: f32,
    /// Range `[low, high]` of the preferred speed in m/s, drawn per pedestrian per episode.
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub speed_range: [f32; 2],
    /// Relaxation time `tau` of the driving force, in seconds.
    pub relaxation_time: f32,
    /// Speed cap as a multiple of the preferred speed.
    pub max_speed_factor: f32,
    /// Strength `A` of the pedestrian-pedestrian repulsion, in m/s^2.
    pub pedestrian_strength: f32,
    /// Range `B` of the pedestrian-pedestrian repulsion, in metres.
    pub pedestrian_range: f32,
    /// Strength of the repulsion from the robot, in m/s^2.
    pub robot_strength: f32,
    /// Range of the repulsion from the robot, in metres.
    pub robot_range: f32,
    /// Share in [0, 1] of the pedestrians that feel no force from the robot (robot-blind:
    /// they walk into it as if it were not there), drawn per pedestrian per episode. 0 (the
    /// default) draws nothing, so the episodes are those of a crowd without the option.
    pub robot_blind_share: f32,
    /// Share in [0, 1] of wandering pedestrians whose first walk crosses the robot's straight
    /// start-goal line: each starts 2-6 m to one side of a point on the middle 70 % of the
    /// line and walks to a point 2-6 m beyond it on the other side, then wanders as the
    /// others. 0 (the default) draws nothing. Scenario pedestrians keep their routes.
    pub crossing_share: f32,
    /// Anisotropy `lambda` in [0, 1]: weight of what is behind relative to what is ahead.
    pub anisotropy: f32,
    /// Weight `k` of the sideways push that makes walkers pass on their right.
    pub keep_right: f32,
    /// Others farther than this many metres (centre to centre) are ignored.
    pub interaction_cutoff: f32,
    /// Strength `A_w` of the wall repulsion, in m/s^2.
    pub wall_strength: f32,
    /// Range `B_w` of the wall repulsion, in metres.
    pub wall_range: f32,
    /// Walls farther than this many metres from the disc's edge are ignored.
    pub wall_cutoff: f32,
    /// A waypoint counts as passed within this distance, in metres (reference: 1.0).
    pub waypoint_tolerance: f32,
    /// The last waypoint counts as reached within this distance, in metres (reference: 0.5).
    pub goal_tolerance: f32,
    /// New goals of wandering pedestrians are at least this far, in metres (reference: 10).
    pub min_goal_distance: f32,
    /// A wandering pedestrian that reaches no waypoint for this many seconds picks a new goal
    /// (pedestrians slower than 0.1 m/s count as standing and never do).
    pub patience: f32,
    /// Longest integration sub-step, in seconds.
    pub max_substep: f32,
    /// Least gap, in metres, between the discs of two pedestrians when they are placed.
    pub spawn_gap: f32,
}

impl Default for CrowdConfig {
    fn default() -> Self {
        Self {
            radius: 0.25,
            speed_range: [0.0, 0.6],
            relaxation_time: 0.5,
            max_speed_factor: 1.3,
            pedestrian_strength: 2.0,
            pedestrian_range: 0.3,
            robot_strength: 3.0,
            robot_range: 0.3,
            robot_blind_share: 0.0,
            crossing_share: 0.0,
            anisotropy: 0.35,
            keep_right: 0.5,
            interaction_cutoff: 3.0,
            wall_strength: 5.0,
            wall_range: 0.1,
            wall_cutoff: 0.5,
            waypoint_tolerance: 1.0,
            goal_tolerance: 0.5,
            min_goal_distance: 10.0,
            patience: 30.0,
            max_substep: 0.1,
            spawn_gap: 0.3,
        }
    }
}

impl CrowdConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), CrowdError> {
        let bad = |field: &'static str, problem: &str| {
            Err(CrowdError::BadConfig {
                field,
                problem: problem.to_string(),
            })
        };
        let positive = [
            ("radius", self.radius),
            ("relaxation_time", self.relaxation_time),
            ("pedestrian_range", self.pedestrian_range),
            ("robot_range", self.robot_range),
            ("interaction_cutoff", self.interaction_cutoff),
            ("wall_range", self.wall_range),
            ("waypoint_tolerance", self.waypoint_tolerance),
            ("goal_tolerance", self.goal_tolerance),
            ("patience", self.patience),
            ("max_substep", self.max_substep),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(
                    field,
                    &format!("is {v}: it must be a positive finite number"),
                );
            }
        }
        let non_negative = [
            ("max_speed_factor", self.max_speed_factor),
            ("pedestrian_strength", self.pedestrian_strength),
            ("robot_strength", self.robot_strength),
            ("keep_right", self.keep_right),
            ("wall_strength", self.wall_strength),
            ("wall_cutoff", self.wall_cutoff),
            ("min_goal_distance", self.min_goal_distance),
            ("spawn_gap", self.spawn_gap),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, &format!("is {v}: it must be a finite number >= 0"));
            }
        }
        for (field, share) in [
            ("robot_blind_share", self.robot_blind_share),
            ("crossing_share", self.crossing_share),
        ] {
            if !(0.0..=1.0).contains(&share) {
                return bad(field, &format!("is {share}: it must lie in [0, 1]"));
            }
        }
        if !(0.0..=1.0).contains(&self.anisotropy) {
            return bad(
                "anisotropy",
                &format!("is {}: it must lie in [0, 1]", self.anisotropy),
            );
        }
        let [lo, hi] = self.speed_range;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return bad(
                "speed_range",
                &format!("is [{lo}, {hi}]: it must be finite with 0 <= low <= high"),
            );
        }
        Ok(())
    }
}

/// What a scenario pedestrian does once it reaches the end of its route.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RouteEnd {
    /// Stop and stand on the goal (pushed away, it walks back to it), as in the reference's
    /// test scenarios.
    #[default]
    Stop,
    /// Walk the same route back to the start, and so on forever.
    Return,
    /// Carry on like a training pedestrian: random reachable goals, one after another.
    Wander,
}

/// Why a crowd could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CrowdError {
    /// A config field is out of range.
    #[error("crowd field `{field}` {problem}")]
    BadConfig {
        /// The field's name.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// A route's start is not free on the pedestrians' inflated grid.
    #[error(
        "pedestrian route {route}: start ({}, {}) is not free on the pedestrians' inflated grid",
        point[0],
        point[1]
    )]
    StartBlocked {
        /// Index of the route.
        route: usize,
        /// The start point.
        point: [f32; 2],
    },
    /// A route's goal is not free on the pedestrians' inflated grid.
    #[error(
        "pedestrian route {route}: goal ({}, {}) is not free on the pedestrians' inflated grid",
        point[0],
        point[1]
    )]
    GoalBlocked {
        /// Index of the route.
        route: usize,
        /// The goal point.
        point: [f32; 2],
    },
    /// A route's start and goal are free but not connected.
    #[error(
        "pedestrian route {route}: no path from ({}, {}) to ({}, {}) on the pedestrians' inflated grid",
        start[0],
        start[1],
        goal[0],
        goal[1]
    )]
    NotConnected {
        /// Index of the route.
        route: usize,
        /// The start point.
        start: [f32; 2],
        /// The goal point.
        goal: [f32; 2],
    },
    /// Not enough free room to place all wandering pedestrians.
    #[error("placed only {placed} of {requested} pedestrians: no free room left for the others")]
    NoRoom {
        /// Pedestrians placed before giving up.
        placed: usize,
        /// Pedestrians asked for.
        requested: usize,
    },
}

/// One pedestrian: a disc with a route of waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Pedestrian {
    /// Centre in metres.
    pub position: [f32; 2],
    /// Velocity in m/s.
    pub velocity: [f32; 2],
    /// Disc radius in metres.
    pub radius: f32,
    preferred_speed: f32,
    /// Route points: where the route began, then the planner's waypoints, the goal last.
    route: Vec<[f32; 2]>,
    /// Index in `route` of the point walked towards.
    next: usize,
    /// Walking the route from its end back to its start ([`RouteEnd::Return`]).
    backwards: bool,
    /// Picks a new goal on arrival.
    wandering: bool,
    /// Seconds since the last waypoint was reached.
    since_progress: f32,
    /// Feels no force from the robot ([`CrowdConfig::robot_blind_share`]).
    robot_blind: bool,
}

impl Pedestrian {
    /// Whether it feels no force from the robot ([`CrowdConfig::robot_blind_share`]).
    pub fn is_robot_blind(&self) -> bool {
        self.robot_blind
    }

    /// The disc the LiDAR sees.
    pub fn disc(&self) -> Disc {
        Disc {
            center: self.position,
            radius: self.radius,
        }
    }

    /// Preferred walking speed in m/s.
    pub fn preferred_speed(&self) -> f32 {
        self.preferred_speed
    }

    /// The route point the pedestrian walks towards now.
    pub fn target(&self) -> [f32; 2] {
        self.route[self.next]
    }

    /// Where the current route leads: its goal, or its start when walking back.
    pub fn destination(&self) -> [f32; 2] {
        self.route[self.last_index()]
    }

    /// The route being walked: its first point, the waypoints, then the goal.
    pub fn route(&self) -> &[[f32; 2]] {
        &self.route
    }

    /// Whether the pedestrian stands within the goal tolerance of its destination, with no
    /// waypoint left.
    pub fn has_arrived(&self, cfg: &CrowdConfig) -> bool {
        self.next == self.last_index() && dist(self.position, self.target()) < cfg.goal_tolerance
    }

    fn last_index(&self) -> usize {
        if self.backwards {
            0
        } else {
            self.route.len() - 1
        }
    }

    fn advance(&mut self) {
        if self.backwards {
            self.next -= 1;
        } else {
            self.next += 1;
        }
        self.since_progress = 0.0;
    }
}

/// A group of pedestrians stepped together.
#[derive(Debug, Clone)]
pub struct Crowd {
    pedestrians: Vec<Pedestrian>,
    cfg: CrowdConfig,
    end: RouteEnd,
    /// Scratch: accelerations of the current sub-step, one per pedestrian.
    accel: Vec<[f32; 2]>,
    /// Scratch: waypoints of a new path.
    path: Vec<[f32; 2]>,
    /// A replayed crowd's recording and the second of it the crowd is at.
    replay: Option<(Arc<Recording>, f64)>,
}

/// A replayed walker's velocity is its motion over this many seconds up to now.
const REPLAY_VELOCITY_WINDOW_S: f64 = 0.1;

/// Tries at drawing a goal at least `min_goal_distance` away before taking the farthest drawn.
const GOAL_TRIES: usize = 16;
/// Tries at placing one wandering pedestrian.
const SPAWN_TRIES: usize = 500;
/// Tries at placing a crossing pedestrian before it is placed as the others.
const CROSSING_TRIES: usize = 50;
/// Range of the distance (m) from the robot's line at which a crossing walk starts and ends.
const CROSSING_OFFSET_M: [f32; 2] = [2.0, 6.0];
/// How far, in metres, a pedestrian pushed off the free grid looks for a cell to replan from.
const REPLAN_SEARCH: f32 = 2.0;
/// Pedestrians slower than this (m/s) count as standing: they never lose patience.
const STANDING_SPEED: f32 = 0.1;
/// Cap on exponents of the repulsion terms, so extreme settings give large forces, not infinity.
const MAX_EXPONENT: f32 = 20.0;

impl Crowd {
    /// Scenario pedestrians: one per (start, goal) route; errors name the route index and the
    /// point if a start/goal is not free or not connected.
    pub fn on_routes(
        planner: &CoarsePlanner,
        routes: &[([f32; 2], [f32; 2])],
        cfg: &CrowdConfig,
        end: RouteEnd,
        rng: &mut ChaCha8Rng,
    ) -> Result<Crowd, CrowdError> {
        cfg.validate()?;
        let mut pedestrians = Vec::with_capacity(routes.len());
        for (route, &(start, goal)) in routes.iter().enumerate() {
            if !planner.is_free(start) || !planner.disc_clear_coarse(start, cfg.radius) {
                return Err(CrowdError::StartBlocked {
                    route,
                    point: start,
                });
            }
            if !planner.is_free(goal) {
                return Err(CrowdError::GoalBlocked { route, point: goal });
            }
            let mut points = vec![start];
            let mut waypoints = Vec::new();
            if !planner.path_into(start, goal, &mut waypoints) {
                return Err(CrowdError::NotConnected { route, start, goal });
            }
            points.extend_from_slice(&waypoints);
            pedestrians.push(new_pedestrian(cfg, points, false, rng));
        }
        Ok(Self::from_pedestrians(pedestrians, cfg, end))
    }

    /// Training pedestrians at random free spots, wandering between random reachable goals; none
    /// starts within the given (point, radius) keep-clear discs (robot start, goal). With
    /// `robot_line` = the robot's (start, goal), a [`CrowdConfig::crossing_share`] of them
    /// first walk across that line.
    pub fn wandering(
        planner: &CoarsePlanner,
        count: usize,
        keep_clear: &[([f32; 2], f32)],
        robot_line: Option<([f32; 2], [f32; 2])>,
        cfg: &CrowdConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<Crowd, CrowdError> {
        cfg.validate()?;
        let mut pedestrians: Vec<Pedestrian> = Vec::with_capacity(count);
        let mut path = Vec::new();
        let no_room = |placed| CrowdError::NoRoom {
            placed,
            requested: count,
        };
        for placed in 0..count {
            let fits = |p: [f32; 2], pedestrians: &[Pedestrian]| {
                keep_clear.iter().all(|&(c, r)| dist(p, c) >= r)
                    && pedestrians
                        .iter()
                        .all(|o| dist(p, o.position) >= cfg.radius + o.radius + cfg.spawn_gap)
                    && planner.disc_clear_coarse(p, cfg.radius)
            };
            // Drawn only when asked for, so that crowds without crossers keep their streams.
            let crossing = match robot_line {
                Some(line)
                    if cfg.crossing_share > 0.0 && rng.random::<f32>() < cfg.crossing_share =>
                {
                    (0..CROSSING_TRIES).find_map(|_| {
                        let (start, goal) = crossing_walk(line, rng);
                        (planner.is_free(start)
                            && planner.is_free(goal)
                            && fits(start, &pedestrians)
                            && planner.path_into(start, goal, &mut path))
                        .then_some(start)
                    })
                }
                _ => None,
            };
            let mut ped = if let Some(start) = crossing {
                let mut route = vec![start];
                route.extend_from_slice(&path);
                new_pedestrian(cfg, route, true, rng)
            } else {
                let spot = (0..SPAWN_TRIES).find_map(|_| {
                    let p = planner.random_free_point(rng, None)?;
                    fits(p, &pedestrians).then_some(p)
                });
                let start = spot.ok_or_else(|| no_room(placed))?;
                new_pedestrian(cfg, vec![start, start], true, rng)
            };
            if crossing.is_none() && !pick_new_goal(&mut ped, planner, cfg, rng, &mut path) {
                return Err(no_room(placed));
            }
            pedestrians.push(ped);
        }
        Ok(Self::from_pedestrians(pedestrians, cfg, RouteEnd::Wander))
    }

    /// A prediction of walkers seen at `(position, velocity)`: each walks at its current speed
    /// toward the free point `lookahead_m` ahead along its heading (the nearest free cell
    /// within `snap_m` of it when that point is in a wall), along the planner's path, with
    /// the social forces among them and from the walls; none reacts to a robot. Walkers
    /// slower than the standing speed stand, and all do when `lookahead_m` is not a positive
    /// number. A diagnostic of what the map tells of where people walk (the bench's
    /// `track_recall` scores it against constant velocity).
    pub fn predicted(
        planner: &CoarsePlanner,
        walkers: &[([f32; 2], [f32; 2])],
        lookahead_m: f32,
        snap_m: f32,
        cfg: &CrowdConfig,
    ) -> Crowd {
        let mut path = Vec::new();
        let walks = lookahead_m > 0.0 && lookahead_m.is_finite();
        let pedestrians = walkers
            .iter()
            .map(|&(position, velocity)| {
                let speed = velocity[0].hypot(velocity[1]);
                let mut route = vec![position];
                if walks && speed >= STANDING_SPEED {
                    let ahead = [
                        position[0] + velocity[0] / speed * lookahead_m,
                        position[1] + velocity[1] / speed * lookahead_m,
                    ];
                    let goal = if planner.is_free(ahead) {
                        Some(ahead)
                    } else {
                        planner.nearest_free_point(ahead, snap_m)
                    };
                    let from = planner.nearest_free_point(position, REPLAN_SEARCH);
                    match (from, goal) {
                        (Some(from), Some(goal)) if planner.path_into(from, goal, &mut path) => {
                            route.extend_from_slice(&path)
                        }
                        _ => route.push(ahead),
                    }
                }
                Pedestrian {
                    position,
                    velocity,
                    radius: cfg.radius,
                    preferred_speed: speed,
                    next: 1.min(route.len() - 1),
                    route,
                    backwards: false,
                    wandering: false,
                    since_progress: 0.0,
                    robot_blind: true,
                }
            })
            .collect();
        Self::from_pedestrians(pedestrians, cfg, RouteEnd::Stop)
    }

    fn from_pedestrians(pedestrians: Vec<Pedestrian>, cfg: &CrowdConfig, end: RouteEnd) -> Self {
        let n = pedestrians.len();
        Self {
            pedestrians,
            cfg: cfg.clone(),
            end,
            accel: vec![[0.0; 2]; n],
            path: Vec::new(),
            replay: None,
        }
    }

    /// A recorded crowd ([`crate::replay`]): the walkers of `recording` present at `start_s`
    /// seconds into it, then at each step those present at the new time, where the
    /// recording puts them. They never react to the robot, to each other or to walls; their
    /// discs have `cfg.radius`. The crowd's pedestrians are the walkers present now, so their
    /// number changes as walkers come and go.
    pub fn replayed(
        recording: Arc<Recording>,
        start_s: f64,
        cfg: &CrowdConfig,
    ) -> Result<Crowd, CrowdError> {
        cfg.validate()?;
        let mut crowd = Self::from_pedestrians(Vec::new(), cfg, RouteEnd::Stop);
        crowd.replay = Some((recording, start_s));
        crowd.place_replayed();
        Ok(crowd)
    }

    /// Seconds into its recording for a replayed crowd.
    pub fn replay_time_s(&self) -> Option<f64> {
        self.replay.as_ref().map(|(_, t)| *t)
    }

    /// Puts the walkers present at the replay's time where the recording has them.
    fn place_replayed(&mut self) {
        let Some((recording, t_s)) = &self.replay else {
            return;
        };
        let t_s = *t_s;
        self.pedestrians.clear();
        for walker in recording.walkers() {
            let Some(position) = walker.position_at(t_s) else {
                continue;
            };
            let before = walker
                .position_at(t_s - REPLAY_VELOCITY_WINDOW_S)
                .unwrap_or(position);
            let window = REPLAY_VELOCITY_WINDOW_S as f32;
            let velocity = [
                (position[0] - before[0]) / window,
                (position[1] - before[1]) / window,
            ];
            self.pedestrians.push(Pedestrian {
                position,
                velocity,
                radius: self.cfg.radius,
                preferred_speed: velocity[0].hypot(velocity[1]),
                route: vec![position],
                next: 0,
                backwards: false,
                wandering: false,
                since_progress: 0.0,
                robot_blind: true,
            });
        }
        self.accel.resize(self.pedestrians.len(), [0.0; 2]);
    }

    /// Advance dt seconds; the robot is a disc (centre, radius) to avoid.
    ///
    /// `grid` and `planner` must be the map the crowd was set up on (the planner built from
    /// that grid). A `dt` that is not a positive finite number leaves the crowd as it is.
    pub fn step(
        &mut self,
        dt: f32,
        grid: &OccupancyGrid,
        planner: &CoarsePlanner,
        robot: ([f32; 2], f32),
        rng: &mut ChaCha8Rng,
    ) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        if let Some((_, t_s)) = &mut self.replay {
            *t_s += f64::from(dt);
            self.place_replayed();
            return;
        }
        let substeps = (dt / self.cfg.max_substep).ceil().clamp(1.0, 1000.0) as usize;
        let h = dt / substeps as f32;
        let robot_ok = robot.0[0].is_finite() && robot.0[1].is_finite() && robot.1.is_finite();
        for _ in 0..substeps {
            for ped in &mut self.pedestrians {
                update_route(ped, planner, &self.cfg, self.end, rng, &mut self.path);
                ped.since_progress += h;
            }
            for i in 0..self.pedestrians.len() {
                self.accel[i] = self.acceleration(i, planner, robot_ok.then_some(robot));
            }
            for (ped, a) in self.pedestrians.iter_mut().zip(&self.accel) {
                integrate(ped, *a, h, &self.cfg, grid, planner);
            }
        }
    }

    /// The pedestrians, in the order they were created.
    pub fn pedestrians(&self) -> &[Pedestrian] {
        &self.pedestrians
    }

    /// The settings the crowd was built with.
    pub fn config(&self) -> &CrowdConfig {
        &self.cfg
    }

    /// Social-force acceleration of pedestrian `i`.
    fn acceleration(
        &self,
        i: usize,
        planner: &CoarsePlanner,
        robot: Option<([f32; 2], f32)>,
    ) -> [f32; 2] {
        let cfg = &self.cfg;
        let ped = &self.pedestrians[i];
        let (heading, desired) = desired_velocity(ped, cfg);
        let mut a = [
            (desired[0] - ped.velocity[0]) / cfg.relaxation_time,
            (desired[1] - ped.velocity[1]) / cfg.relaxation_time,
        ];
        let cutoff2 = cfg.interaction_cutoff * cfg.interaction_cutoff;
        for (j, other) in self.pedestrians.iter().enumerate() {
            let offset = [
                ped.position[0] - other.position[0],
                ped.position[1] - other.position[1],
            ];
            if j == i || offset[0] * offset[0] + offset[1] * offset[1] > cutoff2 {
                continue;
            }
            // Coincident discs part along x, in opposite directions.
            let fallback = if i < j { [1.0, 0.0] } else { [-1.0, 0.0] };
            let f = Repulsion {
                strength: cfg.pedestrian_strength,
                range: cfg.pedestrian_range,
                reach: ped.radius + other.radius,
            }
            .social(offset, heading, fallback, cfg);
            a[0] += f[0];
            a[1] += f[1];
        }
        if let Some((centre, radius)) = robot.filter(|_| !ped.robot_blind) {
            let offset = [ped.position[0] - centre[0], ped.position[1] - centre[1]];
            if offset[0] * offset[0] + offset[1] * offset[1] <= cutoff2 {
                let f = Repulsion {
                    strength: cfg.robot_strength,
                    range: cfg.robot_range,
                    reach: ped.radius + radius.max(0.0),
                }
                .social(offset, heading, [1.0, 0.0], cfg);
                a[0] += f[0];
                a[1] += f[1];
            }
        }
        let f = wall_force(ped, planner, cfg);
        [a[0] + f[0], a[1] + f[1]]
    }
}

/// A walk across the robot's straight line `(start, goal)`: from a point 2-6 m to one side
/// of a point on the line's middle 70 % to a point 2-6 m to the other side.
fn crossing_walk((from, to): ([f32; 2], [f32; 2]), rng: &mut ChaCha8Rng) -> ([f32; 2], [f32; 2]) {
    let along = rng.random_range(0.15f32..0.85);
    let on_line = [
        from[0] + along * (to[0] - from[0]),
        from[1] + along * (to[1] - from[1]),
    ];
    let length = dist(from, to).max(f32::EPSILON);
    let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let normal = [
        -(to[1] - from[1]) / length * side,
        (to[0] - from[0]) / length * side,
    ];
    let [lo, hi] = CROSSING_OFFSET_M;
    let (a, b) = (rng.random_range(lo..hi), rng.random_range(lo..hi));
    (
        [on_line[0] + a * normal[0], on_line[1] + a * normal[1]],
        [on_line[0] - b * normal[0], on_line[1] - b * normal[1]],
    )
}

fn new_pedestrian(
    cfg: &CrowdConfig,
    route: Vec<[f32; 2]>,
    wandering: bool,
    rng: &mut ChaCha8Rng,
) -> Pedestrian {
    let [lo, hi] = cfg.speed_range;
    let preferred_speed = if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    };
    // Drawn only when asked for, so that crowds without robot-blind walkers keep their streams.
    let robot_blind = cfg.robot_blind_share > 0.0 && rng.random::<f32>() < cfg.robot_blind_share;
    Pedestrian {
        position: route[0],
        velocity: [0.0; 2],
        radius: cfg.radius,
        preferred_speed,
        next: 1.min(route.len() - 1),
        route,
        backwards: false,
        wandering,
        since_progress: 0.0,
        robot_blind,
    }
}

/// Passes waypoints within tolerance and handles arrival and lost patience.
fn update_route(
    ped: &mut Pedestrian,
    planner: &CoarsePlanner,
    cfg: &CrowdConfig,
    end: RouteEnd,
    rng: &mut ChaCha8Rng,
    path: &mut Vec<[f32; 2]>,
) {
    while ped.next != ped.last_index() && dist(ped.position, ped.target()) < cfg.waypoint_tolerance
    {
        ped.advance();
    }
    if ped.wandering && ped.preferred_speed >= STANDING_SPEED && ped.since_progress > cfg.patience {
        pick_new_goal(ped, planner, cfg, rng, path);
        return;
    }
    if !ped.has_arrived(cfg) {
        return;
    }
    if ped.wandering {
        pick_new_goal(ped, planner, cfg, rng, path);
        return;
    }
    match end {
        RouteEnd::Stop => {}
        RouteEnd::Return => {
            if ped.route.len() > 1 {
                ped.backwards = !ped.backwards;
                ped.advance();
            }
        }
        RouteEnd::Wander => {
            ped.wandering = true;
            pick_new_goal(ped, planner, cfg, rng, path);
        }
    }
}

/// Plans a route from the pedestrian's position to a random goal in its free component, at
/// least `min_goal_distance` away when one is drawn in a few tries (else the farthest drawn).
/// Returns false, leaving the route as it was, when no goal or no free start is found.
fn pick_new_goal(
    ped: &mut Pedestrian,
    planner: &CoarsePlanner,
    cfg: &CrowdConfig,
    rng: &mut ChaCha8Rng,
    path: &mut Vec<[f32; 2]>,
) -> bool {
    ped.since_progress = 0.0;
    let from = if planner.is_free(ped.position) {
        ped.position
    } else {
        match planner.nearest_free_point(ped.position, REPLAN_SEARCH) {
            Some(q) => q,
            None => return false,
        }
    };
    let mut farthest: Option<(f32, [f32; 2])> = None;
    for _ in 0..GOAL_TRIES {
        let Some(g) = planner.random_free_point(rng, Some(from)) else {
            break;
        };
        let d = dist(g, from);
        if farthest.is_none_or(|(fd, _)| d > fd) {
            farthest = Some((d, g));
        }
        if d >= cfg.min_goal_distance {
            break;
        }
    }
    let Some((_, goal)) = farthest else {
        return false;
    };
    if !planner.path_into(from, goal, path) {
        return false;
    }
    ped.route.clear();
    ped.route.push(ped.position);
    if from != ped.position {
        ped.route.push(from);
    }
    ped.route.extend_from_slice(path);
    ped.next = 1;
    ped.backwards = false;
    true
}

/// Unit heading and desired velocity towards the current route point; the last one is
/// approached at a speed that lets the pedestrian come to rest on it.
fn desired_velocity(ped: &Pedestrian, cfg: &CrowdConfig) -> ([f32; 2], [f32; 2]) {
    let target = ped.target();
    let to = [target[0] - ped.position[0], target[1] - ped.position[1]];
    let d = (to[0] * to[0] + to[1] * to[1]).sqrt();
    if d < 1e-6 {
        return ([0.0; 2], [0.0; 2]);
    }
    let e = [to[0] / d, to[1] / d];
    let speed = if ped.next == ped.last_index() {
        ped.preferred_speed.min(d / cfg.relaxation_time)
    } else {
        ped.preferred_speed
    };
    (e, [e[0] * speed, e[1] * speed])
}

/// An exponential repulsion `strength * exp((reach - d) / range)`.
struct Repulsion {
    strength: f32,
    range: f32,
    reach: f32,
}

impl Repulsion {
    fn magnitude(&self, d: f32) -> f32 {
        self.strength * ((self.reach - d) / self.range).min(MAX_EXPONENT).exp()
    }

    /// Social repulsion from another agent `offset` away (from it to us), weighted by the
    /// anisotropy and with the keep-right push; `fallback` is the direction when `d` is 0.
    fn social(
        &self,
        offset: [f32; 2],
        heading: [f32; 2],
        fallback: [f32; 2],
        cfg: &CrowdConfig,
    ) -> [f32; 2] {
        let d = (offset[0] * offset[0] + offset[1] * offset[1]).sqrt();
        let n = if d > 1e-6 {
            [offset[0] / d, offset[1] / d]
        } else {
            fallback
        };
        // cos(phi): how much the other lies ahead along our heading.
        let ahead = -(n[0] * heading[0] + n[1] * heading[1]);
        let weight = cfg.anisotropy + (1.0 - cfg.anisotropy) * 0.5 * (1.0 + ahead);
        let side = cfg.keep_right * ahead.max(0.0);
        let m = self.magnitude(d);
        [
            m * (weight * n[0] - side * n[1]),
            m * (weight * n[1] + side * n[0]),
        ]
    }
}

/// Repulsion from a nearby wall point, if it is within the wall cutoff of the disc's edge.
fn wall_force(ped: &Pedestrian, planner: &CoarsePlanner, cfg: &CrowdConfig) -> [f32; 2] {
    let reach = ped.radius + cfg.wall_cutoff;
    if planner.wall_clearance_bound(ped.position) > reach {
        return [0.0; 2];
    }
    let Some(q) = planner.nearby_wall_point(ped.position) else {
        return [0.0; 2];
    };
    let offset = [ped.position[0] - q[0], ped.position[1] - q[1]];
    let d = (offset[0] * offset[0] + offset[1] * offset[1]).sqrt();
    if d > reach || d < 1e-6 {
        // Beyond the cutoff, or inside a coarse wall cell (where the fine grid rule holds it).
        return [0.0; 2];
    }
    let m = Repulsion {
        strength: cfg.wall_strength,
        range: cfg.wall_range,
        reach: ped.radius,
    }
    .magnitude(d);
    [m * offset[0] / d, m * offset[1] / d]
}

/// Applies the acceleration with the speed cap, then moves the disc only where it stays clear
/// of walls: the full move, else along one axis (the larger first), else not at all.
fn integrate(
    ped: &mut Pedestrian,
    a: [f32; 2],
    h: f32,
    cfg: &CrowdConfig,
    grid: &OccupancyGrid,
    planner: &CoarsePlanner,
) {
    let mut v = [ped.velocity[0] + a[0] * h, ped.velocity[1] + a[1] * h];
    let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
    let cap = cfg.max_speed_factor * ped.preferred_speed;
    if !speed.is_finite() {
        v = [0.0; 2];
    } else if speed > cap {
        let s = if speed > 0.0 { cap / speed } else { 0.0 };
        v = [v[0] * s, v[1] * s];
    }
    let p = ped.position;
    let r = ped.radius;
    let clear = |q: [f32; 2]| planner.wall_clearance_bound(q) >= r || disc_clear(grid, q, r);
    let full = [p[0] + v[0] * h, p[1] + v[1] * h];
    let along_x = [full[0], p[1]];
    let along_y = [p[0], full[1]];
    let x_first = v[0].abs() >= v[1].abs();
    let (first, second) = if x_first {
        (along_x, along_y)
    } else {
        (along_y, along_x)
    };
    if clear(full) {
        ped.position = full;
    } else if clear(first) {
        ped.position = first;
        v[if x_first { 1 } else { 0 }] = 0.0;
    } else if clear(second) {
        ped.position = second;
        v[if x_first { 0 } else { 1 }] = 0.0;
    } else {
        v = [0.0; 2];
    }
    ped.velocity = v;
}

#[cfg(test)]
mod tests {
    use super::*;
    use nav_plan::planner::PlannerConfig;
    use rand::SeedableRng;

    fn open_map() -> (OccupancyGrid, CoarsePlanner) {
        let g = OccupancyGrid::new_free(200, 200, 0.05, [0.0, 0.0]).unwrap();
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        (g, p)
    }

    fn fixed_speed(speed: f32) -> CrowdConfig {
        CrowdConfig {
            speed_range: [speed, speed],
            ..CrowdConfig::default()
        }
    }

    const FAR_ROBOT: ([f32; 2], f32) = ([-100.0, -100.0], 0.5);

    #[test]
    fn scenario_pedestrians_reach_and_stay_on_their_goals() {
        let (g, p) = open_map();
        let cfg = fixed_speed(0.5);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let routes = [([1.5, 1.5], [8.5, 8.0]), ([8.5, 1.5], [1.5, 8.5])];
        let mut crowd = Crowd::on_routes(&p, &routes, &cfg, RouteEnd::Stop, &mut rng).unwrap();
        for _ in 0..400 {
            crowd.step(0.2, &g, &p, FAR_ROBOT, &mut rng);
        }
        for (ped, (_, goal)) in crowd.pedestrians().iter().zip(routes) {
            assert!(
                dist(ped.position, goal) < 0.3,
                "{:?} vs {goal:?}",
                ped.position
            );
            assert!(ped.has_arrived(&cfg));
        }
    }

    #[test]
    fn returning_pedestrians_walk_back_to_their_start() {
        let (g, p) = open_map();
        let cfg = fixed_speed(0.6);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let routes = [([1.5, 5.0], [8.5, 5.0])];
        let mut crowd = Crowd::on_routes(&p, &routes, &cfg, RouteEnd::Return, &mut rng).unwrap();
        let mut reached_goal = false;
        let mut back_home = false;
        for _ in 0..300 {
            crowd.step(0.2, &g, &p, FAR_ROBOT, &mut rng);
            let x = crowd.pedestrians()[0].position[0];
            reached_goal |= x > 8.0;
            back_home |= reached_goal && x < 2.0;
        }
        assert!(reached_goal && back_home);
    }

    #[test]
    fn head_on_walkers_pass_without_overlapping() {
        let (g, p) = open_map();
        let cfg = fixed_speed(0.6);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let routes = [([1.5, 5.0], [8.5, 5.0]), ([8.5, 5.0], [1.5, 5.0])];
        let mut crowd = Crowd::on_routes(&p, &routes, &cfg, RouteEnd::Stop, &mut rng).unwrap();
        let mut closest = f32::INFINITY;
        for _ in 0..300 {
            crowd.step(0.2, &g, &p, FAR_ROBOT, &mut rng);
            let [a, b] = [&crowd.pedestrians()[0], &crowd.pedestrians()[1]];
            closest = closest.min(dist(a.position, b.position));
        }
        assert!(
            closest > 2.0 * cfg.radius - 0.05,
            "discs overlapped: {closest}"
        );
        for (ped, (_, goal)) in crowd.pedestrians().iter().zip(routes) {
            assert!(
                dist(ped.position, goal) < 0.5,
                "stalled at {:?}",
                ped.position
            );
        }
    }

    #[test]
    fn pedestrians_give_way_to_the_robot_unless_robot_blind() {
        let (g, p) = open_map();
        let run = |share: f32| {
            let cfg = CrowdConfig {
                robot_blind_share: share,
                ..fixed_speed(0.6)
            };
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let mut crowd = Crowd::on_routes(
                &p,
                &[([1.5, 5.0], [8.5, 5.0])],
                &cfg,
                RouteEnd::Stop,
                &mut rng,
            )
            .unwrap();
            let robot = ([5.0, 5.0], 0.5);
            let mut closest = f32::INFINITY;
            for _ in 0..200 {
                crowd.step(0.2, &g, &p, robot, &mut rng);
                closest = closest.min(dist(crowd.pedestrians()[0].position, robot.0));
            }
            (crowd.pedestrians()[0].is_robot_blind(), closest)
        };
        let (blind, closest) = run(1.0);
        assert!(blind);
        assert!(closest < 0.5 + 0.25 - 0.1, "kept away: {closest}");
        let (blind, closest) = run(0.0);
        assert!(!blind);
        assert!(
            closest > 0.5 + 0.25 - 0.05,
            "walked into the robot: {closest}"
        );
        let bad = CrowdConfig {
            robot_blind_share: 1.5,
            ..CrowdConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(CrowdError::BadConfig {
                field: "robot_blind_share",
                ..
            })
        ));
    }

    #[test]
    fn predicted_walkers_walk_round_what_stands_in_their_way() {
        // An open floor 14 x 10 m with a block 1 x 3 m in the middle of it.
        let mut g = OccupancyGrid::new_free(280, 200, 0.05, [0.0, 0.0]).unwrap();
        for ix in 100..120 {
            for iy in 70..130 {
                g.set_occupied(ix, iy, true);
            }
        }
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        // One walks straight at the block, one barely moves.
        let walkers = [([2.0, 5.0], [0.5, 0.0]), ([10.0, 2.0], [0.0, 0.05])];
        let mut crowd = Crowd::predicted(&p, &walkers, 10.0, 3.0, &CrowdConfig::default());
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..100 {
            crowd.step(0.2, &g, &p, FAR_ROBOT, &mut rng);
        }
        let [walker, stander] = crowd.pedestrians() else {
            panic!("two walkers")
        };
        // Held at its velocity it would stand at the block's face (x = 5 m); on the map's
        // path it walks round the block toward the point 10 m ahead.
        assert!(walker.position[0] > 7.0, "{:?}", walker.position);
        assert!(disc_clear(&g, walker.position, walker.radius));
        assert!(
            dist(stander.position, [10.0, 2.0]) < 0.1,
            "{:?}",
            stander.position
        );
    }

    #[test]
    fn blocked_or_disconnected_routes_name_the_route() {
        let mut g = OccupancyGrid::new_free(200, 200, 0.05, [0.0, 0.0]).unwrap();
        for iy in 0..200 {
            g.set_occupied(100, iy, true);
        }
        let p = CoarsePlanner::new(&g, &PlannerConfig::default());
        let cfg = CrowdConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let ok = ([2.0, 2.0], [3.0, 8.0]);
        let err = |routes: &[([f32; 2], [f32; 2])]| {
            Crowd::on_routes(&p, routes, &cfg, RouteEnd::Stop, &mut rng.clone()).unwrap_err()
        };
        assert_eq!(
            err(&[ok, ([5.0, 2.0], [3.0, 3.0])]),
            CrowdError::StartBlocked {
                route: 1,
                point: [5.0, 2.0]
            }
        );
        assert_eq!(
            err(&[([2.0, 2.0], [0.1, 3.0])]),
            CrowdError::GoalBlocked {
                route: 0,
                point: [0.1, 3.0]
            }
        );
        let e = err(&[ok, ok, ([2.0, 2.0], [8.0, 8.0])]);
        assert!(
            matches!(e, CrowdError::NotConnected { route: 2, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("route 2"), "{e}");
        let bad = CrowdConfig {
            anisotropy: 2.0,
            ..CrowdConfig::default()
        };
        let e = Crowd::on_routes(&p, &[ok], &bad, RouteEnd::Stop, &mut rng).unwrap_err();
        assert!(e.to_string().contains("`anisotropy`"), "{e}");
        assert!(toml::from_str::<CrowdConfig>("radius = 0.3\nspeed = 1").is_err());
    }

    #[test]
    fn wandering_respects_keep_clear_discs_and_room() {
        let (_, p) = open_map();
        let cfg = CrowdConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let keep = [([5.0, 5.0], 3.0)];
        let crowd = Crowd::wandering(&p, 10, &keep, None, &cfg, &mut rng).unwrap();
        assert_eq!(crowd.pedestrians().len(), 10);
        for ped in crowd.pedestrians() {
            assert!(dist(ped.position, keep[0].0) >= 3.0);
            assert!(p.connected(ped.position, ped.destination()));
        }
        let everywhere = [([5.0, 5.0], 100.0)];
        let e = Crowd::wandering(&p, 3, &everywhere, None, &cfg, &mut rng).unwrap_err();
        assert_eq!(
            e,
            CrowdError::NoRoom {
                placed: 0,
                requested: 3
            }
        );
    }

    #[test]
    fn crossing_pedestrians_start_on_one_side_of_the_robot_line_and_head_to_the_other() {
        let (_, p) = open_map();
        let line = ([2.0, 5.0], [8.0, 5.0]);
        let keep = [(line.0, 1.0), (line.1, 1.0)];
        let side = |q: [f32; 2]| (q[1] - 5.0).signum();
        let crossing = CrowdConfig {
            crossing_share: 1.0,
            ..CrowdConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let crowd = Crowd::wandering(&p, 6, &keep, Some(line), &crossing, &mut rng).unwrap();
        for ped in crowd.pedestrians() {
            let (start, end) = (ped.position, ped.destination());
            assert!((2.0..=8.0).contains(&start[0]), "{start:?}");
            assert!((5.0 - start[1]).abs() >= 2.0 - 1e-4, "{start:?}");
            assert_eq!(side(start), -side(end), "{start:?} -> {end:?}");
        }
        // Share 0 draws nothing: the crowd is the one without the option, draw for draw.
        let plain = |line| {
            let mut rng = ChaCha8Rng::seed_from_u64(8);
            let cfg = CrowdConfig::default();
            let crowd = Crowd::wandering(&p, 6, &keep, line, &cfg, &mut rng).unwrap();
            crowd
                .pedestrians()
                .iter()
                .map(|q| q.position)
                .collect::<Vec<_>>()
        };
        assert_eq!(plain(Some(line)), plain(None));
        let bad = CrowdConfig {
            crossing_share: 1.5,
            ..CrowdConfig::default()
        };
        let e = bad.validate().unwrap_err();
        assert!(e.to_string().contains("crossing_share"), "{e}");
    }
}
