//! The entropy temperature alpha, learnt as `log alpha` with a scalar Adam.
//!
//! The loss is linear in `log alpha` with a gradient that is one number per update, so the
//! temperature lives on the host: no tensor, no tape, and the same steps as PyTorch's Adam.

use serde::{Deserialize, Serialize};

use crate::config::SacConfig;

/// `log alpha`, its target entropy and its Adam moments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Temperature {
    pub(crate) log_alpha: f64,
    pub(crate) target_entropy: f64,
    /// Adam first and second moments and step count.
    pub(crate) m: f64,
    pub(crate) v: f64,
    pub(crate) t: u64,
    beta1: f64,
    beta2: f64,
    epsilon: f64,
}

impl Temperature {
    pub(crate) fn new(config: &SacConfig, target_entropy: f64) -> Self {
        Self {
            log_alpha: config.initial_alpha.ln(),
            target_entropy,
            m: 0.0,
            v: 0.0,
            t: 0,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: config.adam_epsilon,
        }
    }

    pub(crate) fn alpha(&self) -> f64 {
        self.log_alpha.exp()
    }

    /// One Adam step on `J(log alpha) = -log alpha * (mean_log_prob + H_target)`; returns `J`
    /// before the step.
    pub(crate) fn step(&mut self, mean_log_prob: f64, lr: f64) -> f64 {
        let slack = mean_log_prob + self.target_entropy;
        let loss = -self.log_alpha * slack;
        let grad = -slack;
        self.t += 1;
        self.m = self.beta1 * self.m + (1.0 - self.beta1) * grad;
        self.v = self.beta2 * self.v + (1.0 - self.beta2) * grad * grad;
        let m_hat = self.m / (1.0 - self.beta1.powi(self.t as i32));
        let v_hat = self.v / (1.0 - self.beta2.powi(self.t as i32));
        self.log_alpha -= lr * m_hat / (v_hat.sqrt() + self.epsilon);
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
        assert!((one.log_alpha + 1e-3).abs() < 1e-9, "{}", one.log_alpha);
    }
}
