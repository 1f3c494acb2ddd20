//! The shipped scenario files load and validate; broken ones give errors naming the field.

mod common;

use common::scratch_folder;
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
    let (_guard, dir) = scratch_folder("scn");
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
            "field `speed`: line 9, column 1",
            "unknown field `speed`",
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

/// The corridor scenario with its map path made absolute, `edit` applied, written as
/// `name.toml` into a fresh folder; the error of loading it.
fn corridor_error(name: &str, edit: impl Fn(&str) -> String) -> String {
    let text = std::fs::read_to_string(scenario_dir().join("corridor.toml")).unwrap();
    let map = scenario_dir().join("../../maps/keti4floor.yaml");
    let text = text.replace("../../maps/keti4floor.yaml", &map.display().to_string());
    let (_guard, dir) = scratch_folder("hostile");
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, edit(&text)).unwrap();
    let msg = Scenario::load(&file, &EnvConfig::default())
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(msg.contains(&format!("{name}.toml: field `")), "{msg}");
    msg
}

#[test]
fn huge_resolution_factors_are_errors_not_panics_or_gigabytes() {
    // Once an index out of bounds in the planner.
    let msg = corridor_error("factor-1e37", |t| {
        t.replace("resolution_factor = 1.5", "resolution_factor = 1e37")
    });
    assert!(
        msg.contains("field `resolution_factor`") && msg.contains("must lie in [0.01, 100]"),
        "{msg}"
    );
    // Once 3 GB of planner cells: now refused from the size alone.
    let msg = corridor_error("factor-100", |t| {
        t.replace("resolution_factor = 1.5", "resolution_factor = 100")
    });
    assert!(
        msg.contains("field `resolution_factor`: 100 times the `resolution` of")
            && msg.contains("keti4floor.yaml")
            && msg.contains(&format!(
                "limit of {}",
                nav_plan::planner::MAX_PLANNER_CELLS
            )),
        "{msg}"
    );
}

#[test]
fn a_map_yaml_resolution_of_10_is_refused_by_the_planner_limit() {
    let (_guard, dir) = scratch_folder("res10");
    let pgm = scenario_dir().join("../../maps/keti4floor.pgm");
    let yaml = std::fs::read_to_string(scenario_dir().join("../../maps/keti4floor.yaml"))
        .unwrap()
        .replace(
            "image: keti4floor.pgm",
            &format!("image: {}", pgm.display()),
        )
        .replace("resolution: 0.050000", "resolution: 10");
    let map = dir.join("coarse.yaml");
    std::fs::write(&map, yaml).unwrap();
    let msg = corridor_error("res-10", |t| {
        t.replace(
            &scenario_dir()
                .join("../../maps/keti4floor.yaml")
                .display()
                .to_string(),
            &map.display().to_string(),
        )
    });
    assert!(
        msg.contains("field `resolution_factor`: 1.5 times the `resolution` of")
            && msg.contains("coarse.yaml gives 15 m a pixel")
            && msg.contains("planner cells"),
        "{msg}"
    );
}

#[test]
fn nothing_in_a_scenario_is_dropped_or_capped_silently() {
    let msg = corridor_error("xyz", |t| {
        t.replace("start = [10.0, 23.4]", "start = [10.0, 23.4, 5.0]")
    });
    assert!(
        msg.contains("field `robot.start`: line 11, column 9: invalid length 3"),
        "{msg}"
    );
    let msg = corridor_error("short", |t| {
        t.replacen("goal = [10.0, 23.4]", "goal = [10.0]", 1)
    });
    assert!(
        msg.contains("field `pedestrians[0].goal`: line 17"),
        "{msg}"
    );
    let msg = corridor_error("steps-float", |t| {
        t.replace("max_steps = 1000", "max_steps = 1e12")
    });
    assert!(
        msg.contains("field `max_steps`: line 8, column 13: invalid type: floating point")
            && msg.contains("expected a whole number of steps in [1, 100000]"),
        "{msg}"
    );
    let msg = corridor_error("steps-big", |t| {
        t.replace("max_steps = 1000", "max_steps = 1000000000000")
    });
    assert!(
        msg.contains("field `max_steps`: line 8, column 13: invalid value: integer `1000000000000`, expected a whole number of steps in [1, 100000]"),
        "{msg}"
    );
    let msg = corridor_error("steps-zero", |t| {
        t.replace("max_steps = 1000", "max_steps = 0")
    });
    assert!(msg.contains("invalid value: integer `0`"), "{msg}");
    let msg = corridor_error("syntax", |t| t.replace("heading = 0.0", "heading = 0.0.0"));
    assert!(
        msg.contains("field `robot.heading`: line 12, column"),
        "{msg}"
    );
    let msg = corridor_error("missing", |t| t.replace("heading = 0.0\n", ""));
    assert!(
        msg.contains("field `(toml)`: line") && msg.contains("missing field `heading`"),
        "{msg}"
    );
    let msg = corridor_error("name", |t| {
        t.replace("name = \"corridor\"", "name = \"  \"")
    });
    assert!(msg.contains("field `name`: is empty"), "{msg}");
    let msg = corridor_error("crowd", |t| {
        let route = "\n[[pedestrians]]\nstart = [30.0, 19.0]\ngoal = [10.0, 23.4]\n";
        format!(
            "{t}{}",
            route.repeat(nav_sim::scenario::MAX_SCENARIO_PEDESTRIANS)
        )
    });
    assert!(
        msg.contains("field `pedestrians`: 1004 routes, more than the limit of 1000"),
        "{msg}"
    );
}

#[test]
fn out_of_bound_headings_goals_and_radii_are_refused_by_field() {
    let msg = corridor_error("heading", |t| t.replace("heading = 0.0", "heading = 1e30"));
    assert!(
        msg.contains("field `robot.heading`") && msg.contains("within"),
        "{msg}"
    );
    let msg = corridor_error("goal-radius", |t| {
        t.replace("goal_radius = 1.0", "goal_radius = 1e6")
    });
    assert!(
        msg.contains("field `goal_radius`") && msg.contains("at most"),
        "{msg}"
    );
    let msg = corridor_error("goal-at-start", |t| {
        t.replacen("goal = [16.2, 40.0]", "goal = [10.0, 23.4]", 1)
    });
    assert!(
        msg.contains("field `robot.goal`") && msg.contains("at once"),
        "{msg}"
    );
}
