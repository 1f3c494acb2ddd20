//! Paired test runs of a controller in a simulator, in parallel over runs.
//!
//! Run `k` of an evaluation starts its episode from [`episode_seed`]`(seed, k)`, whatever the
//! method, so every method meets the same pedestrians and the same sensor noise in run `k`
//! (provided the simulator draws all of an episode's randomness from its reset seed). Runs are
//! independent, so their results do not depend on the number of threads.

use crate::protocol::Protocol;
use crate::stats::RunOutcome;
use nav_plan::explored::{ExplorerCounts, MemorySnapshot};
use nav_plan::route::PlannedRoute;
use nav_sim::lidar::Disc;
use rayon::prelude::*;

/// A velocity command: linear speed `v` (m/s) and angular speed `w` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Action {
    /// Linear speed in m/s.
    pub v: f32,
    /// Angular speed in rad/s, counter-clockwise positive.
    pub w: f32,
}

/// Why a controller could not produce a command (a policy that failed on its input).
pub type ControllerError = Box<dyn std::error::Error + Send + Sync>;

/// A navigation method that turns observations into velocity commands.
///
/// Besides its observation a controller is handed what a robot with a map and a
/// localisation would know: a route planned on the map at the start of the run and the
/// robot's pose at every step. Map-based methods (a global planner with a local one) use
/// them; the learned policies of the paper see their observations only and ignore both.
/// A controller moves to the thread that drives it (an evaluation worker, or a robot's
/// callback thread under the Python bindings), hence `Send`.
pub trait Controller<O: ?Sized>: Send {
    /// Prepares for a new run; `run_seed` seeds any randomness the controller has, and
    /// `route` holds a collision-free route from the start to the goal on the map, with the
    /// map, where the simulator has a map planner.
    fn reset(&mut self, run_seed: u64, route: Option<&PlannedRoute>);
    /// The command for the current observation, with the robot's pose `(x, y, heading)` in
    /// the map frame; an error ends the evaluation (a broken policy must not read as a
    /// robot that stood still).
    fn act(&mut self, observation: &O, pose: [f32; 3]) -> Result<Action, ControllerError>;
    /// The skill weights the controller's high level chose for its last command, for
    /// methods that have them (`None` by default).
    fn skill_weights(&self) -> Option<[f32; 5]> {
        None
    }
    /// What the controller's scan memory planned in this run so far, for methods that have
    /// one (`None` by default).
    fn memory_counts(&self) -> Option<ExplorerCounts> {
        None
    }
    /// Steps of this run so far whose command the controller's safety filter replaced, for
    /// controllers that have one (`None` by default).
    fn shield_replaced(&self) -> Option<u32> {
        None
    }
    /// What the controller's scan memory holds now (walls and route), for methods that have
    /// one (`None` by default).
    fn memory_snapshot(&self) -> Option<MemorySnapshot> {
        None
    }
    /// For diagnostic controllers that are told what the simulator knows of its pedestrians
    /// ([`EvalEnv::pedestrian_truth`]): how many steps ahead they want it before each
    /// command (`None` by default: a robot knows nothing of the kind).
    fn pedestrian_truth_wanted(&self) -> Option<usize> {
        None
    }
    /// Takes what the simulator knows of its pedestrians before the next command (called
    /// only where [`Self::pedestrian_truth_wanted`] asks for it).
    fn see_pedestrian_truth(&mut self, _truth: PedestrianTruth) {}
}

/// What a simulator knows of its pedestrians, told to diagnostic controllers only: where
/// they are and how fast they walk, and where they will be.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PedestrianTruth {
    /// Each pedestrian now: its disc (map frame) and its velocity (m/s).
    pub now: Vec<(Disc, [f32; 2])>,
    /// The discs after each of the next control periods (index `k` after `k + 1` periods)
    /// if the robot stood where it is.
    pub ahead: Vec<Vec<Disc>>,
}

/// Makes fresh controllers of one method, one per run (shared by the worker threads).
pub trait ControllerFactory<O: ?Sized>: Send + Sync {
    /// A new controller.
    fn make(&self) -> Box<dyn Controller<O>>;
}

