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
//! later ([`crate::hindsight`]). Decisions of episodes still open at a checkpoint are not
//! relabelled after a resume (the worlds restart).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nav_sim::config::RobotLimits;
use nav_sim::env::{EnvSource, Observation, Step};
use nav_sim::vec_env::{VecEnv, episode_seed};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sac::{Mode, ReplayBuffer, Sac, UpdateStats};
use serde::{Deserialize, Serialize};

use crate::baseline::{BaselineEncoder, ScanHistory};
use crate::config::TrainConfig;
use crate::controller::LowLevelController;
use crate::error::HrlError;
use crate::hindsight::{ClosedDecision, relabel_episode};
use crate::model::{ModelCard, Provenance};
use crate::observation::{Level, ObservationEncoder};
use crate::run::{MetricsRow, RunDir, RunMeta};
use crate::weights::{SkillWeights, WEIGHT_COUNT, WEIGHT_MAX};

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

/// What the caller learns after every log interval.
pub type ProgressFn<'a> = dyn FnMut(&MetricsRow, u64) + 'a;

/// The loop's own state, saved beside the learner's checkpoint.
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
    recent: Vec<EpisodeSummary>,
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
        low: LowLevelController,
        weights: Vec<SkillWeights>,
        scratch: Vec<f32>,
        /// Closed decisions of each world's open episode, kept for hindsight relabelling
        /// (empty and unused when `hindsight_goals` is 0).
        episodes: Vec<Vec<ClosedDecision>>,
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
        if let Some(baseline) = config.stage.baseline() {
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
        let level = config
            .stage
            .level()
            .expect("a stage is a level or a baseline");
        let encoder = ObservationEncoder::new(&config.observation, level, limits, beams)?;
        Ok(match level {
            Level::Low => Self::Low {
                encoder,
                weights: vec![SkillWeights([0.0; WEIGHT_COUNT]); n],
            },
            Level::HighEc | Level::HighPlain => Self::High {
                encoder,
                low: LowLevelController::load(&config.high_level.low_level_policy, device)?,
                weights: vec![SkillWeights([0.0; WEIGHT_COUNT]); n],
                scratch: Vec::new(),
                episodes: vec![Vec::new(); n],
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
            Self::Low { .. } | Self::Baseline { .. } => {
                (vec![0.0, -limits.w_max], vec![limits.v_max, limits.w_max])
            }
            Self::High { .. } => (vec![0.0; WEIGHT_COUNT], vec![WEIGHT_MAX; WEIGHT_COUNT]),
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

    /// Robot commands for all worlds from each world's open decision.
    fn commands(
        &mut self,
        observations: &[Observation],
        decisions: &[Decision],
    ) -> Result<Vec<[f32; 2]>, HrlError> {
        match self {
            Self::Low { .. } | Self::Baseline { .. } => Ok(decisions
                .iter()
                .map(|d| [d.action[0], d.action[1]])
                .collect()),
            Self::High {
                low,
                weights,
                scratch,
                ..
            } => {
                for (w, d) in weights.iter_mut().zip(decisions) {
                    let mut raw = [0.0; WEIGHT_COUNT];
                    raw.copy_from_slice(&d.action);
                    *w = SkillWeights::clamped(raw);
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
            // Eq. 5: 0 on reaching the goal, -1 otherwise.
            Self::High { .. } => {
                if step.info.reached_goal {
                    0.0
                } else {
                    -1.0
                }
            }
        }
    }
}

/// A decision of the trained level that is still collecting reward.
#[derive(Debug, Clone, Default)]
struct Decision {
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: f32,
    steps_left: usize,
    /// Low-level steps taken so far.
    steps: u32,
    /// Robot pose when the decision was made.
    pose: [f32; 3],
}

/// Per-world episode bookkeeping.
#[derive(Debug, Clone, Copy, Default)]
struct EpisodeTally {
    ret: f32,
    length: u32,
    collided: bool,
}

/// Trains `config.stage` into `run`. With `resume`, continues the run's last checkpoint
/// (its config is the run's, not `config`, except for `steps`). `commit` is recorded in the
/// run's metadata; `stop` is polled every loop step; `progress` hears every log row and the
/// step budget.
pub fn train(
    config: &TrainConfig,
    run: &RunDir,
    resume: bool,
    commit: &str,
    stop: &AtomicBool,
    progress: &mut ProgressFn<'_>,
) -> Result<Finish, HrlError> {
    config.validate()?;
    let device = config.device.device()?;
    let limits = config.env.robot;
    let beams = config.env.lidar.beams;
    let n = config.envs;
    let mut logic = TrainedLevel::new(config, n, &device)?;
    let layout = logic.layout();
    let (low_bounds, high_bounds) = logic.action_bounds(&limits);

    let (mut agent, mut buffer, mut state) = if resume {
        let (agent, buffer) = Sac::load_checkpoint(&run.checkpoint_path(), &device)?;
        agent.ensure_compatible(&layout, &sac::ActionBounds::new(&low_bounds, &high_bounds)?)?;
        let path = run.loop_state_path();
        let bytes = std::fs::read(&path).map_err(|e| HrlError::io(&path, e))?;
        let mut state: LoopState = serde_json::from_slice(&bytes).map_err(|e| HrlError::Run {
            path: path.clone(),
            problem: format!("not a valid loop state: {e}"),
        })?;
        if state.env_steps != agent.counters().env_steps || state.world_episodes.len() != n {
            return Err(HrlError::Run {
                path,
                problem: "does not match the learner checkpoint beside it (different step count \
                          or number of worlds)"
                    .into(),
            });
        }
        let buffer = match buffer {
            Some(b) => b,
            None => ReplayBuffer::new(
                config.sac.buffer_size,
                &layout,
                low_bounds.len(),
                config.storage.into(),
            )?,
        };
        state.resumes += 1;
        state.commits.push(commit.to_string());
        (agent, buffer, state)
    } else {
        std::fs::create_dir_all(run.root()).map_err(|e| HrlError::io(run.root(), e))?;
        crate::run::write_atomic(&run.config_path(), config.to_toml().as_bytes())?;
        let agent = Sac::new(
            &config.sac,
            &layout,
            &low_bounds,
            &high_bounds,
            &device,
            config.seed,
        )?;
        // Every environment step stores at most one decision, plus its hindsight copies.
        let stored =
            (config.steps as usize + 1).saturating_mul(1 + config.high_level.hindsight_goals);
        let capacity = config
            .sac
            .buffer_size
            .min(stored)
            .max(config.sac.batch_size);
        let buffer = ReplayBuffer::new(capacity, &layout, low_bounds.len(), config.storage.into())?;
        let state = LoopState {
            env_steps: 0,
            episodes: 0,
            resumes: 0,
            wall_seconds: 0.0,
            commits: vec![commit.to_string()],
            world_episodes: vec![0; n],
            updates_due: 0.0,
            recent: Vec::new(),
        };
        (agent, buffer, state)
    };

    let hold = match logic {
        TrainedLevel::High { .. } => config.high_level.hold,
        TrainedLevel::Low { .. } | TrainedLevel::Baseline { .. } => 1,
    };
    let hindsight_goals = config.high_level.hindsight_goals;

    // Each resume restarts the worlds on fresh seeds derived from the run seed.
    let env_seed = episode_seed(config.seed, usize::MAX, state.resumes);
    let mut envs = VecEnv::new(
        &config.env,
        &EnvSource::TrainingMaps,
        n,
        env_seed,
        config.threads,
    )?;
    let mut observations = envs.reset()?;
    for (w, obs) in observations.iter().enumerate() {
        logic.begin_episode(w, config.seed, state.world_episodes[w]);
        logic.observe(w, obs, true)?;
    }

    let mut recent: VecDeque<EpisodeSummary> = state.recent.iter().copied().collect();
    let mut decisions: Vec<Option<Decision>> = vec![None; n];
    let mut tallies = vec![EpisodeTally::default(); n];
    let mut last_stats: Option<UpdateStats> = None;
    let mut encoded = Vec::new();
    let mut next_obs = Vec::new();
    let obs_dim = layout.raw_dim();
    let started = Instant::now();
    let wall_before = state.wall_seconds;
    let mut interval_start = (Instant::now(), state.env_steps);
    let mut next_log = (state.env_steps / config.log_every + 1) * config.log_every;
    let mut next_checkpoint =
        (state.env_steps / config.checkpoint_every + 1) * config.checkpoint_every;

    while state.env_steps < config.steps {
        if stop.load(Ordering::Relaxed) {
            state.wall_seconds = wall_before + started.elapsed().as_secs_f64();
            state.recent = recent.iter().copied().collect();
            save_checkpoint(
                config, run, &mut agent, &buffer, &state, &recent, last_stats, false,
            )?;
            return Ok(Finish::Interrupted);
        }
        // 1. decisions for the worlds that need one
        let deciding: Vec<usize> = (0..n).filter(|&w| decisions[w].is_none()).collect();
        if !deciding.is_empty() {
            encoded.clear();
            for &w in &deciding {
                logic.encode(w, &observations[w], &mut encoded)?;
            }
            let actions = if (state.env_steps as usize) < config.sac.learning_starts {
                agent.random_actions(deciding.len())
            } else {
                agent.act_batch(&encoded, deciding.len(), Mode::Stochastic)?
            };
            let a = low_bounds.len();
            for (k, &w) in deciding.iter().enumerate() {
                decisions[w] = Some(Decision {
                    obs: encoded[k * obs_dim..(k + 1) * obs_dim].to_vec(),
                    action: actions[k * a..(k + 1) * a].to_vec(),
                    reward: 0.0,
                    steps_left: hold,
                    steps: 0,
                    pose: envs.robot_pose(w).unwrap_or_default(),
                });
            }
        }
        // 2. commands, 3. step
        let open: Vec<Decision> = decisions
            .iter()
            .map(|d| d.clone().unwrap_or_default())
            .collect();
        let commands = logic.commands(&observations, &open)?;
        let results = envs.step(&commands)?;
        // 4. rewards and transitions
        for (w, result) in results.into_iter().enumerate() {
            let step = &result.step;
            logic.observe(w, &step.observation, false)?;
            let r = logic.reward(w, step);
            let tally = &mut tallies[w];
            tally.ret += r;
            tally.length += 1;
            tally.collided |= step.info.crashed;
            let done = step.terminated || step.truncated;
            let decision = decisions[w]
                .as_mut()
                .expect("every world has an open decision");
            decision.reward += r;
            decision.steps_left -= 1;
            decision.steps += 1;
            if decision.steps_left == 0 || done {
                next_obs.clear();
                logic.encode(w, &step.observation, &mut next_obs)?;
                let d = decisions[w].take().expect("open decision");
                buffer.push(&d.obs, &d.action, d.reward, &next_obs, step.terminated)?;
                if let (TrainedLevel::High { episodes, .. }, true) =
                    (&mut logic, hindsight_goals > 0)
                {
                    episodes[w].push(ClosedDecision {
                        obs: d.obs,
                        action: d.action,
                        next_obs: next_obs.clone(),
                        steps: d.steps,
                        before: d.pose,
                        after: result.pose,
                    });
                }
            }
            if let (
                TrainedLevel::High {
                    encoder, episodes, ..
                },
                true,
            ) = (&mut logic, done)
            {
                let episode = std::mem::take(&mut episodes[w]);
                let mut rng = ChaCha8Rng::seed_from_u64(episode_seed(
                    config.seed ^ HINDSIGHT_SALT,
                    w,
                    state.world_episodes[w],
                ));
                let relabelled = relabel_episode(
                    &episode,
                    hindsight_goals,
                    config.env.goal_radius,
                    encoder,
                    &mut rng,
                )?;
                for t in relabelled {
                    buffer.push(&t.obs, &t.action, t.reward, &t.next_obs, t.terminated)?;
                }
            }
            if done {
                recent.push_back(EpisodeSummary {
                    success: step.info.reached_goal,
                    collided: tally.collided,
                    ret: tally.ret,
                    length: tally.length,
                });
                while recent.len() > config.metrics_window {
                    recent.pop_front();
                }
                *tally = EpisodeTally::default();
                state.episodes += 1;
                state.world_episodes[w] += 1;
                logic.begin_episode(w, config.seed, state.world_episodes[w]);
                observations[w] = result
                    .reset_observation
                    .unwrap_or_else(|| step.observation.clone());
                logic.observe(w, &observations[w], true)?;
            } else {
                observations[w] = result.step.observation;
            }
        }
        state.env_steps += n as u64;
        {
            let c = agent.counters_mut();
            c.env_steps = state.env_steps;
            c.episodes = state.episodes;
        }
        // 5. updates
        if state.env_steps as usize >= config.sac.learning_starts
            && buffer.len() >= config.sac.batch_size
        {
            state.updates_due +=
                n as f64 * config.sac.updates_per_step as f64 / config.sac.train_every as f64;
            while state.updates_due >= 1.0 {
                last_stats = Some(agent.update(&buffer)?);
                state.updates_due -= 1.0;
            }
        }
        if state.env_steps >= next_log || state.env_steps >= config.steps {
            next_log += config.log_every;
            let now = Instant::now();
            let dt = now.duration_since(interval_start.0).as_secs_f64().max(1e-9);
            let rate = (state.env_steps - interval_start.1) as f64 / dt;
            interval_start = (now, state.env_steps);
            state.wall_seconds = wall_before + started.elapsed().as_secs_f64();
            let row = metrics_row(&state, &agent, &recent, last_stats, rate);
            run.append_metrics(&row)?;
            progress(&row, config.steps);
        }
        if state.env_steps >= next_checkpoint && state.env_steps < config.steps {
            next_checkpoint += config.checkpoint_every;
            state.wall_seconds = wall_before + started.elapsed().as_secs_f64();
            state.recent = recent.iter().copied().collect();
            save_checkpoint(
                config, run, &mut agent, &buffer, &state, &recent, last_stats, false,
            )?;
        }
    }
    state.wall_seconds = wall_before + started.elapsed().as_secs_f64();
    state.recent = recent.iter().copied().collect();
    save_checkpoint(
        config, run, &mut agent, &buffer, &state, &recent, last_stats, true,
    )?;
    let policy_path = run.policy_path(config.stage.name());
    agent.save_actor(&policy_path)?;
    ModelCard {
        stage: config.stage,
        observation: config.observation.clone(),
        robot: limits,
        beams,
        hold,
        provenance: Provenance {
            config: config.to_toml(),
            seed: config.seed,
            commit: state.commits.join(" "),
            wall_seconds: state.wall_seconds,
            env_steps: state.env_steps,
            updates: agent.counters().updates,
        },
    }
    .save_beside(&policy_path)?;
    Ok(Finish::Completed)
}

fn metrics_row(
    state: &LoopState,
    agent: &Sac,
    recent: &VecDeque<EpisodeSummary>,
    stats: Option<UpdateStats>,
    steps_per_s: f64,
) -> MetricsRow {
    let k = recent.len().max(1) as f64;
    let share = |f: fn(&EpisodeSummary) -> bool| recent.iter().filter(|e| f(e)).count() as f64 / k;
    let stats = stats.unwrap_or(UpdateStats {
        critic_loss: 0.0,
        actor_loss: 0.0,
        alpha: agent.alpha() as f32,
        alpha_loss: 0.0,
        q_mean: 0.0,
        entropy: 0.0,
    });
    MetricsRow {
        env_steps: state.env_steps,
        episodes: state.episodes,
        updates: agent.counters().updates,
        wall_seconds: state.wall_seconds,
        steps_per_s,
        success_rate: share(|e| e.success),
        collision_rate: share(|e| e.collided),
        mean_return: recent.iter().map(|e| e.ret as f64).sum::<f64>() / k,
        mean_length: recent.iter().map(|e| e.length as f64).sum::<f64>() / k,
        alpha: agent.alpha(),
        critic_loss: stats.critic_loss as f64,
        actor_loss: stats.actor_loss as f64,
        entropy: stats.entropy as f64,
    }
}

#[allow(clippy::too_many_arguments)]
fn save_checkpoint(
    config: &TrainConfig,
    run: &RunDir,
    agent: &mut Sac,
    buffer: &ReplayBuffer,
    state: &LoopState,
    recent: &VecDeque<EpisodeSummary>,
    stats: Option<UpdateStats>,
    finished: bool,
) -> Result<(), HrlError> {
    let buffer = config.checkpoint_buffer.then_some(buffer);
    agent.save_checkpoint(&run.checkpoint_path(), buffer)?;
    let bytes = serde_json::to_vec(state).map_err(|e| HrlError::Run {
        path: run.loop_state_path(),
        problem: e.to_string(),
    })?;
    crate::run::write_atomic(&run.loop_state_path(), &bytes)?;
    run.save_meta(&RunMeta {
        stage: config.stage.name().into(),
        seed: config.seed,
        commits: state.commits.clone(),
        wall_seconds: state.wall_seconds,
        env_steps: state.env_steps,
        updates: agent.counters().updates,
        finished,
        last_metrics: metrics_row(state, agent, recent, stats, 0.0),
    })
}
