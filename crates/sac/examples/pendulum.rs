//! Train SAC on Pendulum-v1, evaluate the deterministic policy, print one JSON line.
//!
//! `cargo run --release -p sac --example pendulum -- --steps 20000 --seed 0 --threads 1`
//!
//! Hyperparameters are Stable-Baselines3's SAC defaults, with its peer script's
//! `learning_starts = 1000`. Evaluation: 10 episodes reset with `episode_rng(1000, i)`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use sac::envs::{Env, Pendulum};
use sac::{
    DeviceChoice, ObsLayout, ReplayBuffer, Sac, SacConfig, Storage, Trainer, UpdateOrder, evaluate,
};

/// burn-flex allocates every tensor it makes; mimalloc reuses freed blocks where the system
/// allocator returns large ones to the kernel and faults them in again.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser, Debug)]
#[command(about = "Train SAC on Pendulum-v1 and evaluate it")]
struct Args {
    /// Environment steps of training.
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Seed of the agent and of the training episodes.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// CPU threads for the tensor kernels.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Update order, sequential or simultaneous (overrides the configuration's).
    #[arg(long)]
    update_order: Option<UpdateOrder>,
    /// Backend: flex, ndarray, cuda or wgpu.
    #[arg(long, default_value = "flex")]
    device: String,
    /// Optional SAC configuration (TOML); defaults to Stable-Baselines3's settings.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the trained policy here.
    #[arg(long)]
    save_policy: Option<PathBuf>,
}

/// Stable-Baselines3's SAC defaults (and its peer script's learning_starts).
fn sb3_config() -> SacConfig {
    SacConfig {
        learning_rate: 3e-4,
        tau: 0.005,
        buffer_size: 1_000_000,
        learning_starts: 1000,
        ..SacConfig::default()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    sac::with_cpu_threads(args.threads, || run(&args).map_err(|e| e.to_string()))??;
    Ok(())
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let device = args.device.parse::<DeviceChoice>()?.device()?;
    let mut config = match &args.config {
        Some(path) => SacConfig::from_toml_file(path)?,
        None => sb3_config(),
    };
    if let Some(order) = args.update_order {
        config.update_order = order;
    }
    let mut env = Pendulum::new();
    let layout = ObsLayout::flat(env.obs_dim());
    let (low, high) = env.action_bounds();
    let mut agent = Sac::new(&config, &layout, &low, &high, &device, args.seed)?;
    let capacity = config.buffer_size.min(args.steps.max(1) as usize);
    let mut buffer = ReplayBuffer::new(capacity, &layout, low.len(), Storage::F32)?;

    let start = Instant::now();
    let mut trainer = Trainer::new(Pendulum::new(), args.seed);
    let mut episodes = Vec::new();
    trainer.run(&mut agent, &mut buffer, args.steps, |r| {
        episodes.push(r);
        if episodes.len().is_multiple_of(10) {
            eprintln!("episode {}: return {r:.1}", episodes.len());
        }
    })?;
    let train_seconds = start.elapsed().as_secs_f64();

    let policy = agent.policy();
    if let Some(path) = &args.save_policy {
        agent.save_actor(path)?;
    }
    let returns = evaluate(&policy, &mut env, 10, 1000)?;
    let mean = returns.iter().sum::<f32>() / returns.len() as f32;
    let std =
        (returns.iter().map(|r| (r - mean).powi(2)).sum::<f32>() / returns.len() as f32).sqrt();
    println!(
        "{}",
        serde_json::json!({
            "task": "pendulum",
            "steps": args.steps,
            "seed": args.seed,
            "threads": args.threads,
            "update_order": format!("{:?}", config.update_order).to_lowercase(),
            "device": args.device,
            "train_seconds": (train_seconds * 100.0).round() / 100.0,
            "steps_per_s": (args.steps as f64 / train_seconds * 10.0).round() / 10.0,
            "updates": agent.counters().updates,
            "eval_mean_return": (mean as f64 * 100.0).round() / 100.0,
            "eval_std_return": (std as f64 * 100.0).round() / 100.0,
        })
    );
    Ok(())
}
