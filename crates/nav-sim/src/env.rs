//! The Gymnasium-like environment: `reset(seed)` and `step(action)`.
//!
//! An episode's randomness comes only from its reset seed, split into three independent
//! ChaCha8 streams: the episode set-up (training map, pedestrian speeds and routes, the noise
//! level), the pedestrians' later random choices, and the range noise. Two runs with the same
//! seed therefore see the same pedestrians and noise level whatever the robot does, which
//! lets an evaluation pair its runs across methods.

use std::collections::VecDeque;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::collision::MovingBodies;
use crate::config::{ConfigError, CrashProtocol, EnvConfig};
use crate::crowd::{Crowd, CrowdError, Pedestrian};
use crate::layouts::{LayoutError, LayoutWorld};
use crate::lidar::{Disc, LaserScan, add_discs, add_noise, beam_directions};
use crate::mapgen::{MapGenError, TrainingMap, generate};
use crate::reward::{RewardTerms, StepOutcome, reward_terms};
use crate::robot::{goal_in_robot_frame, unicycle_step};
use crate::scenario::Scenario;
use crate::world::StaticWorld;
use nav_plan::route::{PlannedRoute, RouteFollower};

/// Where episodes come from.
#[derive(Debug, Clone)]
pub enum EnvSource {
    /// A fixed scenario: its map, start, goal and pedestrian routes; pedestrian speeds and
    /// sensor noise are drawn per episode.
    Scenario(Arc<Scenario>),
    /// A new randomised training map per episode (`mapgen::generate`).
    TrainingMaps,
    /// A fixed layout of a layout family: its map, start and goal, with wandering pedestrians,
    /// their places, speeds and sensor noise drawn per episode.
    Layout(Arc<LayoutWorld>),
}

/// What the robot observes.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// The LiDAR scan (noisy), in the robot frame.
    pub scan: LaserScan,
    /// The applied (clipped) action: forward speed v (m/s) and turn rate w (rad/s).
    pub velocity: [f32; 2],
    /// The goal in the robot frame: distance (m) and angle (rad, in [-pi, pi), 0 ahead,
    /// positive to the left).
    pub goal: [f32; 2],
    /// The robot's pose `[x, y, heading]` by its odometry when the scan was taken (in the
    /// simulator the true pose in the map frame; only differences between poses are meant
    /// to be used, as a real robot's odometry drifts).
    pub odometry: [f32; 3],
    /// Earlier scans, newest first: [`EnvConfig::scan_history`](crate::config::EnvConfig)
    /// `- 1` of them. At the start of an episode they are copies of the first scan at the
    /// start pose, as if the robot had stood there.
    pub history: Vec<PastScan>,
}

/// The earlier scans an observation carries, newest first, each with the odometry pose it
/// was taken at: what a simulator or a robot's driver keeps between two steps.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanHistory {
    /// Earlier scans kept.
    earlier: usize,
    /// Seconds between two scans.
    dt: f32,
    /// The scans and their poses, newest first.
    past: VecDeque<(Vec<f32>, [f32; 3])>,
}

impl ScanHistory {
    /// A history for observations of `scans` scans (the current one and `scans - 1`
    /// earlier ones), taken `dt` seconds apart.
    pub fn new(scans: usize, dt: f32) -> Self {
        let earlier = scans.saturating_sub(1);
        Self {
            earlier,
            dt,
            past: VecDeque::with_capacity(earlier),
        }
    }

    /// Whether it holds no scan yet (before the first [`ScanHistory::restart`]).
    pub fn is_empty(&self) -> bool {
        self.past.is_empty()
    }

    /// Starts over at `ranges` taken at `pose`: every earlier scan is a copy of it, as if the
    /// robot had stood there.
    pub fn restart(&mut self, ranges: &[f32], pose: [f32; 3]) {
        self.past.clear();
        self.past
            .extend((0..self.earlier).map(|_| (ranges.to_vec(), pose)));
    }

