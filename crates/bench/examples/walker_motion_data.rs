//! Rows for fitting the learned walker prediction of the safety filter
//! (`bench::walker_motion`), or the scores of a fitted model: on every layout of a crowd
//! suite, runs of a robot that drives toward the goal at 0.3 m/s while the filter's scan
//! tracker follows what moves; at every step each moving track seen in that scan that lies
//! within 0.5 m of a walking pedestrian (the simulator's, above 0.2 m/s) gives a row: the
//! track's features and where that pedestrian is after each horizon (the simulator's
//! forecast, exact for walkers blind to the robot) as the model's targets.
//!
//! `cargo run --release -p bench --example walker_motion_data -- SUITE RUNS SET [MODEL]`
//!
//! SET `suite` keeps the suite's layouts; `training` takes the layouts of the same seeds,
//! families and difficulties from the `training` set instead, so that no held-out building
//! is read. Without MODEL: CSV on stdout (`layout,run,` the features, the targets). With
//! MODEL (a model file of `scripts/fit_walker_motion.py`): one JSON line of the mean
//! distance between the predicted and the true positions after each horizon, for the
//! model and for the track's constant velocity.

use bench::protocol::Protocol;
use bench::runner::{Action, EvalEnv};
use bench::scenario::TestScenario;
use bench::shield::ShieldConfig;
use bench::suite::Suite;
use bench::tracks::Tracker;
use bench::walker_motion::{
    FEATURE_NAMES, HORIZONS_S, WalkerModel, features, targets, wall_points,
};
use nav_sim::config::EnvConfig;
use std::fmt::Write as _;
use std::path::PathBuf;

/// A track this near a pedestrian is taken as following it (m).
const FOUND_M: f32 = 0.5;
/// Pedestrians slower than this are not counted as walking (m/s).
const WALKING_MPS: f32 = 0.2;
/// Steps of each run at most.
const STEPS: usize = 300;
/// Forward speed of the probing robot (m/s).
const SPEED: f32 = 0.3;
/// Run seeds: run `r` of layout `i` is seeded `r * RUN_SEED_STRIDE + i`.
const RUN_SEED_STRIDE: u64 = 1000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [suite_file, runs, set] = [0, 1, 2].map(|i| args.get(i).cloned());
    let (Some(suite_file), Some(runs), Some(set)) = (suite_file, runs, set) else {
        return Err("usage: walker_motion_data SUITE RUNS SET [MODEL]".into());
    };
    let runs: u64 = runs.parse().map_err(|e| format!("RUNS ({runs}): {e}"))?;
    let config = EnvConfig::default();
    let suite_file = PathBuf::from(suite_file);
    let text = std::fs::read_to_string(&suite_file)
        .map_err(|e| format!("{}: {e}", suite_file.display()))?;
    let suite = match set.as_str() {
        "suite" => Suite::from_toml(&text, &suite_file, &config)?,
        "training" => Suite::training_twin(&text, &suite_file, &config)?,
        other => return Err(format!("SET is {other:?}: `suite` or `training`").into()),
    };
    let model = args
        .get(3)
        .map(|file| WalkerModel::load(&PathBuf::from(file)))
        .transpose()?;
    let mut scores = Scores::default();
    if model.is_none() {
        let mut header = String::from("layout,run");
        for name in FEATURE_NAMES {
            write!(header, ",{name}")?;
        }
        for t in HORIZONS_S {
            write!(header, ",along_{t}s,across_{t}s")?;
        }
        println!("{header}");
    }
    for (index, layout) in suite.layouts.iter().enumerate() {
        for run in 0..runs {
            let mut env = layout.make_env(Protocol::Paper)?;
            env.reset(run * RUN_SEED_STRIDE + index as u64)?;
            probe(&mut env, (index, run), model.as_ref(), &mut scores)?;
        }
    }
    if model.is_some() {
        let mean = |sums: &[f32; HORIZONS_S.len()]| {
            let parts: Vec<String> = HORIZONS_S
                .iter()
                .zip(sums)
                .map(|(h, e)| format!("\"{h}\": {:.3}", e / scores.rows.max(1) as f32))
                .collect();
            format!("{{{}}}", parts.join(", "))
        };
        println!(
            "{{\"suite\": {:?}, \"set\": {set:?}, \"rows\": {}, \"model_error_m\": {}, \"constant_velocity_error_m\": {}}}",
            suite.name,
            scores.rows,
            mean(&scores.model),
            mean(&scores.constant_velocity),
        );
    }
    Ok(())
}

