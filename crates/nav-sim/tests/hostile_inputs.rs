//! Long randomised sweeps over the parsers of the files a user hands in: map YAML, PGM
//! images and scenario TOML. Every case must end quickly in a loaded map or scenario or in an
//! error that names the file, never in a panic, and the process's peak memory must stay far
//! below what a hostile header declares. A short sweep of each parser runs with the ordinary
//! tests; the long ones take minutes, so they are ignored by default: run them with
//! `cargo test -p nav-sim --test hostile_inputs -- --ignored` (`PROPTEST_CASES` sets the cases).
//! (The concrete faults they look for have fast tests in `map_loader.rs` and `scenarios.rs`.)

mod common;

use common::scratch_folder;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nav_sim::config::EnvConfig;
use nav_sim::ros_map::{MAX_MAP_CELLS, MapFrame, load_ros_map};
use nav_sim::scenario::{MAX_SCENARIO_PEDESTRIANS, MAX_SCENARIO_STEPS, Scenario};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Cases per long sweep, unless `PROPTEST_CASES` says otherwise.
const CASES: u32 = 10_000;
/// Cases per short sweep, run with the ordinary tests.
const QUICK_CASES: u32 = 64;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(CASES)
}

/// Longest a single case may take (a release build needs well under a second).
const CASE_TIME: Duration = Duration::from_secs(10);

/// Peak resident memory the whole sweep may reach: a small multiple of the largest map the
/// cases can hold, nowhere near the gigabytes their headers claim.
const PEAK_MEMORY: u64 = 1 << 30;

/// The process's peak resident memory in bytes, from `/proc/self/status` (Linux; `None`
/// elsewhere, where the sweeps check time and errors only).
fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Checks the time of one case and the process's peak memory so far.
fn check_budget(started: Instant, case: &str) -> Result<(), TestCaseError> {
    let took = started.elapsed();
    prop_assert!(took < CASE_TIME, "{case}: took {took:?}");
    if let Some(peak) = peak_memory() {
        prop_assert!(peak < PEAK_MEMORY, "{case}: peak memory {peak} bytes");
    }
    Ok(())
}

/// A header number: small, at the limits, huge, or not a number at all.
fn header_number() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0_u64..64).prop_map(|n| n.to_string()),
        1 => (0_u64..5000).prop_map(|n| n.to_string()),
        // Powers of two and their neighbours: products that reach and pass 2^64.
        3 => (0_u32..64, -1_i8..=1).prop_map(|(k, d)| (1_u64 << k).wrapping_add_signed(d.into()).to_string()),
        2 => prop::sample::select(vec![
            "4096", "4097", "16777216", "16777217", "65535", "65536", "100000",
            "2147483648", "4294967296", "18446744073709551615", "18446744073709551616",
            "99999999999999999999999", "-1", "0", "+3", "1e3", "0x10", "",
        ])
        .prop_map(str::to_string),
        1 => "[0-9a-zA-Z#.\\-]{0,12}",
    ]
}

/// Whitespace or a comment between header tokens.
fn separator() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => Just(" ".to_string()),
        2 => Just("\n".to_string()),
        1 => Just("\t\r\n".to_string()),
        1 => "\n# [ -~]{0,40}\n",
        1 => Just(String::new()),
    ]
}

