use super::*;
use crate::dwa::DwaConfig;
use crate::dwa_controller::DwaFactory;

const TINY: &str = r#"
name = "tiny"
set = "validation"

[[entry]]
family = "hall"
seeds = [0, 1]
distance_m = [6.0, 9.0]
detour = [1.0, 1.3]

[[entry]]
family = "narrow"
seeds = [0]
distance_m = [6.0, 9.0]
detour = [1.0, 2.0]
"#;

fn load(text: &str) -> Result<Suite, SuiteError> {
    Suite::from_toml(text, Path::new("suites/x.toml"), &EnvConfig::default())
}

/// The error of `text` as text: it must name the file.
fn problem(text: &str) -> String {
    let e = load(text).expect_err("rejected").to_string();
    assert!(e.starts_with("suites/x.toml: "), "{e}");
    e
}

#[test]
fn a_tiny_suite_loads_its_layouts_in_file_order() {
    let suite = load(TINY).unwrap();
    assert_eq!(suite.name, "tiny");
    let names: Vec<String> = suite.layouts.iter().map(|l| l.generated().name()).collect();
    assert_eq!(
        names,
        [
            "hall-validation-0",
            "hall-validation-1",
            "narrow-validation-0"
        ]
    );
    assert_eq!(suite.families(), [LayoutFamily::Hall, LayoutFamily::Narrow]);
    for l in &suite.layouts {
        let w = l.layout_world();
        assert_eq!(w.goal_radius, 1.0);
        assert_eq!(
            w.max_steps,
            ((25.0 * w.layout.route_m).ceil() as usize).max(300)
        );
        assert!(!l.layout().walls.is_empty());
    }
}

#[test]
fn bad_suites_are_rejected_with_the_entry_and_the_problem() {
    let entry = |family: &str, seeds: &str, distance: &str, detour: &str| {
        format!(
            "name = \"x\"\nset = \"test\"\n[[entry]]\nfamily = \"{family}\"\nseeds = {seeds}\n\
             distance_m = {distance}\ndetour = {detour}\n"
        )
    };
    let e = problem(&entry("kitchen", "[1]", "[6, 9]", "[1, 2]"));
    assert!(
        e.contains("entry 1: unknown family `kitchen`") && e.contains("office"),
        "{e}"
    );
    let e = problem(&entry("maze", "[]", "[6, 9]", "[1, 2]"));
    assert!(
        e.contains("entry 1: family `maze`: `seeds` is empty"),
        "{e}"
    );
    let e = problem(&entry("maze", "[3, 4, 3]", "[6, 9]", "[1, 2]"));
    assert!(e.contains("seed 3 is listed twice"), "{e}");
    let e = problem(&entry("maze", "[-3]", "[6, 9]", "[1, 2]"));
    assert!(e.contains("-3"), "{e}");
    let e = problem(&entry("maze", "[1]", "[6, 70]", "[1, 2]"));
    assert!(
        e.contains("entry 1: maze layouts: impossible difficulty"),
        "{e}"
    );
    let e = problem(&entry("hall", "[1]", "[6, 9]", "[2.5, 3]"));
    assert!(e.contains("outside the [1, 1.6]"), "{e}");
    let twice = format!(
        "{}[[entry]]\nfamily = \"maze\"\nseeds = [7, 1]\ndistance_m = [10, 20]\ndetour = [1, 3]\n",
        entry("maze", "[1]", "[6, 9]", "[1, 2]")
    );
    let e = problem(&twice);
    assert!(
        e.contains("entry 2: family `maze`: seed 1 is already drawn by entry 1"),
        "{e}"
    );
    let e = problem(&format!(
        "{}colour = \"red\"\n",
        entry("maze", "[1]", "[6, 9]", "[1, 2]")
    ));
    assert!(e.contains("colour"), "{e}");
    let e = problem(&entry("maze", "[1]", "[6, 9]", "[1, 2]").replace("\"test\"", "\"training\""));
    assert!(e.contains("held-out"), "{e}");
    let e = problem("name = \"x\"\nset = \"test\"\n");
    assert!(e.contains("no [[entry]]"), "{e}");
    // Arrays of a fixed length take no extra elements; TOML errors give the line.
    let e = problem(&entry("maze", "[1]", "[10.0, 25.0, 999.0]", "[1, 2]"));
    assert!(
        e.contains("invalid length 3") && e.contains("line 6"),
        "{e}"
    );
    let e = problem(&entry("maze", "[1]", "[6, 9]", "[1.1, 2.0, -5]"));
    assert!(e.contains("invalid length 3"), "{e}");
    // Every number has a bound that keeps the work proportional to what was asked.
    let base = entry("maze", "[1]", "[6, 9]", "[1, 2]");
    for (key, value, named) in [
        ("goal_radius", "1e6", "goal_radius"),
        ("steps_per_route_metre", "1e30", "steps_per_route_metre"),
        ("min_steps", "18446744073709551615", "min_steps"),
    ] {
        let e = problem(&base.replace(
            "set = \"test\"\n",
            &format!("set = \"test\"\n{key} = {value}\n"),
        ));
        assert!(e.contains(named), "{key} = {value}: {e}");
    }
    let many: Vec<String> = (0..1001).map(|i| i.to_string()).collect();
    let e = problem(&entry(
        "maze",
        &format!("[{}]", many.join(", ")),
        "[6, 9]",
        "[1, 2]",
    ));
    assert!(e.contains("1001 layouts"), "{e}");
}

