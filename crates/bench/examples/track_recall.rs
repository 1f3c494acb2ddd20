//! How well the scan tracker of the safety filter (`bench::tracks`) follows the walkers of a
//! suite: on every layout one run of a robot that drives toward the goal at 0.3 m/s; at each
//! step, every walking pedestrian (above 0.2 m/s) within 3 m that at least two beams of the
//! scan hit counts, and is found when a track lies within 0.5 m of it, as a mover when that
//! track moves above the filter's threshold; the velocity error is that of the movers found.
//! False movers are moving tracks with no pedestrian within 0.5 m. The prediction error is
//! how far a walker's constant-velocity prediction lies from where it is after 1, 3, 5 and
//! 7 s (the simulator's forecast, exact for walkers blind to the robot), mean over the
//! walkers counted: from its true velocity and from its track's; and how far a map-aware
//! prediction from the true states lies (`nav_sim::crowd::Crowd::predicted`: every walker
//! walking the map's path toward the point `LOOKAHEAD_M` ahead along its heading, with the
//! social forces among them and from the walls). One JSON line on stdout.
//!
//! `cargo run --release -p bench --example track_recall -- [SUITE] [MOVING_ABOVE_MPS] [LOOKAHEAD_M] [SNAP_M]`
//!
//! Defaults: `configs/suites/validation-crowd.toml`, the filter's default threshold, 10 m
//! and 3 m.

use bench::navsim::ScenarioEnv;
use bench::protocol::Protocol;
use bench::runner::{Action, EvalEnv};
use bench::scenario::TestScenario;
use bench::shield::ShieldConfig;
use bench::suite::Suite;
use bench::tracks::{Track, Tracker};
use nav_sim::config::EnvConfig;
use nav_sim::crowd::{Crowd, Pedestrian};
use nav_sim::env::NavEnv;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// Pedestrians farther than this from the robot are not counted (m).
const NEAR_M: f32 = 3.0;
/// A track this near a pedestrian is taken as following it (m).
const FOUND_M: f32 = 0.5;
/// Pedestrians slower than this are not counted as walking (m/s).
const WALKING_MPS: f32 = 0.2;
/// Steps of each run at most.
const STEPS: usize = 300;
/// Forward speed of the probing robot (m/s).
const SPEED: f32 = 0.3;
/// Horizons of the prediction error (s).
const HORIZONS_S: [f32; 4] = [1.0, 3.0, 5.0, 7.0];

/// What one suite gave.
#[derive(Default)]
struct Counts {
    sightings: u32,
    found: u32,
    movers: u32,
    velocity_error: f32,
    false_movers: u32,
    steps: u32,
    /// Summed errors of constant-velocity predictions per horizon: from the true velocity,
    /// and from the track's for the movers found.
    true_velocity_error: [f32; HORIZONS_S.len()],
    track_error: [f32; HORIZONS_S.len()],
    /// Walkers counted for the prediction errors (still in the crowd at the last horizon).
    predicted: u32,
    predicted_from_tracks: u32,
    /// Summed errors of the map-aware prediction from the true states, per horizon.
    map_error: [f32; HORIZONS_S.len()],
}

