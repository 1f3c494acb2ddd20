//! Times training-map generation, the pedestrians' planner and one crowd step.
//!
//! Run: `cargo run --release -p nav-sim --example crowdbench`. Prints one JSON line per figure:
//! milliseconds per generated map and per planner build (indoor and outdoor, at 0.1 m and at the
//! reference's 0.05 m), microseconds per A* query, and nanoseconds per `Crowd::step` of 15
//! wandering pedestrians (dt = 0.2 s) with a robot driving through them, with the number of
//! new goals (one A* query each) per step.

use std::hint::black_box;
use std::time::Instant;

use nav_plan::planner::{CoarsePlanner, PlannerConfig};
use nav_sim::crowd::{Crowd, CrowdConfig};
use nav_sim::mapgen::{TrainingMap, TrainingMapConfig, generate};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const MAPS: u64 = 40;
const STEPS: usize = 20_000;
const PATHS: usize = 200;

fn kind_name(indoor_ratio: f32) -> &'static str {
    if indoor_ratio == 1.0 {
        "indoor"
    } else {
        "outdoor"
    }
}

/// Mean milliseconds per map and per planner build over `MAPS` seeds; returns the last map.
fn time_generation(indoor_ratio: f32, resolution: f32) -> TrainingMap {
    let cfg = TrainingMapConfig {
        indoor_ratio,
        resolution,
        ..TrainingMapConfig::default()
    };
    let mut last = None;
    let t = Instant::now();
    for seed in 0..MAPS {
        last = Some(generate(&cfg, &mut ChaCha8Rng::seed_from_u64(seed)).expect("map"));
    }
    let gen_ms = t.elapsed().as_secs_f64() * 1e3 / MAPS as f64;
    let map = last.expect("at least one map");
    let t = Instant::now();
    for _ in 0..MAPS {
        black_box(CoarsePlanner::new(
            black_box(&map.grid),
            &PlannerConfig::default(),
        ));
    }
    let plan_ms = t.elapsed().as_secs_f64() * 1e3 / MAPS as f64;
    let kind = kind_name(indoor_ratio);
    println!(
        "{{\"figure\":\"mapgen\",\"kind\":\"{kind}\",\"resolution\":{resolution},\"maps\":{MAPS},\"ms_per_map\":{gen_ms:.3}}}"
    );
    println!(
        "{{\"figure\":\"planner_build\",\"kind\":\"{kind}\",\"resolution\":{resolution},\"ms_per_build\":{plan_ms:.3}}}"
    );
    map
}

fn time_paths(map: &TrainingMap, kind: &str, heuristic_weight: f32) {
    let cfg = PlannerConfig {
        heuristic_weight,
        ..PlannerConfig::default()
    };
    let planner = CoarsePlanner::new(&map.grid, &cfg);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pairs: Vec<_> = (0..PATHS)
        .filter_map(|_| {
            let a = planner.random_free_point(&mut rng, None)?;
            let b = planner.random_free_point(&mut rng, Some(a))?;
            Some((a, b))
        })
        .collect();
    let t = Instant::now();
    let mut waypoints = 0;
    for &(a, b) in &pairs {
        waypoints += planner.path(a, b).map_or(0, |p| p.len());
    }
    let us = t.elapsed().as_secs_f64() * 1e6 / pairs.len() as f64;
    println!(
        "{{\"figure\":\"astar\",\"kind\":\"{kind}\",\"heuristic_weight\":{heuristic_weight},\"queries\":{},\"mean_waypoints\":{:.1},\"us_per_path\":{us:.1}}}",
        pairs.len(),
        waypoints as f64 / pairs.len() as f64
    );
}

fn time_crowd(map: &TrainingMap, kind: &str) {
    let planner = CoarsePlanner::new(&map.grid, &PlannerConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut crowd = Crowd::wandering(
        &planner,
        15,
        &[(map.start, 4.0)],
        None,
        &CrowdConfig::default(),
        &mut rng,
    )
    .expect("crowd");
    let robot_at = |s: usize| {
        let t = (s % 400) as f32 / 400.0;
        [
            map.start[0] + t * (map.goal[0] - map.start[0]),
            map.start[1] + t * (map.goal[1] - map.start[1]),
        ]
    };
    for s in 0..500 {
        crowd.step(0.2, &map.grid, &planner, (robot_at(s), 0.5), &mut rng);
    }
    let t = Instant::now();
    for s in 0..STEPS {
        crowd.step(
            0.2,
            black_box(&map.grid),
            &planner,
            (robot_at(s), 0.5),
            &mut rng,
        );
    }
    let ns = t.elapsed().as_secs_f64() * 1e9 / STEPS as f64;
    // The same steps again, counting new goals (each costs one A* query).
    let mut goals = 0usize;
    for s in 0..STEPS {
        let before: Vec<[f32; 2]> = crowd
            .pedestrians()
            .iter()
            .map(|p| p.destination())
            .collect();
        crowd.step(0.2, &map.grid, &planner, (robot_at(s), 0.5), &mut rng);
        goals += crowd
            .pedestrians()
            .iter()
            .zip(&before)
            .filter(|(p, b)| p.destination() != **b)
            .count();
    }
    let goals_per_step = goals as f64 / STEPS as f64;
    println!(
        "{{\"figure\":\"crowd_step\",\"kind\":\"{kind}\",\"pedestrians\":15,\"dt\":0.2,\"steps\":{STEPS},\"ns_per_step\":{ns:.0},\"new_goals_per_step\":{goals_per_step:.4}}}"
    );
}

fn main() {
    for indoor_ratio in [1.0, 0.0] {
        time_generation(indoor_ratio, 0.05);
        let map = time_generation(indoor_ratio, 0.1);
        let kind = kind_name(indoor_ratio);
        time_paths(&map, kind, 1.0);
        time_paths(&map, kind, 2.0);
        time_crowd(&map, kind);
    }
}
