//! Steps per second of `nav_sim::env::NavEnv` called straight from Rust, with the same loop
//! as the Python benchmark (`python/examples/bench_steps.py`): a fixed cycle of commands,
//! a reset with the next seed whenever an episode ends, the reward weighted as the Python
//! env does. Prints one JSON line.
//!
//! ```sh
//! cargo run --release -p ec-hrl-nav-py --example step_rate -- --steps 20000 [--scenario configs/scenarios/corridor.toml]
//! ```

use std::path::PathBuf;
use std::time::Instant;

use ec_hrl_nav_py::source::{env_config, env_source};
use nav_sim::env::NavEnv;

/// The command cycle both benchmarks drive with (v, w).
pub const COMMANDS: [[f32; 2]; 4] = [[0.5, 0.0], [0.4, 0.3], [0.3, -0.3], [0.5, 0.1]];

fn main() -> Result<(), String> {
    let mut steps = 20_000_usize;
    let mut scenario: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--steps" => steps = value()?.parse().map_err(|e| format!("--steps: {e}"))?,
            "--scenario" => scenario = Some(PathBuf::from(value()?)),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let config = env_config(None, None)?;
    let source = env_source(scenario.as_deref(), &config)?;
    let mut env = NavEnv::new(config, source).map_err(|e| e.to_string())?;
    let weights = [0.1_f32; 5];
    let mut seed = 0;
    env.reset(seed).map_err(|e| e.to_string())?;
    let (mut resets, mut total) = (0, 0.0_f64);
    let start = Instant::now();
    for k in 0..steps {
        let step = env
            .step(COMMANDS[k % COMMANDS.len()])
            .map_err(|e| e.to_string())?;
        total += f64::from(step.reward.weighted(weights));
        if step.terminated || step.truncated {
            seed += 1;
            resets += 1;
            env.reset(seed).map_err(|e| e.to_string())?;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{{\"runner\": \"rust NavEnv\", \"source\": \"{}\", \"steps\": {steps}, \"resets\": {resets}, \"seconds\": {seconds:.4}, \"steps_per_s\": {:.0}, \"reward_sum\": {total:.3}}}",
        scenario.map_or("training_maps".into(), |p| p.display().to_string()),
        steps as f64 / seconds
    );
    Ok(())
}
