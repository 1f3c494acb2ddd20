//! The SAC learner: acting, and one gradient update written out loss by loss.
//!
//! One update (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications"), in the
//! order Stable-Baselines3 uses:
//! 1. sample a minibatch and an action `a~ ~ pi(.|s)` with its log-density (kept on the tape);
//! 2. temperature step on `log alpha` ([`Sac::temperature_step`]);
//! 3. critic step ([`Sac::critic_step`]);
//! 4. actor step through the updated critics ([`Sac::actor_step`]);
//! 5. Polyak update of the target critics ([`crate::polyak`]).

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::buffer::{Batch, ReplayBuffer};
use crate::config::SacConfig;
use crate::error::{Result, SacError};
use crate::layout::ObsLayout;
use crate::nets::{Actor, Critics};
use crate::policy::{self, ActionBounds, Mode, PolicySpec, to_host};
use crate::polyak::polyak_update;
use crate::temperature::Temperature;

/// Figures of one update, for logging.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    /// `L_Q`, the critics' soft Bellman error.
    pub critic_loss: f32,
    /// `L_pi`, the actor's loss.
    pub actor_loss: f32,
    /// The temperature used in this update.
    pub alpha: f32,
    /// `J(alpha)`, the temperature loss (0 with a fixed temperature).
    pub alpha_loss: f32,
    /// Mean of `Q_k(s, a)` over critics and batch.
    pub q_mean: f32,
    /// Estimated policy entropy, `-mean log pi(a~|s)`.
    pub entropy: f32,
}

/// Progress counters, saved in checkpoints.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counters {
    /// Environment steps taken (kept by the training loop).
    pub env_steps: u64,
    /// Episodes started (kept by the training loop).
    pub episodes: u64,
    /// Gradient updates done.
    pub updates: u64,
}

/// A minibatch on the device: what the three losses read.
struct DeviceBatch {
    /// `[1, B, stored_dim]`, on the autodiff device (no gradient).
    obs: Tensor<3>,
    /// `[B, A]` in `[-1, 1]`, on the autodiff device.
    act: Tensor<2>,
    /// `[1, B, stored_dim]`, on the plain device.
    next_obs: Tensor<3>,
    /// `[B, 1]`, on the plain device.
    reward: Tensor<2>,
    /// `[B, 1]`: 1 where the episode goes on, 0 where it terminated.
    not_terminated: Tensor<2>,
}

/// A SAC agent: actor, twin critics with targets, temperature, optimisers and RNG.
pub struct Sac {
    pub(crate) config: SacConfig,
    pub(crate) layout: ObsLayout,
    pub(crate) bounds: ActionBounds,
    /// The autodiff device (parameters live here).
    pub(crate) device: Device,
    /// The same device without autodiff (targets, acting).
    pub(crate) plain: Device,
    pub(crate) actor: Actor,
    pub(crate) critics: Critics,
    pub(crate) targets: Critics,
    pub(crate) actor_optim: Adam,
    pub(crate) critic_optim: Adam,
    pub(crate) temperature: Temperature,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) counters: Counters,
    batch: Batch,
}

impl std::fmt::Debug for Sac {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sac")
            .field("config", &self.config)
            .field("layout", &self.layout)
            .field("bounds", &self.bounds)
            .field("counters", &self.counters)
            .field("alpha", &self.alpha())
            .finish_non_exhaustive()
    }
}

