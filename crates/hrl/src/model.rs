//! Model cards: the JSON file beside every shipped policy that says how to feed it and
//! where it came from.

use std::path::{Path, PathBuf};

use nav_sim::config::RobotLimits;
use serde::{Deserialize, Serialize};

use sac::Policy;

use crate::baseline::BaselineEncoder;
use crate::config::{Stage, StageKind};
use crate::error::HrlError;
use crate::observation::{Level, ObservationConfig, ObservationEncoder};
use crate::weights::WEIGHT_COUNT;

/// Largest forward speed a card may give, in m/s (indoor mobile robots stay well below).
pub const CARD_V_MAX_LIMIT: f32 = 3.0;

/// Largest turn rate a card may give, in rad/s.
pub const CARD_W_MAX_LIMIT: f32 = std::f32::consts::TAU;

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

    /// Reads and checks the card beside `policy`.
    pub fn load_beside(policy: &Path) -> Result<Self, HrlError> {
        let path = Self::path_beside(policy);
        if !policy.exists() {
            return Err(HrlError::Run {
                path: policy.to_path_buf(),
                problem: "no such policy file".into(),
            });
        }
        let card: Self = match fileio::read_json(&path) {
            Err(fileio::FileError::Json { path, problem }) => {
                return Err(HrlError::Run {
                    path,
                    problem: format!("not a valid model card: {problem}"),
                });
            }
            read => read?,
        };
        card.validate().map_err(|problem| HrlError::Run {
            path: path.clone(),
            problem,
        })?;
        Ok(card)
    }

    /// Checks the values a policy is fed with; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let RobotLimits { v_max, w_max } = self.robot;
        if !(v_max > 0.0 && v_max <= CARD_V_MAX_LIMIT) {
            return Err(format!(
                "robot.v_max = {v_max}: must be above 0 and at most {CARD_V_MAX_LIMIT} m/s"
            ));
        }
        if !(w_max > 0.0 && w_max <= CARD_W_MAX_LIMIT) {
            return Err(format!(
                "robot.w_max = {w_max}: must be above 0 and at most {CARD_W_MAX_LIMIT} rad/s"
            ));
        }
        if self.beams == 0 {
            return Err("beams = 0: a policy reads at least one beam".into());
        }
        if self.hold == 0 {
            return Err("hold = 0: a decision is held for at least one step".into());
        }
        if !self.stage.is_high_level() && self.hold != 1 {
            return Err(format!(
                "hold = {}: only a high level holds its decisions (a {} policy acts every step)",
                self.hold, self.stage
            ));
        }
        Ok(())
    }

    /// Loads the policy at `path` with the card beside it, checking that the policy reads the
    /// observations and gives the actions that the card's stage and settings say.
    pub fn load_policy(path: &Path, device: &sac::Device) -> Result<(Self, Policy), HrlError> {
        let card = Self::load_beside(path)?;
        let policy = Policy::load(path, device)?;
        let mismatch = |problem: String| HrlError::Run {
            path: path.to_path_buf(),
            problem,
        };
        let (layout, actions) = card.policy_shape().map_err(|e| mismatch(e.to_string()))?;
        if policy.layout() != &layout || policy.bounds().dim() != actions {
            return Err(mismatch(format!(
                "the policy does not match its model card (a {} policy reads {} inputs and \
                 gives {actions} actions; this one reads {} and gives {})",
                card.stage,
                layout.raw_dim(),
                policy.layout().raw_dim(),
                policy.bounds().dim()
            )));
        }
        Ok((card, policy))
    }

    /// The observation layout and action count of a policy of this card.
    fn policy_shape(&self) -> Result<(sac::ObsLayout, usize), HrlError> {
        Ok(match self.stage.kind() {
            StageKind::Level(level) => {
                let actions = if level == Level::Low { 2 } else { WEIGHT_COUNT };
                (self.encoder(level)?.layout(), actions)
            }
            StageKind::Baseline(_) => (self.baseline_encoder()?.layout(), 2),
        })
    }

    /// The encoder of a flat baseline's card.
    pub fn baseline_encoder(&self) -> Result<BaselineEncoder, HrlError> {
        let StageKind::Baseline(baseline) = self.stage.kind() else {
            return Err(HrlError::Input(format!(
                "a {} policy is not a flat baseline",
                self.stage
            )));
        };
        BaselineEncoder::new(
            baseline,
            self.robot,
            self.beams,
            self.observation.goal_distance_clip,
        )
    }

    /// Checks the card and writes it beside `policy`, atomically (a card that would not load
    /// is never written).
    pub fn save_beside(&self, policy: &Path) -> Result<(), HrlError> {
        let path = Self::path_beside(policy);
        self.validate().map_err(|problem| HrlError::Run {
            path: path.clone(),
            problem,
        })?;
        Ok(fileio::write_json(&path, self)?)
    }

    /// The encoder that feeds this policy at `level`.
    pub fn encoder(&self, level: Level) -> Result<ObservationEncoder, HrlError> {
        ObservationEncoder::new(&self.observation, level, self.robot, self.beams)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn card() -> ModelCard {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/ec_hrl.policy");
        ModelCard::load_beside(&path).expect("the shipped card is valid")
    }

    #[test]
    fn implausible_cards_are_rejected_with_the_card_and_field_named() {
        let dir = std::env::temp_dir().join(format!("hrl-cards-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let policy = dir.join("x.policy");
        std::fs::write(&policy, b"").unwrap();
        type Spoil = fn(&mut ModelCard);
        let card_path = ModelCard::path_beside(&policy);
        let bad: [(&str, Spoil); 8] = [
            ("robot.v_max", |c| c.robot.v_max = 0.0),
            ("robot.v_max", |c| c.robot.v_max = -0.5),
            ("robot.v_max", |c| c.robot.v_max = 50.0),
            ("robot.w_max", |c| c.robot.w_max = 50.0),
            ("beams = 0", |c| c.beams = 0),
            ("hold = 0", |c| c.hold = 0),
            ("hold = 4", |c| {
                c.stage = Stage::LowLevel;
                c.hold = 4;
            }),
            ("robot.w_max", |c| c.robot.w_max = f32::NAN),
        ];
        for (field, spoil) in bad {
            let mut c = card();
            spoil(&mut c);
            let err = c.save_beside(&policy).unwrap_err().to_string();
            assert!(
                err.contains("x.card.json") && err.contains(field),
                "{field}: {err}"
            );
            if c.robot.w_max.is_nan() {
                continue; // JSON has no NaN: such a card cannot be written by hand either.
            }
            // Written by hand, the same card is refused on loading.
            fileio::write_json(&card_path, &c).unwrap();
            let err = ModelCard::load_beside(&policy).unwrap_err().to_string();
            assert!(
                err.contains("x.card.json") && err.contains(field),
                "{field}: {err}"
            );
        }
        // A card whose number is JSON's null (what a NaN serialises to) names file and place.
        let mut value = serde_json::to_value(card()).unwrap();
        value["robot"]["w_max"] = serde_json::Value::Null;
        let text = serde_json::to_string(&value).unwrap();
        std::fs::write(&card_path, text).unwrap();
        let err = ModelCard::load_beside(&policy).unwrap_err().to_string();
        assert!(
            err.contains("x.card.json") && err.contains("not a valid model card"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_policy_under_another_stages_card_is_rejected() {
        let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let dir = std::env::temp_dir().join(format!("hrl-swap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let policy = dir.join("ec_hrl.policy");
        // EC-HRL's weights under HRL's card: the EC branch makes the layouts differ.
        std::fs::copy(models.join("ec_hrl.policy"), &policy).unwrap();
        std::fs::copy(
            models.join("hrl.card.json"),
            ModelCard::path_beside(&policy),
        )
        .unwrap();
        let device = sac::DeviceChoice::Flex.device().unwrap();
        let err = ModelCard::load_policy(&policy, &device)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ec_hrl.policy") && err.contains("does not match its model card"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