/// The map-aware prediction's settings: the lookahead along the heading and the snap
/// distance of [`Crowd::predicted`] (m).
#[derive(Clone, Copy)]
struct MapPrediction {
    lookahead_m: f32,
    snap_m: f32,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let suite_file = PathBuf::from(
        args.first()
            .map_or("configs/suites/validation-crowd.toml", String::as_str),
    );
    let above: f32 = match args.get(1) {
        Some(text) => text.parse()?,
        None => ShieldConfig::default().moving_above_mps,
    };
    let map = MapPrediction {
        lookahead_m: args.get(2).map_or(Ok(10.0), |t| t.parse())?,
        snap_m: args.get(3).map_or(Ok(3.0), |t| t.parse())?,
    };
    let config = EnvConfig::default();
    let suite = Suite::load(&suite_file, &config)?;
    let mut counts = Counts::default();
    for (index, layout) in suite.layouts.iter().enumerate() {
        let mut env = layout.make_env(Protocol::Paper)?;
        env.reset(index as u64)?;
        probe(&mut env, config.dt, above, map, &mut counts)?;
    }
    let share = |n: u32| f64::from(n) / f64::from(counts.sightings.max(1));
    let errors = |sums: &[f32], n: u32| {
        let parts: Vec<String> = HORIZONS_S
            .iter()
            .zip(sums)
            .map(|(h, e)| format!("\"{h}\": {:.3}", e / n.max(1) as f32))
            .collect();
        format!("{{{}}}", parts.join(", "))
    };
    println!(
        "{{\"suite\": {:?}, \"moving_above_mps\": {above}, \"sightings\": {}, \"found\": {:.4}, \"found_as_movers\": {:.4}, \"mover_velocity_error_mps\": {:.3}, \"false_movers_per_step\": {:.4}, \"predicted\": {}, \"true_velocity_prediction_error_m\": {}, \"predicted_from_tracks\": {}, \"track_prediction_error_m\": {}, \"lookahead_m\": {}, \"snap_m\": {}, \"map_prediction_error_m\": {}}}",
        suite.name,
        counts.sightings,
        share(counts.found),
        share(counts.movers),
        counts.velocity_error / counts.movers.max(1) as f32,
        f64::from(counts.false_movers) / f64::from(counts.steps.max(1)),
        counts.predicted,
        errors(&counts.true_velocity_error, counts.predicted),
        counts.predicted_from_tracks,
        errors(&counts.track_error, counts.predicted_from_tracks),
        map.lookahead_m,
        map.snap_m,
        errors(&counts.map_error, counts.predicted),
    );
    Ok(())
}

/// Drives one run of `env` and counts what the tracker saw.
fn probe(
    env: &mut ScenarioEnv,
    dt: f32,
    above: f32,
    map: MapPrediction,
    counts: &mut Counts,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut tracker = Tracker::default();
    let steps_ahead = (HORIZONS_S[HORIZONS_S.len() - 1] / dt).round() as usize;
    for _ in 0..STEPS {
        let pose = env.robot_pose();
        let observation = env.observation().clone();
        tracker.update(&observation.scan, pose, dt);
        counts.steps += 1;
        let pedestrians = env.env().pedestrians();
        let forecast = env.env().pedestrian_forecast(steps_ahead);
        let map_forecast = map_prediction(env.env(), map, steps_ahead);
        counts.false_movers += tracker
            .tracks()
            .iter()
            .filter(|t| t.is_moving(above) && t.missed == 0)
            .filter(|t| !pedestrians.iter().any(|p| gap(t, p, dt) < FOUND_M))
            .count() as u32;
        for (index, p) in pedestrians.iter().enumerate() {
            let near = (p.position[0] - pose[0]).hypot(p.position[1] - pose[1]) < NEAR_M;
            let walking = p.velocity[0].hypot(p.velocity[1]) >= WALKING_MPS;
            if !near || !walking || beams_on(&observation.scan, pose, p) < 2 {
                continue;
            }
            counts.sightings += 1;
            // Where the walker is after each horizon (walkers of a replay come and go: one
            // that left before the last horizon is not counted).
            let truth: Option<Vec<[f32; 2]>> = HORIZONS_S
                .iter()
                .map(|h| {
                    let step = (h / dt).round() as usize;
                    forecast[step - 1].get(index).map(|d| d.center)
                })
                .collect();
            let truth = truth.filter(|_| forecast[steps_ahead - 1].len() == pedestrians.len());
            if let Some(truth) = &truth {
                counts.predicted += 1;
                let sums = counts.map_error.iter_mut();
                for ((sum, h), at) in sums.zip(HORIZONS_S).zip(truth) {
                    let guess = map_forecast[(h / dt).round() as usize - 1][index];
                    *sum += (guess[0] - at[0]).hypot(guess[1] - at[1]);
                }
                add_errors(
                    &mut counts.true_velocity_error,
                    p.position,
                    p.velocity,
                    0.0,
                    truth,
                );
            }
            let nearest = tracker
                .tracks()
                .iter()
                .map(|t| (gap(t, p, dt), t))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((distance, track)) = nearest
                && distance < FOUND_M
            {
                counts.found += 1;
                if track.is_moving(above) {
                    counts.movers += 1;
                    counts.velocity_error += (track.velocity[0] - p.velocity[0])
                        .hypot(track.velocity[1] - p.velocity[1]);
                    if let Some(truth) = &truth {
                        counts.predicted_from_tracks += 1;
                        let since = track.missed as f32 * dt;
                        add_errors(
                            &mut counts.track_error,
                            track.position,
                            track.velocity,
                            since,
                            truth,
                        );
                    }
                }
            }
        }
        let [_, angle] = observation.goal;
        let w_max = EnvConfig::default().robot.w_max;
        let w = (1.5 * angle).clamp(-w_max, w_max);
        if env.step(Action { v: SPEED, w })?.done {
            break;
        }
    }
    Ok(())
}

