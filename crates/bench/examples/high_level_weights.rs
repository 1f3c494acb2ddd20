//! Which skill weights a trained high level chooses: the mean of each weight over every step
//! of the runs, and over the steps within 5 m of the goal, on one scenario, as Markdown.
//!
//! `cargo run --release -p bench --example high_level_weights -- [MODELS_DIR] [SCENARIO] [RUNS]`
//!
//! Defaults: `models`, `corridor`, 20 runs (paired with `nav-eval --seed 0`: run k uses the same
//! episode seed), paper protocol.

use bench::navsim::NavScenario;
use bench::protocol::Protocol;
use bench::runner::{Action, EvalEnv, episode_seed};
use bench::scenario::TestScenario;
use hrl::controller::Navigator;
use hrl::weights::{WEIGHT_COUNT, WEIGHT_NAMES};
use nav_sim::config::EnvConfig;
use std::path::{Path, PathBuf};

/// Steps this close to the goal (m) count as "near the goal".
const NEAR_GOAL_M: f32 = 5.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let models = PathBuf::from(args.first().map_or("models", String::as_str));
    let scenario_name = args.get(1).map_or("corridor", String::as_str);
    let runs: usize = match args.get(2) {
        Some(text) => text.parse().map_err(|e| format!("RUNS {text:?}: {e}"))?,
        None => 20,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join(format!("configs/scenarios/{scenario_name}.toml"));
    let scenario = NavScenario::load(&file, EnvConfig::default())?;
    let device = sac::DeviceChoice::Flex.device()?;
    println!("Mean skill weights over {runs} runs of {scenario_name} (paper protocol).\n");
    println!("| method | steps | {} |", WEIGHT_NAMES.join(" | "));
    println!("|---|---|{}", "---|".repeat(WEIGHT_COUNT));
    for (label, file) in [("EC-HRL", "ec_hrl.policy"), ("HRL", "hrl.policy")] {
        let mut navigator = Navigator::load_hierarchy(
            &models.join(file),
            &models.join("low_level.policy"),
            &device,
        )?;
        let mut env = scenario.make_env(Protocol::Paper)?;
        let (mut all, mut near) = (Tally::default(), Tally::default());
        for k in 0..runs {
            env.reset(episode_seed(0, k))?;
            navigator.reset();
            loop {
                let [v, w] = navigator.act(env.observation())?;
                let weights = navigator.weights().0;
                all.add(&weights);
                if env.observation().goal[0] < NEAR_GOAL_M {
                    near.add(&weights);
                }
                if env.step(Action { v, w })?.done {
                    break;
                }
            }
        }
        println!("| {label}, all steps | {} | {} |", all.steps, all.means());
        println!(
            "| {label}, within {NEAR_GOAL_M} m of the goal | {} | {} |",
            near.steps,
            near.means()
        );
    }
    Ok(())
}

/// Sums of the weights over steps.
#[derive(Default)]
struct Tally {
    sums: [f64; WEIGHT_COUNT],
    steps: usize,
}

impl Tally {
    fn add(&mut self, weights: &[f32; WEIGHT_COUNT]) {
        for (s, &w) in self.sums.iter_mut().zip(weights) {
            *s += f64::from(w);
        }
        self.steps += 1;
    }

    fn means(&self) -> String {
        let n = self.steps.max(1) as f64;
        self.sums
            .iter()
            .map(|s| format!("{:.3}", s / n))
            .collect::<Vec<_>>()
            .join(" | ")
    }
}
