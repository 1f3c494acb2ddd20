//! Drives one episode of `nav_sim::env::NavEnv` with a learned method of `nav-eval`, built
//! as `nav-eval` builds it (`nav_cli::methods::Method::load` with the default options), and
//! prints each step's command and the robot's pose before it as the bit patterns of their
//! `f32` values, one JSON object per line: the reference the Python navigator's parity test
//! (`python/tests/test_policy.py`) compares `Navigator.from_models` against.
//!
//! ```sh
//! cargo run --release -p ec-hrl-nav-py --example method_actions -- --method ec-hrl-memory \
//!     --models models/memory --seed 3 --steps 60 [--scenario configs/scenarios/corridor.toml] [--shield]
//! ```
//!
//! `--shield`: the method's commands pass the safety filter of `bench::shield` with its
//! default settings (`[shield]` of an evaluation config).

use std::path::PathBuf;

use bench::shield::ShieldConfig;
use nav_cli::methods::{Method, MethodOptions};
use nav_sim::env::NavEnv;
use serde_json::{Value, json};

use ec_hrl_nav_py::source::{env_config, env_source};

fn bits(values: &[f32]) -> Value {
    values.iter().map(|x| x.to_bits()).collect()
}

fn main() -> Result<(), String> {
    let mut seed = 0_u64;
    let mut steps = 50_usize;
    let mut scenario: Option<PathBuf> = None;
    let mut method: Option<Method> = None;
    let mut models = PathBuf::from("models");
    let mut options = MethodOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--seed" => seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--steps" => steps = value()?.parse().map_err(|e| format!("--steps: {e}"))?,
            "--scenario" => scenario = Some(PathBuf::from(value()?)),
            "--models" => models = PathBuf::from(value()?),
            "--shield" => options.shield = Some(ShieldConfig::default()),
            "--method" => {
                let name = value()?;
                method = Some(
                    <Method as clap::ValueEnum>::from_str(&name, false)
                        .map_err(|e| format!("--method: {e}"))?,
                );
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let method = method.ok_or("--method is needed")?;
    let factory = method.load(&models, &options).map_err(|e| e.to_string())?;
    let config = env_config(None, None)?;
    let source = env_source(scenario.as_deref(), &config)?;
    let mut env = NavEnv::new(config, source).map_err(|e| e.to_string())?;
    let mut obs = env.reset(seed).map_err(|e| e.to_string())?;
    let mut controller = factory.make();
    controller.reset(0, None);
    for _ in 0..steps {
        let pose = env.robot_pose().ok_or("no pose after a reset")?;
        let action = controller.act(&obs, pose).map_err(|e| e.to_string())?;
        println!(
            "{}",
            json!({"pose": bits(&pose), "action": bits(&[action.v, action.w])})
        );
        let step = env.step([action.v, action.w]).map_err(|e| e.to_string())?;
        if step.terminated || step.truncated {
            break;
        }
        obs = step.observation;
    }
    Ok(())
}
