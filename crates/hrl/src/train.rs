//! The training loop shared by both levels: worlds stepped in parallel, one SAC agent,
//! periodic logs and checkpoints, resumable and interruptible.
//!
//! One loop step, for `N` worlds:
//! 1. every world that needs a decision encodes its observation for the trained level;
//!    the agent picks actions for all of them in one batch (uniformly random ones before
//!    `learning_starts`);
//! 2. the actions become robot commands: as they are for the low level and the flat
//!    baselines (LONG, GRING, [`crate::baseline`]); for a high level,
//!    they are skill weights handed, with each world's observation, to the frozen low level;
//!    with a [`CommandFilter`] (`shield` of the config), each world's command then passes it,
//!    part of the environment the trained level acts in (the stored action stays the trained
//!    level's own);
//! 3. the vectorised simulator steps all worlds (auto-resetting finished episodes);
//! 4. each world adds the step's reward (Eq. 4 for the low level, Eq. 5 for a high level,
//!    its own paper's for a flat baseline, which also stacks the new scan) to
//!    its open decision; a decision closes after `hold` steps or at the episode's end and is
//!    stored as one transition (bootstrapping cut only when the episode terminated);
//! 5. the agent does its share of gradient updates (`updates_per_step / train_every` per
//!    environment step).
//!
//! With `high_level.hindsight_goals > 0`, a high level's closed decisions of each episode are
//! also kept, and when the episode ends they are stored again with goals the robot reached
//! later ([`crate::hindsight`]).
//!
//! A checkpoint holds the learner (networks, optimisers, temperature, RNG, optionally the
//! replay buffer) and the loop's counters, committed by one folder rename. A resumed run is
//! deterministic, but it is not the run that was never stopped: the worlds restart on fresh
//! seeds (their pedestrians, maps and episodes in flight are not saved), open decisions are
//! dropped, and their episodes are not relabelled.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nav_sim::config::RobotLimits;
use nav_sim::env::{EnvSource, Observation, Step};
use nav_sim::vec_env::{VecEnv, VecStep, episode_seed};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sac::{Mode, ReplayBuffer, Sac, UpdateStats};
use serde::{Deserialize, Serialize};

use crate::baseline::{BaselineEncoder, ScanHistory};
use crate::config::{ShieldAction, StageKind, TrainConfig};
use crate::controller::LowLevelController;
use crate::error::HrlError;
use crate::hindsight::{ClosedDecision, relabel_episode};
use crate::model::{ModelCard, Provenance};
use crate::observation::{Level, ObservationEncoder};
use crate::run::{LOOP_STATE, MetricsRow, RunDir, RunMeta};
use crate::weights::{SkillWeights, WEIGHT_COUNT};

/// Salt of the per-episode skill-weight streams, so they differ from the simulator's.
const WEIGHT_SALT: u64 = 0x005E_ED0F_5C11_u64;

/// Salt of the per-episode hindsight streams.
const HINDSIGHT_SALT: u64 = 0x0000_4E1D_5167_u64;

/// How a training call ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finish {
    /// The step budget was reached; the final policy is written.
    Completed,
    /// The stop flag was raised; a checkpoint is written and the run can be resumed.
    Interrupted,
}

/// What every command of the robot passes on its way to the worlds when the config names a
/// `shield`: the safety filter in the loop. Called once per step for all worlds, in step order.
pub trait CommandFilter {
    /// World `world` starts an episode: forget the one before.
    fn begin_episode(&mut self, world: usize);
    /// Replaces each world's command in `commands` (the trained level's, world `w` at index
    /// `w`) by the one it gets, on its observation in `observations`.
    fn filter(&mut self, observations: &[Observation], commands: &mut [[f32; 2]]);
}

/// What the caller learns after every log interval.
pub type ProgressFn<'a> = dyn FnMut(&MetricsRow, u64) + 'a;

/// How a policy did on the validation suite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationScore {
    /// Share of the runs that reached the goal.
    pub success: f64,
    /// Share of the runs with at least one crash.
    pub collision: f64,
}

impl ValidationScore {
    /// Whether `self` is better than `other`: more successes, or as many with fewer crashes.
    pub fn beats(&self, other: &ValidationScore) -> bool {
        self.success > other.success
            || (self.success == other.success && self.collision < other.collision)
    }
}

/// Evaluates the policy file given (its model card beside it) on the validation suite of
/// `config.validation`; the caller provides it (the evaluation lives above this crate).
pub type ValidateFn<'a> = dyn FnMut(&std::path::Path) -> Result<ValidationScore, String> + 'a;

/// The best validation so far.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BestValidation {
    env_steps: u64,
    score: ValidationScore,
}

/// The loop's own state, saved inside the learner's checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LoopState {
    env_steps: u64,
    episodes: u64,
    /// Times the run was resumed (each resume restarts the worlds on fresh seeds).
    resumes: u64,
    wall_seconds: f64,
    commits: Vec<String>,
    /// Episodes started per world (for the skill-weight streams).
    world_episodes: Vec<u64>,
    updates_due: f64,
    /// The last `metrics_window` finished episodes, oldest first.
    recent: VecDeque<EpisodeSummary>,
    /// The best validation so far, when validation is on.
    #[serde(default)]
    best: Option<BestValidation>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct EpisodeSummary {
    success: bool,
    collided: bool,
    ret: f32,
    length: u32,
}

/// The part of the loop that differs between the levels.
enum TrainedLevel {
    Low {
        encoder: ObservationEncoder,
        weights: Vec<SkillWeights>,
    },
    High {
        encoder: ObservationEncoder,
        low: Box<LowLevelController>,
        weights: Vec<SkillWeights>,
        scratch: Vec<f32>,
        /// Closed decisions of each world's open episode, kept for hindsight relabelling
        /// (empty and unused when `hindsight_goals` is 0).
        episodes: Vec<Vec<ClosedDecision>>,
        /// Reward off a step with a crash (`high_level.crash_cost`).
        crash_cost: f32,
        /// The weights its actions move (`high_level.prior_weights`).
        prior: Option<SkillWeights>,
    },
    /// A flat baseline: commands straight from its policy, its own reward, and a scan
    /// history per world.
    Baseline {
        encoder: BaselineEncoder,
        histories: Vec<Option<ScanHistory>>,
        reward_scale: f32,
    },
}

