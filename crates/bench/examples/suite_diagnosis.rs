//! Why the mapless high levels fail on a benchmark suite: per family, for EC-HRL, HRL and the
//! low level alone (w = 0.1), the outcomes, how much of each run the robot spends crashing
//! (pose restored, paper protocol), the skill weights the high levels choose away from and
//! near walls, how far the EC features leave the range seen on the training maps, and the
//! task lengths of the training maps against the suite's. Markdown on stdout.
//!
//! `cargo run --release --example suite_diagnosis -- [MODELS_DIR] [SUITE] [RUNS] [TRAINING_EPISODES]`
//!
//! Defaults: `models`, `configs/suites/test.toml`, 2 runs per layout (paired with
//! `nav-eval --suite SUITE --seed 0`: run k on layout j uses the same episode seed), 40
//! training-map episodes for the reference range of the EC features.

use bench::navsim::ScenarioEnv;
use bench::protocol::Protocol;
use bench::runner::{Action, EvalEnv, episode_seed};
use bench::scenario::TestScenario;
use bench::suite::Suite;
use hrl::controller::{LowLevelController, Navigator};
use hrl::observation::{Level, ObservationConfig, ObservationEncoder};
use hrl::weights::{SkillWeights, WEIGHT_COUNT, WEIGHT_NAMES};
use nav_plan::planner::path_length;
use nav_sim::config::EnvConfig;
use nav_sim::layouts::LayoutFamily;
use rayon::prelude::*;
use std::path::PathBuf;

/// Steps whose clearance (footprint to nearest return) is below this count as near a wall.
const NEAR_WALL_M: f32 = 0.3;
/// Beams of the scan.
const BEAMS: usize = 512;
/// EC features (36 directions, variation rate and entropy each).
const EC_LEN: usize = 72;
/// Quantiles of the training range.
const RANGE_QUANTILES: [f64; 2] = [0.005, 0.995];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let models = PathBuf::from(args.first().map_or("models", String::as_str));
    let suite_file = PathBuf::from(
        args.get(1)
            .map_or("configs/suites/test.toml", String::as_str),
    );
    let number = |i: usize, default: usize| -> Result<usize, String> {
        args.get(i).map_or(Ok(default), |t| {
            t.parse().map_err(|e| format!("argument {i} {t:?}: {e}"))
        })
    };
    let runs = number(2, 2)?;
    let training_episodes = number(3, 40)?;
    let config = EnvConfig::default();
    let suite = Suite::load(&suite_file, &config)?;
    let device = sac::DeviceChoice::Flex.device()?;
    let low = LowLevelController::load(&models.join("low_level.policy"), &device)?;
    let ec = ObservationEncoder::new(
        &ObservationConfig::default(),
        Level::HighEc,
        config.robot,
        BEAMS,
    )?;
    let drivers = [
        (
            "EC-HRL",
            Navigator::load_hierarchy(
                &models.join("ec_hrl.policy"),
                &models.join("low_level.policy"),
                &device,
            )?,
        ),
        (
            "HRL",
            Navigator::load_hierarchy(
                &models.join("hrl.policy"),
                &models.join("low_level.policy"),
                &device,
            )?,
        ),
        (
            "low level, w = 0.1",
            Navigator::with_fixed_weights(low, SkillWeights([0.1; WEIGHT_COUNT])),
        ),
    ];

    println!(
        "Diagnosis on suite `{}` ({} layouts, {runs} runs each, paper protocol, seed 0), models `{}`.\n",
        suite.name,
        suite.layouts.len(),
        models.display()
    );
    task_lengths(&suite, &config, training_episodes)?;

    // The EC features EC-HRL meets on the training maps: the range a high level was trained on.
    let (ec_hrl_name, ec_hrl) = &drivers[0];
    let mut training = Trace::default();
    let mut train_env = ScenarioEnv::training_maps(config.clone())?;
    for k in 0..training_episodes {
        drive(
            &mut train_env,
            &mut ec_hrl.clone(),
            &ec,
            None,
            episode_seed(1_000_000, k),
            &mut training,
        )?;
    }
    let ranges = feature_ranges(&training.ec);
    println!(
        "EC features: reference range per feature = the [{}, {}] quantiles over {} steps of {ec_hrl_name} on {training_episodes} training-map episodes.\n",
        RANGE_QUANTILES[0], RANGE_QUANTILES[1], training.steps
    );

    for (name, driver) in &drivers {
        let traces: Vec<(LayoutFamily, Trace)> = suite
            .layouts
            .par_iter()
            .enumerate()
            .map(|(j, layout)| -> Result<_, String> {
                let mut trace = Trace::default();
                let mut env = layout
                    .make_env(Protocol::Paper)
                    .map_err(|e| e.to_string())?;
                let mut driver = driver.clone();
                for k in 0..runs {
                    let seed = episode_seed(episode_seed(0, j), k);
                    drive(&mut env, &mut driver, &ec, Some(&ranges), seed, &mut trace)
                        .map_err(|e| e.to_string())?;
                }
                Ok((layout.generated().family, trace))
            })
            .collect::<Result<_, _>>()?;
        report(name, &suite, &traces, *name != "low level, w = 0.1");
    }
    Ok(())
}

