//! Paired test runs of a controller in a simulator, in parallel over runs.
//!
//! Run `k` of an evaluation starts its episode from [`episode_seed`]`(seed, k)`, whatever the
//! method, so every method meets the same pedestrians and the same sensor noise in run `k`
//! (provided the simulator draws all of an episode's randomness from its reset seed). Runs are
//! independent, so their results do not depend on the number of threads.

use crate::protocol::Protocol;
use crate::stats::RunOutcome;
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
pub trait Controller<O: ?Sized> {
    /// Prepares for a new run; `run_seed` seeds any randomness the controller has, and
    /// `route` holds the waypoints of a collision-free path from the start to the goal on
    /// the map, where the simulator has a map planner.
    fn reset(&mut self, run_seed: u64, route: Option<&[[f32; 2]]>);
    /// The command for the current observation, with the robot's pose `(x, y, heading)` in
    /// the map frame; an error ends the evaluation (a broken policy must not read as a
    /// robot that stood still).
    fn act(&mut self, observation: &O, pose: [f32; 3]) -> Result<Action, ControllerError>;
    /// The skill weights the controller's high level chose for its last command, for
    /// methods that have them (`None` by default).
    fn skill_weights(&self) -> Option<[f32; 5]> {
        None
    }
}

/// Makes fresh controllers of one method, one per run (shared by the worker threads).
pub trait ControllerFactory<O: ?Sized>: Sync {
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
    /// After a reset: waypoints of a collision-free path from the robot to the goal planned
    /// on the map, or `None` where the simulator has no map planner (the default).
    fn route(&self) -> Option<Vec<[f32; 2]>> {
        None
    }
    /// Control period in seconds.
    fn dt(&self) -> f32;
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
                let record = run_observed(env, controller.as_mut(), config, run, &mut |_, _, _| {});
                on_run_done();
                record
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
    let seed = episode_seed(config.seed, run);
    env.reset(seed).map_err(|e| EvalError::Reset {
        run,
        seed,
        cause: Box::new(e),
    })?;
    let start = env.robot_pose();
    let route = env.route();
    let route_length_m = route
        .as_deref()
        .map(|r| route_length([start[0], start[1]], r));
    controller.reset(seed, route.as_deref());
    let dt = f64::from(env.dt());
    let mut poses = vec![start];
    let mut crash_points = Vec::new();
    let mut clearances_m = Vec::new();
    let mut pedestrian_gaps_m = Vec::new();
    let mut velocities = Vec::new();
    let mut pedestrian_crashes = 0u32;
    let mut path_length_m = 0.0f64;
    let (mut success, mut crashes, mut steps) = (false, 0u32, 0u32);
    let mut done = false;
    while !done && steps < config.max_steps {
        steps += 1;
        let action = controller
            .act(env.observation(), env.robot_pose())
            .map_err(|source| EvalError::Controller {
                run,
                seed,
                step: steps,
                source,
            })?;
        let report = env.step(action).map_err(|e| EvalError::Step {
            run,
            seed,
            step: steps,
            cause: Box::new(e),
        })?;
        on_step(&*env, &*controller, &report);
        let pose = env.robot_pose();
        let last = poses[poses.len() - 1];
        path_length_m += f64::from((pose[0] - last[0]).hypot(pose[1] - last[1]));
        poses.push(pose);
        clearances_m.push(report.clearance_m);
        pedestrian_gaps_m.push(report.pedestrian_gap_m.unwrap_or(f32::INFINITY));
        velocities.push(report.velocity);
        if report.crashed {
            crashes += 1;
            pedestrian_crashes += u32::from(report.pedestrian_crash);
            crash_points.push([pose[0], pose[1]]);
        }
        let crash_ends_run = report.crashed && config.protocol.ends_at_first_crash();
        success = report.reached_goal && !crash_ends_run;
        done = report.done || report.reached_goal || crash_ends_run;
    }
    let ended_by_crash = crashes > 0 && config.protocol.ends_at_first_crash();
    Ok(RunRecord {
        run,
        seed,
        outcome: RunOutcome {
            success,
            crashes,
            timed_out: !success && !ended_by_crash,
            path_length_m,
            time_to_goal_s: success.then_some(f64::from(steps) * dt),
            steps,
        },
        poses,
        crash_points,
        clearances_m,
        pedestrian_crashes,
        pedestrian_gaps_m,
        velocities,
        route_length_m,
        dt_s: dt,
    })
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