impl TrainedLevel {
    /// The trained agent for `config`'s stage over `n` worlds.
    fn new(config: &TrainConfig, n: usize, device: &sac::Device) -> Result<Self, HrlError> {
        let limits = config.env.robot;
        let beams = config.env.lidar.beams;
        let level = match config.stage.kind() {
            StageKind::Baseline(baseline) => {
                return Ok(Self::Baseline {
                    encoder: BaselineEncoder::new(
                        baseline,
                        limits,
                        beams,
                        config.observation.goal_distance_clip,
                    )?,
                    histories: vec![None; n],
                    reward_scale: config.env.reward.scale,
                });
            }
            StageKind::Level(level) => level,
        };
        let encoder = ObservationEncoder::new(&config.observation, level, limits, beams)?;
        Ok(match level {
            Level::Low => Self::Low {
                encoder,
                weights: vec![SkillWeights([0.0; WEIGHT_COUNT]); n],
            },
            Level::HighEc | Level::HighPlain => Self::High {
                encoder,
                low: Box::new(LowLevelController::load(
                    &config.high_level.low_level_policy,
                    device,
                )?),
                weights: vec![SkillWeights([0.0; WEIGHT_COUNT]); n],
                scratch: Vec::new(),
                episodes: vec![Vec::new(); n],
                crash_cost: config.high_level.crash_cost,
                prior: config.high_level.prior_weights.map(SkillWeights),
            },
        })
    }

    /// The observation layout of the trained agent.
    fn layout(&self) -> sac::ObsLayout {
        match self {
            Self::Low { encoder, .. } | Self::High { encoder, .. } => encoder.layout(),
            Self::Baseline { encoder, .. } => encoder.layout(),
        }
    }

    /// The bounds of the trained agent's actions: robot commands, or skill weights.
    fn action_bounds(&self, limits: &RobotLimits) -> (Vec<f32>, Vec<f32>) {
        match self {
            Self::Low { .. } | Self::Baseline { .. } => crate::model::command_bounds(limits),
            Self::High { .. } => crate::model::weight_bounds(),
        }
    }

    /// `obs` is world `world`'s newest observation: its first of an episode when `first`.
    fn observe(&mut self, world: usize, obs: &Observation, first: bool) -> Result<(), HrlError> {
        if let Self::Baseline {
            encoder, histories, ..
        } = self
        {
            match (&mut histories[world], first) {
                (Some(history), false) => encoder.observe(history, obs)?,
                (slot, _) => *slot = Some(encoder.start(obs)?),
            }
        }
        Ok(())
    }

    /// A new episode in `world`: the low level draws its skill weights.
    fn begin_episode(&mut self, world: usize, seed: u64, episode: u64) {
        if let Self::Low { weights, .. } = self {
            let mut rng =
                ChaCha8Rng::seed_from_u64(episode_seed(seed ^ WEIGHT_SALT, world, episode));
            weights[world] = SkillWeights::sample(&mut rng);
        }
    }

    fn encode(&self, world: usize, obs: &Observation, out: &mut Vec<f32>) -> Result<(), HrlError> {
        match self {
            Self::Low { encoder, weights } => encoder.encode_into(obs, Some(&weights[world]), out),
            Self::High { encoder, .. } => encoder.encode_into(obs, None, out),
            Self::Baseline {
                encoder, histories, ..
            } => {
                let history = histories[world].as_ref().ok_or_else(|| {
                    HrlError::Input("a baseline world was encoded before its first scan".into())
                })?;
                encoder.encode_into(history, obs, out)
            }
        }
    }

    /// Robot commands for all worlds from each world's open decision (every world has one).
    fn commands(
        &mut self,
        observations: &[Observation],
        decisions: &[Option<Decision>],
    ) -> Result<Vec<[f32; 2]>, HrlError> {
        let actions = decisions
            .iter()
            .map(|d| {
                d.as_ref().map(|d| d.action.as_slice()).ok_or_else(|| {
                    HrlError::Input("a world was stepped without an open decision".into())
                })
            })
            .collect::<Result<Vec<&[f32]>, _>>()?;
        match self {
            Self::Low { .. } | Self::Baseline { .. } => {
                Ok(actions.iter().map(|a| [a[0], a[1]]).collect())
            }
            Self::High {
                low,
                weights,
                scratch,
                prior,
                ..
            } => {
                for (w, a) in weights.iter_mut().zip(&actions) {
                    let mut raw = [0.0; WEIGHT_COUNT];
                    raw.copy_from_slice(a);
                    *w = SkillWeights::decided(raw, prior.as_ref());
                }
                let obs: Vec<&Observation> = observations.iter().collect();
                low.act_batch(&obs, weights, scratch)
            }
        }
    }

    /// The trained level's reward for one step.
    fn reward(&self, world: usize, step: &Step) -> f32 {
        match self {
            Self::Low { weights, .. } => step.reward.weighted(weights[world].0),
            Self::Baseline {
                encoder,
                reward_scale,
                ..
            } => encoder.baseline().reward(step, *reward_scale),
            // Eq. 5: 0 on reaching the goal, -1 otherwise; less the crash cost on a crash.
            Self::High { crash_cost, .. } => {
                let eq5 = if step.info.reached_goal { 0.0 } else { -1.0 };
                if step.info.crashed {
                    eq5 - crash_cost
                } else {
                    eq5
                }
            }
        }
    }
}

/// A decision of the trained level that is still collecting reward.
#[derive(Debug, Clone)]
struct Decision {
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: f32,
    steps_left: usize,
    /// Low-level steps taken so far.
    steps: u32,
    /// Steps with a crash so far.
    crashes: u32,
    /// Robot pose when the decision was made.
    pose: [f32; 3],
    /// With `shield_action = "both"`: the filter's command where it replaced the action, and
    /// what that cost (`shield_cost`), for a second transition without the cost.
    filtered: Option<(Vec<f32>, f32)>,
}

/// Per-world episode bookkeeping.
#[derive(Debug, Clone, Copy, Default)]
struct EpisodeTally {
    ret: f32,
    length: u32,
    collided: bool,
}

/// A run folder claimed for one training process: locked until the claim is dropped (or
/// the process ends), what a killed run left behind repaired, and checked to hold a run to
/// resume or none to overwrite.
#[derive(Debug)]
pub struct RunClaim<'a> {
    run: &'a RunDir,
    resume: bool,
    /// The folder did not exist before the claim.
    created: bool,
    _lock: fileio::FolderLock,
}

