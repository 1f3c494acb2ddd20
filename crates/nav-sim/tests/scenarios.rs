//! The shipped scenario files load and validate; broken ones give errors naming the field.

use std::path::{Path, PathBuf};

use nav_sim::config::EnvConfig;
use nav_sim::scenario::Scenario;

fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

#[test]
fn shipped_scenarios_are_valid() {
    let cfg = EnvConfig::default();
    for (name, routes) in [("corridor", 4), ("mall", 8), ("office", 9)] {
        let s = Scenario::load(&scenario_dir().join(format!("{name}.toml")), &cfg)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.name, name);
        assert_eq!(s.routes.len(), routes);
        assert_eq!(s.goal_radius, 1.0);
        assert_eq!(s.max_steps, 1000);
    }
}

#[test]
fn bad_scenarios_name_file_field_and_point() {
    let cfg = EnvConfig::default();
    let text = std::fs::read_to_string(scenario_dir().join("corridor.toml")).unwrap();
    let map = scenario_dir().join("../../maps/keti4floor.yaml");
    let text = text.replace("../../maps/keti4floor.yaml", &map.display().to_string());
    let dir = std::env::temp_dir().join(format!("nav-sim-scn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "wall",
            text.replace("goal = [16.2, 40.0]\n\n[[", "goal = [0.5, 0.5]\n\n[["),
            "robot.goal",
            "(0.5, 0.5)",
        ),
        (
            "ped",
            text.replacen("start = [30.0, 19.0]", "start = [30.0, 1.0]", 1),
            "pedestrians[0].goal",
            "(30, 1)",
        ),
        (
            "key",
            text.replace("max_steps = 1000", "max_steps = 1000\nspeed = 2"),
            "(toml)",
            "speed",
        ),
        (
            "factor",
            text.replace("resolution_factor = 1.5", "resolution_factor = -1"),
            "resolution_factor",
            "-1",
        ),
    ];
    for (name, body, field, point) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, body).unwrap();
        let msg = Scenario::load(&file, &cfg).unwrap_err().to_string();
        assert!(msg.contains(&format!("{name}.toml")), "{msg}");
        assert!(msg.contains(field) && msg.contains(point), "{name}: {msg}");
    }
}
