//! Steps `nav_sim::env::NavEnv` straight from Rust and prints every observation as the bit
//! patterns of its `f32` values, one JSON object per line: the reference the Python
//! bindings' parity test (`python/tests/test_env.py`) compares the Gymnasium env against.
//!
//! ```sh
//! printf '0.3 0.1\n0.5 -0.2\n' | cargo run --release -p ec-hrl-nav-py --example dump_observations -- \
//!     --seed 7 [--scenario configs/scenarios/corridor.toml] [--config-json '{"max_steps": 30}']
//! ```
//!
//! Reads one action `v w` per line of standard input; stops at the end of the input or of
//! the episode. Each line holds `scan`, `state`, `goal` (and, after a step, the six reward
//! `terms`, `terminated`, `truncated`).

use std::io::BufRead;
use std::path::PathBuf;

use ec_hrl_nav_py::env::terms_array;
use ec_hrl_nav_py::source::{env_config, env_source};
use nav_sim::env::{NavEnv, Observation};
use serde_json::{Value, json};

fn bits(values: &[f32]) -> Value {
    values.iter().map(|x| x.to_bits()).collect()
}

fn observation(obs: &Observation) -> serde_json::Map<String, Value> {
    let mut m = serde_json::Map::new();
    m.insert("scan".into(), bits(&obs.scan.ranges));
    m.insert("state".into(), bits(&obs.velocity));
    m.insert("goal".into(), bits(&obs.goal));
    m
}

fn main() -> Result<(), String> {
    let mut seed = 0_u64;
    let mut scenario: Option<PathBuf> = None;
    let mut config_json: Option<String> = None;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--seed" => seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--scenario" => scenario = Some(PathBuf::from(value()?)),
            "--config-json" => config_json = Some(value()?),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let config = env_config(config_json.as_deref(), None)?;
    let source = env_source(scenario.as_deref(), &config)?;
    let mut env = NavEnv::new(config, source).map_err(|e| e.to_string())?;
    let first = env.reset(seed).map_err(|e| e.to_string())?;
    println!("{}", Value::Object(observation(&first)));
    for (number, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| e.to_string())?;
        let action: Vec<f32> = line
            .split_whitespace()
            .map(|x| {
                x.parse::<f32>()
                    .map_err(|e| format!("action line {}: {e}", number + 1))
            })
            .collect::<Result<_, _>>()?;
        let [v, w] = action[..] else {
            return Err(format!("action line {}: expected `v w`", number + 1));
        };
        let step = env.step([v, w]).map_err(|e| e.to_string())?;
        let t = &step.reward;
        let mut m = observation(&step.observation);
        m.insert("terms".into(), bits(&terms_array(t)));
        m.insert("terminated".into(), json!(step.terminated));
        m.insert("truncated".into(), json!(step.truncated));
        println!("{}", Value::Object(m));
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(())
}