impl<'a> RunClaim<'a> {
    /// Claims `run` for a fresh run, or, with `resume`, for continuing its last checkpoint;
    /// refused while another process holds it (named by its process id).
    pub fn new(run: &'a RunDir, resume: bool) -> Result<Self, HrlError> {
        let created = !resume && !run.root().exists();
        // One process at a time on a run folder, until this one ends in any way.
        let lock = fileio::FolderLock::acquire(run.root(), &run.root().join(RUN_LOCK_FILE))
            .map_err(|e| match e {
                fileio::LockError::File(e) => HrlError::from(e),
                held => HrlError::Run {
                    path: run.root().to_path_buf(),
                    problem: format!("cannot be trained into: {held}"),
                },
            })?;
        let claim = Self {
            run,
            resume,
            created,
            _lock: lock,
        };
        // A run killed at any moment leaves its last committed checkpoint and perhaps some
        // temporary files: put the one back in place and remove the others.
        fileio::recover_dir(&run.checkpoint_path())?;
        fileio::remove_temporaries(run.root())?;
        if !resume && run.checkpoint_path().exists() {
            return Err(HrlError::Run {
                path: run.root().to_path_buf(),
                problem: "already holds a run: resume it, or train into another folder".into(),
            });
        }
        Ok(claim)
    }
}

/// Trains `config.stage` into `run`: [`RunClaim::new`], then [`train_claimed`].
pub fn train(
    config: &TrainConfig,
    run: &RunDir,
    resume: bool,
    commit: &str,
    stop: &AtomicBool,
    progress: &mut ProgressFn<'_>,
    validate: Option<&mut ValidateFn<'_>>,
) -> Result<Finish, HrlError> {
    config.validate()?;
    let claim = RunClaim::new(run, resume)?;
    train_claimed(config, claim, commit, stop, progress, validate, None)
}

/// Trains `config.stage` into the claimed run folder. With a resume claim, continues the
/// run's last checkpoint (its config is the run's, not `config`, except for `steps`).
/// `commit` is recorded in the run's metadata; `stop` is polled every loop step; `progress`
/// hears every log row and the step budget; `validate` scores a policy on the validation
/// suite (needed when `config.validation.every` is above 0); `filter` is the config's
/// `shield` (needed when it names one). A fresh run that fails before its first checkpoint
/// removes the folder it created.
pub fn train_claimed(
    config: &TrainConfig,
    claim: RunClaim<'_>,
    commit: &str,
    stop: &AtomicBool,
    progress: &mut ProgressFn<'_>,
    mut validate: Option<&mut ValidateFn<'_>>,
    filter: Option<&mut dyn CommandFilter>,
) -> Result<Finish, HrlError> {
    let (run, resume, created) = (claim.run, claim.resume, claim.created);
    let result = (|| {
        config.validate()?;
        if config.validation.every > 0 && validate.is_none() {
            return Err(HrlError::Config {
                field: "validation.every".into(),
                problem: "validation needs an evaluator of the suite (nav-train has one)".into(),
            });
        }
        if config.shield.is_some() != filter.is_some() {
            return Err(HrlError::Config {
                field: "shield".into(),
                problem: "the safety filter in the loop needs the filter the config names, and \
                          only that (nav-train builds it)"
                    .into(),
            });
        }
        let mut training = TrainingLoop::start(config, run, resume, commit, filter)?;
        if let Some(validate) = validate.as_deref_mut() {
            // Due here only for a fresh run with `validation.at_start`.
            training.validate_if_due(validate, false)?;
        }
        while !training.budget_reached() {
            if stop.load(Ordering::Relaxed) {
                training.save_checkpoint(false)?;
                return Ok(Finish::Interrupted);
            }
            training.decide()?;
            let results = training.step_worlds()?;
            training.record(results)?;
            training.update()?;
            training.log(progress)?;
            if let Some(validate) = validate.as_deref_mut() {
                training.validate_if_due(validate, false)?;
            }
            training.checkpoint_if_due()?;
        }
        if let Some(validate) = validate {
            training.validate_if_due(validate, true)?;
        }
        training.finish()?;
        Ok(Finish::Completed)
    })();
    if result.is_err() && created && !run.checkpoint_path().exists() {
        let _ = std::fs::remove_dir_all(run.root());
    }
    result
}

/// The lock file inside a run folder: a second process that trains into the folder while a
/// first one holds it is refused.
pub const RUN_LOCK_FILE: &str = ".lock";

/// Everything one training run holds between loop steps.
struct TrainingLoop<'a, 'f> {
    config: &'a TrainConfig,
    run: &'a RunDir,
    level: TrainedLevel,
    agent: Sac,
    buffer: ReplayBuffer,
    state: LoopState,
    envs: VecEnv,
    /// Each world's newest observation.
    observations: Vec<Observation>,
    /// Each world's open decision (`None` between a close and the next decision).
    decisions: Vec<Option<Decision>>,
    tallies: Vec<EpisodeTally>,
    /// Steps a decision is held for.
    hold: usize,
    /// Sizes of the trained level's encoded observations and of its actions.
    obs_dim: usize,
    act_dim: usize,
    last_stats: Option<UpdateStats>,
    /// The filter every command passes (the config's `shield`).
    filter: Option<&'f mut dyn CommandFilter>,
    /// Whether the filter replaced each world's command of the step being taken.
    replaced: Vec<bool>,
    /// Scratch buffers for encoded observations.
    encoded: Vec<f32>,
    next_obs: Vec<f32>,
    /// When this invocation started, and the wall time of the earlier ones.
    started: Instant,
    wall_before: f64,
    /// Start of the current log interval (time, steps).
    interval: (Instant, u64),
    next_log: u64,
    next_checkpoint: u64,
    next_validation: u64,
}

