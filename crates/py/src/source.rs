//! What an environment is built from: the simulator settings (defaults, a JSON object of
//! overrides, or a TOML file) and the episode source (training maps or a scenario file), and
//! how each episode's skill weights are chosen.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hrl::weights::{SkillWeights, WEIGHT_COUNT};
use nav_sim::config::EnvConfig;
use nav_sim::env::EnvSource;
use nav_sim::scenario::Scenario;
use pyo3::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Stream of an episode seed's ChaCha8 generator that draws the skill weights (the
/// simulator uses streams 0 to 2 of the same seed).
const WEIGHTS_STREAM: u64 = 3;

/// The simulator settings: the defaults, updated from `json` (an object of `EnvConfig`
/// fields) or read from the TOML file `path`; unknown keys are errors naming the key.
pub fn env_config(json: Option<&str>, path: Option<&Path>) -> Result<EnvConfig, String> {
    let config: EnvConfig = match (json, path) {
        (Some(_), Some(_)) => {
            return Err("give the env config as a dict or a file, not both".into());
        }
        (Some(text), None) => serde_json::from_str(text).map_err(|e| format!("env config: {e}"))?,
        (None, Some(path)) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
            toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message()))?
        }
        (None, None) => EnvConfig::default(),
    };
    config.validate().map_err(|e| e.to_string())?;
    Ok(config)
}

/// Training maps, or the scenario in `scenario` (checked against its map on load).
pub fn env_source(scenario: Option<&Path>, config: &EnvConfig) -> Result<EnvSource, String> {
    match scenario {
        None => Ok(EnvSource::TrainingMaps),
        Some(file) => Ok(EnvSource::Scenario(Arc::new(
            Scenario::load(file, config).map_err(|e| e.to_string())?,
        ))),
    }
}

/// How the skill weights of Eq. 4 are chosen per episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WeightChoice {
    /// The same weights in every episode.
    Fixed(SkillWeights),
    /// Drawn i.i.d. from `U[0, 0.2]` per episode (the low level's training distribution),
    /// from the episode's seed.
    Sampled,
}

impl WeightChoice {
    /// Fixed weights when given (each checked to lie in `[0, 0.2]`), else sampled.
    pub fn new(weights: Option<[f32; WEIGHT_COUNT]>) -> Result<Self, String> {
        match weights {
            None => Ok(Self::Sampled),
            Some(w) => SkillWeights::checked(&w).map(Self::Fixed).map_err(|_| {
                format!(
                    "weights: {w:?} must each lie in [0, {}] (collision, progress, speed, smoothness, safety)",
                    hrl::weights::WEIGHT_MAX
                )
            }),
        }
    }

    /// The weights of the episode reset with `seed`.
    pub fn for_episode(&self, seed: u64) -> SkillWeights {
        match self {
            Self::Fixed(w) => *w,
            Self::Sampled => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(WEIGHTS_STREAM);
                SkillWeights::sample(&mut rng)
            }
        }
    }
}

/// Everything the constructors of both environments take, parsed.
#[derive(Debug, Clone)]
pub struct EnvSpec {
    /// Simulator settings.
    pub config: EnvConfig,
    /// Episode source.
    pub source: EnvSource,
    /// Skill weights per episode.
    pub weights: WeightChoice,
    /// EC settings when the observation carries the EC features.
    pub ec: Option<ec_metrics::EcConfig>,
}

impl EnvSpec {
    /// Parses the constructor arguments shared by both environments.
    pub fn new(
        config_json: Option<&str>,
        config_path: Option<PathBuf>,
        scenario: Option<PathBuf>,
        weights: Option<[f32; WEIGHT_COUNT]>,
        ec_features: bool,
    ) -> Result<Self, String> {
        let config = env_config(config_json, config_path.as_deref())?;
        let source = env_source(scenario.as_deref(), &config)?;
        let ec = if ec_features {
            Some(crate::features::ec_config(36, 7)?)
        } else {
            None
        };
        Ok(Self {
            config,
            source,
            weights: WeightChoice::new(weights)?,
            ec,
        })
    }

    /// The robot's speed limits `(v_min, v_max, w_max)`, the beams and range of the LiDAR.
    pub fn limits(&self) -> (f32, f32, f32, usize, f32) {
        let c = &self.config;
        (
            c.robot.v_min,
            c.robot.v_max,
            c.robot.w_max,
            c.lidar.beams,
            c.lidar.range_max,
        )
    }

    /// The EC features of `ranges` (one scan of this env's LiDAR), if they are observed.
    pub fn ec_of(&self, ranges: &[f32]) -> Result<Option<Vec<f32>>, String> {
        let Some(ec) = &self.ec else { return Ok(None) };
        let scan =
            nav_sim::lidar::LaserScan::empty(self.config.lidar.beams, self.config.lidar.range_max);
        crate::features::features_of_rows(
            ranges,
            ranges.len(),
            (scan.angle_min, scan.angle_increment, scan.range_max),
            ec,
        )
        .map(Some)
    }

    /// The scenario's name, or `training_maps`.
    pub fn source_name(&self) -> String {
        match &self.source {
            EnvSource::TrainingMaps => "training_maps".into(),
            EnvSource::Scenario(s) => s.name.clone(),
            EnvSource::Layout(l) => l.layout.name(),
        }
    }
}

/// The default simulator settings as JSON (for documentation and for building overrides).
#[pyfunction]
pub fn default_config_json() -> PyResult<String> {
    serde_json::to_string_pretty(&EnvConfig::default()).map_err(crate::value_error)
}