/// What one simulator step reports to the runner.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// The robot crashed during this step.
    pub crashed: bool,
    /// The robot reached the goal during this step.
    pub reached_goal: bool,
    /// The episode ended for any reason (goal, crash under the strict protocol, step limit).
    pub done: bool,
    /// Gap in metres between the robot's footprint and the nearest obstacle after the step
    /// (negative inside an obstacle), as the robot's sensor sees it.
    pub clearance_m: f32,
    /// The crash of this step touched a pedestrian (false without a crash and for a crash
    /// into walls alone).
    pub pedestrian_crash: bool,
    /// In a pedestrian crash: the robot drove into the pedestrian (false where the
    /// pedestrian walked into a robot standing still, passing by or moving away).
    pub robot_drove_in: bool,
    /// Gap in metres between the robot's footprint and the nearest pedestrian's disc after
    /// the step (0 at a crash into a pedestrian); `None` where there is no pedestrian.
    pub pedestrian_gap_m: Option<f32>,
    /// The velocity `(v, w)` the robot drove with during the step: the command after the
    /// simulator clipped it to the robot's limits.
    pub velocity: [f32; 2],
}

/// What the runner needs from a simulator.
pub trait EvalEnv {
    /// What controllers see.
    type Observation: ?Sized;
    /// Why a reset or a step failed.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Starts the episode drawn from `seed`; every random draw of the episode must follow from
    /// it.
    fn reset(&mut self, seed: u64) -> Result<(), Self::Error>;
    /// The current observation.
    fn observation(&self) -> &Self::Observation;
    /// Applies `action` for one control period.
    fn step(&mut self, action: Action) -> Result<StepReport, Self::Error>;
    /// The robot's pose `(x, y, heading)` in the world frame.
    fn robot_pose(&self) -> [f32; 3];
    /// After a reset: a collision-free route from the robot to the goal planned on the map,
    /// with the map, or `None` where the simulator has no map planner (the default).
    fn route(&self) -> Option<PlannedRoute> {
        None
    }
    /// Control period in seconds.
    fn dt(&self) -> f32;
    /// A copy of the simulator in its current state whose steps follow the strict protocol:
    /// a crash ends its episode with the robot where it crashed. A run under the paper
    /// protocol is the strict protocol's run up to its first crash, so with this copy taken
    /// before each step one simulation gives both ([`evaluate_both`]).
    fn strict_fork(&self) -> Self
    where
        Self: Sized;
    /// What the simulator knows of its pedestrians now and `steps_ahead` control periods
    /// ahead, for diagnostic controllers; `None` where the simulator cannot tell (the
    /// default).
    fn pedestrian_truth(&self, _steps_ahead: usize) -> Option<PedestrianTruth> {
        None
    }
}

/// Settings of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalConfig {
    /// Number of runs.
    pub runs: usize,
    /// Base seed; run `k` uses [`episode_seed`]`(seed, k)`.
    pub seed: u64,
    /// Crash protocol. Under [`Protocol::Strict`] the runner ends a run at its first crash even
    /// if the simulator would go on.
    pub protocol: Protocol,
    /// Safety cap on steps per run, on top of the simulator's own limit; a run that hits it
    /// counts as timed out.
    pub max_steps: u32,
}

/// One finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Index of the run.
    pub run: usize,
    /// The episode seed it used.
    pub seed: u64,
    /// What happened.
    pub outcome: RunOutcome,
    /// Robot poses `(x, y, heading)`: the start, then one per step.
    pub poses: Vec<[f32; 3]>,
    /// Robot positions at which a crash was reported.
    pub crash_points: Vec<[f32; 2]>,
    /// The clearance after each step ([`StepReport::clearance_m`]), one per step.
    pub clearances_m: Vec<f32>,
    /// Crashes that touched a pedestrian ([`StepReport::pedestrian_crash`]); the others
    /// were into walls alone.
    pub pedestrian_crashes: u32,
    /// Of those, the crashes where the robot drove into the pedestrian
    /// ([`StepReport::robot_drove_in`]).
    pub robot_drove_in_crashes: u32,
    /// The gap to the nearest pedestrian after each step ([`StepReport::pedestrian_gap_m`]),
    /// one per step; infinite where there was no pedestrian.
    pub pedestrian_gaps_m: Vec<f32>,
    /// The velocity `(v, w)` of each step ([`StepReport::velocity`]), one per step.
    pub velocities: Vec<[f32; 2]>,
    /// Length in metres of the route the map planner found from the start to the goal
    /// ([`EvalEnv::route`]), `None` where the simulator has no planner or found no route.
    pub route_length_m: Option<f64>,
    /// Control period of the run in seconds.
    pub dt_s: f64,
    /// What the controller's scan memory planned ([`Controller::memory_counts`]), for methods
    /// that have one.
    pub memory_counts: Option<ExplorerCounts>,
    /// Steps whose command the safety filter replaced ([`Controller::shield_replaced`]),
    /// for controllers that have one.
    pub shield_replaced: Option<u32>,
    /// For a run that failed: what the controller's scan memory held at its end
    /// ([`Controller::memory_snapshot`]), drawn in its failure figure.
    pub memory: Option<MemorySnapshot>,
}

