//! A safety filter between a controller and the robot for crowds that do not step aside:
//! each command is rolled out at constant speeds over a short horizon against where the
//! moving things of the scan ([`crate::tracks`]) are going at their velocities (or along
//! the walks a learned model predicts for them, [`crate::walker_motion`]). A command
//! that keeps the robot's footprint clear of them by the margin is sent as it is; otherwise
//! the filter sends, among a grid of commands, the one that keeps clear longest (of the
//! movers and of every other return of the scan), the nearest to the controller's command
//! among those. The controller keeps driving wherever no mover comes its way.

use std::sync::Arc;

use hrl::train::CommandFilter;
use nav_plan::planner::point_from_robot;
use nav_sim::config::EnvConfig;
use nav_sim::env::Observation;
use nav_sim::footprint::Footprint;
use nav_sim::lidar::{Disc, LaserScan};
use nav_sim::robot::unicycle_step;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::runner::PedestrianTruth;
use crate::tracks::{Tracker, distance, return_point, returns_without};
use crate::walker_motion::{WalkerModel, along_prediction, wall_points};

/// Settings of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShieldConfig {
    /// Seconds a command is rolled out (0.2 to 10).
    pub horizon_s: f32,
    /// Clearance kept between the footprint and a mover's disc (m, 0 to 2).
    pub margin_m: f32,
    /// Tracks slower than this are taken as standing (m/s, 0 to 3): the controller handles
    /// them as it handles walls.
    pub moving_above_mps: f32,
    /// The returns of movers are kept out of the scan memory of the `*-memory` methods, so
    /// that walkers leave no walls behind in it (default: yes).
    pub movers_out_of_memory: bool,
    /// Where the movers come from: the tracks of the scan (the default, what a robot has)
    /// or, to measure what better perception or prediction would give, the simulator's
    /// own pedestrians.
    pub movers: MoverSource,
    /// How much a replacement command is judged by the progress it makes toward the goal
    /// the controller steers for (0 to 20): 0 (the default) sends the clear command nearest
    /// the controller's; above 0, a clear command that leaves the robot nearer that goal
    /// after [`Self::progress_s`] wins over a nearer one that makes way backwards. One unit
    /// weighs a top-speed drive over that time as much as the whole span of one speed.
    pub progress_weight: f32,
    /// Seconds of a replacement command's drive over which its progress is measured (0.1
    /// to 10; the horizon at most).
    pub progress_s: f32,
}

/// Where the filter learns of the movers it keeps clear of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MoverSource {
    /// The tracks of the scan ([`crate::tracks`]), at constant velocity.
    #[default]
    Scan,
    /// A diagnostic: every pedestrian of the simulator where it is, at its true velocity,
    /// constant (perfect tracking).
    TrueVelocity,
    /// A diagnostic: every pedestrian of the simulator where it will walk while the robot
    /// stands (perfect tracking and, for walkers blind to the robot, perfect prediction).
    TrueFuture,
    /// A diagnostic: the pedestrians the newest scan hits, each where it will walk while
    /// the robot stands (perfect prediction of the walkers in sight; those out of sight, as
    /// behind a corner, are unknown until the scan hits them).
    SeenTrueFuture,
}

impl Default for ShieldConfig {
    fn default() -> Self {
        Self {
            horizon_s: 3.0,
            margin_m: 0.1,
            moving_above_mps: 0.15,
            movers_out_of_memory: true,
            movers: MoverSource::Scan,
            progress_weight: 0.0,
            progress_s: 2.0,
        }
    }
}

/// A filter setting out of its bounds.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{field}` = {value}: {problem}")]
pub struct ShieldConfigError {
    /// The key.
    pub field: &'static str,
    /// Its value.
    pub value: f32,
    /// The bounds it breaks.
    pub problem: &'static str,
}

impl ShieldConfig {
    /// Checks every field against its bounds; the error names the first one outside.
    pub fn validate(&self) -> Result<(), ShieldConfigError> {
        let checks = [
            (
                "horizon_s",
                self.horizon_s,
                0.2,
                10.0,
                "must lie in [0.2, 10] s",
            ),
            ("margin_m", self.margin_m, 0.0, 2.0, "must lie in [0, 2] m"),
            (
                "moving_above_mps",
                self.moving_above_mps,
                0.0,
                3.0,
                "must lie in [0, 3] m/s",
            ),
            (
                "progress_weight",
                self.progress_weight,
                0.0,
                20.0,
                "must lie in [0, 20]",
            ),
            (
                "progress_s",
                self.progress_s,
                0.1,
                10.0,
                "must lie in [0.1, 10] s",
            ),
        ];
        for (field, value, lo, hi, problem) in checks {
            if !(value >= lo && value <= hi) {
                return Err(ShieldConfigError {
                    field,
                    value,
                    problem,
                });
            }
        }
        Ok(())
    }
}

/// Forward speeds of the grid of commands tried, from the lowest to the top speed.
const SPEEDS: usize = 7;
/// Turn rates of the grid, from full right to full left.
const TURNS: usize = 9;
/// Returns of the scan farther than this beyond the footprint's reach and the horizon's
/// drive are left out of a rollout (m).
const REACH_SLACK_M: f32 = 0.2;

