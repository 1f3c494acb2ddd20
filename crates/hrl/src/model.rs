//! Model cards: the JSON file beside every shipped policy that says how to feed it and
//! where it came from.

use std::path::{Path, PathBuf};

use nav_sim::config::{MAX_SCAN_HISTORY, RobotLimits};
use serde::{Deserialize, Serialize};

use sac::Policy;

use crate::baseline::BaselineEncoder;
use crate::config::{Stage, StageKind};
use crate::error::HrlError;
use crate::observation::{Level, ObservationConfig, ObservationEncoder};
use crate::weights::{SkillWeights, WEIGHT_COUNT, WEIGHT_MAX};
use nav_sim::lidar::MAX_BEAMS;

/// Largest forward speed a card may give, in m/s (indoor mobile robots stay well below).
pub const CARD_V_MAX_LIMIT: f32 = 3.0;

/// Largest turn rate a card may give, in rad/s.
pub const CARD_W_MAX_LIMIT: f32 = std::f32::consts::TAU;

/// The most steps a card's high level may hold a decision (200 s at the reference's 0.2 s).
pub const CARD_MAX_HOLD: usize = 1000;

/// The longest scan clip a card may state (m): beyond any indoor LiDAR's range.
pub const CARD_MAX_SCAN_CLIP_M: f32 = 100.0;

/// The longest goal-distance clip a card may state (m).
pub const CARD_MAX_GOAL_CLIP_M: f32 = 1000.0;

/// The bounds of a robot command `(v, w)` for a robot with `limits`: what the low level and
/// the flat baselines output.
pub fn command_bounds(limits: &RobotLimits) -> (Vec<f32>, Vec<f32>) {
    (
        vec![limits.v_min, -limits.w_max],
        vec![limits.v_max, limits.w_max],
    )
}

/// The bounds of the five skill weights: what the high levels output.
pub fn weight_bounds() -> (Vec<f32>, Vec<f32>) {
    (vec![0.0; WEIGHT_COUNT], vec![WEIGHT_MAX; WEIGHT_COUNT])
}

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
    /// The weights a high level's actions move ([`crate::weights::SkillWeights::decided`];
    /// absent: its actions are the weights, as in the paper).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_weights: Option<[f32; WEIGHT_COUNT]>,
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
        let RobotLimits {
            v_max,
            v_min: _,
            w_max,
        } = self.robot;
        if !(v_max > 0.0 && v_max <= CARD_V_MAX_LIMIT) {
            return Err(format!(
                "robot.v_max = {v_max}: must be above 0 and at most {CARD_V_MAX_LIMIT} m/s"
            ));
        }
        self.robot
            .check_v_min()
            .map_err(|p| format!("robot.v_min: {p}"))?;
        if !(1..=MAX_SCAN_HISTORY).contains(&self.observation.scan_history) {
            return Err(format!(
                "observation.scan_history = {}: must be from 1 to {MAX_SCAN_HISTORY}",
                self.observation.scan_history
            ));
        }
        if !(w_max > 0.0 && w_max <= CARD_W_MAX_LIMIT) {
            return Err(format!(
                "robot.w_max = {w_max}: must be above 0 and at most {CARD_W_MAX_LIMIT} rad/s"
            ));
        }
        if !(1..=MAX_BEAMS).contains(&self.beams) {
            return Err(format!(
                "beams = {}: a policy reads from 1 to {MAX_BEAMS} beams",
                self.beams
            ));
        }
        if !(1..=CARD_MAX_HOLD).contains(&self.hold) {
            return Err(format!(
                "hold = {}: a decision is held for 1 to {CARD_MAX_HOLD} steps",
                self.hold
            ));
        }
        let clips = [
            (
                "observation.scan_clip",
                self.observation.scan_clip,
                CARD_MAX_SCAN_CLIP_M,
            ),
            (
                "observation.goal_distance_clip",
                self.observation.goal_distance_clip,
                CARD_MAX_GOAL_CLIP_M,
            ),
        ];
        for (field, value, max) in clips {
            if !(value > 0.0 && value <= max) {
                return Err(format!(
                    "{field} = {value}: must be above 0 and at most {max} m"
                ));
            }
        }
        if !self.stage.is_high_level() && self.hold != 1 {
            return Err(format!(
                "hold = {}: only a high level holds its decisions (a {} policy acts every step)",
                self.hold, self.stage
            ));
        }
        if let Some(prior) = &self.prior_weights {
            if !self.stage.is_high_level() {
                return Err(format!(
                    "prior_weights: only a high level chooses weights (this is a {} policy)",
                    self.stage
                ));
            }
            SkillWeights::checked(prior).map_err(|problem| format!("prior_weights: {problem}"))?;
        }
        Ok(())
    }

    /// The weights the high level's actions move (none for the paper's high level).
    pub fn prior(&self) -> Option<SkillWeights> {
        self.prior_weights.map(SkillWeights)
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
        let (layout, (low, high)) = card.policy_shape().map_err(|e| mismatch(e.to_string()))?;
        let describe = |layout: &sac::ObsLayout| {
            let parts: Vec<String> = layout
                .segments
                .iter()
                .map(|s| {
                    format!(
                        "{} ({} values into {})",
                        s.name,
                        s.len,
                        s.encoder.output_len(s.len)
                    )
                })
                .collect();
            parts.join(", ")
        };
        if policy.layout() != &layout {
            return Err(mismatch(format!(
                "the policy does not match its model card {}: a {} policy of that card reads {}; \
                 this one reads {}",
                Self::path_beside(path).display(),
                card.stage,
                describe(&layout),
                describe(policy.layout())
            )));
        }
        let bounds = policy.bounds();
        if bounds.low != low || bounds.high != high {
            return Err(mismatch(format!(
                "the policy's action bounds {:?} to {:?} are not those of its model card {} \
                 ({:?} to {:?} for a {} policy of that robot)",
                bounds.low,
                bounds.high,
                Self::path_beside(path).display(),
                low,
                high,
                card.stage
            )));
        }
        Ok((card, policy))
    }

    /// The observation layout and action bounds of a policy of this card.
    #[allow(clippy::type_complexity)]
    fn policy_shape(&self) -> Result<(sac::ObsLayout, (Vec<f32>, Vec<f32>)), HrlError> {
        Ok(match self.stage.kind() {
            StageKind::Level(level) => {
                let bounds = if level == Level::Low {
                    command_bounds(&self.robot)
                } else {
                    weight_bounds()
                };
                (self.encoder(level)?.layout(), bounds)
            }
            StageKind::Baseline(_) => (
                self.baseline_encoder()?.layout(),
                command_bounds(&self.robot),
            ),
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
        let bad: [(&str, Spoil); 14] = [
            ("prior_weights", |c| {
                c.prior_weights = Some([0.1, 0.1, 0.3, 0.1, 0.1])
            }),
            ("prior_weights", |c| {
                c.stage = Stage::LowLevel;
                c.prior_weights = Some([0.1; WEIGHT_COUNT]);
            }),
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
            ("hold = 4294967295", |c| c.hold = 4_294_967_295),
            ("beams = 100000", |c| c.beams = 100_000),
            ("observation.scan_clip", |c| c.observation.scan_clip = 1e30),
            ("observation.goal_distance_clip", |c| {
                c.observation.goal_distance_clip = 1e9
            }),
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