/// An evaluation that could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The simulator could not be built.
    #[error("cannot build the simulator: {0}")]
    Build(Box<dyn std::error::Error + Send + Sync>),
    /// An episode could not start.
    #[error("run {run} (seed {seed}) could not start: {cause}")]
    Reset {
        /// Index of the run.
        run: usize,
        /// Its episode seed.
        seed: u64,
        /// What went wrong (part of the message, so not also a `source()`).
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A step failed.
    #[error("run {run} (seed {seed}) failed at step {step}: {cause}")]
    Step {
        /// Index of the run.
        run: usize,
        /// Its episode seed.
        seed: u64,
        /// The step that failed (1 for the first).
        step: u32,
        /// What went wrong (part of the message, so not also a `source()`).
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The controller failed to produce a command.
    #[error("run {run} (seed {seed}): the controller failed at step {step}")]
    Controller {
        /// Index of the run.
        run: usize,
        /// Its episode seed.
        seed: u64,
        /// The step whose command failed (1 for the first).
        step: u32,
        /// What went wrong.
        #[source]
        source: ControllerError,
    },
    /// The settings are unusable.
    #[error("evaluation settings: {0}")]
    Config(&'static str),
    /// The simulator's strict copy ([`EvalEnv::strict_fork`]) did not crash at the step where
    /// the run did: the simulator is not deterministic, and the protocols cannot share a run.
    #[error(
        "run {run} (seed {seed}): the strict copy of the simulator did not crash at step {step} as the run did"
    )]
    Fork {
        /// Index of the run.
        run: usize,
        /// Its episode seed.
        seed: u64,
        /// The step of the first crash.
        step: u32,
    },
}

/// The episode seed of run `run` under base seed `seed`: the simulator's SplitMix64 mix
/// ([`nav_sim::vec_env::episode_seed`]) with the run as world `run + 1`, so nearby base seeds
/// give unrelated episodes.
pub fn episode_seed(seed: u64, run: usize) -> u64 {
    nav_sim::vec_env::episode_seed(seed, run + 1, 0)
}

/// Runs `config.runs` paired runs of the controllers of `factory`, in parallel on the current
/// rayon pool, each worker with its own simulator from `make_env`. `on_run_done` is called
/// once per finished run (from worker threads), e.g. to advance a progress bar. Records come
/// back in run order.
pub fn evaluate<E, B>(
    make_env: &(dyn Fn() -> Result<E, B> + Sync),
    factory: &dyn ControllerFactory<E::Observation>,
    config: &EvalConfig,
    on_run_done: &(dyn Fn() + Sync),
) -> Result<Vec<RunRecord>, EvalError>
where
    E: EvalEnv,
    B: std::error::Error + Send + Sync + 'static,
{
    in_parallel(
        make_env,
        factory,
        config,
        on_run_done,
        |env, controller, run| run_observed(env, controller, config, run, &mut |_, _, _| {}),
    )
}

/// The records of the same runs under both protocols, `(paper, strict)`, from one simulation
/// per run: the paper protocol's run, forked before each step up to its first crash
/// ([`EvalEnv::strict_fork`]); the strict run is the fork that crashed, or the whole run if
/// it never crashed. Gives exactly what [`evaluate`] gives under each protocol apart, for
/// about the cost of one. `make_env` makes simulators of the paper protocol; `config.protocol`
/// is not read.
pub fn evaluate_both<E, B>(
    make_env: &(dyn Fn() -> Result<E, B> + Sync),
    factory: &dyn ControllerFactory<E::Observation>,
    config: &EvalConfig,
    on_run_done: &(dyn Fn() + Sync),
) -> Result<(Vec<RunRecord>, Vec<RunRecord>), EvalError>
where
    E: EvalEnv,
    B: std::error::Error + Send + Sync + 'static,
{
    let paper = EvalConfig {
        protocol: Protocol::Paper,
        ..*config
    };
    let pairs = in_parallel(
        make_env,
        factory,
        config,
        on_run_done,
        |env, controller, run| {
            run_forked(env, controller, &paper, run, &mut |_, _, _| {}, true).map(
                |(record, strict)| {
                    let strict = strict.unwrap_or_else(|| record.clone());
                    (record, strict)
                },
            )
        },
    )?;
    Ok(pairs.into_iter().unzip())
}

