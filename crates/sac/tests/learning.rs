//! SAC learns Pendulum-v1 on a small budget: its deterministic policy beats a random one.

use rand::{RngExt, SeedableRng};
use sac::envs::{Env, Pendulum};
use sac::{
    DeviceChoice, ObsLayout, ReplayBuffer, Sac, SacConfig, Storage, Trainer, episode_rng, evaluate,
};

/// Training budget in environment steps.
const STEPS: u64 = 4000;

fn random_policy_mean_return(episodes: u64) -> f32 {
    let mut env = Pendulum::new();
    let mut rng = rand_chacha::ChaCha8Rng::from_seed([7; 32]);
    let mut total = 0.0;
    for episode in 0..episodes {
        env.reset(&mut episode_rng(1000, episode));
        loop {
            let step = env.step(&[rng.random_range(-2.0..2.0)]);
            total += step.reward;
            if step.truncated || step.terminated {
                break;
            }
        }
    }
    total / episodes as f32
}

#[test]
fn pendulum_return_rises_well_above_random() {
    let config = SacConfig {
        hidden: vec![64, 64],
        batch_size: 64,
        buffer_size: 10_000,
        learning_starts: 500,
        learning_rate: 1e-3,
        tau: 0.01,
        ..SacConfig::default()
    };
    let env = Pendulum::new();
    let layout = ObsLayout::flat(env.obs_dim());
    let (low, high) = env.action_bounds();
    let device = DeviceChoice::Flex.device().unwrap();
    let mut agent = Sac::new(&config, &layout, &low, &high, &device, 0).unwrap();
    let mut buffer = ReplayBuffer::new(10_000, &layout, 1, Storage::F32).unwrap();
    Trainer::new(Pendulum::new(), 0)
        .run(&mut agent, &mut buffer, STEPS, |_| {})
        .unwrap();
    let returns = evaluate(&agent.policy(), &mut Pendulum::new(), 10, 1000).unwrap();
    let trained = returns.iter().sum::<f32>() / returns.len() as f32;
    let random = random_policy_mean_return(10);
    eprintln!("random {random:.1}, trained {trained:.1}");
    assert!(
        trained > random + 400.0,
        "trained mean return {trained:.1} vs random {random:.1}"
    );
}