/// A return of the scan nearer than this to the footprint counts as touching it (m): the
/// noise of the ranges.
const STATIC_MARGIN_M: f32 = 0.05;

/// With the simulator's pedestrians as movers, a return within this of a pedestrian's disc
/// is the pedestrian's (m): the noise of the ranges.
const TRUE_MOVER_SLACK_M: f32 = 0.1;

/// A pedestrian followed through the simulator's forecast is the disc of the next step
/// within this of where it was (m): farther than anyone walks in a control period.
const FORECAST_STEP_M: f32 = 0.6;

/// The filter for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Shield {
    config: ShieldConfig,
    footprint: Footprint,
    /// Seconds between two commands.
    dt: f32,
    /// The grid of commands tried when the controller's is not clear.
    grid: Vec<[f32; 2]>,
    /// Steps of a rollout.
    steps: usize,
    /// The learned prediction of the tracks' walks (`None`: constant velocity).
    walker_model: Option<Arc<WalkerModel>>,
}

/// What the filter keeps through a run.
#[derive(Debug, Clone, Default)]
pub struct ShieldState {
    tracker: Tracker,
    /// Indices of the tracks that move, after the newest scan.
    movers: Vec<usize>,
    /// The beams of the newest scan that hit a mover.
    mover_beams: Vec<usize>,
    /// What the simulator told of its pedestrians before this step (with the sources other
    /// than [`MoverSource::Scan`] only).
    truth: Option<PedestrianTruth>,
    /// Indices (in the truth's `now`) of the pedestrians the newest scan hits.
    seen: Vec<usize>,
    /// Steps whose command the filter replaced.
    replaced: u32,
}

impl ShieldState {
    /// Forgets the previous run.
    pub fn reset(&mut self) {
        self.tracker.reset();
        self.movers.clear();
        self.mover_beams.clear();
        self.truth = None;
        self.seen.clear();
        self.replaced = 0;
    }

    /// Takes what the simulator knows of its pedestrians before the next step (used with
    /// the sources other than [`MoverSource::Scan`] only).
    pub fn see_truth(&mut self, truth: PedestrianTruth) {
        self.truth = Some(truth);
    }

    /// Steps of the run whose command the filter replaced.
    pub fn replaced(&self) -> u32 {
        self.replaced
    }
}

impl Shield {
    /// The filter for `robot` (its footprint, speed limits and control period) with checked
    /// settings; `v_min` is the robot's lowest forward speed (below 0 for one that backs up).
    pub fn for_robot(
        config: ShieldConfig,
        robot: &EnvConfig,
        v_min: f32,
    ) -> Result<Self, ShieldConfigError> {
        config.validate()?;
        let limits = robot.robot;
        let v_min = v_min.min(0.0);
        let mut grid = Vec::with_capacity(SPEEDS * TURNS);
        for i in 0..SPEEDS {
            let v = v_min + (limits.v_max - v_min) * i as f32 / (SPEEDS - 1) as f32;
            for j in 0..TURNS {
                let w = limits.w_max * (2.0 * j as f32 / (TURNS - 1) as f32 - 1.0);
                grid.push([v, w]);
            }
        }
        Ok(Self {
            config,
            footprint: robot.footprint,
            dt: robot.dt,
            grid,
            steps: (config.horizon_s / robot.dt).ceil() as usize,
            walker_model: None,
        })
    }

    /// The same filter predicting the walks of the scan's tracks with `model` instead of
    /// at constant velocity (the simulator's pedestrians, where they stand in for the
    /// tracks, keep their own prediction).
    pub fn with_walker_model(self, model: Arc<WalkerModel>) -> Self {
        Self {
            walker_model: Some(model),
            ..self
        }
    }

    /// Takes in `scan`, taken at `pose` (odometry frame): once per step, before
    /// [`Self::command`].
    pub fn observe(&self, state: &mut ShieldState, scan: &LaserScan, pose: [f32; 3]) {
        if self.config.movers != MoverSource::Scan {
            let discs: Vec<Disc> = state
                .truth
                .iter()
                .flat_map(|t| t.now.iter().map(|(disc, _)| *disc))
                .collect();
            let hits = beams_on_discs(scan, pose, &discs);
            state.mover_beams = hits.iter().map(|&(beam, _)| beam).collect();
            state.seen = hits.iter().map(|&(_, disc)| disc).collect();
            state.seen.sort_unstable();
            state.seen.dedup();
            return;
        }
        state.tracker.update(scan, pose, self.dt);
        let above = self.config.moving_above_mps;
        state.movers = (0..state.tracker.tracks().len())
            .filter(|&t| state.tracker.tracks()[t].is_moving(above))
            .collect();
        state.mover_beams = state.tracker.beams_of(&state.movers, scan.ranges.len());
    }

    /// With the simulator's pedestrians as movers: how many steps ahead the filter wants to
    /// know of them before each command (`None` with the tracks of the scan).
    pub fn truth_steps_wanted(&self) -> Option<usize> {
        match self.config.movers {
            MoverSource::Scan => None,
            MoverSource::TrueVelocity => Some(0),
            MoverSource::TrueFuture | MoverSource::SeenTrueFuture => Some(self.steps),
        }
    }