impl Sac {
    /// A fresh agent. All randomness (initial weights, exploration noise, minibatches) comes
    /// from one ChaCha8 stream seeded with `seed`.
    pub fn new(
        config: &SacConfig,
        layout: &ObsLayout,
        action_low: &[f32],
        action_high: &[f32],
        device: &Device,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        layout.validate()?;
        let bounds = ActionBounds::new(action_low, action_high)?;
        let plain = device.clone().without_autodiff();
        let device = plain.clone().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let log_std_range = (config.log_std_min, config.log_std_max);
        let a = bounds.dim();
        let actor = Actor::new(layout, a, &config.hidden, log_std_range, &device, &mut rng);
        let critics = Critics::new(layout, a, &config.hidden, &device, &mut rng);
        let targets = critics.valid();
        let target_entropy = config.target_entropy.unwrap_or(-(a as f64));
        Ok(Self {
            config: config.clone(),
            layout: layout.clone(),
            bounds,
            device,
            plain,
            actor,
            critics,
            targets,
            actor_optim: Adam::new(config.adam_epsilon),
            critic_optim: Adam::new(config.adam_epsilon),
            temperature: Temperature::new(config, target_entropy),
            rng,
            counters: Counters::default(),
            batch: Batch::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The observation layout.
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// The action bounds.
    pub fn bounds(&self) -> &ActionBounds {
        &self.bounds
    }

    /// Progress counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Mutable progress counters, for a training loop that counts its steps and episodes.
    pub fn counters_mut(&mut self) -> &mut Counters {
        &mut self.counters
    }

    /// The current temperature alpha.
    pub fn alpha(&self) -> f64 {
        self.temperature.alpha()
    }

    /// Actions for `n` raw observations (`obs` is `n * raw_dim`, row-major): `n * act_dim`
    /// values scaled to the bounds. Stochastic mode draws its noise from the agent's RNG.
    pub fn act_batch(&mut self, obs: &[f32], n: usize, mode: Mode) -> Result<Vec<f32>> {
        let noise = match mode {
            Mode::Deterministic => None,
            Mode::Stochastic => Some(self.normal_noise(n * self.bounds.dim())),
        };
        let actor = self.actor.valid();
        policy::act(
            &actor,
            &self.layout,
            &self.bounds,
            obs,
            n,
            noise,
            &self.plain,
        )
    }

    /// `n` actions uniform in the bounds (exploration before learning starts).
    pub fn random_actions(&mut self, n: usize) -> Vec<f32> {
        let a = self.bounds.dim();
        (0..n * a)
            .map(|i| {
                let (l, h) = (self.bounds.low[i % a], self.bounds.high[i % a]);
                self.rng.random_range(l..h)
            })
            .collect()
    }

    /// The deterministic policy alone, for evaluation or shipping.
    pub fn policy(&self) -> policy::Policy {
        policy::Policy::from_parts(self.actor.valid(), self.policy_spec(), self.plain.clone())
    }

    pub(crate) fn policy_spec(&self) -> PolicySpec {
        PolicySpec {
            layout: self.layout.clone(),
            bounds: self.bounds.clone(),
            hidden: self.config.hidden.clone(),
            log_std_range: (self.config.log_std_min, self.config.log_std_max),
        }
    }

    fn normal_noise(&mut self, len: usize) -> Vec<f32> {
        (0..len).map(|_| self.rng.sample(StandardNormal)).collect()
    }

    /// One gradient update on a minibatch sampled from `buffer`.
    pub fn update(&mut self, buffer: &ReplayBuffer) -> Result<UpdateStats> {
        if buffer.layout() != &self.layout || buffer.act_dim() != self.bounds.dim() {
            return Err(SacError::input(
                "update: the buffer's layout or action size differs from the agent's",
            ));
        }
        let b = self.config.batch_size;
        let mut batch = std::mem::take(&mut self.batch);
        buffer.sample_into(&mut self.rng, b, &mut batch)?;
        let a = self.bounds.dim();
        let pi_noise = self.normal_noise(b * a);
        let next_noise = self.normal_noise(b * a);
        let t = self.to_device(&mut batch);
        self.batch = batch;

        // 1. a~ = tanh(mu(s) + sigma(s) eps), log pi(a~|s), on the actor's tape.
        let noise = Tensor::from_data(TensorData::new(pi_noise, [b, a]), &self.device);
        let (act_pi, log_prob_pi) = self.actor.sample(t.obs.clone(), noise);
        let mean_log_prob = to_host(log_prob_pi.clone().detach().mean())?[0];
        let alpha = self.temperature.alpha();

        // 2.-4. the three steps.
        let alpha_loss = self.temperature_step(f64::from(mean_log_prob));
        let (critic_loss, q_mean) = self.critic_step(&t, next_noise, alpha)?;
        let actor_loss = self.actor_step(t.obs, act_pi, log_prob_pi, alpha)?;

        // 5. target <- (1 - tau) target + tau online.
        self.counters.updates += 1;
        if self
            .counters
            .updates
            .is_multiple_of(self.config.target_update_every as u64)
        {
            self.targets = polyak_update(&self.critics, self.targets.clone(), self.config.tau);
        }
        let stats = UpdateStats {
            critic_loss,
            actor_loss,
            alpha: alpha as f32,
            alpha_loss: alpha_loss as f32,
            q_mean,
            entropy: -mean_log_prob,
        };
        if [critic_loss, actor_loss, q_mean, stats.entropy]
            .iter()
            .any(|x| !x.is_finite())
        {
            return Err(SacError::input(format!(
                "update {}: non-finite loss ({stats:?}); check rewards and observations",
                self.counters.updates
            )));
        }
        Ok(stats)
    }

    fn to_device(&self, batch: &mut Batch) -> DeviceBatch {
        let (b, d) = (batch.len, self.layout.stored_dim());
        self.bounds.unscale(&mut batch.act);
        let not_terminated = batch
            .terminated
            .iter()
            .map(|t| 1.0 - t)
            .collect::<Vec<f32>>();
        let tensor3 = |v: &[f32], device: &Device| {
            Tensor::from_data(TensorData::new(v.to_vec(), [1, b, d]), device)
        };
        let column = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, [b, 1]), &self.plain);
        DeviceBatch {
            obs: tensor3(&batch.obs, &self.device),
            act: Tensor::from_data(
                TensorData::new(batch.act.clone(), [b, self.bounds.dim()]),
                &self.device,
            ),
            next_obs: tensor3(&batch.next_obs, &self.plain),
            reward: column(batch.reward.clone()),
            not_terminated: column(not_terminated),
        }
    }

    /// Temperature step. With `log alpha` as the variable,
    ///
    /// `J(alpha) = E_s[ -log alpha * (log pi(a~|s) + H_target) ]`,
    /// `dJ/d log alpha = -(E[log pi(a~|s)] + H_target)`:
    ///
    /// alpha falls while the entropy `-E[log pi]` is above the target and rises below it.
    /// Returns `J`.
    fn temperature_step(&mut self, mean_log_prob: f64) -> f64 {
        if !self.config.auto_alpha {
            return 0.0;
        }
        self.temperature
            .step(mean_log_prob, self.config.learning_rate)
    }

    /// Critic step. With `a' ~ pi(.|s')` and the target critics `Q'_k`,
    ///
    /// `y = r + gamma (1 - terminated) (min_k Q'_k(s', a') - alpha log pi(a'|s'))`
    /// `L_Q = 1/2 sum_k mean_batch (Q_k(s, a) - y)^2`
    ///
    /// `y` is computed off the tape. Returns `L_Q` and the mean of `Q_k(s, a)`.
    fn critic_step(
        &mut self,
        t: &DeviceBatch,
        next_noise: Vec<f32>,
        alpha: f64,
    ) -> Result<(f32, f32)> {
        let (b, a) = (self.config.batch_size, self.bounds.dim());
        let noise = Tensor::from_data(TensorData::new(next_noise, [b, a]), &self.plain);
        let (next_act, next_log_prob) = self.actor.valid().sample(t.next_obs.clone(), noise);
        let next_q = self.targets.min_q(t.next_obs.clone(), next_act);
        let soft_value = next_q - next_log_prob.mul_scalar(alpha);
        let y =
            t.reward.clone() + t.not_terminated.clone() * soft_value.mul_scalar(self.config.gamma);
        let y = y.autodiff().unsqueeze_dim::<3>(0);

        let q = self.critics.forward(t.obs.clone(), t.act.clone());
        let q_mean = to_host(q.clone().detach().mean())?[0];
        let critics = crate::nets::CRITICS as f64;
        let loss = (q - y).powi_scalar(2).mean().mul_scalar(0.5 * critics);
        let loss_value = to_host(loss.clone().detach())?[0];
        let grads = GradientsParams::from_grads(loss.backward(), &self.critics);
        self.critics =
            self.critic_optim
                .step(self.config.learning_rate, self.critics.clone(), grads);
        Ok((loss_value, q_mean))
    }

    /// Actor step, through the reparameterised sample `a~` and the updated critics (whose
    /// weights are held fixed here):
    ///
    /// `L_pi = mean_batch [ alpha log pi(a~|s) - min_k Q_k(s, a~) ]`
    fn actor_step(
        &mut self,
        obs: Tensor<3>,
        act_pi: Tensor<2>,
        log_prob_pi: Tensor<2>,
        alpha: f64,
    ) -> Result<f32> {
        let critics = self.critics.clone().no_grad();
        let q_pi = critics.min_q(obs, act_pi);
        let loss = (log_prob_pi.mul_scalar(alpha) - q_pi).mean();
        let loss_value = to_host(loss.clone().detach())?[0];
        let grads = GradientsParams::from_grads(loss.backward(), &self.actor);
        self.actor = self
            .actor_optim
            .step(self.config.learning_rate, self.actor.clone(), grads);
        Ok(loss_value)
    }
}

#[cfg(test)]
mod tests {
    use burn::module::{ModuleVisitor, Param};