/// A PGM file: a random header (magic, width, height, maxval) and a random body, or a valid
/// small image with a few of its bytes changed.
fn pgm_file() -> impl Strategy<Value = Vec<u8>> {
    let magic = prop_oneof![
        4 => Just("P5"),
        4 => Just("P2"),
        1 => prop::sample::select(vec!["P6", "p5", "P", ""]),
    ];
    let header = (
        magic,
        header_number(),
        header_number(),
        header_number(),
        prop::collection::vec(separator(), 4),
    );
    let body = prop_oneof![
        prop::collection::vec(any::<u8>(), 0..4096),
        prop::collection::vec((0_u32..70_000).prop_map(|v| v.to_string()), 0..600)
            .prop_map(|values| values.join(" ").into_bytes()),
    ];
    let random = (header, body).prop_map(|((magic, w, h, maxval, sep), body)| {
        let mut file = format!(
            "{magic}{}{w}{}{h}{}{maxval}{}",
            sep[0], sep[1], sep[2], sep[3]
        )
        .into_bytes();
        file.extend(body);
        file
    });
    let mutated = (
        (1_usize..40, 1_usize..30, any::<bool>()),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0_u8..3), 1..8),
    )
        .prop_map(|((w, h, binary), edits)| {
            let mut file = if binary {
                let mut f = format!("P5\n{w} {h}\n255\n").into_bytes();
                f.extend((0..w * h).map(|i| (i * 37 % 256) as u8));
                f
            } else {
                let values: Vec<String> = (0..w * h).map(|i| (i * 37 % 256).to_string()).collect();
                format!("P2\n{w} {h}\n255\n{}\n", values.join(" ")).into_bytes()
            };
            for (at, byte, kind) in edits {
                let i = at.index(file.len() + 1);
                match kind {
                    0 if i < file.len() => file[i] = byte,
                    1 => file.insert(i, byte),
                    _ if i < file.len() => {
                        file.remove(i);
                    }
                    _ => {}
                }
            }
            file
        });
    prop_oneof![random, mutated]
}

const GOOD_YAML: &str = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

/// A YAML value: numbers of every kind, lists of any length, quoted and unquoted text.
fn yaml_value() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        (-1e3_f64..1e3).prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "0",
            "-0",
            "1",
            "0.5",
            "1e37",
            "3e38",
            "1e39",
            "1e-45",
            "nan",
            "inf",
            "-inf",
            "NaN",
            "1e",
            "",
            "0.05.1",
            "true",
            "99999999999999999999",
        ])
        .prop_map(str::to_string),
    ];
    prop_oneof![
        3 => number.clone(),
        2 => prop::collection::vec(number, 0..6).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => prop::sample::select(vec!["m.pgm", "\"m.pgm\"", "'m.pgm'", "missing.pgm", "", "trinary", "scale", "\"", "[", "]"])
            .prop_map(str::to_string),
        1 => "[ -~]{0,30}",
    ]
}

/// A YAML file: the good one with some lines replaced, repeated or added.
fn yaml_file() -> impl Strategy<Value = String> {
    let keys = prop::sample::select(vec![
        "image",
        "resolution",
        "origin",
        "negate",
        "occupied_thresh",
        "free_thresh",
        "mode",
        "colour",
        "",
        "origin ",
        " image",
    ]);
    prop::collection::vec((keys, yaml_value(), 0_u8..4), 0..6).prop_map(|edits| {
        let mut lines: Vec<String> = GOOD_YAML.lines().map(str::to_string).collect();
        for (key, value, kind) in edits {
            let line = format!("{key}: {value}");
            match kind {
                0 => {
                    if let Some(l) = lines.iter_mut().find(|l| l.starts_with(key)) {
                        *l = line;
                    }
                }
                1 => lines.push(line),
                2 => lines.retain(|l| !l.starts_with(key) || key.is_empty()),
                _ => lines.push(value),
            }
        }
        lines.join("\n")
    })
}

/// Writes the map files into `dir` and loads them.
fn load(dir: &Path, yaml: &str, pgm: &[u8], frame: &MapFrame) -> Result<(), TestCaseError> {
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    std::fs::write(dir.join("m.yaml"), yaml).unwrap();
    let started = Instant::now();
    match load_ros_map(&dir.join("m.yaml"), frame) {
        Ok(grid) => {
            prop_assert!(grid.width() * grid.height() <= MAX_MAP_CELLS);
            prop_assert!(grid.resolution().is_finite() && grid.resolution() > 0.0);
            let [ex, ey] = grid.extent();
            prop_assert!(ex.is_finite() && ey.is_finite());
        }
        Err(e) => {
            let msg = e.to_string();
            // It names the file: the YAML, the PGM, or the image the YAML points at.
            prop_assert!(msg.starts_with(&dir.display().to_string()), "{msg}");
        }
    }
    check_budget(started, "map")
}

