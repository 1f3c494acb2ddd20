//! The `[crowd]` table of scenario files: pedestrians that ignore the robot, and a density
//! factor.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nav_sim::config::EnvConfig;
use nav_sim::env::{EnvSource, NavEnv};
use nav_sim::scenario::Scenario;

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

/// The corridor scenario with `extra` appended, written to a temporary file whose map path
/// points at the shipped map. The file is deleted when the returned path is dropped.
fn corridor_with(extra: &str, tag: &str) -> tempfile::TempPath {
    let text = std::fs::read_to_string(scenarios().join("corridor.toml")).unwrap();
    let map = scenarios().join("../../maps/keti4floor.yaml");
    let text = text.replace(
        "map = \"../../maps/keti4floor.yaml\"",
        &format!("map = {:?}", map.to_string_lossy()),
    );
    let file = tempfile::Builder::new()
        .prefix(&format!("crowd-{tag}-"))
        .suffix(".toml")
        .tempfile()
        .unwrap()
        .into_temp_path();
    std::fs::write(&file, format!("{text}\n{extra}\n")).unwrap();
    file
}

fn load(file: &Path) -> Result<Scenario, nav_sim::scenario::ScenarioError> {
    Scenario::load(file, &EnvConfig::default())
}

#[test]
fn a_density_factor_adds_pedestrians_along_the_routes() {
    let cfg = EnvConfig::default();
    let plain = Scenario::load(&scenarios().join("corridor.toml"), &cfg).unwrap();
    let dense = load(&corridor_with("[crowd]\ndensity = 2.5", "dense")).unwrap();
    assert_eq!(plain.routes.len(), 4);
    assert_eq!(dense.routes.len(), 10);
    // The written routes come first, unchanged; the others share their goals.
    assert_eq!(dense.routes[..4], plain.routes[..]);
    for (k, &(start, goal)) in dense.routes.iter().enumerate().skip(4) {
        assert_eq!(goal, plain.routes[k % 4].1);
        assert_ne!(
            start,
            plain.routes[k % 4].0,
            "pedestrian {k} starts on another"
        );
        assert!(dense.world.planner.is_free(start));
    }
    let sparse = load(&corridor_with("[crowd]\ndensity = 0.5", "sparse")).unwrap();
    assert_eq!(sparse.routes, plain.routes[..2]);
    // Episodes of the dense scenario have the added pedestrians.
    let mut env = NavEnv::new(cfg, EnvSource::Scenario(Arc::new(dense))).unwrap();
    env.reset(3).unwrap();
    assert_eq!(env.pedestrians().len(), 10);
}

#[test]
fn bad_crowd_tables_name_the_field() {
    let err = load(&corridor_with("[crowd]\ndensity = -1.0", "negative")).unwrap_err();
    assert_eq!(err.field, "crowd.density");
    assert!(err.problem.contains("-1"), "{err}");
    let err = load(&corridor_with("[crowd]\ndensity = 1e6", "huge")).unwrap_err();
    assert_eq!(err.field, "crowd.density");
    let err = load(&corridor_with("[crowd]\nyield = false", "unknown")).unwrap_err();
    assert!(err.to_string().contains("yield"), "{err}");
}

/// Pedestrian positions over `steps` steps of an episode in which the robot drives `v`.
fn pedestrian_track(scenario: &Arc<Scenario>, v: f32, steps: usize) -> Vec<[f32; 2]> {
    let mut env = NavEnv::new(EnvConfig::default(), EnvSource::Scenario(scenario.clone())).unwrap();
    env.reset(11).unwrap();
    let mut track = Vec::new();
    for _ in 0..steps {
        let step = env.step([v, 0.0]).unwrap();
        track.extend(env.pedestrians().iter().map(|p| p.position));
        if step.terminated || step.truncated {
            break;
        }
    }
    track
}

#[test]
fn pedestrians_that_ignore_the_robot_walk_the_same_whatever_it_does() {
    let yielding = Arc::new(
        Scenario::load(&scenarios().join("corridor.toml"), &EnvConfig::default()).unwrap(),
    );
    let ignoring =
        Arc::new(load(&corridor_with("[crowd]\nignores_robot = true", "ignoring")).unwrap());
    assert!(ignoring.crowd.ignores_robot && !yielding.crowd.ignores_robot);
    // One pedestrian walks to the robot's start: standing there or driving off changes
    // the yielding crowd's walk, not the ignoring one's.
    let steps = 300;
    assert_ne!(
        pedestrian_track(&yielding, 0.0, steps),
        pedestrian_track(&yielding, 0.3, steps)
    );
    assert_eq!(
        pedestrian_track(&ignoring, 0.0, steps),
        pedestrian_track(&ignoring, 0.3, steps)
    );
}

#[test]
fn a_pedestrian_walking_into_a_standing_robot_is_not_the_robot_driving_into_it() {
    let ignoring =
        Arc::new(load(&corridor_with("[crowd]\nignores_robot = true", "who-hit")).unwrap());
    // Standing at the start, where a pedestrian's route ends: only it can walk in.
    let mut walked_in = 0;
    for seed in 0..8 {
        let mut env =
            NavEnv::new(EnvConfig::default(), EnvSource::Scenario(ignoring.clone())).unwrap();
        env.reset(seed).unwrap();
        for _ in 0..1000 {
            let step = env.step([0.0, 0.0]).unwrap();
            if step.info.pedestrian_crash {
                walked_in += 1;
                assert!(!step.info.robot_drove_into_pedestrian);
            }
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    assert!(walked_in > 0, "no pedestrian reached the standing robot");
    // Driving on, every pedestrian crash in which the robot closed in counts as its own.
    let mut env = NavEnv::new(EnvConfig::default(), EnvSource::Scenario(ignoring)).unwrap();
    env.reset(11).unwrap();
    let (mut crashes, mut drove_in) = (0, 0);
    for _ in 0..400 {
        let step = env.step([0.5, 0.0]).unwrap();
        crashes += usize::from(step.info.pedestrian_crash);
        drove_in += usize::from(step.info.robot_drove_into_pedestrian);
        assert!(!step.info.robot_drove_into_pedestrian || step.info.pedestrian_crash);
        if step.terminated || step.truncated {
            break;
        }
    }
    assert!(drove_in <= crashes);
}