    /// `ranges`, taken at `pose`, becomes the newest earlier scan; the oldest drops out.
    pub fn push(&mut self, ranges: &[f32], pose: [f32; 3]) {
        if let Some(mut oldest) = self.past.pop_back() {
            oldest.0.clear();
            oldest.0.extend_from_slice(ranges);
            oldest.1 = pose;
            self.past.push_front(oldest);
        }
    }

    /// The earlier scans as an [`Observation`] holds them.
    pub fn past_scans(&self) -> Vec<PastScan> {
        self.past
            .iter()
            .zip(1..)
            .map(|((ranges, odometry), age)| PastScan {
                ranges: ranges.clone(),
                odometry: *odometry,
                age_s: self.dt * age as f32,
            })
            .collect()
    }
}

/// An earlier scan of an [`Observation`].
#[derive(Debug, Clone, PartialEq)]
pub struct PastScan {
    /// Its ranges, with the beam angles and `range_max` of the current scan.
    pub ranges: Vec<f32>,
    /// The odometry pose it was taken at.
    pub odometry: [f32; 3],
    /// How many seconds before the current scan it was taken.
    pub age_s: f32,
}

/// A step that brings the robot's pose at least this much nearer to a pedestrian it then
/// touches counts as the robot driving into the pedestrian (m; 0.05 m/s at the reference's
/// 0.2 s step).
pub const APPROACH_M: f32 = 0.01;

/// Facts about the step for logging and evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The robot crashed in this step.
    pub crashed: bool,
    /// The crash of this step touched a pedestrian (false without a crash, and for a crash
    /// into walls alone).
    pub pedestrian_crash: bool,
    /// The robot drove into a pedestrian it touched: its motion of the step brought it at
    /// least [`APPROACH_M`] nearer to that pedestrian. A pedestrian crash without it is one
    /// where a pedestrian walked into a robot standing still, passing by or moving away.
    pub robot_drove_into_pedestrian: bool,
    /// The robot reached the goal in this step.
    pub reached_goal: bool,
    /// Crashes so far in this episode.
    pub crashes: usize,
    /// Distance driven so far (m).
    pub path_length: f32,
    /// Steps so far in this episode.
    pub steps: usize,
}

/// The result of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub observation: Observation,
    /// The raw reward terms (unweighted).
    pub reward: RewardTerms,
    /// The episode ended: goal reached, or a crash under [`CrashProtocol::EndEpisode`].
    pub terminated: bool,
    /// The episode hit its step limit without terminating.
    pub truncated: bool,
    /// Step facts.
    pub info: StepInfo,
}