/// A tiny map: 40 x 40 pixels of 0.25 m, a wall around the border.
fn write_tiny_map(dir: &Path) -> PathBuf {
    let n = 40;
    let mut pgm = format!("P5\n{n} {n}\n255\n").into_bytes();
    pgm.extend((0..n * n).map(|i| {
        let (x, y) = (i % n, i / n);
        if x == 0 || y == 0 || x == n - 1 || y == n - 1 {
            0
        } else {
            255
        }
    }));
    std::fs::write(dir.join("tiny.pgm"), pgm).unwrap();
    let yaml = dir.join("tiny.yaml");
    std::fs::write(
        &yaml,
        GOOD_YAML
            .replace("m.pgm", "tiny.pgm")
            .replace("0.05", "0.25"),
    )
    .unwrap();
    yaml
}

/// A TOML number: plain, huge, not finite, an integer where a float goes, or not a number.
fn toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (1.0_f64..9.0).prop_map(|v| format!("{v:.2}")),
        1 => prop::sample::select(vec![
            "0", "-1", "1e12", "1e37", "1e39", "1e-40", "nan", "inf", "-inf", "100", "25.6",
            "1000000000000", "18446744073709551616", "\"5\"", "[]", "true", "1_000", "0x10",
        ])
        .prop_map(str::to_string),
    ]
}

/// A point with any number of entries.
fn toml_point() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => ((1.5_f64..8.5), (1.5_f64..8.5)).prop_map(|(x, y)| format!("[{x:.2}, {y:.2}]")),
        1 => prop::collection::vec(toml_number(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => toml_number(),
    ]
}

/// A scenario file for the tiny map with every field drawn, sometimes cut, extended or with a
/// few bytes changed.
fn scenario_file() -> impl Strategy<Value = String> {
    let fields = (
        prop::sample::select(vec!["\"tiny\"", "\"\"", "5", "\"a\\u0000b\""]),
        prop_oneof![4 => Just("1.0".to_string()), 1 => toml_number()],
        prop_oneof![2 => Just("1.0".to_string()), 1 => toml_number()],
        prop_oneof![
            2 => (1_u64..2000).prop_map(|n| n.to_string()),
            1 => Just(MAX_SCENARIO_STEPS.to_string()),
            1 => Just((MAX_SCENARIO_STEPS + 1).to_string()),
            1 => toml_number(),
        ],
        (toml_point(), toml_number(), toml_point()),
        prop::collection::vec((toml_point(), toml_point()), 0..4),
    );
    let text = (fields, prop_oneof![4 => Just(String::new()), 1 => "[a-z_]{1,8} = [0-9]{1,3}\n"])
        .prop_map(|((name, factor, radius, steps, (start, heading, goal), peds), extra)| {
            let mut t = format!(
                "name = {name}\nmap = \"tiny.yaml\"\nresolution_factor = {factor}\ngoal_radius = {radius}\nmax_steps = {steps}\n{extra}\n[robot]\nstart = {start}\nheading = {heading}\ngoal = {goal}\n"
            );
            for (s, g) in peds {
                t.push_str(&format!("\n[[pedestrians]]\nstart = {s}\ngoal = {g}\n"));
            }
            t
        });
    (
        text,
        prop::collection::vec(
            (any::<prop::sample::Index>(), any::<char>(), any::<bool>()),
            0..3,
        ),
        any::<prop::sample::Index>(),
        any::<bool>(),
    )
        .prop_map(|(mut t, edits, cut, do_cut)| {
            for (at, c, insert) in edits {
                let i = t.floor_char_boundary(at.index(t.len() + 1));
                if insert {
                    t.insert(i, c);
                } else if i < t.len() {
                    t.remove(i);
                }
            }
            if do_cut {
                let i = t.floor_char_boundary(cut.index(t.len() + 1));
                t.truncate(i);
            }
            t
        })
}

