//! The training configuration: one TOML file per run, every hyperparameter in it.

use std::path::{Path, PathBuf};

use nav_sim::config::EnvConfig;
use sac::{DeviceChoice, SacConfig, Storage};
use serde::{Deserialize, Serialize};

use crate::baseline::Baseline;
use crate::error::HrlError;
use crate::observation::{Level, ObservationConfig, ObservationEncoder};
use crate::weights::{SkillWeights, WEIGHT_COUNT};
use nav_plan::explored::ExplorerConfig;

/// Which agent a run trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The reward-conditioned low level (Eq. 4), weights drawn per episode.
    LowLevel,
    /// The EC-HRL high level (Eq. 5) with the EC branch, over a frozen low level.
    EcHrl,
    /// EC-HRL-T, beyond the paper: the EC-HRL high level that also reads the temporal EC
    /// features (`observation.temporal = true`), over a frozen low level.
    EcHrlT,
    /// The HRL high level (Lee et al.) without EC features, over a frozen low level.
    Hrl,
    /// The flat LONG baseline (Long et al. 2018).
    Long,
    /// The flat GRING baseline (Guldenring et al. 2020).
    Gring,
}

/// What kind of agent a stage trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageKind {
    /// A level of the hierarchy (the low level, or a high level with or without EC features).
    Level(Level),
    /// A flat baseline.
    Baseline(Baseline),
}

impl Stage {
    /// Every stage, in training order.
    pub const ALL: [Stage; 6] = [
        Stage::LowLevel,
        Stage::EcHrl,
        Stage::EcHrlT,
        Stage::Hrl,
        Stage::Long,
        Stage::Gring,
    ];

    /// What kind of agent this stage trains.
    pub fn kind(self) -> StageKind {
        match self {
            Self::LowLevel => StageKind::Level(Level::Low),
            Self::EcHrl | Self::EcHrlT => StageKind::Level(Level::HighEc),
            Self::Hrl => StageKind::Level(Level::HighPlain),
            Self::Long => StageKind::Baseline(Baseline::Long),
            Self::Gring => StageKind::Baseline(Baseline::Gring),
        }
    }

    /// Whether this stage trains a high level (EC-HRL or HRL).
    pub fn is_high_level(self) -> bool {
        matches!(
            self.kind(),
            StageKind::Level(Level::HighEc | Level::HighPlain)
        )
    }

    /// The name used in configs and file names.
    pub fn name(self) -> &'static str {
        match self {
            Self::LowLevel => "low_level",
            Self::EcHrl => "ec_hrl",
            Self::EcHrlT => "ec_hrl_t",
            Self::Hrl => "hrl",
            Self::Long => "long",
            Self::Gring => "gring",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Stage {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|stage| stage.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|stage| stage.name()).collect();
                format!("unknown stage `{s}`: expected one of {}", names.join(", "))
            })
    }
}

/// Largest `high_level.hindsight_goals`.
const MAX_HINDSIGHT_GOALS: usize = 16;

/// The most parallel training worlds a config may ask for.
pub const MAX_ENVS: usize = 256;

/// The most threads a config may ask for.
pub const MAX_THREADS: usize = 64;

/// Largest `high_level.crash_cost`.
const MAX_CRASH_COST: f32 = 1000.0;
/// Largest `shield_cost` (ten crashes per replaced command).
const MAX_SHIELD_COST: f32 = 10.0;

