//! The SAC learner: acting, and one gradient update written out loss by loss.
//!
//! One update (Haarnoja et al. 2018, "Soft Actor-Critic Algorithms and Applications"), in the
//! order Stable-Baselines3 uses:
//! 1. sample a minibatch;
//! 2. critic step ([`critic_step`]);
//! 3. actor step ([`actor_step`]) through the updated critics, or, with
//!    [`UpdateOrder::Simultaneous`], through the critics before step 2, on a second thread
//!    at the same time as step 2;
//! 4. temperature step on `log alpha` ([`Sac::temperature_step`]), with the log-density of
//!    step 3's sample (alpha in steps 2 and 3 is the value before this step);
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
use crate::config::{SacConfig, UpdateOrder};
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
        let pi_noise = Tensor::from_data(
            TensorData::new(self.normal_noise(b * a), [b, a]),
            &self.device,
        );
        let next_noise = Tensor::from_data(
            TensorData::new(self.normal_noise(b * a), [b, a]),
            &self.plain,
        );
        let t = self.to_device(&mut batch);
        self.batch = batch;
        let step = StepInputs {
            batch: &t,
            alpha: self.temperature.alpha(),
            config: &self.config,
        };

        // 1.-3. critic step, actor step (each samples its own a~ or a').
        let (critic, actor) = match self.config.update_order {
            UpdateOrder::Sequential => {
                let critic = critic_step(
                    &mut self.critics,
                    &mut self.critic_optim,
                    &self.targets,
                    &self.actor.valid(),
                    next_noise,
                    &step,
                )?;
                let fixed = self.critics.clone().no_grad();
                let actor = actor_step(
                    &mut self.actor,
                    &mut self.actor_optim,
                    &fixed,
                    pi_noise,
                    &step,
                )?;
                (critic, actor)
            }
            UpdateOrder::Simultaneous => {
                let next_actor = self.actor.valid();
                let fixed = self.critics.clone().no_grad();
                let critic_job = || {
                    critic_step(
                        &mut self.critics,
                        &mut self.critic_optim,
                        &self.targets,
                        &next_actor,
                        next_noise,
                        &step,
                    )
                };
                let actor_job = || {
                    actor_step(
                        &mut self.actor,
                        &mut self.actor_optim,
                        &fixed,
                        pi_noise,
                        &step,
                    )
                };
                // On a pool of one thread, `join` runs the two jobs one after the other.
                let (critic, actor) = rayon::join(critic_job, actor_job);
                (critic?, actor?)
            }
        };
        let alpha = step.alpha;

        // 4. temperature step, with the log-density of the actor step's sample.
        let alpha_loss = self.temperature_step(f64::from(actor.mean_log_prob));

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
            critic_loss: critic.loss,
            actor_loss: actor.loss,
            alpha: alpha as f32,
            alpha_loss: alpha_loss as f32,
            q_mean: critic.q_mean,
            entropy: -actor.mean_log_prob,
        };
        if [
            stats.critic_loss,
            stats.actor_loss,
            stats.q_mean,
            stats.entropy,
        ]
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
}

/// What both losses of one update read.
struct StepInputs<'a> {
    batch: &'a DeviceBatch,
    /// The temperature before this update's temperature step.
    alpha: f64,
    config: &'a SacConfig,
}

/// Figures of a critic step.
struct CriticFigures {
    loss: f32,
    q_mean: f32,
}

/// Figures of an actor step.
struct ActorFigures {
    loss: f32,
    mean_log_prob: f32,
}

/// Critic step. With `a' ~ pi(.|s')` from `next_actor` (off the tape) and the target
/// critics `Q'_k`,
///
/// `y = r + gamma (1 - terminated) (min_k Q'_k(s', a') - alpha log pi(a'|s'))`
/// `L_Q = 1/2 sum_k mean_batch (Q_k(s, a) - y)^2`
///
/// `y` is computed off the tape; one Adam step on the critics.
fn critic_step(
    critics: &mut Critics,
    optim: &mut Adam,
    targets: &Critics,
    next_actor: &Actor,
    next_noise: Tensor<2>,
    step: &StepInputs,
) -> Result<CriticFigures> {
    let t = step.batch;
    let (next_act, next_log_prob) = next_actor.sample(t.next_obs.clone(), next_noise);
    let next_q = targets.min_q(t.next_obs.clone(), next_act);
    let soft_value = next_q - next_log_prob.mul_scalar(step.alpha);
    let y = t.reward.clone() + t.not_terminated.clone() * soft_value.mul_scalar(step.config.gamma);
    let y = y.autodiff().unsqueeze_dim::<3>(0);

    let q = critics.forward(t.obs.clone(), t.act.clone());
    let q_mean = to_host(q.clone().detach().mean())?[0];
    let members = crate::nets::CRITICS as f64;
    let loss = (q - y).powi_scalar(2).mean().mul_scalar(0.5 * members);
    let loss_value = to_host(loss.clone().detach())?[0];
    let grads = GradientsParams::from_grads(loss.backward(), &*critics);
    *critics = optim.step(step.config.learning_rate, critics.clone(), grads);
    Ok(CriticFigures {
        loss: loss_value,
        q_mean,
    })
}