/// `run_one` for every run of `config`, in parallel, each worker with its own simulator from
/// `make_env` and each run with a fresh controller; results in run order.
fn in_parallel<E, B, T>(
    make_env: &(dyn Fn() -> Result<E, B> + Sync),
    factory: &dyn ControllerFactory<E::Observation>,
    config: &EvalConfig,
    on_run_done: &(dyn Fn() + Sync),
    run_one: impl Fn(&mut E, &mut dyn Controller<E::Observation>, usize) -> Result<T, EvalError> + Sync,
) -> Result<Vec<T>, EvalError>
where
    E: EvalEnv,
    B: std::error::Error + Send + Sync + 'static,
    T: Send,
{
    if config.runs == 0 {
        return Err(EvalError::Config("the number of runs must be at least 1"));
    }
    if config.max_steps == 0 {
        return Err(EvalError::Config("max_steps must be at least 1"));
    }
    (0..config.runs)
        .into_par_iter()
        .map_init(
            || make_env().map_err(|e| EvalError::Build(Box::new(e))),
            |env, run| {
                let env = match env {
                    Ok(env) => env,
                    Err(e) => return Err(EvalError::Build(e.to_string().into())),
                };
                let mut controller = factory.make();
                let result = run_one(env, controller.as_mut(), run);
                on_run_done();
                result
            },
        )
        .collect()
}

/// What [`run_observed`] calls after every step: the simulator, the controller, the report.
pub type StepObserver<'a, E> =
    dyn FnMut(&E, &dyn Controller<<E as EvalEnv>::Observation>, &StepReport) + 'a;

/// Run `run` of an evaluation under `config`, from reset (with
/// [`episode_seed`]`(config.seed, run)`) to the end of its episode, exactly as [`evaluate`]
/// runs it; `on_step` sees the simulator, the controller and the step's report after every
/// step (to draw the run, say).
pub fn run_observed<E: EvalEnv>(
    env: &mut E,
    controller: &mut dyn Controller<E::Observation>,
    config: &EvalConfig,
    run: usize,
    on_step: &mut StepObserver<'_, E>,
) -> Result<RunRecord, EvalError> {
    run_forked(env, controller, config, run, on_step, false).map(|(record, _)| record)
}

/// [`run_observed`], and with `fork` also the run's strict-protocol record where it differs:
/// the steps up to the first crash, that step taken by a strict copy of the simulator
/// ([`EvalEnv::strict_fork`]) made before it; `None` when the run never crashed.
fn run_forked<E: EvalEnv>(
    env: &mut E,
    controller: &mut dyn Controller<E::Observation>,
    config: &EvalConfig,
    run: usize,
    on_step: &mut StepObserver<'_, E>,
    mut fork: bool,
) -> Result<(RunRecord, Option<RunRecord>), EvalError> {
    let seed = episode_seed(config.seed, run);
    env.reset(seed).map_err(|e| EvalError::Reset {
        run,
        seed,
        cause: Box::new(e),
    })?;
    let start = env.robot_pose();
    let route = env.route();
    let route_length_m = route.as_ref().map(|r| route_length(r.start, &r.waypoints));
    controller.reset(seed, route.as_ref());
    let ends = RunEnds {
        run,
        seed,
        route_length_m,
        dt_s: f64::from(env.dt()),
    };
    let step_error = |step: u32| {
        move |e: E::Error| EvalError::Step {
            run,
            seed,
            step,
            cause: Box::new(e),
        }
    };
    let mut recording = Recording::new(start);
    let mut strict = None;
    while !recording.done && recording.steps < config.max_steps {
        let step = recording.steps + 1;
        if let Some(steps_ahead) = controller.pedestrian_truth_wanted()
            && let Some(truth) = env.pedestrian_truth(steps_ahead)
        {
            controller.see_pedestrian_truth(truth);
        }
        let action = controller
            .act(env.observation(), env.robot_pose())
            .map_err(|source| EvalError::Controller {
                run,
                seed,
                step,
                source,
            })?;
        let strict_env = fork.then(|| env.strict_fork());
        let report = env.step(action).map_err(step_error(step))?;
        on_step(&*env, &*controller, &report);
        if let Some(mut strict_env) = strict_env.filter(|_| report.crashed) {
            let strict_report = strict_env.step(action).map_err(step_error(step))?;
            if !strict_report.crashed {
                return Err(EvalError::Fork { run, seed, step });
            }
            let mut branch = recording.clone();
            branch.push(&strict_report, strict_env.robot_pose(), Protocol::Strict);
            strict = Some(branch.finish(&ends, Protocol::Strict, &*controller));
            fork = false;
        }
        recording.push(&report, env.robot_pose(), config.protocol);
    }
    Ok((
        recording.finish(&ends, config.protocol, &*controller),
        strict,
    ))
}

