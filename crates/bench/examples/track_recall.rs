//! How well the scan tracker of the safety filter (`bench::tracks`) follows the walkers of a
//! suite: on every layout one run of a robot that drives toward the goal at 0.3 m/s; at each
//! step, every walking pedestrian (above 0.2 m/s) within 3 m that at least two beams of the
//! scan hit counts, and is found when a track lies within 0.5 m of it, as a mover when that
//! track moves above the filter's threshold; the velocity error is that of the movers found.
//! False movers are moving tracks with no pedestrian within 0.5 m. One JSON line on stdout.
//!
//! `cargo run --release -p bench --example track_recall -- [SUITE] [MOVING_ABOVE_MPS]`
//!
//! Defaults: `configs/suites/validation-crowd.toml` and the filter's default threshold.

use bench::navsim::ScenarioEnv;
use bench::protocol::Protocol;
use bench::runner::{Action, EvalEnv};
use bench::scenario::TestScenario;
use bench::shield::ShieldConfig;
use bench::suite::Suite;
use bench::tracks::{Track, Tracker};
use nav_sim::config::EnvConfig;
use nav_sim::crowd::Pedestrian;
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

/// What one suite gave.
#[derive(Default)]
struct Counts {
    sightings: u32,
    found: u32,
    movers: u32,
    velocity_error: f32,
    false_movers: u32,
    steps: u32,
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
    let config = EnvConfig::default();
    let suite = Suite::load(&suite_file, &config)?;
    let mut counts = Counts::default();
    for (index, layout) in suite.layouts.iter().enumerate() {
        let mut env = layout.make_env(Protocol::Paper)?;
        env.reset(index as u64)?;
        probe(&mut env, config.dt, above, &mut counts)?;
    }
    let share = |n: u32| f64::from(n) / f64::from(counts.sightings.max(1));
    println!(
        "{{\"suite\": {:?}, \"moving_above_mps\": {above}, \"sightings\": {}, \"found\": {:.4}, \"found_as_movers\": {:.4}, \"mover_velocity_error_mps\": {:.3}, \"false_movers_per_step\": {:.4}}}",
        suite.name,
        counts.sightings,
        share(counts.found),
        share(counts.movers),
        counts.velocity_error / counts.movers.max(1) as f32,
        f64::from(counts.false_movers) / f64::from(counts.steps.max(1)),
    );
    Ok(())
}

/// Drives one run of `env` and counts what the tracker saw.
fn probe(
    env: &mut ScenarioEnv,
    dt: f32,
    above: f32,
    counts: &mut Counts,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut tracker = Tracker::default();
    for _ in 0..STEPS {
        let pose = env.robot_pose();
        let observation = env.observation().clone();
        tracker.update(&observation.scan, pose, dt);
        counts.steps += 1;
        let pedestrians = env.env().pedestrians();
        counts.false_movers += tracker
            .tracks()
            .iter()
            .filter(|t| t.is_moving(above) && t.missed == 0)
            .filter(|t| !pedestrians.iter().any(|p| gap(t, p, dt) < FOUND_M))
            .count() as u32;
        for p in pedestrians {
            let near = (p.position[0] - pose[0]).hypot(p.position[1] - pose[1]) < NEAR_M;
            let walking = p.velocity[0].hypot(p.velocity[1]) >= WALKING_MPS;
            if !near || !walking || beams_on(&observation.scan, pose, p) < 2 {
                continue;
            }
            counts.sightings += 1;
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