    /// The movers' discs after each step of a rollout (index `k` after `k + 1` steps): the
    /// tracks' walks (at constant velocity, or as the walker model predicts from `scan`,
    /// taken at `pose`), the true velocities held constant, or the simulator's forecast;
    /// empty when nothing moves.
    fn movers_ahead(
        &self,
        state: &ShieldState,
        scan: &LaserScan,
        pose: [f32; 3],
    ) -> Vec<Vec<Disc>> {
        if let (MoverSource::Scan, Some(model)) = (self.config.movers, &self.walker_model) {
            return self.predicted_ahead(state, model, scan, pose);
        }
        // Each mover as last seen: position, velocity, radius and the seconds since.
        let walkers: Vec<([f32; 2], [f32; 2], f32, f32)> = match self.config.movers {
            MoverSource::Scan => {
                let tracks = state.tracker.tracks();
                state
                    .movers
                    .iter()
                    .map(|&t| {
                        let track = &tracks[t];
                        let since = track.missed as f32 * self.dt;
                        (track.position, track.velocity, track.radius, since)
                    })
                    .collect()
            }
            MoverSource::TrueVelocity => {
                let now = state.truth.as_ref().map_or(&[][..], |t| &t.now);
                now.iter()
                    .map(|(disc, velocity)| (disc.center, *velocity, disc.radius, 0.0))
                    .collect()
            }
            MoverSource::TrueFuture => {
                let ahead = state.truth.as_ref().map_or(&[][..], |t| &t.ahead);
                return (0..self.steps)
                    .map(|k| ahead.get(k).or(ahead.last()).cloned().unwrap_or_default())
                    .collect();
            }
            MoverSource::SeenTrueFuture => return self.seen_ahead(state),
        };
        if walkers.is_empty() {
            return Vec::new();
        }
        (0..self.steps)
            .map(|k| {
                let t = (k + 1) as f32 * self.dt;
                walkers
                    .iter()
                    .map(|&(p, v, radius, since)| Disc {
                        center: [p[0] + v[0] * (t + since), p[1] + v[1] * (t + since)],
                        radius,
                    })
                    .collect()
            })
            .collect()
    }

    /// The discs of the moving tracks along the walks `model` predicts for them.
    fn predicted_ahead(
        &self,
        state: &ShieldState,
        model: &WalkerModel,
        scan: &LaserScan,
        pose: [f32; 3],
    ) -> Vec<Vec<Disc>> {
        if state.movers.is_empty() {
            return Vec::new();
        }
        let tracks = state.tracker.tracks();
        let walls = wall_points(scan, pose, &state.mover_beams);
        // Each mover: its track, the points predicted for it (`None`: it stands) and the
        // seconds since it was seen.
        let walks: Vec<_> = state
            .movers
            .iter()
            .map(|&t| {
                let track = &tracks[t];
                let points = model.predict(tracks, t, &walls);
                (track, points, track.missed as f32 * self.dt)
            })
            .collect();
        (0..self.steps)
            .map(|k| {
                let t = (k + 1) as f32 * self.dt;
                walks
                    .iter()
                    .map(|&(track, points, since)| Disc {
                        center: match &points {
                            Some(points) => along_prediction(track.position, points, t + since),
                            None => track.position_after(t + since),
                        },
                        radius: track.radius,
                    })
                    .collect()
            })
            .collect()
    }

    /// The forecast discs of the pedestrians the newest scan hits: each followed from step
    /// to step to the nearest disc within [`FORECAST_STEP_M`] (dropped where none is, a
    /// recorded walker that left), the last step held beyond the forecast.
    fn seen_ahead(&self, state: &ShieldState) -> Vec<Vec<Disc>> {
        let Some(truth) = &state.truth else {
            return vec![Vec::new(); self.steps];
        };
        let mut followed: Vec<Disc> = state.seen.iter().map(|&i| truth.now[i].0).collect();
        (0..self.steps)
            .map(|k| {
                if let Some(discs) = truth.ahead.get(k) {
                    followed = followed
                        .iter()
                        .filter_map(|last| {
                            discs
                                .iter()
                                .map(|d| (distance(d.center, last.center), d))
                                .filter(|(gap, _)| *gap < FORECAST_STEP_M)
                                .min_by(|a, b| a.0.total_cmp(&b.0))
                                .map(|(_, d)| *d)
                        })
                        .collect();
                }
                followed.clone()
            })
            .collect()
    }

    /// Whether the movers' returns are to be kept out of a scan memory
    /// ([`ShieldConfig::movers_out_of_memory`]).
    pub fn keeps_movers_out_of_memory(&self) -> bool {
        self.config.movers_out_of_memory
    }