/// Settings of the high-level stages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HighLevelConfig {
    /// The frozen low level's policy file (relative paths are taken from the config file's
    /// folder).
    pub low_level_policy: PathBuf,
    /// Low-level steps each high-level decision is held for (reference: 1).
    pub hold: usize,
    /// Hindsight relabelling: for every stored decision, this many extra copies whose goal
    /// is a position the robot reached later in the same episode ("future" strategy). 0
    /// turns it off; 4 relabels 80 % of the stored decisions, as the reference does.
    pub hindsight_goals: usize,
    /// Reward taken off a high-level step on which the robot crashed (0 in the paper's Eq. 5,
    /// under which a crash whose pose is restored costs the high level nothing but time: a
    /// deviation when above 0).
    pub crash_cost: f32,
    /// Weights the high level chooses around (a deviation from the paper when set): its
    /// action moves them by at most 0.1 each way ([`SkillWeights::decided`]), so an
    /// untrained high level drives the low level near these weights. Left out: the paper's
    /// high level, whose action is the weights.
    ///
    /// [`SkillWeights::decided`]: crate::weights::SkillWeights::decided
    pub prior_weights: Option<[f32; WEIGHT_COUNT]>,
}

impl Default for HighLevelConfig {
    fn default() -> Self {
        Self {
            low_level_policy: PathBuf::from("../models/low_level.policy"),
            hold: 1,
            hindsight_goals: 0,
            crash_cost: 0.0,
            prior_weights: None,
        }
    }
}

/// How the replay buffer stores observations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StorageChoice {
    /// 32-bit floats.
    F32,
    /// 16-bit floats (half the memory; the reference stores float16 too).
    #[default]
    F16,
}

impl From<StorageChoice> for Storage {
    fn from(s: StorageChoice) -> Self {
        match s {
            StorageChoice::F32 => Storage::F32,
            StorageChoice::F16 => Storage::F16,
        }
    }
}

/// One training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Which agent to train.
    pub stage: Stage,
    /// Seed of every random stream of the run.
    #[serde(default)]
    pub seed: u64,
    /// Environment steps to train for (over all worlds).
    pub steps: u64,
    /// Worlds stepped in parallel.
    #[serde(default = "default_envs")]
    pub envs: usize,
    /// CPU threads for the simulator and the learner.
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// The learner's device.
    #[serde(default)]
    pub device: DeviceChoice,
    /// Environment steps between two log lines (and CSV rows).
    #[serde(default = "default_log_every")]
    pub log_every: u64,
    /// Environment steps between two checkpoints.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// Episodes the recent success, collision and return figures average over.
    #[serde(default = "default_window")]
    pub metrics_window: usize,
    /// Whether checkpoints include the replay buffer (needed to resume exactly).
    #[serde(default = "default_true")]
    pub checkpoint_buffer: bool,
    /// Replay-buffer storage.
    #[serde(default)]
    pub storage: StorageChoice,
    /// The learner's hyperparameters.
    #[serde(default)]
    pub sac: SacConfig,
    /// The simulator (training maps by default).
    #[serde(default)]
    pub env: EnvConfig,
    /// The observation encoding.
    #[serde(default)]
    pub observation: ObservationConfig,
    /// High-level settings (used by `ec_hrl` and `hrl`).
    #[serde(default)]
    pub high_level: HighLevelConfig,
    /// Periodic validation of the policy being trained (off by default).
    #[serde(default)]
    pub validation: ValidationConfig,
    /// An evaluation config (`nav-eval --config`) whose `[shield]` table filters every
    /// command the robot gets, in training and in the validation runs: the safety filter in
    /// the loop, part of the environment the trained level acts in (relative paths are taken
    /// from the config file's folder). Left out: no filter, as the paper trains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield: Option<PathBuf>,
    /// What a command the `shield` replaced costs the low level, as a share of its crash
    /// penalty (`w_c` times the reward scale): the policy hears that the filter had to step
    /// in. 0 (the default): nothing, the filter is silent.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shield_cost: f32,
    /// Which command the replay buffer keeps as the low level's action where the `shield`
    /// replaced it: the policy's own (the default; the filter is part of the environment),
    /// the filter's (the transition that happened, so that the policy learns the filter's
    /// way out) or both, as two transitions (the filter's without `shield_cost`).
    #[serde(default, skip_serializing_if = "ShieldAction::is_policy")]
    pub shield_action: ShieldAction,
}

