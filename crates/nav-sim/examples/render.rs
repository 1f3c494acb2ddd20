//! Draws a scenario: `cargo run -p nav-sim --example render -- corridor [OUT.svg]`.
//!
//! Shows the map, the robot at its start with its first scan, the goal, the pedestrians at
//! their starts and their routes, and the trajectory of a short run of a simple
//! go-to-goal controller.

use std::path::PathBuf;
use std::sync::Arc;

use nav_sim::config::EnvConfig;
use nav_sim::crowd::Pedestrian;
use nav_sim::env::{EnvSource, NavEnv};
use nav_sim::lidar::Disc;
use nav_sim::render::{Scene, Trajectory, render_svg, write_svg};
use nav_sim::scenario::Scenario;

fn main() {
    if let Err(e) = run() {
        eprintln!("render: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("corridor", String::as_str);
    let out = PathBuf::from(args.get(1).cloned().unwrap_or(format!("{name}.svg")));
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let file = root.join(format!("configs/scenarios/{name}.toml"));
    let cfg = EnvConfig::default();
    let scenario = Arc::new(Scenario::load(&file, &cfg).map_err(|e| e.to_string())?);
    let mut env = NavEnv::new(cfg.clone(), EnvSource::Scenario(scenario.clone()))
        .map_err(|e| e.to_string())?;
    let first = env.reset(0).map_err(|e| e.to_string())?;
    let start = env.robot_pose().ok_or("no pose")?;
    let peds: Vec<Disc> = env.pedestrians().iter().map(Pedestrian::disc).collect();
    // A short run of a greedy controller: turn towards the goal, drive when roughly facing it.
    let mut path = vec![[start[0], start[1]]];
    let mut obs = first.clone();
    for _ in 0..300 {
        let [_, angle] = obs.goal;
        let action = [if angle.abs() < 0.5 { 0.5 } else { 0.1 }, 2.0 * angle];
        let step = env.step(action).map_err(|e| e.to_string())?;
        let p = env.robot_pose().ok_or("no pose")?;
        path.push([p[0], p[1]]);
        obs = step.observation;
        if step.terminated || step.truncated {
            break;
        }
    }
    let trajectories = [Trajectory {
        points: &path,
        colour: "#d62728",
        label: "greedy go-to-goal, 300 steps",
    }];
    let title = format!("{name}: start, goal (1 m), pedestrian routes, first scan");
    let scene = Scene {
        robot: Some((start, cfg.footprint)),
        goal: Some((scenario.goal, scenario.goal_radius)),
        pedestrians: &peds,
        scan: Some(&first.scan),
        routes: &scenario.routes,
        trajectories: &trajectories,
        title: &title,
    };
    let svg = render_svg(&scenario.world.grid, &scene, 10.0);
    write_svg(&out, &svg).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("wrote {} ({} bytes)", out.display(), svg.len());
    Ok(())
}