    /// The command to send for the controller's `proposed` one, with `scan` taken at `pose`
    /// (odometry frame), the scan [`Self::observe`] took in last; `target` is the point the
    /// controller steers for (odometry frame), which [`ShieldConfig::progress_weight`] weighs.
    pub fn command(
        &self,
        state: &mut ShieldState,
        scan: &LaserScan,
        pose: [f32; 3],
        proposed: [f32; 2],
        target: [f32; 2],
    ) -> [f32; 2] {
        let movers = self.movers_ahead(state, scan, pose);
        if movers.iter().all(Vec::is_empty) {
            return proposed;
        }
        let world = World {
            movers,
            statics: self.static_points(state, scan, pose),
        };
        let kept = self.clear_steps(&world, pose, proposed);
        let never = self.steps + 1;
        let mut best = (kept.rank(never), 0.0f32, proposed);
        if kept.margin < never {
            let progress = Progress::of(self, pose, proposed, target);
            for &command in &self.grid {
                let clear = self.clear_steps(&world, pose, command).rank(never);
                let change = self.change(proposed, command) + progress.cost(self, pose, command);
                if clear > best.0 || (clear == best.0 && change < best.1) {
                    best = (clear, change, command);
                }
            }
        }
        if best.2 != proposed {
            state.replaced += 1;
        }
        best.2
    }

    /// `ranges` of the scan [`Self::observe`] took in last, with the returns of the movers'
    /// blobs made "not a number" (no information for a scan memory).
    pub fn without_movers(&self, state: &ShieldState, ranges: &mut [f32]) {
        for &beam in &state.mover_beams {
            if let Some(range) = ranges.get_mut(beam) {
                *range = f32::NAN;
            }
        }
    }

    /// The fastest speed of the grid, forward or back (m/s).
    fn top_speed(&self) -> f32 {
        self.grid.iter().map(|c| c[0].abs()).fold(0.0, f32::max)
    }

    /// How far `command` lies from `proposed`, each speed over its range.
    fn change(&self, proposed: [f32; 2], command: [f32; 2]) -> f32 {
        let [v0, w0] = proposed;
        let span_v = self.grid[self.grid.len() - 1][0] - self.grid[0][0];
        let span_w = 2.0 * self.grid[self.grid.len() - 1][1];
        (command[0] - v0).abs() / span_v.max(f32::EPSILON)
            + (command[1] - w0).abs() / span_w.max(f32::EPSILON)
    }

    /// The returns of the scan (odometry frame) near enough to matter, leaving out those of
    /// the movers' blobs.
    fn static_points(
        &self,
        state: &ShieldState,
        scan: &LaserScan,
        pose: [f32; 3],
    ) -> Vec<[f32; 2]> {
        let top_speed = self.top_speed();
        let reach = self.footprint.bounding_radius()
            + top_speed * self.steps as f32 * self.dt
            + REACH_SLACK_M;
        returns_without(scan, pose, &state.mover_beams, reach)
    }

    /// How long the rollout of `command` from `pose` stays clear: steps before the footprint touches a mover or comes within
    /// the noise of a return of the scan, steps before it comes within the margin of a
    /// mover (each `steps + 1` when it never does), and the smallest gap on the way.
    fn clear_steps(&self, world: &World, pose: [f32; 3], command: [f32; 2]) -> Clearance {
        let never = self.steps + 1;
        let (mut contact, mut margin, mut smallest) = (never, never, f32::INFINITY);
        let mut at = pose;
        for step in 1..=self.steps {
            at = unicycle_step(at, command[0], command[1], self.dt);
            let (s, c) = at[2].sin_cos();
            let local = |p: [f32; 2]| {
                let (dx, dy) = (p[0] - at[0], p[1] - at[1]);
                [c * dx + s * dy, -s * dx + c * dy]
            };
            let mover_gap = world.movers[step - 1]
                .iter()
                .map(|disc| self.footprint.distance(local(disc.center)) - disc.radius)
                .fold(f32::INFINITY, f32::min);
            let static_gap = world
                .statics
                .iter()
                .map(|&p| self.footprint.distance(local(p)) - STATIC_MARGIN_M)
                .fold(f32::INFINITY, f32::min);
            smallest = smallest.min(mover_gap).min(static_gap);
            if margin == never && mover_gap < self.config.margin_m {
                margin = step;
            }
            if mover_gap < 0.0 || static_gap < 0.0 {
                contact = step;
                margin = margin.min(step);
                break;
            }
        }
        Clearance {
            contact,
            margin,
            gap_mm: (smallest.min(10.0) * 1000.0) as i32,
        }
    }
}

/// How long a rollout stays clear, in steps, and how near it comes: the later and the wider
/// the better, contact first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Clearance {
    /// Steps before the footprint touches something.
    contact: usize,
    /// Steps before it comes within the margin of a mover.
    margin: usize,
    /// The smallest gap on the way, in millimetres (at most 10 m).
    gap_mm: i32,
}

impl Clearance {
    /// The clearance as commands are ranked: the gap counts only for rollouts that come
    /// within the margin (`never` is the step count of one that does not), so that among
    /// clear ones the nearest to the controller's command wins.
    fn rank(self, never: usize) -> Self {
        if self.margin == never {
            Self { gap_mm: 0, ..self }
        } else {
            self
        }
    }
}

/// What a rollout is checked against.
struct World {
    /// The movers' discs after each step of the rollout (index `k` after `k + 1` steps).
    movers: Vec<Vec<Disc>>,
    /// The other returns of the scan near enough to matter (odometry frame).
    statics: Vec<[f32; 2]>,
}

