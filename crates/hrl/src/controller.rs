//! The trained agents as controllers: the frozen low level driven by skill weights, the
//! full hierarchy (a high level choosing the weights) that the evaluation deploys, and the
//! flat LONG and GRING baselines with their scan histories.

use std::path::Path;
use std::sync::Arc;

use nav_sim::env::Observation;
use sac::Policy;

use crate::baseline::{Baseline, BaselineEncoder, ScanHistory};
use crate::config::{Stage, StageKind};
use crate::error::HrlError;
use crate::model::ModelCard;
use crate::observation::{Level, ObservationEncoder};
use crate::weights::{SkillWeights, WEIGHT_COUNT};

/// The low-level policy with its observation encoder: `(observation, weights) -> (v, w)`.
#[derive(Debug, Clone)]
pub struct LowLevelController {
    encoder: ObservationEncoder,
    policy: Arc<Policy>,
}

impl LowLevelController {
    /// Wraps a low-level policy; its layout must be the encoder's.
    pub fn new(encoder: ObservationEncoder, policy: Arc<Policy>) -> Result<Self, HrlError> {
        if encoder.level() != Level::Low {
            return Err(HrlError::Input(
                "a low-level controller needs a low-level encoder".into(),
            ));
        }
        if policy.layout() != &encoder.layout() || policy.bounds().dim() != 2 {
            return Err(HrlError::Input(
                "the low-level policy's observation layout or action size does not match the \
                 observation settings"
                    .into(),
            ));
        }
        Ok(Self { encoder, policy })
    }

    /// Loads the policy at `path` with the model card beside it.
    pub fn load(path: &Path, device: &sac::Device) -> Result<Self, HrlError> {
        let (card, policy) = ModelCard::load_policy(path, device)?;
        if card.stage != Stage::LowLevel {
            return Err(HrlError::Run {
                path: path.to_path_buf(),
                problem: format!("is a {} policy, expected the low level", card.stage),
            });
        }
        Self::new(card.encoder(Level::Low)?, Arc::new(policy))
    }

    /// Deterministic actions for a batch of observations, one weight vector each.
    pub fn act_batch(
        &self,
        observations: &[&Observation],
        weights: &[SkillWeights],
        scratch: &mut Vec<f32>,
    ) -> Result<Vec<[f32; 2]>, HrlError> {
        if observations.len() != weights.len() {
            return Err(HrlError::Input("one weight vector per observation".into()));
        }
        scratch.clear();
        for (obs, w) in observations.iter().zip(weights) {
            self.encoder.encode_into(obs, Some(w), scratch)?;
        }
        let actions = self.policy.act_batch(scratch, observations.len())?;
        Ok(actions.chunks_exact(2).map(|a| [a[0], a[1]]).collect())
    }
}

/// Where a navigator's skill weights come from.
#[derive(Debug, Clone)]
enum WeightSource {
    /// Always the weights the navigator was built with (the low level on its own).
    Fixed,
    /// A high-level policy (EC-HRL or HRL) re-deciding every `hold` steps.
    HighLevel {
        encoder: Box<ObservationEncoder>,
        policy: Arc<Policy>,
        hold: usize,
        /// The weights its actions move (none: its actions are the weights).
        prior: Option<SkillWeights>,
    },
}

/// A deployable navigation controller: the low level, with weights that are fixed or chosen
/// by a high level. Cheap to clone (policies are shared); each clone keeps its own hold state.
#[derive(Debug, Clone)]
pub struct Navigator {
    low: LowLevelController,
    source: WeightSource,
    current: SkillWeights,
    steps_left: usize,
    /// High-level decisions since the last reset.
    decisions: u64,
    scratch: Vec<f32>,
}

impl Navigator {
    /// The low level alone with fixed weights.
    pub fn with_fixed_weights(low: LowLevelController, weights: SkillWeights) -> Self {
        Self {
            low,
            source: WeightSource::Fixed,
            current: weights,
            steps_left: 0,
            decisions: 0,
            scratch: Vec::new(),
        }
    }

    /// The hierarchy: a high-level policy file (EC-HRL or HRL) over a low-level one. Each
    /// policy file needs its model card beside it.
    pub fn load_hierarchy(
        high_path: &Path,
        low_path: &Path,
        device: &sac::Device,
    ) -> Result<Self, HrlError> {
        let (card, policy) = ModelCard::load_policy(high_path, device)?;
        let level = match card.stage.kind() {
            StageKind::Level(level @ (Level::HighEc | Level::HighPlain)) => level,
            _ => {
                return Err(HrlError::Run {
                    path: high_path.to_path_buf(),
                    problem: format!("is a {} policy, expected a high level", card.stage),
                });
            }
        };
        let encoder = card.encoder(level)?;
        let low = LowLevelController::load(low_path, device)?;
        Ok(Self::hierarchy(low, encoder, Arc::new(policy), card.hold).with_prior(card.prior()))
    }

