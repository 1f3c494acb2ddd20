//! Time SAC gradient updates alone (no environment), as the Stable-Baselines3 peer script
//! does: a buffer of 10 000 random transitions, 50 warm-up updates, then the best of
//! `--rounds` rounds of `--updates` updates. Prints one JSON line.
//!
//! `cargo run --release -p sac --example update-bench -- --obs-dim 100 --hidden 256,256 --batch 256 --threads 1`

use std::time::Instant;

use clap::Parser;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sac::{DeviceChoice, ObsLayout, ReplayBuffer, Sac, SacConfig, Storage, UpdateOrder};

/// burn-flex allocates every tensor it makes; mimalloc reuses freed blocks where the system
/// allocator returns large ones to the kernel and faults them in again.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser, Debug)]
#[command(about = "Time SAC gradient updates")]
struct Args {
    /// Observation length.
    #[arg(long, default_value_t = 100)]
    obs_dim: usize,
    /// Hidden widths, comma-separated.
    #[arg(long, default_value = "256,256", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// Minibatch size.
    #[arg(long, default_value_t = 256)]
    batch: usize,
    /// CPU threads for the tensor kernels.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Update order: sequential (Stable-Baselines3's) or simultaneous (two threads).
    #[arg(long, default_value = "sequential")]
    update_order: UpdateOrder,
    /// Backend: flex, ndarray, cuda or wgpu.
    #[arg(long, default_value = "flex")]
    device: String,
    /// Timed updates per round.
    #[arg(long, default_value_t = 500)]
    updates: usize,
    /// Rounds; the best is reported.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
}

/// User + system CPU time of this process, from `/proc/self/stat` (Linux; 10 ms ticks).
/// On a shared machine it shows the cost of an update apart from waiting for a core.
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

const FILL: usize = 10_000;
const WARM_UP: usize = 50;
const ACT_DIM: usize = 2;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    sac::with_cpu_threads(args.threads, || run(&args).map_err(|e| e.to_string()))??;
    Ok(())
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let device = args.device.parse::<DeviceChoice>()?.device()?;
    let config = SacConfig {
        hidden: args.hidden.clone(),
        batch_size: args.batch,
        buffer_size: FILL,
        update_order: args.update_order,
        ..SacConfig::default()
    };
    let layout = ObsLayout::flat(args.obs_dim);
    let mut agent = Sac::new(
        &config,
        &layout,
        &[-1.0; ACT_DIM],
        &[1.0; ACT_DIM],
        &device,
        0,
    )?;
    let mut buffer = ReplayBuffer::new(FILL, &layout, ACT_DIM, Storage::F32)?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut normal = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| rng.sample::<f32, _>(rand_distr::StandardNormal))
            .collect()
    };
    for _ in 0..FILL {
        let (obs, next) = (normal(args.obs_dim), normal(args.obs_dim));
        let act: Vec<f32> = normal(ACT_DIM).iter().map(|x| x.clamp(-1.0, 1.0)).collect();
        let reward = normal(1)[0];
        buffer.push(&obs, &act, reward, &next, reward > 2.33)?;
    }
    for _ in 0..WARM_UP {
        agent.update(&buffer)?;
    }
    let mut best = f64::INFINITY;
    let mut best_cpu: Option<f64> = None;
    for _ in 0..args.rounds {
        let (start, cpu_start) = (Instant::now(), process_cpu_seconds());
        for _ in 0..args.updates {
            agent.update(&buffer)?;
        }
        best = best.min(start.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (cpu_start, process_cpu_seconds()) {
            best_cpu = Some(best_cpu.map_or(b - a, |c: f64| c.min(b - a)));
        }
    }
    let ms = 1000.0 * best / args.updates as f64;
    let cpu_ms = best_cpu.map(|c| (1e6 * c / args.updates as f64).round() / 1000.0);
    println!(
        "{}",
        serde_json::json!({
            "bench": "sac-update",
            "obs_dim": args.obs_dim,
            "hidden": args.hidden,
            "batch": args.batch,
            "threads": args.threads,
            "update_order": format!("{:?}", args.update_order).to_lowercase(),
            "device": args.device,
            "ms_per_update": (ms * 1000.0).round() / 1000.0,
            "updates_per_s": (1000.0 / ms * 10.0).round() / 10.0,
            "cpu_ms_per_update": cpu_ms,
            "timed_updates": args.updates,
            "rounds": args.rounds,
        })
    );
    Ok(())
}