/// Straight distance and shortest route of the training maps' tasks against the suite's.
fn task_lengths(
    suite: &Suite,
    config: &EnvConfig,
    episodes: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut env = ScenarioEnv::training_maps(config.clone())?;
    let mut training = Vec::new();
    for k in 0..episodes.max(1) * 5 {
        env.reset(episode_seed(1_000_000, k))?;
        let pose = env.robot_pose();
        if let Some(route) = env.route().map(|r| r.waypoints) {
            let goal = route[route.len() - 1];
            let straight = (goal[0] - pose[0]).hypot(goal[1] - pose[1]);
            training.push((straight, path_length([pose[0], pose[1]], &route)));
        }
    }
    println!("Task lengths (straight start-goal distance, A* route, detour = route / straight):\n");
    println!(
        "| tasks | count | straight mean / max | route mean / max | detour mean / max | route > 40 m |"
    );
    println!("|---|---|---|---|---|---|");
    let row = |name: &str, tasks: &[(f32, f32)]| {
        let n = tasks.len().max(1) as f32;
        let mean = |f: &dyn Fn(&(f32, f32)) -> f32| tasks.iter().map(f).sum::<f32>() / n;
        let max = |f: &dyn Fn(&(f32, f32)) -> f32| tasks.iter().map(f).fold(0.0, f32::max);
        let long = tasks.iter().filter(|t| t.1 > 40.0).count();
        println!(
            "| {name} | {} | {:.1} / {:.1} m | {:.1} / {:.1} m | {:.2} / {:.2} | {:.0} % |",
            tasks.len(),
            mean(&|t| t.0),
            max(&|t| t.0),
            mean(&|t| t.1),
            max(&|t| t.1),
            mean(&|t| t.1 / t.0),
            max(&|t| t.1 / t.0),
            100.0 * long as f32 / n
        );
    };
    row("training maps (robot's route planner)", &training);
    for family in suite.families() {
        let tasks: Vec<(f32, f32)> = suite
            .layouts
            .iter()
            .map(|l| l.generated())
            .filter(|l| l.family == family)
            .map(|l| (l.straight_m, l.route_m))
            .collect();
        row(&format!("suite, {family}"), &tasks);
    }
    println!();
    Ok(())
}

/// What the runs of one method on some layouts did.
#[derive(Default)]
struct Trace {
    runs: usize,
    successes: usize,
    steps: usize,
    crash_steps: usize,
    /// Runs with a crash in at least half of their steps.
    pinned_runs: usize,
    /// Sums of the weights over steps away from walls and near them, with step counts.
    weights_away: ([f64; WEIGHT_COUNT], usize),
    weights_near: ([f64; WEIGHT_COUNT], usize),
    /// Runs by detour bin (< 1.3, 1.3-1.8, >= 1.8): runs, successes.
    by_detour: [(usize, usize); 3],
    /// EC features of every step, when no reference range is given.
    ec: Vec<[f32; EC_LEN]>,
    /// Against the reference range: steps with a feature outside it, features outside it.
    ec_outside: (usize, usize),
}

/// One run of `driver` from `seed`, added to `trace`.
fn drive(
    env: &mut ScenarioEnv,
    driver: &mut Navigator,
    ec: &ObservationEncoder,
    ranges: Option<&[[f32; 2]]>,
    seed: u64,
    trace: &mut Trace,
) -> Result<(), Box<dyn std::error::Error>> {
    env.reset(seed)?;
    driver.reset();
    let start = env.robot_pose();
    let route = env.route().map(|r| r.waypoints).unwrap_or_default();
    let detour = match route.last() {
        Some(goal) => {
            let straight = (goal[0] - start[0]).hypot(goal[1] - start[1]);
            path_length([start[0], start[1]], &route) / straight.max(1e-3)
        }
        None => 1.0,
    };
    let mut encoded = Vec::new();
    let (mut steps, mut crashes, mut success) = (0usize, 0usize, false);
    loop {
        encoded.clear();
        ec.encode_into(env.observation(), None, &mut encoded)?;
        let mut features = [0.0; EC_LEN];
        features.copy_from_slice(&encoded[BEAMS..BEAMS + EC_LEN]);
        match ranges {
            None => trace.ec.push(features),
            Some(ranges) => {
                let out = features
                    .iter()
                    .zip(ranges)
                    .filter(|(x, r)| **x < r[0] || **x > r[1])
                    .count();
                trace.ec_outside.0 += usize::from(out > 0);
                trace.ec_outside.1 += out;
            }
        }
        let [v, w] = driver.act(env.observation())?;
        let weights = driver.weights().0;
        let (sums, n) = if env.clearance_m() < NEAR_WALL_M {
            &mut trace.weights_near
        } else {
            &mut trace.weights_away
        };
        for (s, &x) in sums.iter_mut().zip(&weights) {
            *s += f64::from(x);
        }
        *n += 1;
        let report = env.step(Action { v, w })?;
        steps += 1;
        crashes += usize::from(report.crashed);
        success |= report.reached_goal;
        if report.done {
            break;
        }
    }
    trace.runs += 1;
    trace.successes += usize::from(success);
    trace.steps += steps;
    trace.crash_steps += crashes;
    trace.pinned_runs += usize::from(2 * crashes >= steps);
    let bin = if detour < 1.3 {
        0
    } else if detour < 1.8 {
        1
    } else {
        2
    };
    trace.by_detour[bin].0 += 1;
    trace.by_detour[bin].1 += usize::from(success);
    Ok(())
}