/// Why an environment call failed.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// No training map could be generated.
    #[error(transparent)]
    MapGen(#[from] MapGenError),
    /// No training building could be generated.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The pedestrians could not be set up.
    #[error(transparent)]
    Crowd(#[from] CrowdError),
    /// `step` was called before `reset`.
    #[error("step called before reset")]
    NotReset,
    /// `step` was called after the episode ended.
    #[error("step called after the episode ended; call reset")]
    EpisodeOver,
    /// A vectorised step got a different number of actions than there are worlds.
    #[error("{actions} actions for {worlds} worlds")]
    ActionCount {
        /// Worlds in the vectorised env.
        worlds: usize,
        /// Actions given.
        actions: usize,
    },
    /// A helper thread of the vectorised env could not be started.
    #[error("cannot start a simulator thread: {0}")]
    Thread(std::io::Error),
}

/// Per-beam geometry of the robot against which ranges are judged.
#[derive(Debug, Clone)]
struct BeamGeometry {
    /// Beam directions in the robot frame.
    dirs: Vec<[f32; 2]>,
    /// Distance to the footprint boundary per beam.
    crash: Vec<f32>,
    /// Distance to the safety zone boundary per beam.
    discomfort: Vec<f32>,
}

/// One running episode.
#[derive(Debug, Clone)]
struct Episode {
    world: Arc<StaticWorld>,
    crowd: Crowd,
    bodies: MovingBodies,
    pose: [f32; 3],
    velocity: [f32; 2],
    goal: [f32; 2],
    goal_radius: f32,
    max_steps: usize,
    steps: usize,
    crashes: usize,
    path_length: f32,
    noise_sigma: f32,
    crowd_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    discs: Vec<Disc>,
    /// The static part of the scan (walls only) and the pose it was cast from: a step that
    /// leaves the pose unchanged (a crash that restores the previous pose, or standing
    /// still) reuses it instead of casting again.
    static_ranges: Vec<f32>,
    static_pose: Option<[f32; 3]>,
    scan: LaserScan,
    /// Earlier scans and their poses ([`Observation::history`]).
    past: ScanHistory,
    done: bool,
    /// With a route goal ([`EnvConfig::route_goal`]): the route being followed.
    follower: Option<RouteFollower>,
    /// The goal input of the observation, `(distance, angle)` in the robot frame.
    goal_input: [f32; 2],
}

/// The navigation environment. A clone goes on from the same state, step for step the same.
#[derive(Debug, Clone)]
pub struct NavEnv {
    config: EnvConfig,
    source: EnvSource,
    beams: BeamGeometry,
    episode: Option<Episode>,
}

/// Stream numbers of the three random streams of an episode.
const SETUP_STREAM: u64 = 0;
const CROWD_STREAM: u64 = 1;
const NOISE_STREAM: u64 = 2;

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

impl NavEnv {
    /// An environment over `source`; the config is validated here.
    pub fn new(config: EnvConfig, source: EnvSource) -> Result<Self, EnvError> {
        config.validate()?;
        let dirs = beam_directions(config.lidar.beams);
        let crash = dirs
            .iter()
            .map(|&d| config.footprint.reach(d, 0.0))
            .collect();
        let discomfort = dirs
            .iter()
            .map(|&d| config.footprint.reach(d, config.reward.safety_margin))
            .collect();
        Ok(Self {
            config,
            source,
            beams: BeamGeometry {
                dirs,
                crash,
                discomfort,
            },
            episode: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Handles crashes by `crash` from the next step on; the running episode goes on.
    pub fn set_crash_protocol(&mut self, crash: CrashProtocol) {
        self.config.crash = crash;
    }

    /// Starts an episode whose randomness comes only from `seed`; returns its first
    /// observation.
    pub fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        let mut setup = stream(seed, SETUP_STREAM);
        let cfg = &self.config;
        let noise_sigma = cfg.lidar.noise_sigma_max * setup.random::<f32>();
        let (world, start, goal, goal_radius, max_steps, crowd) = match &self.source {
            EnvSource::Scenario(s) => {
                let crowd_config = s.crowd.applied_to(&cfg.crowd);
                let crowd = match &s.replay {
                    Some(replay) => {
                        let run_s = f64::from(cfg.dt) * s.max_steps as f64;
                        let start_s = replay.table.run_start_s(&replay.recording, seed, run_s);
                        Crowd::replayed(replay.recording.clone(), start_s, &crowd_config)?
                    }
                    None => Crowd::on_routes(
                        &s.world.planner,
                        &s.routes,
                        &crowd_config,
                        cfg.route_end,
                        &mut setup,
                    )?,
                };
                let start = [s.start[0], s.start[1], s.start_heading];
                (
                    s.world.clone(),
                    start,
                    s.goal,
                    s.goal_radius,
                    s.max_steps,
                    crowd,
                )
            }
            EnvSource::TrainingMaps => {
                // No draw at all with buildings off: the paper's maps stay as they were.
                let buildings = &cfg.training_buildings;
                let map = if buildings.ratio > 0.0 && setup.random::<f32>() < buildings.ratio {
                    buildings.draw(&mut setup)?.map
                } else {
                    generate(&cfg.training_maps, &mut setup)?
                };
                let world = Arc::new(StaticWorld::new(map.grid.clone(), &cfg.planner));
                let (start, crowd) = wandering_episode(cfg, &world, &map, &mut setup)?;
                (
                    world,
                    start,
                    map.goal,
                    cfg.goal_radius,
                    cfg.max_steps,
                    crowd,
                )
            }
            EnvSource::Layout(l) => {
                let (start, crowd) = wandering_episode(cfg, &l.world, &l.layout.map, &mut setup)?;
                (
                    l.world.clone(),
                    start,
                    l.layout.map.goal,
                    l.goal_radius,
                    l.max_steps,
                    crowd,
                )
            }
        };
        let radii: Vec<f32> = crowd.pedestrians().iter().map(|p| p.radius).collect();
        let mut bodies = MovingBodies::new(&cfg.footprint, &radii);
        bodies.set_robot(start);
        bodies.set_pedestrians(crowd.pedestrians().iter().map(|p| p.position));
        let mut episode = Episode {
            world,
            crowd,
            bodies,
            pose: start,
            velocity: [0.0, 0.0],
            goal,
            goal_radius,
            max_steps,
            steps: 0,
            crashes: 0,
            path_length: 0.0,
            noise_sigma,
            crowd_rng: stream(seed, CROWD_STREAM),
            noise_rng: stream(seed, NOISE_STREAM),
            discs: Vec::with_capacity(radii.len()),
            static_ranges: vec![cfg.lidar.range_max; cfg.lidar.beams],
            static_pose: None,
            scan: LaserScan::empty(cfg.lidar.beams, cfg.lidar.range_max),
            past: ScanHistory::new(cfg.scan_history, cfg.dt),
            done: false,
            follower: None,
            goal_input: [0.0; 2],
        };
        if let Some(route_goal) = cfg.route_goal {
            let mut follower =
                RouteFollower::new(route_goal.lookahead_m).map_err(|e| ConfigError {
                    field: "route_goal.lookahead_m".into(),
                    problem: e.to_string(),
                })?;
            let from = [start[0], start[1]];
            let route = episode
                .world
                .planner
                .path(from, goal)
                .map(|waypoints| PlannedRoute {
                    start: from,
                    waypoints,
                    map: episode.world.clone(),
                });
            follower.reset(route.as_ref());
            episode.follower = Some(follower);
        }
        episode.update_goal_input();
        episode.sense(&self.beams, cfg.lidar.range_max);
        episode.past.restart(&episode.scan.ranges, episode.pose);
        let obs = episode.observation();
        self.episode = Some(episode);
        Ok(obs)
    }

    /// Applies `action = [v, w]` (clipped to the robot's limits, `v` to `[v_min, v_max]`;
    /// non-finite values count as 0) for one control period.
    pub fn step(&mut self, action: [f32; 2]) -> Result<Step, EnvError> {
        let cfg = &self.config;
        let ep = self.episode.as_mut().ok_or(EnvError::NotReset)?;
        if ep.done {
            return Err(EnvError::EpisodeOver);
        }
        let finite = |a: f32| if a.is_finite() { a } else { 0.0 };
        let v = finite(action[0]).clamp(cfg.robot.v_min, cfg.robot.v_max);
        let w = finite(action[1]).clamp(-cfg.robot.w_max, cfg.robot.w_max);
        let previous_goal_distance = ep.distance_to_go();

        let robot_disc = ([ep.pose[0], ep.pose[1]], cfg.footprint.bounding_radius());
        let world = &*ep.world;
        ep.crowd.step(
            cfg.dt,
            &world.grid,
            &world.planner,
            robot_disc,
            &mut ep.crowd_rng,
        );
        // A recorded crowd's walkers come and go.
        if ep.bodies.pedestrian_count() != ep.crowd.pedestrians().len() {
            let radii: Vec<f32> = ep.crowd.pedestrians().iter().map(|p| p.radius).collect();
            ep.bodies = MovingBodies::new(&cfg.footprint, &radii);
        }
        let moved = unicycle_step(ep.pose, v, w, cfg.dt);
        ep.bodies.set_robot(moved);
        ep.bodies
            .set_pedestrians(ep.crowd.pedestrians().iter().map(|p| p.position));
        let hits_walls = ep.bodies.robot_hits_walls(&world.walls);
        // One pass over the pedestrians the robot touches: whether any, and whether it drove
        // into one of them.
        let (mut pedestrian_crash, mut robot_drove_into_pedestrian) = (false, false);
        for i in ep.bodies.pedestrians_touching_robot() {
            pedestrian_crash = true;
            let p = ep.crowd.pedestrians()[i].position;
            if distance(ep.pose, p) - distance(moved, p) >= APPROACH_M {
                robot_drove_into_pedestrian = true;
                break;
            }
        }
        let crashed = hits_walls || pedestrian_crash;
        if crashed {
            ep.crashes += 1;
        }
        if crashed && cfg.crash == CrashProtocol::RestorePose {
            ep.bodies.set_robot(ep.pose);
        } else {
            ep.path_length += distance(ep.pose, [moved[0], moved[1]]);
            ep.pose = moved;
        }
        ep.velocity = [v, w];
        ep.steps += 1;
        ep.remember_scan();
        ep.sense(&self.beams, cfg.lidar.range_max);
        ep.update_goal_input();

        let reached_goal = !crashed && distance(ep.pose, ep.goal) <= ep.goal_radius;
        let outcome = StepOutcome {
            reached_goal,
            crashed,
            previous_goal_distance,
            goal_distance: ep.distance_to_go(),
            v,
            w,
        };
        let reward = reward_terms(
            &outcome,
            &ep.scan.ranges,
            &self.beams.crash,
            &self.beams.discomfort,
            cfg.reward.scale,
        );
        let terminated = reached_goal || (crashed && cfg.crash == CrashProtocol::EndEpisode);
        let truncated = !terminated && ep.steps >= ep.max_steps;
        ep.done = terminated || truncated;
        Ok(Step {
            observation: ep.observation(),
            reward,
            terminated,
            truncated,
            info: StepInfo {
                crashed,
                pedestrian_crash,
                robot_drove_into_pedestrian,
                reached_goal,
                crashes: ep.crashes,
                path_length: ep.path_length,
                steps: ep.steps,
            },
        })
    }

    /// The robot's pose (x, y, heading) in the map frame; `None` before the first reset.
    pub fn robot_pose(&self) -> Option<[f32; 3]> {
        self.episode.as_ref().map(|e| e.pose)
    }

    /// The goal of the current episode.
    pub fn goal(&self) -> Option<[f32; 2]> {
        self.episode.as_ref().map(|e| e.goal)
    }

    /// The goal radius of the current episode.
    pub fn goal_radius(&self) -> Option<f32> {
        self.episode.as_ref().map(|e| e.goal_radius)
    }

    /// The pedestrians of the current episode (empty before the first reset).
    pub fn pedestrians(&self) -> &[Pedestrian] {
        self.episode.as_ref().map_or(&[], |e| e.crowd.pedestrians())
    }

    /// Where the pedestrians will be after each of the next `steps` control periods if the
    /// robot stood where it is: the crowd and its random stream copied and stepped ahead,
    /// the discs of step `k + 1` at index `k` (empty before the first reset). Exact for
    /// robot-blind and recorded walkers, whose walks do not depend on the robot; the others
    /// would react to where the robot goes. A diagnostic: no robot knows this.
    pub fn pedestrian_forecast(&self, steps: usize) -> Vec<Vec<Disc>> {
        let Some(ep) = &self.episode else {
            return Vec::new();
        };
        let (mut crowd, mut rng) = (ep.crowd.clone(), ep.crowd_rng.clone());
        let robot_disc = (
            [ep.pose[0], ep.pose[1]],
            self.config.footprint.bounding_radius(),
        );
        (0..steps)
            .map(|_| {
                crowd.step(
                    self.config.dt,
                    &ep.world.grid,
                    &ep.world.planner,
                    robot_disc,
                    &mut rng,
                );
                crowd.pedestrians().iter().map(Pedestrian::disc).collect()
            })
            .collect()
    }

    /// The current episode's map (`None` before the first reset).
    pub fn world(&self) -> Option<&StaticWorld> {
        self.episode.as_ref().map(|e| &*e.world)
    }

    /// The current episode's map, shared (`None` before the first reset).
    pub fn shared_world(&self) -> Option<Arc<StaticWorld>> {
        self.episode.as_ref().map(|e| Arc::clone(&e.world))
    }

    /// The range noise standard deviation drawn for this episode (m).
    pub fn noise_sigma(&self) -> Option<f32> {
        self.episode.as_ref().map(|e| e.noise_sigma)
    }

    /// Beam distances from the sensor to the footprint boundary (the crash threshold).
    pub fn crash_thresholds(&self) -> &[f32] {
        &self.beams.crash
    }

    /// Beam distances from the sensor to the safety zone boundary (the discomfort
    /// threshold).
    pub fn discomfort_thresholds(&self) -> &[f32] {
        &self.beams.discomfort
    }
}

impl Episode {
    /// Casts the scan at the current pose: walls, pedestrians, noise.
    fn sense(&mut self, beams: &BeamGeometry, range_max: f32) {
        if self.static_pose != Some(self.pose) {
            self.world
                .caster
                .scan_into(self.pose, &beams.dirs, range_max, &mut self.static_ranges);
            self.static_pose = Some(self.pose);
        }
        let ranges = &mut self.scan.ranges;
        ranges.copy_from_slice(&self.static_ranges);
        self.discs.clear();
        self.discs
            .extend(self.crowd.pedestrians().iter().map(Pedestrian::disc));
        add_discs(self.pose, self.scan.angle_min, &self.discs, ranges);
        add_noise(ranges, self.noise_sigma, range_max, &mut self.noise_rng);
    }

    /// Moves the current scan into the history before the next one is cast; the oldest
    /// drops out.
    fn remember_scan(&mut self) {
        self.past.push(&self.scan.ranges, self.pose_at_scan());
    }

    /// The pose the current scan was cast from.
    fn pose_at_scan(&self) -> [f32; 3] {
        self.static_pose.unwrap_or(self.pose)
    }

    fn observation(&self) -> Observation {
        Observation {
            scan: self.scan.clone(),
            velocity: self.velocity,
            goal: self.goal_input,
            odometry: self.pose_at_scan(),
            history: self.past.past_scans(),
        }
    }

    /// Sets the goal input for the current pose: the goal, or the point the route follower
    /// steers for.
    fn update_goal_input(&mut self) {
        let goal = goal_in_robot_frame(self.pose, self.goal);
        self.goal_input = match &mut self.follower {
            None => goal,
            Some(follower) => {
                let (distance, angle) = follower.steer_for((goal[0], goal[1]), self.pose);
                [distance, angle]
            }
        };
    }

    /// What the progress reward measures: the straight distance to the goal, or with a route
    /// goal the distance still to go along the route.
    fn distance_to_go(&self) -> f32 {
        let robot = [self.pose[0], self.pose[1]];
        self.follower
            .as_ref()
            .and_then(|f| f.distance_to_go(robot))
            .unwrap_or_else(|| distance(self.pose, self.goal))
    }
}

/// The start pose of `map` and its wandering pedestrians on `world`, kept clear of the
/// start and the goal.
fn wandering_episode(
    cfg: &EnvConfig,
    world: &StaticWorld,
    map: &TrainingMap,
    setup: &mut ChaCha8Rng,
) -> Result<([f32; 3], Crowd), CrowdError> {
    let keep = cfg.pedestrian_keep_clear;
    let crowd = Crowd::wandering(
        &world.planner,
        map.pedestrians,
        &[(map.start, keep), (map.goal, keep)],
        Some((map.start, map.goal)),
        &cfg.crowd,
        setup,
    )?;
    Ok(([map.start[0], map.start[1], map.start_heading], crowd))
}

fn distance(pose: [f32; 3], p: [f32; 2]) -> f32 {
    (p[0] - pose[0]).hypot(p[1] - pose[1])
}
