//! Hyperparameters of the learner, with their defaults, read from TOML.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SacError};

/// Hyperparameters of SAC. Defaults follow the EC-HRL paper's Table I where it gives a value
/// (learning rate of the high level, tau, batch, discount, buffer size) and SAC's usual
/// choices otherwise (Haarnoja et al. 2018; Stable-Baselines3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    /// Adam learning rate of the actor, the critics and the temperature (Table I: 3e-4 for
    /// the high level, 1e-4 for the low level).
    pub learning_rate: f64,
    /// Polyak coefficient of the target critics: `target <- (1 - tau) target + tau online`
    /// (Table I: 5e-4).
    pub tau: f64,
    /// Discount factor (Table I: 0.99).
    pub gamma: f64,
    /// Transitions per gradient step (Table I: 256).
    pub batch_size: usize,
    /// Replay buffer capacity in transitions (Table I: 5e6).
    pub buffer_size: usize,
    /// Widths of the hidden layers of the trunk of every network (default [256, 256]).
    pub hidden: Vec<usize>,
    /// Environment steps with uniformly random actions before the first update (default 1000).
    pub learning_starts: usize,
    /// Environment steps between two rounds of updates (default 1; the reference's low level
    /// uses 5).
    pub train_every: usize,
    /// Gradient steps per round of updates (default 1).
    pub updates_per_step: usize,
    /// Gradient steps between two Polyak updates of the targets (default 1).
    pub target_update_every: usize,
    /// Initial entropy temperature alpha (default 1.0, as Stable-Baselines3).
    pub initial_alpha: f64,
    /// Learn alpha so that the policy's entropy tracks `target_entropy` (default true).
    pub auto_alpha: bool,
    /// Target entropy; `None` means `-|A|` (default).
    pub target_entropy: Option<f64>,
    /// Lower clamp of the actor's log standard deviation (default -20).
    pub log_std_min: f64,
    /// Upper clamp of the actor's log standard deviation (default 2).
    pub log_std_max: f64,
    /// Adam epsilon (default 1e-8, as PyTorch).
    pub adam_epsilon: f64,
    /// Which critics the actor's loss goes through (default sequential).
    pub update_order: UpdateOrder,
}

/// The order of the critic and actor steps within one update.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpdateOrder {
    /// Critic step first, then the actor step through the updated critics, as
    /// Stable-Baselines3 and CleanRL do.
    #[default]
    Sequential,
    /// The actor's loss goes through the critics as they were before this update's critic
    /// step. The two steps then share no state and run at the same time on two threads;
    /// the results do not depend on the thread count.
    Simultaneous,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            tau: 5e-4,
            gamma: 0.99,
            batch_size: 256,
            buffer_size: 5_000_000,
            hidden: vec![256, 256],
            learning_starts: 1000,
            train_every: 1,
            updates_per_step: 1,
            target_update_every: 1,
            initial_alpha: 1.0,
            auto_alpha: true,
            target_entropy: None,
            log_std_min: -20.0,
            log_std_max: 2.0,
            adam_epsilon: 1e-8,
            update_order: UpdateOrder::Sequential,
        }
    }
}

impl std::str::FromStr for UpdateOrder {
    type Err = SacError;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "sequential" => Ok(Self::Sequential),
            "simultaneous" => Ok(Self::Simultaneous),
            other => Err(SacError::input(format!(
                "unknown update order `{other}`: expected sequential or simultaneous"
            ))),
        }
    }
}

/// The key a TOML error span points at: the span itself for an unknown key, the text
/// before `=` on its line for a bad value.
fn key_at(text: &str, span: std::ops::Range<usize>) -> String {
    let line_start = text[..span.start.min(text.len())]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let before = &text[line_start..span.start.min(text.len())];
    match before.split_once('=') {
        Some((key, _)) => key.trim().to_string(),
        None => text.get(span).unwrap_or_default().trim().to_string(),
    }
}

/// The largest batch a config may ask for.
pub const MAX_BATCH_SIZE: usize = 65_536;

/// The largest replay buffer a config may ask for (transitions).
pub const MAX_BUFFER_SIZE: usize = 50_000_000;