/// Summed prediction errors per horizon (m).
#[derive(Default)]
struct Scores {
    rows: u32,
    model: [f32; HORIZONS_S.len()],
    constant_velocity: [f32; HORIZONS_S.len()],
}

/// Drives one run of `env`; prints its rows, or adds the model's errors to `scores`.
fn probe(
    env: &mut bench::navsim::ScenarioEnv,
    (layout, run): (usize, u64),
    model: Option<&WalkerModel>,
    scores: &mut Scores,
) -> Result<(), Box<dyn std::error::Error>> {
    let dt = EnvConfig::default().dt;
    let above = ShieldConfig::default().moving_above_mps;
    let mut tracker = Tracker::default();
    let horizon_steps = HORIZONS_S.map(|h| (h / dt).round() as usize);
    let last = horizon_steps[horizon_steps.len() - 1];
    for _ in 0..STEPS {
        let pose = env.robot_pose();
        let scan = env.observation().scan.clone();
        tracker.update(&scan, pose, dt);
        let tracks = tracker.tracks();
        let movers: Vec<usize> = (0..tracks.len())
            .filter(|&t| tracks[t].is_moving(above) && tracks[t].missed == 0)
            .collect();
        let walls = wall_points(&scan, pose, &tracker.beams_of(&movers, scan.ranges.len()));
        let pedestrians = env.env().pedestrians();
        let forecast = env.env().pedestrian_forecast(last);
        for &t in &movers {
            let track = &tracks[t];
            let nearest = pedestrians
                .iter()
                .enumerate()
                .filter(|(_, p)| p.velocity[0].hypot(p.velocity[1]) >= WALKING_MPS)
                .map(|(i, p)| {
                    let gap = (p.position[0] - track.position[0])
                        .hypot(p.position[1] - track.position[1]);
                    (gap, i)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((gap, walker)) = nearest else {
                continue;
            };
            if gap >= FOUND_M {
                continue;
            }
            let future = horizon_steps.map(|k| forecast[k - 1].get(walker).map(|d| d.center));
            if future.iter().any(Option::is_none) {
                continue;
            }
            let future = future.map(|p| p.unwrap_or_default());
            let (Some(x), Some(y)) = (features(tracks, t, &walls), targets(track, &future)) else {
                continue;
            };
            match model {
                None => {
                    let mut row = format!("{layout},{run}");
                    for v in x.iter().chain(&y) {
                        write!(row, ",{v:.4}")?;
                    }
                    println!("{row}");
                }
                Some(model) => {
                    let Some(predicted) = model.predict(tracks, t, &walls) else {
                        continue;
                    };
                    scores.rows += 1;
                    for (h, secs) in HORIZONS_S.iter().enumerate() {
                        let truth = future[h];
                        let p = predicted[h];
                        scores.model[h] += (p[0] - truth[0]).hypot(p[1] - truth[1]);
                        let cv = track.position_after(*secs);
                        scores.constant_velocity[h] += (cv[0] - truth[0]).hypot(cv[1] - truth[1]);
                    }
                }
            }
        }
        let [_, angle] = env.observation().goal;
        let w_max = EnvConfig::default().robot.w_max;
        let w = (1.5 * angle).clamp(-w_max, w_max);
        if env.step(Action { v: SPEED, w })?.done {
            break;
        }
    }
    Ok(())
}