/// The action a transition stores where the safety filter in the loop replaced the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShieldAction {
    /// The command the trained level gave.
    #[default]
    Policy,
    /// The command the filter sent to the robot instead.
    Filter,
    /// Both: the policy's command with `shield_cost`, and the filter's without it (in the
    /// filtered environment either leads to the same next state).
    Both,
}

impl ShieldAction {
    /// Whether this is the default, [`ShieldAction::Policy`].
    fn is_policy(&self) -> bool {
        *self == Self::Policy
    }
}

/// Serde's test for a default of 0 left out of a written config.
fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

/// Periodic evaluation of the policy being trained on a benchmark suite of layouts it is
/// not trained on; the policy with the best validation success is kept beside the final one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ValidationConfig {
    /// Environment steps between two validations; 0 switches validation off.
    pub every: u64,
    /// The suite file (relative paths are taken from the config file's folder).
    pub suite: PathBuf,
    /// Runs per layout of the suite.
    pub runs: usize,
    /// The crash rule of the validation runs (default the paper's).
    pub protocol: ValidationProtocol,
    /// Score the untrained policy too, before the first step, so that a checkpoint is kept
    /// as the best only where it beats where training started (for a high level with
    /// `prior_weights`: about the low level under those weights).
    pub at_start: bool,
    /// Validation runs along a route turn in place toward its point once it lies far off
    /// the heading, as `nav-eval`'s route and memory methods do by default (off: the
    /// policy's own commands alone, as the models trained before this option were kept).
    pub turn_in_place: bool,
    /// Validation runs navigate with the scan memory of these settings (the `*-memory`
    /// methods of `nav-eval`, no map) in place of the A* route; only with `env.route_goal`
    /// (the policy steers for route points). Left out: along the A* route.
    pub memory: Option<ExplorerConfig>,
}

/// The crash rule of validation runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValidationProtocol {
    /// A crash puts the robot back and the run goes on (the paper's tables).
    #[default]
    Paper,
    /// The first crash ends the run, as it ends a real robot's.
    Strict,
}

impl Default for ValidationConfig {
    fn default() -> Self {
        Self {
            every: 0,
            suite: PathBuf::new(),
            runs: 1,
            protocol: ValidationProtocol::default(),
            at_start: false,
            turn_in_place: false,
            memory: None,
        }
    }
}

fn default_envs() -> usize {
    8
}
fn default_threads() -> usize {
    2
}
fn default_log_every() -> u64 {
    5_000
}
fn default_checkpoint_every() -> u64 {
    50_000
}
fn default_window() -> usize {
    100
}
fn default_true() -> bool {
    true
}