/// A random PGM image behind a good YAML file.
fn pgm_case(pgm: &[u8], unknown_is_occupied: bool) -> Result<(), TestCaseError> {
    let (_guard, dir) = scratch_folder("hostile-pgm");
    let frame = MapFrame {
        unknown_is_occupied,
        ..MapFrame::default()
    };
    load(&dir, GOOD_YAML, pgm, &frame)
}

/// A random map YAML file in front of a good image, its resolution scaled by `factor`.
fn yaml_case(yaml: &str, factor: f32) -> Result<(), TestCaseError> {
    let (_guard, dir) = scratch_folder("hostile-yaml");
    let pgm = b"P5 4 3 255\n\x00\xff\x80\x00\xff\x80\x00\xff\x80\x00\xff\x80";
    let frame = MapFrame {
        resolution_factor: factor,
        ..MapFrame::default()
    };
    load(&dir, yaml, pgm, &frame)
}

/// A random scenario file on a tiny map: a valid scenario or an error naming a field.
fn scenario_case(text: &str) -> Result<(), TestCaseError> {
    let (_guard, dir) = scratch_folder("hostile-scenario");
    write_tiny_map(&dir);
    let file = dir.join("s.toml");
    std::fs::write(&file, text).unwrap();
    let started = Instant::now();
    match Scenario::load(&file, &EnvConfig::default()) {
        Ok(s) => {
            prop_assert!((1..=MAX_SCENARIO_STEPS).contains(&s.max_steps));
            prop_assert!(s.routes.len() <= MAX_SCENARIO_PEDESTRIANS);
            prop_assert!(s.goal_radius.is_finite() && s.goal_radius > 0.0);
            prop_assert!(!s.name.trim().is_empty());
            for p in [s.start, s.goal]
                .into_iter()
                .chain(s.routes.iter().flat_map(|r| [r.0, r.1]))
            {
                prop_assert!(s.world.planner.is_free(p), "{p:?}");
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains("s.toml: field `"), "{msg}");
        }
    }
    check_budget(started, "scenario")
}

/// Resolution factors tried on the YAML files.
fn factors() -> impl Strategy<Value = f32> {
    prop_oneof![Just(1.0_f32), 1e-3_f32..1e3, Just(1e37), Just(f32::MAX)]
}

// A short sweep of each parser with the ordinary tests.
proptest! {
    // A fixed seed: the same files on every run, so a test run is reproducible.
    #![proptest_config(ProptestConfig {
        cases: QUICK_CASES,
        rng_seed: RngSeed::Fixed(0),
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_few_random_pgm_files(pgm in pgm_file(), unknown_is_occupied in any::<bool>()) {
        pgm_case(&pgm, unknown_is_occupied)?;
    }

    #[test]
    fn a_few_random_map_yaml_files(yaml in yaml_file(), factor in factors()) {
        yaml_case(&yaml, factor)?;
    }

    #[test]
    fn a_few_random_scenario_files(text in scenario_file()) {
        scenario_case(&text)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    #[ignore = "long sweep: run with --ignored"]
    fn any_pgm_gives_a_bounded_grid_or_an_error(pgm in pgm_file(), unknown_is_occupied in any::<bool>()) {
        pgm_case(&pgm, unknown_is_occupied)?;
    }

    #[test]
    #[ignore = "long sweep: run with --ignored"]
    fn any_map_yaml_gives_a_bounded_grid_or_an_error(yaml in yaml_file(), factor in factors()) {
        yaml_case(&yaml, factor)?;
    }

    #[test]
    #[ignore = "long sweep: run with --ignored"]
    fn any_scenario_gives_a_valid_scenario_or_an_error(text in scenario_file()) {
        scenario_case(&text)?;
    }
}