/// What a finished run's record takes besides its steps.
struct RunEnds {
    run: usize,
    seed: u64,
    route_length_m: Option<f64>,
    dt_s: f64,
}

/// The steps of a run so far.
#[derive(Clone)]
struct Recording {
    poses: Vec<[f32; 3]>,
    crash_points: Vec<[f32; 2]>,
    clearances_m: Vec<f32>,
    pedestrian_gaps_m: Vec<f32>,
    velocities: Vec<[f32; 2]>,
    pedestrian_crashes: u32,
    robot_drove_in_crashes: u32,
    path_length_m: f64,
    crashes: u32,
    steps: u32,
    success: bool,
    done: bool,
}

impl Recording {
    /// A run that starts at `start`.
    fn new(start: [f32; 3]) -> Self {
        Self {
            poses: vec![start],
            crash_points: Vec::new(),
            clearances_m: Vec::new(),
            pedestrian_gaps_m: Vec::new(),
            velocities: Vec::new(),
            pedestrian_crashes: 0,
            robot_drove_in_crashes: 0,
            path_length_m: 0.0,
            crashes: 0,
            steps: 0,
            success: false,
            done: false,
        }
    }

    /// Adds a step that left the robot at `pose`; under [`Protocol::Strict`] a crash ends
    /// the run even if the simulator would go on.
    fn push(&mut self, report: &StepReport, pose: [f32; 3], protocol: Protocol) {
        self.steps += 1;
        let last = self.poses[self.poses.len() - 1];
        self.path_length_m += f64::from((pose[0] - last[0]).hypot(pose[1] - last[1]));
        self.poses.push(pose);
        self.clearances_m.push(report.clearance_m);
        self.pedestrian_gaps_m
            .push(report.pedestrian_gap_m.unwrap_or(f32::INFINITY));
        self.velocities.push(report.velocity);
        if report.crashed {
            self.crashes += 1;
            self.pedestrian_crashes += u32::from(report.pedestrian_crash);
            self.robot_drove_in_crashes +=
                u32::from(report.pedestrian_crash && report.robot_drove_in);
            self.crash_points.push([pose[0], pose[1]]);
        }
        let crash_ends_run = report.crashed && protocol.ends_at_first_crash();
        self.success = report.reached_goal && !crash_ends_run;
        self.done = report.done || report.reached_goal || crash_ends_run;
    }

    /// The record of the run as it stands, with what `controller` can tell of it.
    fn finish<O: ?Sized>(
        self,
        ends: &RunEnds,
        protocol: Protocol,
        controller: &dyn Controller<O>,
    ) -> RunRecord {
        let memory = if self.success {
            None
        } else {
            controller.memory_snapshot()
        };
        let ended_by_crash = self.crashes > 0 && protocol.ends_at_first_crash();
        RunRecord {
            run: ends.run,
            seed: ends.seed,
            outcome: RunOutcome {
                success: self.success,
                crashes: self.crashes,
                timed_out: !self.success && !ended_by_crash,
                path_length_m: self.path_length_m,
                time_to_goal_s: self.success.then_some(f64::from(self.steps) * ends.dt_s),
                steps: self.steps,
            },
            poses: self.poses,
            crash_points: self.crash_points,
            clearances_m: self.clearances_m,
            pedestrian_crashes: self.pedestrian_crashes,
            robot_drove_in_crashes: self.robot_drove_in_crashes,
            pedestrian_gaps_m: self.pedestrian_gaps_m,
            velocities: self.velocities,
            route_length_m: ends.route_length_m,
            dt_s: ends.dt_s,
            memory_counts: controller.memory_counts(),
            shield_replaced: controller.shield_replaced(),
            memory,
        }
    }
}

/// Length in metres of the polyline from `start` through the `route`'s waypoints.
pub fn route_length(start: [f32; 2], route: &[[f32; 2]]) -> f64 {
    let mut last = start;
    let mut length = 0.0f64;
    for &p in route {
        length += f64::from((p[0] - last[0]).hypot(p[1] - last[1]));
        last = p;
    }
    length
}

/// The outcomes of the records, in order.
pub fn outcomes(records: &[RunRecord]) -> Vec<RunOutcome> {
    records.iter().map(|r| r.outcome).collect()
}

#[cfg(test)]
mod tests;