impl<'a, 'f> TrainingLoop<'a, 'f> {
    /// A fresh run, or the run's last checkpoint with `resume`; the worlds reset.
    fn start(
        config: &'a TrainConfig,
        run: &'a RunDir,
        resume: bool,
        commit: &str,
        filter: Option<&'f mut dyn CommandFilter>,
    ) -> Result<Self, HrlError> {
        let device = config.device.device()?;
        let n = config.envs;
        let level = TrainedLevel::new(config, n, &device)?;
        let (agent, buffer, mut state) = if resume {
            resume_learner(config, run, &level, commit, &device)?
        } else {
            fresh_learner(config, run, &level, commit, &device)?
        };
        let hold = match level {
            TrainedLevel::High { .. } => config.high_level.hold,
            TrainedLevel::Low { .. } | TrainedLevel::Baseline { .. } => 1,
        };
        // Each resume restarts the worlds on fresh seeds derived from the run seed.
        let env_seed = episode_seed(config.seed, usize::MAX, state.resumes);
        let envs = VecEnv::new(
            &config.env,
            &EnvSource::TrainingMaps,
            n,
            env_seed,
            config.threads,
        )?;
        while state.recent.len() > config.metrics_window {
            state.recent.pop_front();
        }
        let obs_dim = level.layout().raw_dim();
        let act_dim = level.action_bounds(&config.env.robot).0.len();
        let steps = state.env_steps;
        let mut training = Self {
            config,
            run,
            level,
            agent,
            buffer,
            wall_before: state.wall_seconds,
            state,
            envs,
            observations: Vec::new(),
            decisions: vec![None; n],
            tallies: vec![EpisodeTally::default(); n],
            hold,
            obs_dim,
            act_dim,
            last_stats: None,
            filter,
            replaced: vec![false; n],
            encoded: Vec::new(),
            next_obs: Vec::new(),
            started: Instant::now(),
            interval: (Instant::now(), steps),
            next_log: (steps / config.log_every + 1) * config.log_every,
            next_checkpoint: (steps / config.checkpoint_every + 1) * config.checkpoint_every,
            next_validation: match config.validation.every {
                0 => u64::MAX,
                _ if steps == 0 && config.validation.at_start => 0,
                every => (steps / every + 1) * every,
            },
        };
        training.observations = training.envs.reset()?;
        for w in 0..n {
            training.begin_episode(w)?;
        }
        Ok(training)
    }

    fn budget_reached(&self) -> bool {
        self.state.env_steps >= self.config.steps
    }

    /// World `w` starts an episode on its newest observation.
    fn begin_episode(&mut self, w: usize) -> Result<(), HrlError> {
        let episode = self.state.world_episodes[w];
        self.level.begin_episode(w, self.config.seed, episode);
        if let Some(filter) = self.filter.as_deref_mut() {
            filter.begin_episode(w);
        }
        self.level.observe(w, &self.observations[w], true)
    }

    /// 1. Every world without an open decision gets one, in one batch.
    fn decide(&mut self) -> Result<(), HrlError> {
        let deciding: Vec<usize> = (0..self.decisions.len())
            .filter(|&w| self.decisions[w].is_none())
            .collect();
        if deciding.is_empty() {
            return Ok(());
        }
        self.encoded.clear();
        for &w in &deciding {
            self.level
                .encode(w, &self.observations[w], &mut self.encoded)?;
        }
        let actions = if (self.state.env_steps as usize) < self.config.sac.learning_starts {
            self.agent.random_actions(deciding.len())
        } else {
            self.agent
                .act_batch(&self.encoded, deciding.len(), Mode::Stochastic)?
        };
        let (obs_dim, a) = (self.obs_dim, self.act_dim);
        for (k, &w) in deciding.iter().enumerate() {
            self.decisions[w] = Some(Decision {
                obs: self.encoded[k * obs_dim..(k + 1) * obs_dim].to_vec(),
                action: actions[k * a..(k + 1) * a].to_vec(),
                reward: 0.0,
                steps_left: self.hold,
                steps: 0,
                crashes: 0,
                pose: self.envs.robot_pose(w).unwrap_or_default(),
                filtered: None,
            });
        }
        Ok(())
    }

    /// 2. The open decisions become robot commands (through the filter, if any); 3. every
    ///    world takes one step.
    fn step_worlds(&mut self) -> Result<Vec<VecStep>, HrlError> {
        let mut commands = self.level.commands(&self.observations, &self.decisions)?;
        if let Some(filter) = self.filter.as_deref_mut() {
            let proposed = commands.clone();
            filter.filter(&self.observations, &mut commands);
            self.note_filtered(&proposed, &commands);
        }
        Ok(self.envs.step(&commands)?)
    }

    /// Which commands the filter replaced, and, as `shield_action` says, the filter's
    /// commands in the low level's decisions.
    fn note_filtered(&mut self, proposed: &[[f32; 2]], sent: &[[f32; 2]]) {
        for (replaced, (p, c)) in self.replaced.iter_mut().zip(proposed.iter().zip(sent)) {
            *replaced = p != c;
        }
        if !matches!(self.level, TrainedLevel::Low { .. }) {
            return;
        }
        let replaced = self.replaced.iter().zip(sent);
        for (decision, (&replaced, command)) in self.decisions.iter_mut().zip(replaced) {
            match (decision, self.config.shield_action) {
                (Some(d), ShieldAction::Filter) => d.action.copy_from_slice(command),
                (Some(d), ShieldAction::Both) if replaced => {
                    d.filtered = Some((command.to_vec(), 0.0));
                }
                _ => {}
            }
        }
    }

    /// 4. Rewards, closed decisions into the buffer, finished episodes.
    fn record(&mut self, results: Vec<VecStep>) -> Result<(), HrlError> {
        for (w, result) in results.into_iter().enumerate() {
            self.record_world(w, result)?;
        }
        self.state.env_steps += self.decisions.len() as u64;
        let counters = self.agent.counters_mut();
        counters.env_steps = self.state.env_steps;
        counters.episodes = self.state.episodes;
        Ok(())
    }

    fn record_world(&mut self, w: usize, result: VecStep) -> Result<(), HrlError> {
        let step = &result.step;
        self.level.observe(w, &step.observation, false)?;
        let cost = self.shield_cost(w);
        let r = self.level.reward(w, step) - cost;
        let tally = &mut self.tallies[w];
        tally.ret += r;
        tally.length += 1;
        tally.collided |= step.info.crashed;
        let done = step.terminated || step.truncated;
        let decision = self.decisions[w]
            .as_mut()
            .ok_or_else(|| HrlError::Input("a world stepped without an open decision".into()))?;
        decision.reward += r;
        if let Some((_, filtered_cost)) = &mut decision.filtered {
            *filtered_cost += cost;
        }
        decision.steps_left -= 1;
        decision.steps += 1;
        decision.crashes += u32::from(step.info.crashed);
        if decision.steps_left == 0 || done {
            self.close_decision(w, &result)?;
        }
        if done {
            self.end_episode(w, result)?;
        } else {
            self.observations[w] = result.step.observation;
        }
        Ok(())
    }

    /// What the filter's replacing world `w`'s command cost the low level this step
    /// (`shield_cost` times its crash penalty `w_c * scale`).
    fn shield_cost(&self, w: usize) -> f32 {
        match &self.level {
            TrainedLevel::Low { weights, .. } if self.replaced[w] => {
                self.config.shield_cost * weights[w].0[0] * self.config.env.reward.scale
            }
            _ => 0.0,
        }
    }