/// Adds to `sums` how far the walk from `position` at `velocity`, last seen `since` seconds
/// ago, lies from `truth` after each horizon.
fn add_errors(
    sums: &mut [f32],
    position: [f32; 2],
    velocity: [f32; 2],
    since: f32,
    truth: &[[f32; 2]],
) {
    for ((sum, h), at) in sums.iter_mut().zip(HORIZONS_S).zip(truth) {
        let t = h + since;
        let guess = [position[0] + velocity[0] * t, position[1] + velocity[1] * t];
        *sum += (guess[0] - at[0]).hypot(guess[1] - at[1]);
    }
}

/// Distance from where `track` is now expected (`dt` seconds a step) to the pedestrian `p`.
fn gap(track: &Track, p: &Pedestrian, dt: f32) -> f32 {
    let at = track.position_after(track.missed as f32 * dt);
    (at[0] - p.position[0]).hypot(at[1] - p.position[1])
}

/// Beams of `scan` (taken at `pose`) whose return lies on the pedestrian `p`.
fn beams_on(scan: &nav_sim::lidar::LaserScan, pose: [f32; 3], p: &Pedestrian) -> usize {
    (0..scan.ranges.len())
        .filter(|&i| {
            let r = scan.ranges[i];
            let a = scan.angle(i) + pose[2];
            let (x, y) = (pose[0] + r * a.cos(), pose[1] + r * a.sin());
            (x - p.position[0]).hypot(y - p.position[1]) < p.radius + 0.05
        })
        .count()
}

/// Where the map-aware prediction from the pedestrians' true states puts each of them after
/// each of the next `steps` control periods (index `k` after `k + 1`).
fn map_prediction(env: &NavEnv, map: MapPrediction, steps: usize) -> Vec<Vec<[f32; 2]>> {
    let Some(world) = env.world() else {
        return Vec::new();
    };
    let config = env.config();
    let walkers: Vec<_> = env
        .pedestrians()
        .iter()
        .map(|p| (p.position, p.velocity))
        .collect();
    let mut crowd = Crowd::predicted(
        &world.planner,
        &walkers,
        map.lookahead_m,
        map.snap_m,
        &config.crowd,
    );
    // The predicted walkers ignore the robot and draw nothing: the stream is never used.
    let mut unused = ChaCha8Rng::seed_from_u64(0);
    let nowhere = ([f32::NAN; 2], 0.0);
    (0..steps)
        .map(|_| {
            crowd.step(config.dt, &world.grid, &world.planner, nowhere, &mut unused);
            crowd.pedestrians().iter().map(|p| p.position).collect()
        })
        .collect()
}
