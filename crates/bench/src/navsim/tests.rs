use super::*;
use crate::dwa::DwaConfig;
use crate::dwa_controller::DwaFactory;
use crate::runner::{Controller, ControllerFactory, EvalConfig, episode_seed, evaluate, outcomes};
use crate::stats::summarize;
use nav_plan::route::PlannedRoute;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/scenarios/{name}.toml"))
}

fn corridor() -> &'static NavScenario {
    static CORRIDOR: OnceLock<NavScenario> = OnceLock::new();
    CORRIDOR.get_or_init(|| {
        NavScenario::load(&scenario_file("corridor"), EnvConfig::default()).unwrap()
    })
}

/// `runs` paired runs of at most `max_steps` steps from `seed`, under the paper protocol.
fn paper_runs(runs: usize, seed: u64, max_steps: u32) -> EvalConfig {
    EvalConfig {
        runs,
        seed,
        protocol: Protocol::Paper,
        max_steps,
    }
}

/// A controller that writes down its first observation and drives a fixed command.
struct Recorder {
    command: Action,
    seed: u64,
    seen: &'static Mutex<Vec<(u64, Observation)>>,
    recorded: bool,
}

impl Controller<Observation> for Recorder {
    fn reset(&mut self, run_seed: u64, _route: Option<&PlannedRoute>) {
        self.seed = run_seed;
        self.recorded = false;
    }
    fn act(
        &mut self,
        observation: &Observation,
        _pose: [f32; 3],
    ) -> Result<Action, crate::runner::ControllerError> {
        if !self.recorded {
            self.seen
                .lock()
                .unwrap()
                .push((self.seed, observation.clone()));
            self.recorded = true;
        }
        Ok(self.command)
    }
}

struct RecorderFactory(Action, &'static Mutex<Vec<(u64, Observation)>>);

impl ControllerFactory<Observation> for RecorderFactory {
    fn make(&self) -> Box<dyn Controller<Observation>> {
        Box::new(Recorder {
            command: self.0,
            seed: 0,
            seen: self.1,
            recorded: false,
        })
    }
}

#[test]
fn two_methods_see_the_same_first_scan_in_each_run() {
    let scenario = corridor();
    let config = paper_runs(4, 9, 3);
    let make = || scenario.make_env(Protocol::Paper);
    let mut seen = Vec::new();
    for command in [Action { v: 0.5, w: 0.0 }, Action { v: 0.0, w: -0.6 }] {
        let log: &'static Mutex<Vec<(u64, Observation)>> = Box::leak(Box::default());
        evaluate(&make, &RecorderFactory(command, log), &config, &|| ()).unwrap();
        let mut runs = log.lock().unwrap().clone();
        runs.sort_by_key(|r| r.0);
        seen.push(runs);
    }
    assert_eq!(seen[0].len(), 4);
    assert_eq!(seen[0], seen[1]);
    // Different runs draw different noise, so their first scans differ.
    assert_ne!(seen[0][0].1.scan, seen[0][1].1.scan);
}

#[test]
fn the_same_seed_gives_the_same_pedestrians_and_noise_level() {
    let scenario = corridor();
    let mut a = scenario.make_env(Protocol::Paper).unwrap();
    let mut b = scenario.make_env(Protocol::Strict).unwrap();
    let seed = episode_seed(3, 1);
    a.reset(seed).unwrap();
    b.reset(seed).unwrap();
    let positions = |e: &ScenarioEnv| {
        e.env()
            .pedestrians()
            .iter()
            .map(|p| format!("{p:?}"))
            .collect::<Vec<_>>()
    };
    assert_eq!(positions(&a), positions(&b));
    assert!(!positions(&a).is_empty());
    assert_eq!(a.env().noise_sigma(), b.env().noise_sigma());
    a.reset(episode_seed(3, 2)).unwrap();
    assert_ne!(a.env().noise_sigma(), b.env().noise_sigma());
}

#[test]
fn dwa_drives_towards_the_goal_in_a_short_corridor_evaluation() {
    let scenario = corridor();
    let factory = DwaFactory::new(DwaConfig::default()).unwrap();
    for protocol in Protocol::ALL {
        let config = EvalConfig {
            runs: 2,
            seed: 1,
            protocol,
            max_steps: 40,
        };
        let make = || scenario.make_env(protocol);
        let records = evaluate(&make, &factory, &config, &|| ()).unwrap();
        let summary = summarize("DWA", "corridor", protocol, &outcomes(&records)).unwrap();
        assert_eq!(summary.runs, 2);
        for r in &records {
            assert_eq!(r.poses.len() as u32, r.outcome.steps + 1);
            // 40 steps of 0.2 s at up to 0.5 m/s: at most 4 m, and DWA does move.
            assert!(
                r.outcome.path_length_m > 0.5 && r.outcome.path_length_m <= 4.0 + 1e-3,
                "{:?}",
                r.outcome
            );
        }
    }
}

#[test]
fn a_scenario_run_has_a_route_from_the_start_to_the_goal_through_free_cells() {
    let scenario = corridor();
    let mut env = scenario.make_env(Protocol::Paper).unwrap();
    env.reset(3).unwrap();
    let route = env
        .route()
        .expect("the corridor's start and goal are connected")
        .waypoints;
    let [x, y, _] = env.robot_pose();
    let goal = env.env().goal().unwrap();
    assert!(
        (route[0][0] - x).hypot(route[0][1] - y) < 1.0,
        "{:?}",
        route[0]
    );
    assert_eq!(route[route.len() - 1], goal);
    let grid = &env.env().world().unwrap().grid;
    for &[px, py] in &route {
        let (ix, iy) = grid.cell_of(px, py);
        assert!(!grid.is_occupied(ix, iy), "({px}, {py}) in a wall");
    }
    // The corridor route turns its corners: it is far longer than the straight line.
    let length: f32 = route
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    assert!(length > 1.3 * (goal[0] - x).hypot(goal[1] - y), "{length}");
}

#[test]
fn the_route_following_dwa_moves_along_its_route() {
    let scenario = corridor();
    let factory = DwaFactory::following_routes(DwaConfig::default(), 1.5).unwrap();
    let config = paper_runs(2, 1, 40);
    let make = || scenario.make_env(Protocol::Paper);
    for record in evaluate(&make, &factory, &config, &|| ()).unwrap() {
        assert!(record.outcome.path_length_m > 0.5, "{:?}", record.outcome);
    }
}

#[test]
fn layout_covers_start_goal_and_walls() {
    let layout = corridor().layout();
    assert!(!layout.walls.is_empty());
    let [lo, hi] = layout.extent;
    for p in [layout.start, layout.goal] {
        assert!(p[0] > lo[0] && p[0] < hi[0] && p[1] > lo[1] && p[1] < hi[1]);
    }
    assert_eq!(layout.goal_radius, 1.0);
}

#[test]
fn protocols_map_to_the_simulator_crash_rules() {
    assert_eq!(crash_protocol(Protocol::Paper), CrashProtocol::RestorePose);
    assert_eq!(crash_protocol(Protocol::Strict), CrashProtocol::EndEpisode);
}