/// The progress term of a replacement's cost: how much farther from the target a command
/// leaves the robot than the controller's own, after the progress time.
struct Progress {
    /// The weight over the top speed's drive in the progress time (0: no term).
    per_metre: f32,
    /// Control steps of the progress time.
    steps: usize,
    /// The target (odometry frame).
    target: [f32; 2],
    /// How far from the target the controller's command leaves the robot (m).
    proposed_to_go: f32,
}

impl Progress {
    /// The term for `shield` at `pose`, measured against the controller's `proposed`.
    fn of(shield: &Shield, pose: [f32; 3], proposed: [f32; 2], target: [f32; 2]) -> Self {
        let weight = shield.config.progress_weight;
        let steps =
            ((shield.config.progress_s / shield.dt).round() as usize).clamp(1, shield.steps);
        let top_drive = shield.top_speed() * steps as f32 * shield.dt;
        let mut progress = Self {
            per_metre: if weight > 0.0 && top_drive > 0.0 {
                weight / top_drive
            } else {
                0.0
            },
            steps,
            target,
            proposed_to_go: 0.0,
        };
        if progress.per_metre > 0.0 {
            progress.proposed_to_go = progress.to_go(shield, pose, proposed);
        }
        progress
    }

    /// How far from the target `command`, held for the progress time, leaves the robot (m).
    fn to_go(&self, shield: &Shield, pose: [f32; 3], command: [f32; 2]) -> f32 {
        let mut at = pose;
        for _ in 0..self.steps {
            at = unicycle_step(at, command[0], command[1], shield.dt);
        }
        distance([at[0], at[1]], self.target)
    }

    /// The cost of `command` (0 without the term).
    fn cost(&self, shield: &Shield, pose: [f32; 3], command: [f32; 2]) -> f32 {
        if self.per_metre == 0.0 {
            return 0.0;
        }
        self.per_metre * (self.to_go(shield, pose, command) - self.proposed_to_go)
    }
}

/// The beams of `scan`, taken at `pose`, whose returns lie on one of `discs` (odometry
/// frame) within the noise of the ranges, each with the index of the first such disc.
fn beams_on_discs(scan: &LaserScan, pose: [f32; 3], discs: &[Disc]) -> Vec<(usize, usize)> {
    if discs.is_empty() {
        return Vec::new();
    }
    let heading = pose[2].sin_cos();
    (0..scan.ranges.len())
        .filter_map(|i| {
            if !scan.ranges[i].is_finite() {
                return None;
            }
            let p = return_point(scan, i, pose, heading);
            discs
                .iter()
                .position(|d| distance(p, d.center) < d.radius + TRUE_MOVER_SLACK_M)
                .map(|disc| (i, disc))
        })
        .collect()
}

/// The filter in a training run's loop (`nav-train` with `shield`): one state per world,
/// each world's scan taken in at its odometry pose, the observation's goal (the route's
/// point where training steers for one) as the target; the worlds filtered in parallel.
#[derive(Debug, Clone)]
pub struct ShieldedWorlds {
    shield: Shield,
    states: Vec<ShieldState>,
    /// Commands replaced in the episodes already over.
    replaced_before: u64,
}

impl ShieldedWorlds {
    /// `shield` for the worlds of a run; it must predict from the scan's tracks (the
    /// simulator's pedestrians are not told to it in training).
    pub fn new(shield: Shield) -> Result<Self, TruthInTraining> {
        if shield.truth_steps_wanted().is_some() {
            return Err(TruthInTraining);
        }
        Ok(Self {
            shield,
            states: Vec::new(),
            replaced_before: 0,
        })
    }

    /// Commands the filter replaced, over every world and episode.
    pub fn replaced(&self) -> u64 {
        let open: u64 = self.states.iter().map(|s| u64::from(s.replaced())).sum();
        self.replaced_before + open
    }

    /// A state for each of the first `worlds` worlds, made on first use.
    fn grow(&mut self, worlds: usize) {
        if worlds > self.states.len() {
            self.states.resize_with(worlds, ShieldState::default);
        }
    }
}

/// A filter told the simulator's pedestrians (`movers` other than `"scan"`) cannot train: the
/// training loop does not tell them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "shield field `movers` must be \"scan\" in training: the simulator's pedestrians are not told to the filter there"
)]
pub struct TruthInTraining;

impl CommandFilter for ShieldedWorlds {
    fn begin_episode(&mut self, world: usize) {
        self.grow(world + 1);
        self.replaced_before += u64::from(self.states[world].replaced());
        self.states[world].reset();
    }