    /// The hierarchy from loaded parts.
    pub fn hierarchy(
        low: LowLevelController,
        encoder: ObservationEncoder,
        policy: Arc<Policy>,
        hold: usize,
    ) -> Self {
        Self {
            low,
            source: WeightSource::HighLevel {
                encoder: Box::new(encoder),
                policy,
                hold: hold.max(1),
                prior: None,
            },
            current: SkillWeights([0.0; WEIGHT_COUNT]),
            steps_left: 0,
            decisions: 0,
            scratch: Vec::new(),
        }
    }

    /// The hierarchy with its high level's actions moving `prior` (as its model card's
    /// `prior_weights` says; `None`: its actions are the weights); fixed weights stay as
    /// they are.
    pub fn with_prior(mut self, prior: Option<SkillWeights>) -> Self {
        if let WeightSource::HighLevel { prior: slot, .. } = &mut self.source {
            *slot = prior;
        }
        self
    }

    /// Forget the hold state (call at the start of every run).
    pub fn reset(&mut self) {
        self.steps_left = 0;
        self.decisions = 0;
    }

    /// High-level decisions taken since the last reset (0 for fixed weights): one every
    /// `hold` steps.
    pub fn decisions(&self) -> u64 {
        self.decisions
    }

    /// The weights in force after the last [`Navigator::act`].
    pub fn weights(&self) -> SkillWeights {
        self.current
    }

    /// The action `(v, w)` for `obs`.
    pub fn act(&mut self, obs: &Observation) -> Result<[f32; 2], HrlError> {
        if let WeightSource::HighLevel {
            encoder,
            policy,
            hold,
            prior,
        } = &self.source
        {
            if self.steps_left == 0 {
                self.scratch.clear();
                encoder.encode_into(obs, None, &mut self.scratch)?;
                let w = policy.act_batch(&self.scratch, 1)?;
                let mut raw = [0.0; WEIGHT_COUNT];
                raw.copy_from_slice(&w);
                self.current = SkillWeights::decided(raw, prior.as_ref());
                self.steps_left = *hold;
                self.decisions += 1;
            }
            self.steps_left -= 1;
        }
        let actions = self
            .low
            .act_batch(&[obs], &[self.current], &mut self.scratch)?;
        Ok(actions[0])
    }
}

/// A trained baseline policy as a controller: keeps its own scan history.
#[derive(Debug, Clone)]
pub struct BaselineController {
    encoder: BaselineEncoder,
    policy: Arc<Policy>,
    history: Option<ScanHistory>,
    scratch: Vec<f32>,
}

impl BaselineController {
    /// Wraps a loaded policy; its layout must be the encoder's.
    pub fn new(encoder: BaselineEncoder, policy: Arc<Policy>) -> Result<Self, HrlError> {
        if policy.layout() != &encoder.layout() || policy.bounds().dim() != 2 {
            return Err(HrlError::Input(format!(
                "the policy's observation layout or action size is not {:?}'s",
                encoder.baseline()
            )));
        }
        Ok(Self {
            encoder,
            policy,
            history: None,
            scratch: Vec::new(),
        })
    }

    /// Loads a baseline policy file with the model card beside it.
    pub fn load(path: &Path, device: &sac::Device) -> Result<Self, HrlError> {
        let (card, policy) = ModelCard::load_policy(path, device)?;
        let encoder = card.baseline_encoder().map_err(|_| HrlError::Run {
            path: path.to_path_buf(),
            problem: format!("is a {} policy, expected LONG or GRING", card.stage),
        })?;
        Self::new(encoder, Arc::new(policy))
    }

    /// The baseline this policy is.
    pub fn baseline(&self) -> Baseline {
        self.encoder.baseline()
    }

    /// Forget the scan history (call at the start of every run).
    pub fn reset(&mut self) {
        self.history = None;
    }

    /// The action `(v, w)` for `obs`, the newest observation of the run.
    pub fn act(&mut self, obs: &Observation) -> Result<[f32; 2], HrlError> {
        match &mut self.history {
            Some(history) => self.encoder.observe(history, obs)?,
            None => self.history = Some(self.encoder.start(obs)?),
        }
        let history = self.history.as_ref().expect("set above");
        self.scratch.clear();
        self.encoder.encode_into(history, obs, &mut self.scratch)?;
        let action = self.policy.act_batch(&self.scratch, 1)?;
        Ok([action[0], action[1]])
    }
}