impl SacConfig {
    /// Parse and validate a TOML document; `source_name` (a file name) goes into errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        let config: Self = toml::from_str(text).map_err(|e| SacError::Config {
            source_name: source_name.to_string(),
            key: e.span().map_or_else(String::new, |span| key_at(text, span)),
            message: e.message().to_string(),
        })?;
        config.validate_named(source_name)?;
        Ok(config)
    }

    /// Read, parse and validate a TOML file.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| SacError::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Check every value; the error names the first bad key.
    pub fn validate(&self) -> Result<()> {
        self.validate_named("SacConfig")
    }

    fn validate_named(&self, source_name: &str) -> Result<()> {
        let bad = |key: &str, message: &str| {
            Err(SacError::Config {
                source_name: source_name.to_string(),
                key: key.to_string(),
                message: message.to_string(),
            })
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.learning_rate) {
            return bad("learning_rate", "must be a finite number > 0");
        }
        if !(positive(self.tau) && self.tau <= 1.0) {
            return bad("tau", "must lie in (0, 1]");
        }
        if !(self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma)) {
            return bad("gamma", "must lie in [0, 1)");
        }
        if self.batch_size == 0 {
            return bad("batch_size", "must be at least 1");
        }
        if self.buffer_size < self.batch_size {
            return bad("buffer_size", "must be at least batch_size");
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden", "needs at least one layer, every width at least 1");
        }
        if self.hidden.len() > crate::policy::MAX_HIDDEN_LAYERS
            || self
                .hidden
                .iter()
                .any(|&w| w > crate::policy::MAX_HIDDEN_WIDTH)
        {
            return bad(
                "hidden",
                &format!(
                    "at most {} layers of at most {} each",
                    crate::policy::MAX_HIDDEN_LAYERS,
                    crate::policy::MAX_HIDDEN_WIDTH
                ),
            );
        }
        if self.batch_size > MAX_BATCH_SIZE {
            return bad("batch_size", &format!("must be at most {MAX_BATCH_SIZE}"));
        }
        if self.buffer_size > MAX_BUFFER_SIZE {
            return bad("buffer_size", &format!("must be at most {MAX_BUFFER_SIZE}"));
        }
        if self.learning_rate > 1.0 {
            return bad("learning_rate", "must be at most 1");
        }
        for (key, value) in [
            ("train_every", self.train_every),
            ("updates_per_step", self.updates_per_step),
            ("target_update_every", self.target_update_every),
        ] {
            if value == 0 {
                return bad(key, "must be at least 1");
            }
        }
        if !positive(self.initial_alpha) {
            return bad("initial_alpha", "must be a finite number > 0");
        }
        if self.target_entropy.is_some_and(|h| !h.is_finite()) {
            return bad("target_entropy", "must be finite");
        }
        if !(self.log_std_min.is_finite()
            && self.log_std_max.is_finite()
            && self.log_std_min < self.log_std_max)
        {
            return bad("log_std_min", "must be finite and below log_std_max");
        }
        if !positive(self.adam_epsilon) {
            return bad("adam_epsilon", "must be a finite number > 0");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_partial_toml_fills_in() {
        SacConfig::default().validate().unwrap();
        let c = SacConfig::from_toml_str("tau = 0.005\nhidden = [64, 64]\n", "t.toml").unwrap();
        assert_eq!(c.tau, 0.005);
        assert_eq!(c.hidden, vec![64, 64]);
        assert_eq!(c.batch_size, 256);
        assert_eq!(c.update_order, UpdateOrder::Sequential);
        let c = SacConfig::from_toml_str("update_order = \"simultaneous\"\n", "t.toml").unwrap();
        assert_eq!(c.update_order, UpdateOrder::Simultaneous);
    }

    #[test]
    fn unknown_key_is_named() {
        let err = SacConfig::from_toml_str("tau = 0.01\nlearnig_rate = 1e-3\n", "sac.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("sac.toml") && err.contains("learnig_rate"),
            "{err}"
        );
    }

    #[test]
    fn bad_values_are_named() {
        for (text, key) in [
            ("gamma = 1.5", "gamma"),
            ("tau = 0.0", "tau"),
            ("batch_size = 0", "batch_size"),
            ("hidden = []", "hidden"),
            ("hidden = [100000, 100000]", "hidden"),
            ("hidden = [8, 8, 8, 8, 8, 8, 8, 8, 8]", "hidden"),
            ("learning_rate = 1e30", "learning_rate"),
            ("batch_size = 1000000", "batch_size"),
            ("buffer_size = 1000000000", "buffer_size"),
            ("train_every = 0", "train_every"),
            ("learning_rate = -1.0", "learning_rate"),
            ("update_order = \"parallel\"", "update_order"),
        ] {
            let err = SacConfig::from_toml_str(text, "sac.toml")
                .unwrap_err()
                .to_string();
            assert!(err.contains(&format!("`{key}`")), "{text}: {err}");
        }
        let err = SacConfig::from_toml_str("batch_size = \"big\"", "sac.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("batch_size"), "{err}");
    }
}