impl TrainConfig {
    /// Reads and validates a TOML file; errors name the file and the key. Relative paths
    /// in the file are resolved against the file's folder.
    pub fn from_file(path: &Path) -> Result<Self, HrlError> {
        let text = std::fs::read_to_string(path).map_err(|e| HrlError::io(path, e))?;
        let mut config = Self::from_toml_str(&text).map_err(|problem| HrlError::ConfigFile {
            file: path.to_path_buf(),
            problem,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        if config.high_level.low_level_policy.is_relative() {
            config.high_level.low_level_policy = base.join(&config.high_level.low_level_policy);
        }
        if config.validation.every > 0 && config.validation.suite.is_relative() {
            config.validation.suite = base.join(&config.validation.suite);
        }
        if let Some(shield) = &mut config.shield
            && shield.is_relative()
        {
            *shield = base.join(&*shield);
        }
        config.validate().map_err(|e| HrlError::ConfigFile {
            file: path.to_path_buf(),
            problem: e.to_string(),
        })?;
        Ok(config)
    }

    /// Parses TOML text (no validation); the message gives the line and column and names the
    /// offending key.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| {
            let Some(span) = e.span() else {
                return e.message().trim().to_string();
            };
            let before = text.get(..span.start).unwrap_or_default();
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            let key = text
                .get(span)
                .map(|k| format!(" (at `{}`)", k.trim()))
                .unwrap_or_default();
            format!("line {line}, column {column}: {}{key}", e.message().trim())
        })
    }

    /// The run's settings as TOML (written into every run folder).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise config: {e}\n"))
    }

    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), HrlError> {
        let bad = |field: &str, problem: &str| {
            Err(HrlError::Config {
                field: field.into(),
                problem: problem.into(),
            })
        };
        if self.steps == 0 {
            return bad("steps", "must be at least 1");
        }
        if !(1..=MAX_ENVS).contains(&self.envs) {
            return bad("envs", &format!("must lie in 1..={MAX_ENVS}"));
        }
        if !(1..=MAX_THREADS).contains(&self.threads) {
            return bad("threads", &format!("must lie in 1..={MAX_THREADS}"));
        }
        if self.env.lidar.beams > nav_sim::lidar::MAX_BEAMS {
            return bad(
                "env.lidar.beams",
                &format!("must be at most {}", nav_sim::lidar::MAX_BEAMS),
            );
        }
        if self.log_every == 0 {
            return bad("log_every", "must be at least 1");
        }
        if self.checkpoint_every == 0 {
            return bad("checkpoint_every", "must be at least 1");
        }
        if self.metrics_window == 0 {
            return bad("metrics_window", "must be at least 1");
        }
        if self.high_level.hold == 0 {
            return bad("high_level.hold", "must be at least 1");
        }
        if self.high_level.hindsight_goals > MAX_HINDSIGHT_GOALS {
            return bad(
                "high_level.hindsight_goals",
                "must be at most 16 (each one stores another copy of every decision)",
            );
        }
        let cost = self.high_level.crash_cost;
        if !(cost.is_finite() && (0.0..=MAX_CRASH_COST).contains(&cost)) {
            return bad(
                "high_level.crash_cost",
                "must be a finite number in [0, 1000] (reward off a step with a crash)",
            );
        }
        if !(self.shield_cost.is_finite() && (0.0..=MAX_SHIELD_COST).contains(&self.shield_cost)) {
            return bad(
                "shield_cost",
                "must be a finite number in [0, 10] (a share of the crash penalty)",
            );
        }
        let filtered_low_level = self.shield.is_some() && self.stage == Stage::LowLevel;
        if self.shield_cost > 0.0 && !filtered_low_level {
            return bad(
                "shield_cost",
                "needs a shield and the low_level stage (the cost is a share of w_c's crash penalty)",
            );
        }
        if self.shield_action != ShieldAction::Policy && !filtered_low_level {
            return bad(
                "shield_action",
                "\"filter\" and \"both\" need a shield and the low_level stage (whose actions are commands)",
            );
        }
        if let Some(prior) = &self.high_level.prior_weights
            && let Err(problem) = SkillWeights::checked(prior)
        {
            return bad("high_level.prior_weights", &problem);
        }
        if self.validation.every > 0 {
            if self.validation.suite.as_os_str().is_empty() {
                return bad(
                    "validation.suite",
                    "is needed when validation.every is above 0",
                );
            }
            if self.validation.runs == 0 {
                return bad("validation.runs", "must be at least 1");
            }
            if let Some(memory) = &self.validation.memory {
                if self.env.route_goal.is_none() {
                    return bad(
                        "validation.memory",
                        "needs env.route_goal (the scan memory's routes give the policy its goal points)",
                    );
                }
                if let Err(e) = memory.validate() {
                    return bad("validation.memory", &e.to_string());
                }
            }
        }
        let high = self.stage.is_high_level();
        if self.high_level.prior_weights.is_some() && !high {
            return bad(
                "high_level.prior_weights",
                "applies to the high levels only (they choose the weights)",
            );
        }
        if self.high_level.hindsight_goals > 0 && !high {
            return bad(
                "high_level.hindsight_goals",
                "applies to the high levels only (the other agents' rewards are not goal-only)",
            );
        }
        if self.high_level.hindsight_goals > 0 && self.env.route_goal.is_some() {
            return bad(
                "high_level.hindsight_goals",
                "must be 0 with env.route_goal (relabelled goals are positions, not points on a route)",
            );
        }
        self.sac.validate().map_err(|e| HrlError::Config {
            field: "sac".into(),
            problem: e.to_string(),
        })?;
        self.env.validate().map_err(|e| HrlError::Config {
            field: format!("env.{}", e.field),
            problem: e.problem.clone(),
        })?;
        let temporal_fits = match self.stage {
            Stage::LowLevel => true,
            Stage::EcHrlT => self.observation.temporal,
            Stage::EcHrl | Stage::Hrl | Stage::Long | Stage::Gring => !self.observation.temporal,
        };
        if !temporal_fits {
            return bad(
                "observation.temporal",
                &format!(
                    "is {} for stage {}: it must be true for ec_hrl_t, may be set for the low \
                     level, and stays false for ec_hrl, hrl, long and gring (the paper's inputs)",
                    self.observation.temporal, self.stage
                ),
            );
        }
        let needed = self.observation.scans_needed();
        if self.env.scan_history < needed {
            return bad(
                "env.scan_history",
                &format!(
                    "is {}: the observation settings need {needed} scans (scan_history, and 2 \
                     for the temporal features)",
                    self.env.scan_history
                ),
            );
        }
        if let StageKind::Level(level) = self.stage.kind() {
            ObservationEncoder::new(
                &self.observation,
                level,
                self.env.robot,
                self.env.lidar.beams,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporal_features_belong_to_ec_hrl_t_and_the_low_level_and_need_two_scans() {
        let config = |stage: &str, temporal: bool, scans: usize| {
            TrainConfig::from_toml_str(&format!(
                "stage = \"{stage}\"\nsteps = 100\n[observation]\ntemporal = {temporal}\n\
                 [env]\nscan_history = {scans}\n"
            ))
            .unwrap()
            .validate()
        };
        assert!(config("ec_hrl_t", true, 2).is_ok());
        assert!(config("low_level", true, 2).is_ok());
        assert!(config("low_level", false, 1).is_ok());
        for (stage, temporal) in [("ec_hrl_t", false), ("ec_hrl", true), ("hrl", true)] {
            let err = config(stage, temporal, 2).unwrap_err().to_string();
            assert!(err.contains("observation.temporal"), "{stage}: {err}");
        }
        let err = config("low_level", true, 1).unwrap_err().to_string();
        assert!(err.contains("env.scan_history"), "{err}");
        assert_eq!("ec_hrl_t".parse::<Stage>(), Ok(Stage::EcHrlT));
        let strict = TrainConfig::from_toml_str(
            "stage = \"low_level\"\nsteps = 1\n[validation]\nprotocol = \"strict\"\n",
        )
        .unwrap();
        assert_eq!(strict.validation.protocol, ValidationProtocol::Strict);
        assert!(
            TrainConfig::from_toml_str(
                "stage = \"low_level\"\nsteps = 1\n[validation]\nprotocol = \"lax\"\n"
            )
            .is_err()
        );
        assert!(Stage::EcHrlT.is_high_level());
    }

    #[test]
    fn minimal_config_gets_defaults() {
        let c = TrainConfig::from_toml_str("stage = \"low_level\"\nsteps = 100\n").unwrap();
        assert_eq!(c.stage, Stage::LowLevel);
        assert_eq!(c.envs, 8);
        assert_eq!(c.sac.batch_size, 256);
        c.validate().unwrap();
    }

    #[test]
    fn unknown_keys_are_rejected_with_their_name() {
        let err =
            TrainConfig::from_toml_str("stage = \"hrl\"\nsteps = 1\nstepz = 3\n").unwrap_err();
        assert!(
            err.contains("stepz") && err.contains("line 3, column 1"),
            "{err}"
        );
        let err =
            TrainConfig::from_toml_str("stage = \"hrl\"\nsteps = 1\n[sac]\nlearning_rat = 1e-3\n")
                .unwrap_err();
        assert!(err.contains("learning_rat"), "{err}");
        let err = TrainConfig::from_toml_str("stage = \"mid_level\"\nsteps = 1\n").unwrap_err();
        assert!(err.contains("mid_level"), "{err}");
    }

    #[test]
    fn stages_parse_from_their_names() {
        for stage in Stage::ALL {
            assert_eq!(stage.name().parse::<Stage>(), Ok(stage));
            assert_eq!(stage.to_string(), stage.name());
        }
        let err = "mid_level".parse::<Stage>().unwrap_err();
        assert!(err.contains("mid_level") && err.contains("gring"), "{err}");
        assert!(Stage::EcHrl.is_high_level() && !Stage::Long.is_high_level());
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut c = TrainConfig::from_toml_str("stage = \"ec_hrl\"\nsteps = 10\n").unwrap();
        c.envs = 0;
        assert!(c.validate().unwrap_err().to_string().contains("envs"));
        c.envs = 100_000;
        assert!(c.validate().unwrap_err().to_string().contains("envs"));
        c.envs = 2;
        c.threads = 1000;
        assert!(c.validate().unwrap_err().to_string().contains("threads"));
        c.threads = 1;
        c.env.lidar.beams = 100_000_000;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("env.lidar.beams")
        );
        c.env.lidar.beams = 512;
        c.sac.tau = 2.0;
        assert!(c.validate().unwrap_err().to_string().contains("tau"));
        c.sac.tau = 0.005;
        c.high_level.hindsight_goals = 17;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("hindsight_goals")
        );
        c.high_level.hindsight_goals = 4;
        c.validate().unwrap();
        c.env.route_goal = Some(nav_sim::config::RouteGoal { lookahead_m: 2.0 });
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("hindsight_goals") && err.contains("route_goal"),
            "{err}"
        );
        c.env.route_goal = None;
        c.stage = Stage::LowLevel;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("hindsight_goals")
        );
        c.high_level.hindsight_goals = 0;
        // A prior is checked weight by weight, and only a high level may have one.
        c.high_level.prior_weights = Some([0.05, 0.2, 0.2, 0.05, 0.05]);
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("prior_weights") && err.contains("high levels"),
            "{err}"
        );
        c.stage = Stage::EcHrl;
        c.validate().unwrap();
        c.high_level.prior_weights = Some([0.05, 0.2, 0.25, 0.05, f32::NAN]);
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("prior_weights") && err.contains("0.25"),
            "{err}"
        );
    }

    #[test]
    fn validation_with_the_scan_memory_reads_its_table_and_needs_a_route_goal() {
        let text = "stage = \"ec_hrl\"\nsteps = 10\n[env.route_goal]\nlookahead_m = 2.0\n\
                    [validation]\nevery = 10\nsuite = \"s.toml\"\n\
                    [validation.memory]\nfallback_inflation_m = 0.3\n";
        let mut c = TrainConfig::from_toml_str(text).unwrap();
        let memory = c.validation.memory.expect("the table was given");
        assert_eq!(memory.fallback_inflation_m, 0.3);
        // Fields left out keep the memory's defaults.
        assert_eq!(memory.replan_every, ExplorerConfig::default().replan_every);
        c.validate().unwrap();
        c.validation.memory = Some(ExplorerConfig {
            fallback_inflation_m: 0.7,
            ..memory
        });
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("validation.memory") && err.contains("fallback_inflation_m"),
            "{err}"
        );
        c.validation.memory = Some(memory);
        c.env.route_goal = None;
        let err = c.validate().unwrap_err().to_string();
        assert!(
            err.contains("validation.memory") && err.contains("route_goal"),
            "{err}"
        );
        let unknown = text.replace("fallback_inflation_m", "fallback_m");
        let err = TrainConfig::from_toml_str(&unknown).unwrap_err();
        assert!(err.contains("fallback_m"), "{err}");
    }
}