    fn filter(&mut self, observations: &[Observation], commands: &mut [[f32; 2]]) {
        self.grow(observations.len());
        let shield = &self.shield;
        self.states
            .par_iter_mut()
            .zip(observations.par_iter())
            .zip(commands.par_iter_mut())
            .for_each(|((state, seen), command)| {
                let pose = seen.odometry;
                let target = point_from_robot(pose, (seen.goal[0], seen.goal[1]));
                shield.observe(state, &seen.scan, pose);
                *command = shield.command(state, &seen.scan, pose, *command, target);
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An open scan from `pose`'s frame with a disc of radius 0.3 at `centre` (odometry
    /// frame), nothing else in range.
    fn scan_of_disc(pose: [f32; 3], centre: [f32; 2]) -> LaserScan {
        let mut scan = LaserScan::empty(512, 10.0);
        let (s, c) = pose[2].sin_cos();
        let (dx, dy) = (centre[0] - pose[0], centre[1] - pose[1]);
        let local = [c * dx + s * dy, -s * dx + c * dy];
        for i in 0..scan.ranges.len() {
            let (sa, ca) = scan.angle(i).sin_cos();
            let b = ca * local[0] + sa * local[1];
            let d = b * b - (local[0].powi(2) + local[1].powi(2) - 0.09);
            if d >= 0.0 && b - d.sqrt() > 0.0 {
                scan.ranges[i] = b - d.sqrt();
            }
        }
        scan
    }

    /// A walker of radius 0.3 at 1.2 m ahead of the origin and 1 m to its right, and the
    /// scan of it from the origin.
    fn walker_ahead_right() -> (Disc, LaserScan) {
        let walker = Disc {
            center: [1.2, -1.0],
            radius: 0.3,
        };
        (walker, scan_of_disc([0.0; 3], walker.center))
    }

    /// `from`'s disc after each of the next 35 steps of 0.2 s, walking along y at `speed`.
    fn walking_along_y(from: Disc, speed: f32) -> Vec<Disc> {
        (1..=35)
            .map(|k| Disc {
                center: [from.center[0], from.center[1] + speed * 0.2 * k as f32],
                ..from
            })
            .collect()
    }

    /// One step of the filter: the scan taken in, then the command checked.
    fn filter_step(
        shield: &Shield,
        state: &mut ShieldState,
        scan: &LaserScan,
        pose: [f32; 3],
        proposed: [f32; 2],
    ) -> [f32; 2] {
        shield.observe(state, scan, pose);
        shield.command(state, scan, pose, proposed, [10.0, 0.0])
    }

    fn shield(v_min: f32) -> Shield {
        Shield::for_robot(ShieldConfig::default(), &EnvConfig::default(), v_min).unwrap()
    }

    #[test]
    fn each_world_of_a_training_run_has_its_own_tracks() {
        let mut worlds = ShieldedWorlds::new(shield(0.0)).unwrap();
        let seen = |scan: LaserScan| Observation {
            scan,
            velocity: [0.5, 0.0],
            goal: [10.0, 0.0],
            odometry: [0.0; 3],
            history: Vec::new(),
        };
        let (mut first_replaced, mut open_replaced) = (None, false);
        for step in 0..6 {
            // World 1: a walker crossing from the right 1.2 m ahead; world 0: nothing.
            let y = -3.0 + 1.2 * 0.2 * step as f32;
            let crossing = seen(scan_of_disc([0.0; 3], [1.2, y]));
            let open = seen(LaserScan::empty(512, 10.0));
            let mut commands = [[0.5, 0.0]; 2];
            worlds.filter(&[open, crossing], &mut commands);
            open_replaced |= commands[0] != [0.5, 0.0];
            if commands[1] != [0.5, 0.0] && first_replaced.is_none() {
                first_replaced = Some(step);
            }
        }
        assert!(!open_replaced, "nothing moves in world 0");
        assert!(first_replaced.is_some(), "the walker of world 1 is met");
        assert!(worlds.replaced() >= 1);
        // A new episode forgets the tracks, not the count.
        let replaced = worlds.replaced();
        worlds.begin_episode(1);
        assert_eq!(worlds.replaced(), replaced);
        let config = ShieldConfig {
            movers: MoverSource::TrueFuture,
            ..ShieldConfig::default()
        };
        let told = Shield::for_robot(config, &EnvConfig::default(), 0.0).unwrap();
        let err = ShieldedWorlds::new(told).unwrap_err().to_string();
        assert!(err.contains("movers"), "{err}");
    }

    #[test]
    fn a_command_is_kept_when_nothing_moves_and_replaced_when_a_walker_comes_its_way() {
        let shield = shield(0.0);
        let mut state = ShieldState::default();
        let pose = [0.0, 0.0, 0.0];
        // A person standing 2 m ahead: the controller's business, kept.
        for _ in 0..5 {
            let got = shield.command(
                &mut state,
                &scan_of_disc(pose, [2.0, 0.0]),
                pose,
                [0.5, 0.0],
                [10.0, 0.0],
            );
            assert_eq!(got, [0.5, 0.0]);
        }
        // A walker crossing from the right at 1.2 m/s, 1.2 m ahead: driving on meets it.
        state.reset();
        let mut replaced = None;
        for step in 0..6 {
            let y = -3.0 + 1.2 * 0.2 * step as f32;
            let got = filter_step(
                &shield,
                &mut state,
                &scan_of_disc(pose, [1.2, y]),
                pose,
                [0.5, 0.0],
            );
            if got != [0.5, 0.0] {
                replaced = Some(got);
                break;
            }
        }
        let got = replaced.expect("the filter steps in before the walker arrives");
        assert!(got[0] < 0.5, "{got:?}");
        assert_eq!(state.replaced(), 1);
    }

    #[test]
    fn a_walker_model_that_sees_a_walker_turn_into_the_robots_way_makes_the_filter_step_in() {
        // A walker 1.6 m to the left of the robot's line, coming head-on at 1 m/s: at
        // constant velocity it passes clear; a model that has it swerve 1.2 m to its left
        // (toward the line) has it meet the robot.
        let pose = [0.0, 0.0, 0.0];
        let swerving = Arc::new(crate::walker_motion::constant_model(0.0, 1.2));
        let commands = |shield: &Shield| {
            let mut state = ShieldState::default();
            (0..4)
                .map(|step| {
                    let scan = scan_of_disc(pose, [3.0 - 0.2 * step as f32, 1.6]);
                    filter_step(shield, &mut state, &scan, pose, [0.5, 0.0])
                })
                .collect::<Vec<_>>()
        };
        assert!(commands(&shield(0.0)).iter().all(|c| *c == [0.5, 0.0]));
        let with_model = commands(&shield(0.0).with_walker_model(swerving));
        assert!(
            with_model.iter().any(|c| *c != [0.5, 0.0]),
            "{with_model:?}"
        );
    }

    #[test]
    fn a_dodge_never_drives_into_the_walls_beside_the_robot_and_bad_ranges_change_nothing() {
        let shield = shield(-0.25);
        let mut state = ShieldState::default();
        let pose = [0.0, 0.0, 0.0];
        // A corridor 2.2 m wide (walls at y = +-1.1) and a walker coming head-on at 1 m/s.
        let corridor = |walker_x: f32| {
            let mut scan = scan_of_disc(pose, [walker_x, 0.0]);
            for i in 0..scan.ranges.len() {
                let s = scan.angle(i).sin();
                if s.abs() > 1e-3 {
                    scan.ranges[i] = scan.ranges[i].min(1.1 / s.abs());
                }
            }
            scan
        };
        let mut replaced = Vec::new();
        for step in 0..8 {
            let scan = corridor(4.0 - 0.2 * step as f32);
            let got = filter_step(&shield, &mut state, &scan, pose, [0.5, 0.0]);
            if got != [0.5, 0.0] {
                replaced.push(got);
            }
        }
        assert!(!replaced.is_empty(), "the walker is seen coming");
        // The walker's returns of the last scan, and only they, are hidden from a memory.
        let last_x = 4.0 - 0.2 * 7.0;
        let scan = corridor(last_x);
        let mut hidden = scan.ranges.clone();
        shield.without_movers(&state, &mut hidden);
        let gone: Vec<usize> = (0..hidden.len()).filter(|&i| hidden[i].is_nan()).collect();
        assert!(!gone.is_empty());
        for &i in &gone {
            let a = scan.angle(i);
            let point = [scan.ranges[i] * a.cos(), scan.ranges[i] * a.sin()];
            assert!(
                (point[0] - last_x).hypot(point[1]) < 0.4,
                "beam {i} at {point:?}"
            );
        }
        for [v, w] in replaced {
            // Two seconds of the dodge keep the footprint off both walls.
            let mut at = pose;
            for _ in 0..10 {
                at = unicycle_step(at, v, w, 0.2);
                let corners = Footprint::default().outline(4);
                let (s, c) = at[2].sin_cos();
                for [x, y] in corners {
                    let wy = at[1] + s * x + c * y;
                    assert!(wy.abs() < 1.1, "{v} {w}: corner at y = {wy}");
                }
            }
        }
        // Ranges that are not numbers are no returns: the command passes.
        let mut nan = LaserScan::empty(512, 10.0);
        nan.ranges.iter_mut().for_each(|r| *r = f32::NAN);
        state.reset();
        assert_eq!(
            filter_step(&shield, &mut state, &nan, pose, [0.3, 0.1]),
            [0.3, 0.1]
        );
    }

    #[test]
    fn the_simulators_pedestrians_stand_in_for_the_tracks_when_asked_to() {
        let pose = [0.0, 0.0, 0.0];
        // A walker 1.2 m ahead, 1 m to the right, crossing at 1.2 m/s: driving on meets it.
        let (walker, scan) = walker_ahead_right();
        for movers in [MoverSource::TrueVelocity, MoverSource::TrueFuture] {
            let config = ShieldConfig {
                movers,
                ..Default::default()
            };
            let shield = Shield::for_robot(config, &EnvConfig::default(), 0.0).unwrap();
            let wanted = shield.truth_steps_wanted().unwrap();
            assert_eq!(
                wanted,
                if movers == MoverSource::TrueVelocity {
                    0
                } else {
                    15
                }
            );
            let mut state = ShieldState::default();
            // Told nothing, the filter has no movers: the command passes.
            assert_eq!(
                filter_step(&shield, &mut state, &scan, pose, [0.5, 0.0]),
                [0.5, 0.0]
            );
            let ahead = walking_along_y(walker, 1.2)
                .into_iter()
                .take(15)
                .map(|disc| vec![disc])
                .collect();
            state.see_truth(PedestrianTruth {
                now: vec![(walker, [0.0, 1.2])],
                ahead,
            });
            let got = filter_step(&shield, &mut state, &scan, pose, [0.5, 0.0]);
            assert_ne!(got, [0.5, 0.0], "{movers:?}");
            // The walker's returns, and only they, are the movers' beams.
            let mut hidden = scan.ranges.clone();
            shield.without_movers(&state, &mut hidden);
            let gone = hidden.iter().filter(|r| r.is_nan()).count();
            let hit = scan.ranges.iter().filter(|&&r| r < scan.range_max).count();
            assert!(gone > 0 && gone == hit, "{gone} of {hit}");
        }
        // Two walkers crossing ahead, from the right and from the left: the seen-only source
        // keeps clear of those the scan hits, the full one of both.
        let other = Disc {
            center: [1.2, 2.6],
            radius: 0.3,
        };
        let truth = PedestrianTruth {
            now: vec![(walker, [0.0, 1.2]), (other, [0.0, -1.2])],
            ahead: walking_along_y(walker, 1.2)
                .into_iter()
                .zip(walking_along_y(other, -1.2))
                .map(|(a, b)| vec![a, b])
                .collect(),
        };
        let open = LaserScan::empty(512, 10.0);
        for (movers, scan, kept) in [
            (MoverSource::SeenTrueFuture, &scan, false),
            (MoverSource::SeenTrueFuture, &open, true),
            (MoverSource::TrueFuture, &open, false),
        ] {
            let config = ShieldConfig {
                movers,
                ..Default::default()
            };
            let shield = Shield::for_robot(config, &EnvConfig::default(), 0.0).unwrap();
            let mut state = ShieldState::default();
            state.see_truth(truth.clone());
            let got = filter_step(&shield, &mut state, scan, pose, [0.5, 0.0]);
            assert_eq!(got == [0.5, 0.0], kept, "{movers:?}: {got:?}");
        }
        // With the scan's tracks the filter asks for nothing.
        assert_eq!(shield(0.0).truth_steps_wanted(), None);
    }

    #[test]
    fn a_progress_weight_picks_the_clear_command_that_leaves_the_robot_nearer_the_target() {
        let pose = [0.0, 0.0, 0.0];
        // A walker 1.2 m ahead, 1 m to the right, crossing at 1.2 m/s; the goal lies ahead to
        // the right, where the walker comes from.
        let (walker, scan) = walker_ahead_right();
        let truth = PedestrianTruth {
            now: vec![(walker, [0.0, 1.2])],
            ahead: walking_along_y(walker, 1.2)
                .into_iter()
                .map(|disc| vec![disc])
                .collect(),
        };
        let target = [2.0, -4.0];
        let chosen = |progress_weight: f32| {
            let config = ShieldConfig {
                movers: MoverSource::TrueFuture,
                progress_weight,
                ..Default::default()
            };
            let shield = Shield::for_robot(config, &EnvConfig::default(), -0.25).unwrap();
            let mut state = ShieldState::default();
            state.see_truth(truth.clone());
            shield.observe(&mut state, &scan, pose);
            let got = shield.command(&mut state, &scan, pose, [0.5, 0.0], target);
            let world = World {
                movers: shield.movers_ahead(&state, &scan, pose),
                statics: shield.static_points(&state, &scan, pose),
            };
            let never = shield.steps + 1;
            let clear = shield.clear_steps(&world, pose, got).rank(never);
            let to_go = Progress::of(&shield, pose, got, target).proposed_to_go;
            (got, clear, to_go)
        };
        let (nearest, clear, _) = chosen(0.0);
        let (progressing, progressing_clear, to_go) = chosen(5.0);
        assert_ne!(nearest, [0.5, 0.0], "the walker is in the way");
        assert_ne!(progressing, nearest);
        assert_eq!(progressing_clear, clear, "both keep clear as long");
        // Measured with the weight's own term, the nearest command leaves it farther away.
        let config = ShieldConfig {
            progress_weight: 5.0,
            ..Default::default()
        };
        let shield = Shield::for_robot(config, &EnvConfig::default(), -0.25).unwrap();
        let nearest_to_go = Progress::of(&shield, pose, nearest, target).proposed_to_go;
        assert!(
            to_go < nearest_to_go,
            "{progressing:?} {to_go} against {nearest:?} {nearest_to_go}"
        );
    }

    #[test]
    fn settings_outside_their_bounds_are_named() {
        let config = EnvConfig::default();
        type Edit = fn(&mut ShieldConfig);
        let edits: [(Edit, &str); 5] = [
            (|c| c.horizon_s = 0.0, "horizon_s"),
            (|c| c.margin_m = f32::NAN, "margin_m"),
            (|c| c.moving_above_mps = 4.0, "moving_above_mps"),
            (|c| c.progress_weight = -1.0, "progress_weight"),
            (|c| c.progress_s = f32::INFINITY, "progress_s"),
        ];
        for (edit, field) in edits {
            let mut bad = ShieldConfig::default();
            edit(&mut bad);
            let err = Shield::for_robot(bad, &config, 0.0).unwrap_err();
            assert_eq!(err.field, field);
            assert!(err.to_string().contains(field));
        }
    }
}