/// Actor step, through a reparameterised sample `a~ = tanh(mu(s) + sigma(s) eps)` and the
/// critics `fixed` (no gradient reaches their weights):
///
/// `L_pi = mean_batch [ alpha log pi(a~|s) - min_k Q_k(s, a~) ]`
///
/// One Adam step on the actor; also returns `mean_batch log pi(a~|s)` for the temperature.
fn actor_step(
    actor: &mut Actor,
    optim: &mut Adam,
    fixed: &Critics,
    noise: Tensor<2>,
    step: &StepInputs,
) -> Result<ActorFigures> {
    let obs = step.batch.obs.clone();
    let (act_pi, log_prob_pi) = actor.sample(obs.clone(), noise);
    let mean_log_prob = to_host(log_prob_pi.clone().detach().mean())?[0];
    let q_pi = fixed.min_q(obs, act_pi);
    let loss = (log_prob_pi.mul_scalar(step.alpha) - q_pi).mean();
    let loss_value = to_host(loss.clone().detach())?[0];
    let grads = GradientsParams::from_grads(loss.backward(), &*actor);
    *actor = optim.step(step.config.learning_rate, actor.clone(), grads);
    Ok(ActorFigures {
        loss: loss_value,
        mean_log_prob,
    })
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

    fn small_agent(seed: u64, update_order: UpdateOrder) -> (Sac, ReplayBuffer) {
        let config = SacConfig {
            hidden: vec![16, 16],
            batch_size: 32,
            buffer_size: 128,
            update_order,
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
        let (mut agent, buffer) = small_agent(0, UpdateOrder::Sequential);
        let mut batch = Batch::default();
        buffer.sample_into(&mut agent.rng, 32, &mut batch).unwrap();
        let t = agent.to_device(&mut batch);
        let step = StepInputs {
            batch: &t,
            alpha: 0.5,
            config: &agent.config.clone(),
        };
        let (actor0, critics0, targets0) = (
            params(&agent.actor),
            params(&agent.critics),
            params(&agent.targets),
        );

        let noise = |agent: &mut Sac, device: &Device| {
            Tensor::from_data(TensorData::new(agent.clone_noise(32), [32, 1]), device)
        };
        let (plain, device) = (agent.plain.clone(), agent.device.clone());
        let next_noise = noise(&mut agent, &plain);
        critic_step(
            &mut agent.critics,
            &mut agent.critic_optim,
            &agent.targets,
            &agent.actor.valid(),
            next_noise,
            &step,
        )
        .unwrap();
        let critics1 = params(&agent.critics);
        assert_eq!(params(&agent.actor), actor0, "critic step moved the actor");
        assert_ne!(critics1, critics0, "critic step did not move the critics");
        assert_eq!(params(&agent.targets), targets0);

        let pi_noise = noise(&mut agent, &device);
        let fixed = agent.critics.clone().no_grad();
        actor_step(
            &mut agent.actor,
            &mut agent.actor_optim,
            &fixed,
            pi_noise,
            &step,
        )
        .unwrap();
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
        let (mut agent, buffer) = small_agent(2, UpdateOrder::Sequential);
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

    /// 30 updates of a small agent on a pool of `threads` threads.
    fn thirty_updates(
        order: UpdateOrder,
        threads: usize,
    ) -> (Vec<UpdateStats>, f64, Vec<f32>, Vec<f32>) {
        crate::with_cpu_threads(threads, || {
            let (mut agent, buffer) = small_agent(7, order);
            let stats: Vec<UpdateStats> = (0..30).map(|_| agent.update(&buffer).unwrap()).collect();
            (
                stats,
                agent.alpha(),
                params(&agent.actor),
                params(&agent.targets),
            )
        })
        .unwrap()
    }

    #[test]
    fn updates_are_reproducible_and_move_alpha_down_from_high_entropy() {
        let (a, alpha, actor, targets) = thirty_updates(UpdateOrder::Sequential, 1);
        let (b, _, actor_b, targets_b) = thirty_updates(UpdateOrder::Sequential, 1);
        assert_eq!(a, b);
        assert_eq!((actor, targets), (actor_b, targets_b));
        // A fresh 1-D policy has entropy well above the target -1: alpha must fall.
        assert!(a[0].entropy > -1.0);
        assert!(alpha < 1.0, "alpha {alpha}");
        assert!(
            a.iter()
                .all(|s| s.critic_loss.is_finite() && s.actor_loss.is_finite())
        );
    }

    #[test]
    fn simultaneous_updates_do_not_depend_on_the_thread_count() {
        let one = thirty_updates(UpdateOrder::Simultaneous, 1);
        let two = thirty_updates(UpdateOrder::Simultaneous, 2);
        assert_eq!(one, two);
        // The first update's critic step is the same in both orders; its actor step reads
        // other critics, so the actors part.
        let sequential = thirty_updates(UpdateOrder::Sequential, 1);
        assert_eq!(one.0[0].critic_loss, sequential.0[0].critic_loss);
        assert_ne!(one.0[0].actor_loss, sequential.0[0].actor_loss);
        assert_ne!(one.2, sequential.2);
    }

    #[test]
    fn acting_checks_shapes_and_scales_to_bounds() {
        let (mut agent, _) = small_agent(1, UpdateOrder::Sequential);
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
