//! The low level on its own under fixed skill weights: success, collision and how it drives
//! (speed, turning, clearance) on held-out training maps, one Markdown row per weight vector.
//!
//! `cargo run --release -p bench --example low_level_behaviour -- [MODELS_DIR] [RUNS] [SEED]`
//!
//! Defaults: `models`, 100 runs, seed 1000 (training draws its maps from seed 0's streams, so
//! these maps are held out). Episodes follow `configs/low_level.toml`'s environment: a crash
//! ends the run, as in training.

use bench::behaviour::summarise_driving;
use bench::learned::LearnedFactory;
use bench::navsim::ScenarioEnv;
use bench::protocol::Protocol;
use bench::runner::{EvalConfig, evaluate};
use hrl::config::TrainConfig;
use hrl::controller::{LowLevelController, Navigator};
use hrl::weights::SkillWeights;
use std::path::{Path, PathBuf};

/// The weight vectors studied: a middle setting, then one weight at a time pushed to its
/// ends (order: collision, progress, speed, smoothness, safety).
const PRESETS: [(&str, [f32; 5]); 9] = [
    ("middle", [0.1, 0.1, 0.1, 0.1, 0.1]),
    ("collision 0", [0.0, 0.1, 0.1, 0.1, 0.1]),
    ("collision 0.2", [0.2, 0.1, 0.1, 0.1, 0.1]),
    ("progress 0.2", [0.1, 0.2, 0.1, 0.1, 0.1]),
    ("speed 0", [0.1, 0.1, 0.0, 0.1, 0.1]),
    ("speed 0.2", [0.1, 0.1, 0.2, 0.1, 0.1]),
    ("smoothness 0.2", [0.1, 0.1, 0.1, 0.2, 0.1]),
    ("safety 0", [0.1, 0.1, 0.1, 0.1, 0.0]),
    ("safety 0.2", [0.1, 0.1, 0.1, 0.1, 0.2]),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let models = PathBuf::from(args.first().map_or("models", String::as_str));
    let runs: usize = match args.get(1) {
        Some(text) => text.parse().map_err(|e| format!("RUNS {text:?}: {e}"))?,
        None => 100,
    };
    let seed: u64 = match args.get(2) {
        Some(text) => text.parse().map_err(|e| format!("SEED {text:?}: {e}"))?,
        None => 1000,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let train = TrainConfig::from_file(&root.join("configs/low_level.toml"))?;
    let env_config = train.env.clone();
    let dt = env_config.dt;
    let near_m = env_config.reward.safety_margin;
    let device = sac::DeviceChoice::Flex.device()?;
    let low = LowLevelController::load(&models.join("low_level.policy"), &device)?;
    let config = EvalConfig {
        runs,
        seed,
        protocol: Protocol::Strict,
        max_steps: u32::try_from(env_config.max_steps)?,
    };
    println!("Low level alone, {runs} held-out training maps (seed {seed}), a crash ends the run.");
    println!("Weights are [collision, progress, speed, smoothness, safety].\n");
    println!(
        "| setting | weights | success | collision | timeout | speed (m/s) | turn (rad/s) | clearance (m) | steps under {near_m} m |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, weights) in PRESETS {
        let navigator = Navigator::with_fixed_weights(low.clone(), SkillWeights(weights));
        let factory = LearnedFactory::new(navigator);
        let make_env = || ScenarioEnv::training_maps(env_config.clone());
        let records = evaluate(&make_env, &factory, &config, &|| {})?;
        let s = summarise_driving(&records, dt, near_m);
        println!(
            "| {name} | {weights:?} | {:.0} % | {:.0} % | {:.0} % | {:.3} | {:.3} | {:.2} | {:.0} % |",
            100.0 * s.success_rate,
            100.0 * s.collision_rate,
            100.0 * s.timeout_rate,
            s.mean_speed_mps,
            s.mean_turn_rate,
            s.mean_clearance_m,
            100.0 * s.near_fraction,
        );
    }
    Ok(())
}