    /// World `w`'s decision closed on `result`: one transition, kept for hindsight too.
    fn close_decision(&mut self, w: usize, result: &VecStep) -> Result<(), HrlError> {
        let step = &result.step;
        self.next_obs.clear();
        self.level
            .encode(w, &step.observation, &mut self.next_obs)?;
        let Some(d) = self.decisions[w].take() else {
            return Ok(());
        };
        self.buffer
            .push(&d.obs, &d.action, d.reward, &self.next_obs, step.terminated)?;
        if let Some((command, cost)) = &d.filtered {
            self.buffer.push(
                &d.obs,
                command,
                d.reward + cost,
                &self.next_obs,
                step.terminated,
            )?;
        }
        if let (TrainedLevel::High { episodes, .. }, true) =
            (&mut self.level, self.config.high_level.hindsight_goals > 0)
        {
            episodes[w].push(ClosedDecision {
                obs: d.obs,
                action: d.action,
                next_obs: self.next_obs.clone(),
                steps: d.steps,
                crashes: d.crashes,
                before: d.pose,
                after: result.pose,
            });
        }
        Ok(())
    }

    /// World `w`'s episode ended with `result`: hindsight copies, statistics, the next one.
    fn end_episode(&mut self, w: usize, result: VecStep) -> Result<(), HrlError> {
        let config = self.config;
        if let TrainedLevel::High {
            encoder,
            episodes,
            crash_cost,
            ..
        } = &mut self.level
        {
            let episode = std::mem::take(&mut episodes[w]);
            let mut rng = ChaCha8Rng::seed_from_u64(episode_seed(
                config.seed ^ HINDSIGHT_SALT,
                w,
                self.state.world_episodes[w],
            ));
            let relabelled = relabel_episode(
                &episode,
                config.high_level.hindsight_goals,
                config.env.goal_radius,
                *crash_cost,
                encoder,
                &mut rng,
            )?;
            for t in relabelled {
                self.buffer
                    .push(&t.obs, &t.action, t.reward, &t.next_obs, t.terminated)?;
            }
        }
        let tally = std::mem::take(&mut self.tallies[w]);
        self.state.recent.push_back(EpisodeSummary {
            success: result.step.info.reached_goal,
            collided: tally.collided,
            ret: tally.ret,
            length: tally.length,
        });
        while self.state.recent.len() > config.metrics_window {
            self.state.recent.pop_front();
        }
        self.state.episodes += 1;
        self.state.world_episodes[w] += 1;
        self.observations[w] = result.reset_observation.unwrap_or(result.step.observation);
        self.begin_episode(w)
    }

    /// 5. The learner's share of gradient updates for this step.
    fn update(&mut self) -> Result<(), HrlError> {
        let sac = &self.config.sac;
        if (self.state.env_steps as usize) < sac.learning_starts
            || self.buffer.len() < sac.batch_size
        {
            return Ok(());
        }
        self.state.updates_due +=
            self.decisions.len() as f64 * sac.updates_per_step as f64 / sac.train_every as f64;
        while self.state.updates_due >= 1.0 {
            self.last_stats = Some(self.agent.update(&self.buffer)?);
            self.state.updates_due -= 1.0;
        }
        Ok(())
    }

    /// A metrics row every `log_every` steps and at the end.
    fn log(&mut self, progress: &mut ProgressFn<'_>) -> Result<(), HrlError> {
        let steps = self.state.env_steps;
        if steps < self.next_log && !self.budget_reached() {
            return Ok(());
        }
        self.next_log += self.config.log_every;
        let now = Instant::now();
        let dt = now.duration_since(self.interval.0).as_secs_f64().max(1e-9);
        let rate = (steps - self.interval.1) as f64 / dt;
        self.interval = (now, steps);
        self.state.wall_seconds = self.wall_seconds();
        let row = self.metrics_row(rate);
        self.run.append_metrics(&row)?;
        progress(&row, self.config.steps);
        Ok(())
    }

    /// Every `validation.every` steps: the current policy is scored on the validation suite,
    /// logged to `validation.csv`, and kept as `STAGE.best.policy` when it beats the best;
    /// with `last`, the policy at the end of the run (unless it was just scored).
    fn validate_if_due(
        &mut self,
        validate: &mut ValidateFn<'_>,
        last: bool,
    ) -> Result<(), HrlError> {
        let every = self.config.validation.every;
        let just_scored = self.next_validation.saturating_sub(every) == self.state.env_steps;
        if every == 0
            || (last && just_scored)
            || (!last && self.state.env_steps < self.next_validation)
        {
            return Ok(());
        }
        self.next_validation = (self.state.env_steps / every + 1) * every;
        let stage = self.config.stage.name();
        let latest = self.run.root().join(format!("{stage}.latest.policy"));
        self.save_policy(&latest)?;
        let score = validate(&latest).map_err(|problem| HrlError::Run {
            path: self.config.validation.suite.clone(),
            problem: format!("validation at step {}: {problem}", self.state.env_steps),
        })?;
        self.run
            .append_validation(self.state.env_steps, score.success, score.collision)?;
        if self.state.best.is_none_or(|best| score.beats(&best.score)) {
            let best = self.run.root().join(format!("{stage}.best.policy"));
            for (from, to) in [
                (latest.clone(), best.clone()),
                (
                    ModelCard::path_beside(&latest),
                    ModelCard::path_beside(&best),
                ),
            ] {
                fileio::write_atomic(&to, &fileio::read(&from)?)?;
            }
            self.state.best = Some(BestValidation {
                env_steps: self.state.env_steps,
                score,
            });
        }
        Ok(())
    }

    fn checkpoint_if_due(&mut self) -> Result<(), HrlError> {
        if self.state.env_steps >= self.next_checkpoint && !self.budget_reached() {
            self.next_checkpoint += self.config.checkpoint_every;
            self.save_checkpoint(false)?;
        }
        Ok(())
    }