    use super::*;
    use crate::buffer::Storage;

    /// All float parameters of a module, flattened.
    fn params<M: Module>(m: &M) -> Vec<f32> {
        struct Flat(Vec<f32>);
        impl ModuleVisitor for Flat {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                self.0.extend(to_host(p.val()).unwrap());
            }
        }
        let mut flat = Flat(Vec::new());
        m.visit(&mut flat);
        flat.0
    }

    fn small_agent(seed: u64) -> (Sac, ReplayBuffer) {
        let config = SacConfig {
            hidden: vec![16, 16],
            batch_size: 32,
            buffer_size: 128,
            ..SacConfig::default()
        };
        let layout = ObsLayout::flat(3);
        let agent = Sac::new(&config, &layout, &[-2.0], &[2.0], &Device::flex(), seed).unwrap();
        let mut buffer = ReplayBuffer::new(128, &layout, 1, Storage::F32).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        for i in 0..100 {
            let obs: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let next: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
            let act = [rng.random_range(-2.0..2.0)];
            buffer
                .push(&obs, &act, -obs[0].abs(), &next, i % 17 == 0)
                .unwrap();
        }
        (agent, buffer)
    }

    #[test]
    fn each_step_changes_only_its_own_network() {
        let (mut agent, buffer) = small_agent(0);
        let mut batch = Batch::default();
        buffer.sample_into(&mut agent.rng, 32, &mut batch).unwrap();
        let t = agent.to_device(&mut batch);
        let (actor0, critics0, targets0) = (
            params(&agent.actor),
            params(&agent.critics),
            params(&agent.targets),
        );

        let noise = agent.clone_noise(32);
        agent.critic_step(&t, noise, 0.5).unwrap();
        let critics1 = params(&agent.critics);
        assert_eq!(params(&agent.actor), actor0, "critic step moved the actor");
        assert_ne!(critics1, critics0, "critic step did not move the critics");
        assert_eq!(params(&agent.targets), targets0);

        let noise = Tensor::from_data(
            TensorData::new(agent.clone_noise(32), [32, 1]),
            &agent.device,
        );
        let (act, log_prob) = agent.actor.sample(t.obs.clone(), noise);
        agent.actor_step(t.obs, act, log_prob, 0.5).unwrap();
        assert_eq!(
            params(&agent.critics),
            critics1,
            "actor step moved the critics"
        );
        assert_ne!(
            params(&agent.actor),
            actor0,
            "actor step did not move the actor"
        );
        assert_eq!(params(&agent.targets), targets0);
    }