#[test]
fn suite_runs_are_paired_and_summarised_per_family_and_overall() {
    let suite = load(TINY).unwrap();
    let factory = DwaFactory::following_routes(DwaConfig::default(), 1.5).unwrap();
    let config = EvalConfig {
        runs: 2,
        seed: 5,
        protocol: Protocol::Strict,
        max_steps: 400,
    };
    let records = evaluate_suite(&suite, &factory, &config, &|| {}).unwrap();
    assert_eq!(records.len(), 3);
    assert!(records.iter().all(|r| r.len() == 2));
    assert_eq!(records[0][1].seed, episode_seed(episode_seed(5, 0), 1));
    let again = evaluate_suite(&suite, &factory, &config, &|| {}).unwrap();
    assert_eq!(records, again);
    let rows = summarize_suite("DWA + A* route", &suite, Protocol::Strict, &records).unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r.summary.scenario.as_str()).collect();
    assert_eq!(names, ["hall", "narrow", "all"]);
    assert_eq!((rows[0].layouts, rows[0].summary.runs), (2, 4));
    assert_eq!((rows[2].layouts, rows[2].summary.runs), (3, 6));
    let successes: usize = rows[..2].iter().map(|r| r.summary.success.count).sum();
    assert_eq!(successes, rows[2].summary.success.count);
    for r in &rows {
        assert!(
            (0.0..=r.summary.success_rate + 1e-12).contains(&r.spl),
            "{r:?}"
        );
    }
}

#[test]
fn mutated_suites_load_or_name_the_file_never_panic() {
    use rand::{RngExt, SeedableRng};
    let hostile = [
        "0",
        "-1",
        "1e30",
        "-1e30",
        "nan",
        "inf",
        "18446744073709551615",
        "\"x\"",
        "[]",
        "[1, 2, 3]",
        "true",
        "1e-30",
    ];
    let values: Vec<(usize, usize)> = TINY
        .match_indices(" = ")
        .map(|(i, _)| {
            let start = i + 3;
            (start, start + TINY[start..].find('\n').unwrap_or(0))
        })
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..150 {
        let (start, end) = values[rng.random_range(0..values.len())];
        let with = hostile[rng.random_range(0..hostile.len())];
        let text = format!("{}{with}{}", &TINY[..start], &TINY[end..]);
        match load(&text) {
            Ok(suite) => {
                accepted += 1;
                assert!(!suite.layouts.is_empty() && suite.layouts.len() <= MAX_SUITE_LAYOUTS);
            }
            Err(e) => {
                refused += 1;
                assert!(e.to_string().starts_with("suites/x.toml: "), "{e}");
            }
        }
    }
    assert!(
        accepted > 0 && refused > 0,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn a_crowd_table_scales_the_pedestrians_and_sets_the_crowd_of_every_layout() {
    let plain = load(TINY).unwrap();
    // The table may stand after the entries: TOML puts it at the top level either way.
    let crowd = format!(
        "{TINY}\n[crowd]\nrobot_blind_share = 1.0\ncrossing_share = 0.5\npedestrian_factor = 2.5\n"
    );
    let dense = load(&crowd).unwrap();
    for (a, b) in plain.layouts.iter().zip(&dense.layouts) {
        let (n, m) = (a.generated().map.pedestrians, b.generated().map.pedestrians);
        assert_eq!(m, (n as f32 * 2.5).round() as usize);
        assert_eq!(b.config.crowd.robot_blind_share, 1.0);
        assert_eq!(b.config.crowd.crossing_share, 0.5);
        assert_eq!(a.config.crowd.robot_blind_share, 0.0);
        assert_eq!(
            a.generated().map.goal,
            b.generated().map.goal,
            "the same layouts"
        );
    }
    for (table, expected) in [
        (
            "[crowd]\npedestrian_factor = 6.0",
            "`crowd.pedestrian_factor` is 6",
        ),
        (
            "[crowd]\npedestrian_factor = nan",
            "`crowd.pedestrian_factor` is NaN",
        ),
        ("[crowd]\nrobot_blind_share = 2.0", "robot_blind_share"),
        ("[crowd]\ndensity = 2.0", "unknown field `density`"),
    ] {
        let e = problem(&format!("{TINY}\n{table}\n"));
        assert!(e.contains(expected), "{table}: {e}");
    }
}

#[test]
fn the_far_office_tiers_load_with_goals_40_to_60_m_away() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/suites");
    for (file, layouts) in [
        ("validation-far-office.toml", 10),
        ("test-far-office.toml", 11),
    ] {
        let suite = Suite::load(&root.join(file), &EnvConfig::default()).unwrap();
        assert_eq!(suite.layouts.len(), layouts, "{file}");
        for layout in &suite.layouts {
            let generated = layout.generated();
            assert_eq!(generated.family, LayoutFamily::Office);
            assert!((40.0..=60.0).contains(&generated.straight_m), "{file}");
        }
    }
}