/// Per feature, the reference quantiles of `samples`.
fn feature_ranges(samples: &[[f32; EC_LEN]]) -> Vec<[f32; 2]> {
    (0..EC_LEN)
        .map(|i| {
            let mut v: Vec<f32> = samples.iter().map(|s| s[i]).collect();
            v.sort_by(f32::total_cmp);
            let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
            if v.is_empty() {
                [0.0, 0.0]
            } else {
                [at(RANGE_QUANTILES[0]), at(RANGE_QUANTILES[1])]
            }
        })
        .collect()
}

fn report(name: &str, suite: &Suite, traces: &[(LayoutFamily, Trace)], weights: bool) {
    println!("### {name}\n");
    println!(
        "| family | runs | success | crash steps / all steps | runs crashing in >= half their steps | success by detour < 1.3 / 1.3-1.8 / >= 1.8 | steps with an EC feature outside the training range | EC features outside |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut weight_rows = Vec::new();
    let mut rows: Vec<(String, Vec<&Trace>)> = suite
        .families()
        .into_iter()
        .map(|f| {
            let t = traces
                .iter()
                .filter(|(g, _)| *g == f)
                .map(|(_, t)| t)
                .collect();
            (f.name().to_string(), t)
        })
        .collect();
    rows.push(("all".into(), traces.iter().map(|(_, t)| t).collect()));
    for (family, ts) in &rows {
        let sum = |f: &dyn Fn(&Trace) -> usize| ts.iter().map(|t| f(t)).sum::<usize>();
        let (runs, steps) = (sum(&|t| t.runs), sum(&|t| t.steps));
        let bins: Vec<String> = (0..3)
            .map(|b| {
                let (n, s) = (sum(&|t| t.by_detour[b].0), sum(&|t| t.by_detour[b].1));
                if n == 0 {
                    "-".into()
                } else {
                    format!("{s}/{n}")
                }
            })
            .collect();
        let any = sum(&|t| t.ec_outside.0) as f64 / steps.max(1) as f64;
        let share = sum(&|t| t.ec_outside.1) as f64 / (steps.max(1) * EC_LEN) as f64;
        println!(
            "| {family} | {runs} | {:.0} % | {:.1} % | {:.0} % | {} | {:.1} % | {:.2} % |",
            100.0 * sum(&|t| t.successes) as f64 / runs.max(1) as f64,
            100.0 * sum(&|t| t.crash_steps) as f64 / steps.max(1) as f64,
            100.0 * sum(&|t| t.pinned_runs) as f64 / runs.max(1) as f64,
            bins.join(" / "),
            100.0 * any,
            100.0 * share
        );
        if weights {
            for (label, near) in [("away from walls", false), ("within 0.3 m of a wall", true)] {
                let mut sums = [0.0; WEIGHT_COUNT];
                let mut n = 0;
                for t in ts {
                    let (s, k) = if near {
                        &t.weights_near
                    } else {
                        &t.weights_away
                    };
                    for (a, b) in sums.iter_mut().zip(s) {
                        *a += b;
                    }
                    n += k;
                }
                let means: Vec<String> = sums
                    .iter()
                    .map(|s| format!("{:.3}", s / n.max(1) as f64))
                    .collect();
                weight_rows.push(format!(
                    "| {family}, {label} | {n} | {} |",
                    means.join(" | ")
                ));
            }
        }
    }
    if weights {
        println!("\nMean skill weights ({name}):\n");
        println!("| family, where | steps | {} |", WEIGHT_NAMES.join(" | "));
        println!("|---|---|{}", "---|".repeat(WEIGHT_COUNT));
        for r in weight_rows {
            println!("{r}");
        }
    }
    println!();
}
