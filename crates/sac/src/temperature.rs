//! The entropy temperature alpha, learnt as `log alpha` with a scalar Adam.
//!
//! The loss is linear in `log alpha` with a gradient that is one number per update, so the
//! temperature lives on the host: no tensor, no tape, and the networks' Adam on one value.

use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::config::SacConfig;

/// `log alpha`, its target entropy and its optimiser (the networks' Adam, on one value, as
/// PyTorch steps a one-element `log_alpha` tensor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Temperature {
    pub(crate) log_alpha: f32,
    pub(crate) target_entropy: f64,
    adam: Adam,
}

impl Temperature {
    pub(crate) fn new(config: &SacConfig, target_entropy: f64) -> Self {
        Self {
            log_alpha: config.initial_alpha.ln() as f32,
            target_entropy,
            adam: Adam::new(config.adam_epsilon),
        }
    }

    pub(crate) fn alpha(&self) -> f64 {
        f64::from(self.log_alpha).exp()
    }

    /// One Adam step on `J(log alpha) = -log alpha * (mean_log_prob + H_target)`; returns `J`
    /// before the step.
    pub(crate) fn step(&mut self, mean_log_prob: f64, lr: f64) -> f64 {
        let slack = mean_log_prob + self.target_entropy;
        let loss = -f64::from(self.log_alpha) * slack;
        let mut p = [self.log_alpha];
        self.adam.step_host(lr, &mut p, &[-slack as f32]);
        self.log_alpha = p[0];
        loss
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_moves_towards_the_target_entropy() {
        let config = SacConfig::default();
        // Entropy 3 above a target of -1 (log pi = -3): alpha must fall.
        let mut hot = Temperature::new(&config, -1.0);
        for _ in 0..10 {
            hot.step(-3.0, 1e-2);
        }
        assert!(hot.alpha() < 0.95, "{}", hot.alpha());
        // Entropy below the target (log pi = 2 > 1): alpha must rise.
        let mut cold = Temperature::new(&config, -1.0);
        for _ in 0..10 {
            cold.step(2.0, 1e-2);
        }
        assert!(cold.alpha() > 1.05, "{}", cold.alpha());
        // Adam's first step moves by the learning rate.
        let mut one = Temperature::new(&config, 0.0);
        one.step(-1.0, 1e-3);
        assert!((one.log_alpha + 1e-3).abs() < 1e-6, "{}", one.log_alpha);
    }
}