    #[test]
    fn actor_loss_computes_no_critic_weight_gradients() {
        let (mut agent, buffer) = small_agent(2);
        let mut batch = Batch::default();
        buffer.sample_into(&mut agent.rng, 32, &mut batch).unwrap();
        let t = agent.to_device(&mut batch);
        let noise = Tensor::from_data(
            TensorData::new(agent.clone_noise(32), [32, 1]),
            &agent.device,
        );
        let (act, _) = agent.actor.sample(t.obs.clone(), noise);
        let q = agent.critics.clone().no_grad().min_q(t.obs, act);
        let mut grads = q.mean().backward();
        assert!(GradientsParams::from_module(&mut grads, &agent.critics).is_empty());
        assert!(!GradientsParams::from_module(&mut grads, &agent.actor).is_empty());
    }

    impl Sac {
        fn clone_noise(&mut self, n: usize) -> Vec<f32> {
            self.normal_noise(n)
        }
    }

    #[test]
    fn updates_are_reproducible_and_move_alpha_down_from_high_entropy() {
        let run = || {
            let (mut agent, buffer) = small_agent(7);
            let stats: Vec<UpdateStats> = (0..30).map(|_| agent.update(&buffer).unwrap()).collect();
            (stats, agent.alpha(), params(&agent.targets))
        };
        let (a, alpha, targets) = run();
        let (b, _, targets_b) = run();
        assert_eq!(a, b);
        assert_eq!(targets, targets_b);
        // A fresh 1-D policy has entropy well above the target -1: alpha must fall.
        assert!(a[0].entropy > -1.0);
        assert!(alpha < 1.0, "alpha {alpha}");
        assert!(
            a.iter()
                .all(|s| s.critic_loss.is_finite() && s.actor_loss.is_finite())
        );
    }

    #[test]
    fn acting_checks_shapes_and_scales_to_bounds() {
        let (mut agent, _) = small_agent(1);
        assert!(agent.act_batch(&[0.0; 5], 2, Mode::Deterministic).is_err());
        assert!(
            agent
                .act_batch(&[0.0, f32::NAN, 0.0], 1, Mode::Deterministic)
                .is_err()
        );
        let acts = agent.act_batch(&[0.1; 30], 10, Mode::Stochastic).unwrap();
        assert_eq!(acts.len(), 10);
        assert!(acts.iter().all(|a| (-2.0..=2.0).contains(a)));
        let det = agent.act_batch(&[0.1; 6], 2, Mode::Deterministic).unwrap();
        assert_eq!(det[0], det[1]);
    }
}
