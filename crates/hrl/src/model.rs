//! Model cards: the JSON file beside every shipped policy that says how to feed it and
//! where it came from.

use std::path::{Path, PathBuf};

use nav_sim::config::RobotLimits;
use serde::{Deserialize, Serialize};

use crate::config::Stage;
use crate::error::HrlError;
use crate::observation::{Level, ObservationConfig, ObservationEncoder};
use crate::run::write_atomic;

/// How a policy was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The resolved training config, as TOML.
    pub config: String,
    /// The run's seed.
    pub seed: u64,
    /// The source commit the run was built from.
    pub commit: String,
    /// Wall-clock seconds of training (all invocations of a resumed run).
    pub wall_seconds: f64,
    /// Environment steps trained.
    pub env_steps: u64,
    /// Gradient updates done.
    pub updates: u64,
}

/// What a policy file needs beside it to be used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelCard {
    /// The stage that trained it.
    pub stage: Stage,
    /// The observation encoding it was trained with.
    pub observation: ObservationConfig,
    /// The robot's speed limits (they normalise the velocity inputs).
    pub robot: RobotLimits,
    /// Beams of the scan it reads.
    pub beams: usize,
    /// Steps a high-level decision is held for (1 for the low level).
    pub hold: usize,
    /// Where it came from.
    pub provenance: Provenance,
}

impl ModelCard {
    /// The card's path for the policy at `policy` (`x.policy` -> `x.card.json`).
    pub fn path_beside(policy: &Path) -> PathBuf {
        policy.with_extension("card.json")
    }

    /// Reads the card beside `policy`.
    pub fn load_beside(policy: &Path) -> Result<Self, HrlError> {
        let path = Self::path_beside(policy);
        if !policy.exists() {
            return Err(HrlError::Run {
                path: policy.to_path_buf(),
                problem: "no such policy file".into(),
            });
        }
        let text = std::fs::read(&path).map_err(|e| HrlError::io(&path, e))?;
        serde_json::from_slice(&text).map_err(|e| HrlError::Run {
            path,
            problem: format!("not a valid model card: {e}"),
        })
    }

    /// Writes the card beside `policy`, atomically.
    pub fn save_beside(&self, policy: &Path) -> Result<(), HrlError> {
        let text = serde_json::to_vec_pretty(self).map_err(|e| HrlError::Run {
            path: policy.to_path_buf(),
            problem: e.to_string(),
        })?;
        write_atomic(&Self::path_beside(policy), &text)
    }

    /// The level of the agent in the hierarchy; `None` for a flat baseline.
    pub fn level(&self) -> Option<Level> {
        self.stage.level()
    }

    /// The encoder that feeds this policy at `level`.
    pub fn encoder(&self, level: Level) -> Result<ObservationEncoder, HrlError> {
        ObservationEncoder::new(&self.observation, level, self.robot, self.beams)
    }
}