    fn wall_seconds(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Learner and loop state in one atomic commit, then the metadata.
    fn save_checkpoint(&mut self, finished: bool) -> Result<(), HrlError> {
        self.state.wall_seconds = self.wall_seconds();
        let path = self.run.checkpoint_path();
        let state = fileio::to_json(&path.join(LOOP_STATE), &self.state)?;
        let buffer = self.config.checkpoint_buffer.then_some(&self.buffer);
        self.agent
            .save_checkpoint(&path, buffer, &[(LOOP_STATE, state.as_slice())])?;
        self.run.save_meta(&RunMeta {
            stage: self.config.stage.name().into(),
            seed: self.config.seed,
            commits: self.state.commits.clone(),
            wall_seconds: self.state.wall_seconds,
            env_steps: self.state.env_steps,
            updates: self.agent.counters().updates,
            finished,
            last_metrics: self.metrics_row(0.0),
        })
    }

    /// The last checkpoint, the policy file and its model card.
    fn finish(mut self) -> Result<(), HrlError> {
        self.save_checkpoint(true)?;
        self.save_policy(&self.run.policy_path(self.config.stage.name()))
    }

    /// The current actor as a policy file at `policy_path`, with its model card.
    fn save_policy(&self, policy_path: &std::path::Path) -> Result<(), HrlError> {
        let config = self.config;
        self.agent.save_actor(policy_path)?;
        ModelCard {
            stage: config.stage,
            observation: config.observation.clone(),
            robot: config.env.robot,
            beams: config.env.lidar.beams,
            hold: self.hold,
            prior_weights: config.high_level.prior_weights,
            provenance: Provenance {
                config: config.to_toml(),
                seed: config.seed,
                commit: self.state.commits.join(" "),
                wall_seconds: self.state.wall_seconds,
                env_steps: self.state.env_steps,
                updates: self.agent.counters().updates,
            },
        }
        .save_beside(policy_path)
    }

    fn metrics_row(&self, steps_per_s: f64) -> MetricsRow {
        let recent = &self.state.recent;
        let k = recent.len().max(1) as f64;
        let share =
            |f: fn(&EpisodeSummary) -> bool| recent.iter().filter(|e| f(e)).count() as f64 / k;
        let stats = self.last_stats.unwrap_or(UpdateStats {
            critic_loss: 0.0,
            actor_loss: 0.0,
            alpha: self.agent.alpha() as f32,
            alpha_loss: 0.0,
            q_mean: 0.0,
            entropy: 0.0,
        });
        MetricsRow {
            env_steps: self.state.env_steps,
            episodes: self.state.episodes,
            updates: self.agent.counters().updates,
            wall_seconds: self.state.wall_seconds,
            steps_per_s,
            success_rate: share(|e| e.success),
            collision_rate: share(|e| e.collided),
            mean_return: recent.iter().map(|e| e.ret as f64).sum::<f64>() / k,
            mean_length: recent.iter().map(|e| e.length as f64).sum::<f64>() / k,
            alpha: self.agent.alpha(),
            critic_loss: stats.critic_loss as f64,
            actor_loss: stats.actor_loss as f64,
            entropy: stats.entropy as f64,
        }
    }
}

/// The learner, buffer and loop state of a new run; writes the resolved config.
fn fresh_learner(
    config: &TrainConfig,
    run: &RunDir,
    level: &TrainedLevel,
    commit: &str,
    device: &sac::Device,
) -> Result<(Sac, ReplayBuffer, LoopState), HrlError> {
    let layout = level.layout();
    let (low, high) = level.action_bounds(&config.env.robot);
    fileio::write_atomic(&run.config_path(), config.to_toml().as_bytes())?;
    // A folder without a checkpoint holds no run: a log left by a run killed before its
    // first checkpoint starts over.
    run.truncate_metrics(0)?;
    let agent = Sac::new(&config.sac, &layout, &low, &high, device, config.seed)?;
    // Every environment step stores at most one decision, plus its hindsight copies.
    let stored = (config.steps as usize + 1).saturating_mul(1 + config.high_level.hindsight_goals);
    let capacity = config
        .sac
        .buffer_size
        .min(stored)
        .max(config.sac.batch_size);
    let buffer = ReplayBuffer::new(capacity, &layout, low.len(), config.storage.into())?;
    let state = LoopState {
        env_steps: 0,
        episodes: 0,
        resumes: 0,
        wall_seconds: 0.0,
        commits: vec![commit.to_string()],
        world_episodes: vec![0; config.envs],
        updates_due: 0.0,
        recent: VecDeque::new(),
        best: None,
    };
    Ok((agent, buffer, state))
}

/// The learner, buffer and loop state of the run's last checkpoint, checked against
/// `config`.
fn resume_learner(
    config: &TrainConfig,
    run: &RunDir,
    level: &TrainedLevel,
    commit: &str,
    device: &sac::Device,
) -> Result<(Sac, ReplayBuffer, LoopState), HrlError> {
    let layout = level.layout();
    let (low, high) = level.action_bounds(&config.env.robot);
    let dir = run.checkpoint_path();
    if !dir.join("manifest.json").is_file() {
        return Err(HrlError::Run {
            path: run.root().to_path_buf(),
            problem: "holds no checkpoint to resume (start the run with --config instead)".into(),
        });
    }
    let (agent, buffer) = Sac::load_checkpoint(&dir, device)?;
    agent.ensure_compatible(&layout, &sac::ActionBounds::new(&low, &high)?)?;
    let path = run.loop_state_path();
    let mut state: LoopState =
        serde_json::from_slice(&sac::read_checkpoint_file(&dir, LOOP_STATE)?).map_err(|e| {
            HrlError::Run {
                path: path.clone(),
                problem: format!("not a valid loop state: {e}"),
            }
        })?;
    if state.env_steps != agent.counters().env_steps || state.world_episodes.len() != config.envs {
        return Err(HrlError::Run {
            path,
            problem: "does not match the learner checkpoint beside it (different step count \
                      or number of worlds)"
                .into(),
        });
    }
    // A run killed after its last checkpoint but before its policy was written has its
    // budget done and is resumed only to finish.
    let finished = run.load_meta().is_ok_and(|m| m.finished);
    if config.steps < state.env_steps || (config.steps == state.env_steps && finished) {
        return Err(HrlError::Config {
            field: "steps".into(),
            problem: format!(
                "the run has done {} steps already; give a larger step budget (--steps) to \
                 extend it",
                state.env_steps
            ),
        });
    }
    let buffer = match buffer {
        Some(b) => b,
        None => ReplayBuffer::new(
            config.sac.buffer_size,
            &layout,
            low.len(),
            config.storage.into(),
        )?,
    };
    run.truncate_metrics(state.env_steps)?;
    state.resumes += 1;
    state.commits.push(commit.to_string());
    Ok((agent, buffer, state))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::config::Stage;

    fn smoke_config() -> TrainConfig {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smoke.toml");
        TrainConfig::from_file(&path).expect("configs/smoke.toml is valid")
    }

    /// Every transition in the loop's replay buffer (sampled with replacement, many times
    /// over, by a fixed seed).
    fn stored_transitions(training: &TrainingLoop<'_, '_>) -> sac::Batch {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut batch = sac::Batch::default();
        let draws = training.buffer.len() * 20;
        training
            .buffer
            .sample_into(&mut rng, draws, &mut batch)
            .unwrap();
        batch
    }

    /// `steps` steps of the loop, as `run` takes them.
    fn take_steps(training: &mut TrainingLoop<'_, '_>, steps: usize) {
        for _ in 0..steps {
            training.decide().unwrap();
            let results = training.step_worlds().unwrap();
            training.record(results).unwrap();
        }
    }

    /// A high level over a smoke low level, stepped `steps` times with decisions held for
    /// `hold` steps.
    fn high_level_rewards(
        low_policy: &Path,
        hold: usize,
        hindsight: usize,
        crash_cost: f32,
    ) -> Vec<f32> {
        let dir = std::env::temp_dir().join(format!(
            "hrl-hold-{hold}-{hindsight}-{crash_cost}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.stage = Stage::EcHrl;
        config.high_level.low_level_policy = low_policy.to_path_buf();
        config.high_level.hold = hold;
        config.high_level.hindsight_goals = hindsight;
        config.high_level.crash_cost = crash_cost;
        let run = RunDir::new(&dir);
        let mut training = TrainingLoop::start(&config, &run, false, "test", None).unwrap();
        // Long enough for a crash at every setting (the smoke low level barely drives).
        take_steps(&mut training, if crash_cost > 0.0 { 600 } else { 60 });
        let rewards = stored_transitions(&training).reward;
        std::fs::remove_dir_all(&dir).unwrap();
        rewards
    }

    /// A filter that stops every robot and counts what it is told.
    #[derive(Default)]
    struct Halt {
        begun: Vec<usize>,
        filtered: usize,
    }

    impl CommandFilter for Halt {
        fn begin_episode(&mut self, world: usize) {
            self.begun.push(world);
        }
        fn filter(&mut self, _seen: &[Observation], commands: &mut [[f32; 2]]) {
            self.filtered += commands.len();
            commands.fill([0.0, 0.0]);
        }
    }

    #[test]
    fn the_filter_in_the_loop_drives_every_command_and_must_be_the_configs() {
        let dir = std::env::temp_dir().join(format!("hrl-filter-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.shield = Some("filter.toml".into());
        let run = RunDir::new(&dir);
        let mut halt = Halt::default();
        let mut training =
            TrainingLoop::start(&config, &run, false, "test", Some(&mut halt)).unwrap();
        take_steps(&mut training, 10);
        for seen in &training.observations {
            assert_eq!(
                seen.velocity,
                [0.0, 0.0],
                "the robot drove the filter's stop"
            );
        }
        drop(training);
        assert_eq!(halt.filtered, 10 * config.envs);
        let worlds: Vec<usize> = (0..config.envs).collect();
        assert_eq!(halt.begun[..config.envs], worlds[..]);
        std::fs::remove_dir_all(&dir).unwrap();
        // A config that names a filter trains only with one, and one only with the config's.
        let stop = AtomicBool::new(false);
        let err = train(&config, &run, false, "test", &stop, &mut |_, _| {}, None).unwrap_err();
        assert!(err.to_string().contains("shield"), "{err}");
        config.shield = None;
        let claim = RunClaim::new(&run, false).unwrap();
        let mut halt = Halt::default();
        let err = train_claimed(
            &config,
            claim,
            "test",
            &stop,
            &mut |_, _| {},
            None,
            Some(&mut halt),
        )
        .unwrap_err();
        assert!(err.to_string().contains("shield"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Ten steps of the smoke low level behind [`Halt`] with `shield_cost` and
    /// `shield_action`: the stored transitions.
    fn halted_transitions(shield_cost: f32, shield_action: ShieldAction) -> sac::Batch {
        // Tests run at once: each call its own folder.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let call = CALLS.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("hrl-shield-{call}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.shield = Some("filter.toml".into());
        config.shield_cost = shield_cost;
        config.shield_action = shield_action;
        config.validate().unwrap();
        let run = RunDir::new(&dir);
        let mut halt = Halt::default();
        let mut training =
            TrainingLoop::start(&config, &run, false, "test", Some(&mut halt)).unwrap();
        take_steps(&mut training, 10);
        let batch = stored_transitions(&training);
        drop(training);
        std::fs::remove_dir_all(&dir).unwrap();
        batch
    }

    /// Whether `config` is refused with an error naming `field`.
    fn refuses(config: &TrainConfig, field: &str) -> bool {
        config
            .validate()
            .is_err_and(|e| e.to_string().contains(field))
    }

    #[test]
    fn a_replaced_command_costs_a_share_of_the_crash_penalty() {
        let free = halted_transitions(0.0, ShieldAction::Policy).reward;
        let costly = halted_transitions(1.0, ShieldAction::Policy).reward;
        assert_eq!(free.len(), costly.len());
        let scale = smoke_config().env.reward.scale;
        let cost: Vec<f32> = free.iter().zip(&costly).map(|(f, c)| f - c).collect();
        // Each replaced command costs w_c * scale, w_c in [0, WEIGHT_MAX]; the random first
        // actions are never exactly the filter's stop.
        let most = crate::weights::WEIGHT_MAX * scale + 1e-4;
        assert!(cost.iter().all(|&c| (0.0..=most).contains(&c)), "{cost:?}");
        assert!(
            cost.iter().any(|&c| c > 1e-3),
            "no replaced command cost anything"
        );
        // The cost needs a filter and a low level.
        let mut config = smoke_config();
        config.shield_cost = 0.5;
        assert!(refuses(&config, "shield_cost"));
        config.shield = Some("filter.toml".into());
        config.validate().unwrap();
        config.stage = Stage::EcHrl;
        assert!(refuses(&config, "shield_cost"));
        config.stage = Stage::LowLevel;
        config.shield_cost = f32::NAN;
        assert!(refuses(&config, "shield_cost"));
    }

    #[test]
    fn the_stored_action_is_the_policys_or_the_filters_as_the_config_says() {
        let own = halted_transitions(0.0, ShieldAction::Policy).act;
        let filtered = halted_transitions(0.0, ShieldAction::Filter).act;
        assert!(
            own.iter().any(|&a| a != 0.0),
            "the policy's random actions are stored"
        );
        assert!(
            filtered.iter().all(|&a| a == 0.0),
            "the filter's stops are stored"
        );
        // Both: each replaced step stores the policy's command with the cost and the filter's
        // stop without it.
        let free = halted_transitions(0.0, ShieldAction::Policy);
        let both = halted_transitions(1.0, ShieldAction::Both);
        assert_eq!(both.len, 2 * free.len, "every random action was replaced");
        let stops: Vec<f32> = (0..both.len)
            .filter(|&i| both.act[2 * i..2 * i + 2] == [0.0, 0.0])
            .map(|i| both.reward[i])
            .collect();
        assert!(!stops.is_empty() && stops.len() < both.len);
        for r in stops {
            assert!(
                free.reward.iter().any(|f| (f - r).abs() < 1e-5),
                "{r} paid the cost"
            );
        }
        let mut config = smoke_config();
        config.shield_action = ShieldAction::Filter;
        assert!(refuses(&config, "shield_action"));
        config.shield = Some("filter.toml".into());
        config.validate().unwrap();
        config.stage = Stage::EcHrl;
        assert!(refuses(&config, "shield_action"));
    }

    #[test]
    fn held_decisions_sum_the_steps_they_span() {
        let dir = std::env::temp_dir().join(format!("hrl-hold-low-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let run = RunDir::new(&dir);
        let stop = AtomicBool::new(false);
        train(
            &smoke_config(),
            &run,
            false,
            "test",
            &stop,
            &mut |_, _| {},
            None,
        )
        .unwrap();
        let low = run.policy_path("low_level");

        // Eq. 5 pays -1 per step (0 on reaching the goal): a decision held for 3 steps
        // collects -3, fewer only when its episode ends first.
        let held = high_level_rewards(&low, 3, 0, 0.0);
        assert!(held.iter().all(|&r| (-3.0..=0.0).contains(&r)), "{held:?}");
        assert!(held.contains(&-3.0), "no decision spanned three steps");
        let single = high_level_rewards(&low, 1, 0, 0.0);
        assert!(single.iter().all(|&r| (-1.0..=0.0).contains(&r)));
        // Hindsight copies of held decisions are judged on the same spans.
        let relabelled = high_level_rewards(&low, 3, 2, 0.0);
        assert!(relabelled.iter().all(|&r| (-3.0..=0.0).contains(&r)));
        assert!(relabelled.len() > held.len(), "hindsight stored no copies");
        // A crash cost of 5 takes 5 off every crashed step, in the hindsight copies too: an
        // undrivable smoke low level crashes often.
        let costly = high_level_rewards(&low, 1, 2, 5.0);
        let allowed = [0.0, -1.0, -5.0, -6.0];
        assert!(costly.iter().all(|r| allowed.contains(r)), "{costly:?}");
        assert!(costly.contains(&-6.0), "no crash was charged");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A smoke run validated every 80 steps (first at step 0 with `at_start`) by a scorer
    /// that hands out `scores` in turn: the steps it scored, the step of the policy kept as
    /// the best, and `validation.csv`.
    fn scripted_validation(name: &str, at_start: bool, scores: &[f64]) -> (Vec<u64>, u64, String) {
        let dir = std::env::temp_dir().join(format!("hrl-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.validation.every = 80;
        config.validation.suite = "suite.toml".into();
        config.validation.at_start = at_start;
        let run = RunDir::new(&dir);
        let stop = AtomicBool::new(false);
        let mut scores = scores.iter().copied();
        let mut seen = Vec::new();
        let mut validate = |policy: &std::path::Path| {
            let card = ModelCard::load_beside(policy).map_err(|e| e.to_string())?;
            seen.push(card.provenance.env_steps);
            Ok(ValidationScore {
                success: scores.next().ok_or("too many validations")?,
                collision: 0.1,
            })
        };
        let finish = train(
            &config,
            &run,
            false,
            "test",
            &stop,
            &mut |_, _| {},
            Some(&mut validate),
        )
        .unwrap();
        assert_eq!(finish, Finish::Completed);
        let log = std::fs::read_to_string(run.validation_path()).unwrap();
        let best = ModelCard::load_beside(&dir.join("low_level.best.policy")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        (seen, best.provenance.env_steps, log)
    }

    #[test]
    fn validation_keeps_the_best_policy_and_logs_every_score() {
        // Without an evaluator, validation is refused.
        let dir = std::env::temp_dir().join(format!("hrl-no-validator-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.validation.every = 80;
        config.validation.suite = "suite.toml".into();
        let stop = AtomicBool::new(false);
        let run = RunDir::new(&dir);
        let err = train(&config, &run, false, "test", &stop, &mut |_, _| {}, None).unwrap_err();
        assert!(err.to_string().contains("validation.every"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
        let (seen, best, log) = scripted_validation("validation", false, &[0.2, 0.5, 0.3]);
        assert_eq!(seen, vec![80, 160, 240]);
        assert_eq!(log.lines().count(), 4, "{log}");
        assert_eq!(best, 160);
    }

    #[test]
    fn validation_at_start_keeps_the_untrained_policy_until_training_beats_it() {
        // The start scores best, a later tie does not replace it.
        let (seen, best, log) = scripted_validation("at-start", true, &[0.4, 0.2, 0.4, 0.3]);
        assert_eq!(seen, vec![0, 80, 160, 240]);
        assert!(
            log.lines().nth(1).is_some_and(|row| row.starts_with("0,")),
            "{log}"
        );
        assert_eq!(best, 0);
    }

    #[test]
    fn the_papers_convolutional_scan_encoder_trains_and_its_policy_loads() {
        let dir = std::env::temp_dir().join(format!("hrl-conv-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = smoke_config();
        config.steps = 120;
        // The reference's two layers, narrower.
        config.observation.scan_conv = vec![
            sac::ConvLayer {
                channels: 4,
                kernel: 5,
                stride: 2,
            },
            sac::ConvLayer {
                channels: 4,
                kernel: 3,
                stride: 2,
            },
        ];
        config.observation.scan_hidden = vec![16];
        let run = RunDir::new(&dir);
        let stop = AtomicBool::new(false);
        train(&config, &run, false, "test", &stop, &mut |_, _| {}, None).unwrap();
        let device = sac::DeviceChoice::Flex.device().unwrap();
        let (card, policy) =
            ModelCard::load_policy(&run.policy_path("low_level"), &device).unwrap();
        assert_eq!(card.observation.scan_conv, config.observation.scan_conv);
        assert!(matches!(
            policy.layout().segments[0].encoder,
            sac::EncoderConfig::Conv1d { .. }
        ));
        // A kernel wider than the scan is refused with the field named.
        config.observation.scan_conv[0].kernel = 10_000;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("observation.scan_conv"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
