//! Recorded crowds: trajectory files written here are replayed at hand-computed points, and
//! every broken file or `[replay]` table gives an error naming the file, the line or field,
//! and the problem.

mod common;

use common::scratch_folder;
use std::path::{Path, PathBuf};

use nav_sim::replay::{
    MAX_REPLAY_FILE_BYTES, MAX_REPLAY_ROWS, Recording, ReplayError, ReplayStart, ReplayTable,
};

/// A table reading `file` with 0.5 s a frame, no rotation and no offset.
fn table(file: &str) -> ReplayTable {
    ReplayTable {
        file: file.into(),
        seconds_per_frame: 0.5,
        offset_m: [0.0, 0.0],
        start_s: ReplayStart::AtSeconds(0.0),
        rotate_deg: 0.0,
        max_speed_mps: nav_sim::replay::MAX_WALKER_SPEED_MPS,
    }
}

/// Writes `rows` as `dir/walk.txt` and loads it with `table`, as the `[replay]` table of the
/// scenario file `dir/scenario.toml`.
fn load(dir: &Path, rows: &str, table: &ReplayTable) -> Result<Recording, ReplayError> {
    std::fs::write(dir.join(&table.file), rows).unwrap();
    table.load(&dir.join("scenario.toml"))
}

/// Three walkers at 0.5 s a frame (frames 10 to 16 are 0 to 3 s), some frames written as
/// floats and one frame's rows out of id order: walker 1 walks from (0, 0) to (2, 0) in
/// [0, 2] s, walker 2 from (5, 5) to (5, 6) in [0, 1] s, walker 3 from (-1, -1) to (-1, 1)
/// in [2, 3] s.
const THREE_WALKERS: &str = "\
10 1 0.0 0.0
10.0 2.0 5.0 5.0

12 2 5.0 6.0
12 1 1.0 0.0
14\t1\t2.0\t0.0
14 3 -1.0 -1.0
16.0 3 -1 1
";

/// A walker's id and point.
type Placed = (u32, [f32; 2]);

fn assert_near(got: &[Placed], want: &[Placed], t: f64) {
    assert_eq!(got.len(), want.len(), "at {t} s: {got:?}, want {want:?}");
    for (&(id, p), &(want_id, q)) in got.iter().zip(want) {
        assert_eq!(id, want_id, "at {t} s: {got:?}, want {want:?}");
        assert!(
            (p[0] - q[0]).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5,
            "at {t} s: walker {id} at {p:?}, want {q:?}"
        );
    }
}

#[test]
fn walkers_are_interpolated_rotated_and_offset() {
    let (_guard, dir) = scratch_folder("replay");
    let plain = load(&dir, THREE_WALKERS, &table("walk.txt")).unwrap();
    assert_eq!(plain.duration_s(), 3.0);
    let ids: Vec<u32> = plain.walkers().iter().map(|w| w.id()).collect();
    assert_eq!(ids, [1, 2, 3]);
    let times: Vec<f64> = plain.walkers()[0]
        .samples()
        .iter()
        .map(|s| s.time_s)
        .collect();
    assert_eq!(times, [0.0, 1.0, 2.0]);
    assert_near(
        &plain.positions_at(0.25),
        &[(1, [0.25, 0.0]), (2, [5.0, 5.25])],
        0.25,
    );

    // A quarter turn counterclockwise takes (x, y) to (-y, x); then (10, 20) is added.
    let turned = ReplayTable {
        rotate_deg: 90.0,
        offset_m: [10.0, 20.0],
        ..table("walk.txt")
    };
    let recording = load(&dir, THREE_WALKERS, &turned).unwrap();
    assert_eq!(recording.duration_s(), 3.0);
    let cases: [(f64, &[Placed]); 9] = [
        (-0.1, &[]),
        (0.0, &[(1, [10.0, 20.0]), (2, [5.0, 25.0])]),
        (0.5, &[(1, [10.0, 20.5]), (2, [4.5, 25.0])]),
        (1.0, &[(1, [10.0, 21.0]), (2, [4.0, 25.0])]),
        (1.5, &[(1, [10.0, 21.5])]),
        (2.0, &[(1, [10.0, 22.0]), (3, [11.0, 19.0])]),
        (2.5, &[(3, [10.0, 19.0])]),
        (3.0, &[(3, [9.0, 19.0])]),
        (3.01, &[]),
    ];
    let mut buffer = vec![(99, [0.0, 0.0])];
    for (t, want) in cases {
        assert_near(&recording.positions_at(t), want, t);
        recording.fill_positions_at(t, &mut buffer);
        assert_near(&buffer, want, t);
    }
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(recording.positions_at(t).is_empty(), "{t}");
    }

    // Presence windows: from each walker's first row to its last.
    let windows: Vec<(u32, f64, f64)> = recording
        .walkers()
        .iter()
        .map(|w| {
            let (a, b) = (w.samples().first().unwrap(), w.samples().last().unwrap());
            (w.id(), a.time_s, b.time_s)
        })
        .collect();
    assert_eq!(windows, [(1, 0.0, 2.0), (2, 0.0, 1.0), (3, 2.0, 3.0)]);
}

#[test]
fn the_trajectory_file_is_relative_to_the_scenario_file() {
    let (_guard, dir) = scratch_folder("replay");
    std::fs::create_dir_all(dir.join("eth")).unwrap();
    std::fs::write(dir.join("eth/walk.txt"), "3 7 1.5 2.5\n").unwrap();
    let t = table("eth/walk.txt");
    let scenario = dir.join("scenario.toml");
    assert_eq!(t.trajectory_path(&scenario), dir.join("eth/walk.txt"));
    let one_row = t.load(&scenario).unwrap();
    assert_eq!(one_row.duration_s(), 0.0);
    assert_eq!(one_row.positions_at(0.0), [(7, [1.5, 2.5])]);
}

#[test]
fn broken_rows_name_the_file_the_line_and_the_problem() {
    let (_guard, dir) = scratch_folder("replay");
    let cases: &[(&str, &str, usize, &str)] = &[
        (
            "three",
            "1 1 0 0\n2 1 0\n",
            2,
            "expected 4 fields `frame id x y`, found 3",
        ),
        (
            "five",
            "1 1 0 0 0\n",
            1,
            "expected 4 fields `frame id x y`, found 5",
        ),
        (
            "word",
            "1 1 0 0\n\n2 1 one 0\n",
            3,
            "x `one` is not a number",
        ),
        ("comma", "1 1 0,5 0\n", 1, "x `0,5` is not a number"),
        ("nan", "1 1 0 NaN\n", 1, "y is NaN"),
        ("inf", "1 1 inf 0\n", 1, "x `inf` is infinite"),
        ("huge", "1 1 1e400 0\n", 1, "x `1e400` is infinite"),
        ("far", "1 1 20000 0\n", 1, "x 20000 m is beyond +-10000 m"),
        (
            "half",
            "1 1 0 0\n1.5 2 0 0\n",
            2,
            "frame `1.5` is not a whole number in [0, 100000000]",
        ),
        (
            "minus",
            "1 -1 0 0\n",
            1,
            "id `-1` is not a whole number in [0, 4294967295]",
        ),
        (
            "big",
            "100000001 1 0 0\n",
            1,
            "frame `100000001` is not a whole number",
        ),
        (
            "twice",
            "1 1 0 0\n1 2 0 0\n1.0 1.0 0.5 0\n",
            3,
            "walker 1 has a second row for frame 1 (the first is line 1)",
        ),
        (
            "order",
            "1 1 0 0\n3 1 0 0\n2 2 0 0\n",
            3,
            "frame 2 comes after frame 3 (line 2): rows must be in frame order",
        ),
        (
            "fast",
            "1 1 0 0\n1 2 0 0\n2 2 0.1 0\n3 1 3 4\n",
            4,
            "walker 1 moves 5.000 m in 1.000 s since its row on line 1 (5.00 m/s, faster than the 3 m/s",
        ),
    ];
    // A table may allow faster walkers, and then the same file loads.
    let fast = "1 1 0 0\n1 2 0 0\n2 2 0.1 0\n3 1 3 4\n";
    let allowed = ReplayTable {
        max_speed_mps: 5.5,
        ..table("fast-allowed.txt")
    };
    assert_eq!(load(&dir, fast, &allowed).unwrap().walkers().len(), 2);
    for &(name, rows, line, problem) in cases {
        let file = format!("{name}.txt");
        let err = load(&dir, rows, &table(&file)).unwrap_err();
        let text = err.to_string();
        let path = dir.join(&file);
        assert!(
            matches!(&err, ReplayError::Row { path: p, line: l, .. } if *p == path && *l == line),
            "{name}: {text}"
        );
        assert!(
            text.starts_with(&format!("{}: line {line}: ", path.display()))
                && text.contains(problem),
            "{name}: {text}"
        );
    }

    // Bytes that are no UTF-8 name their line.
    std::fs::write(dir.join("bytes.txt"), b"1 1 0 0\n2 1 \xff 0\n").unwrap();
    let err = table("bytes.txt")
        .load(&dir.join("scenario.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("line 2: not UTF-8 text (byte 12)"), "{err}");

    // A walker just under the speed limit passes.
    load(&dir, "1 1 0 0\n2 1 1.49 0\n", &table("slow.txt")).unwrap();
}

#[test]
fn empty_missing_and_oversized_files_are_errors() {
    let (_guard, dir) = scratch_folder("replay");
    for (name, rows) in [("empty", ""), ("blank", "\n  \n\t\n")] {
        let file = format!("{name}.txt");
        let err = load(&dir, rows, &table(&file)).unwrap_err();
        assert!(matches!(err, ReplayError::Empty { .. }), "{name}: {err}");
        assert!(
            err.to_string()
                .starts_with(&format!("{}: no rows", dir.join(&file).display())),
            "{name}: {err}"
        );
    }

    let err = table("absent.txt")
        .load(&dir.join("scenario.toml"))
        .unwrap_err();
    assert!(matches!(err, ReplayError::Io { .. }), "{err}");
    assert!(err.to_string().contains("absent.txt: cannot read"), "{err}");

    // One byte over the limit (a sparse file: nothing is written to disk).
    let file = std::fs::File::create(dir.join("large.txt")).unwrap();
    file.set_len(MAX_REPLAY_FILE_BYTES + 1).unwrap();
    let err = table("large.txt")
        .load(&dir.join("scenario.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!(
            "larger than the limit of {MAX_REPLAY_FILE_BYTES} bytes"
        )),
        "{err}"
    );
}

#[test]
fn more_rows_than_the_limit_are_an_error_at_the_first_row_beyond_it() {
    let (_guard, dir) = scratch_folder("replay");
    let mut rows = String::new();
    for frame in 0..=MAX_REPLAY_ROWS {
        rows.push_str(&format!("{frame} 0 0 0\n"));
    }
    let err = load(&dir, &rows, &table("many.txt")).unwrap_err();
    let line = MAX_REPLAY_ROWS + 1;
    assert!(
        matches!(err, ReplayError::Row { line: l, .. } if l == line),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains(&format!("line {line}: more than {MAX_REPLAY_ROWS} rows")),
        "{err}"
    );
    let at_limit = rows.rsplitn(3, '\n').nth(2).unwrap();
    let recording = load(&dir, at_limit, &table("many.txt")).unwrap();
    assert_eq!(recording.walkers()[0].samples().len(), MAX_REPLAY_ROWS);
}

/// A scenario file's `[replay]` table.
#[derive(Debug, serde::Deserialize)]
struct WithReplay {
    replay: ReplayTable,
}

fn parse(body: &str) -> Result<ReplayTable, String> {
    toml::from_str::<WithReplay>(&format!("[replay]\n{body}"))
        .map(|s| s.replay)
        .map_err(|e| e.to_string())
}

const GOOD_TABLE: &str =
    "file = \"walk.txt\"\nseconds_per_frame = 0.5\noffset_m = [1.0, 2]\nstart_s = 1\n";

#[test]
fn the_replay_table_reads_its_fields() {
    let t = parse(GOOD_TABLE).unwrap();
    assert_eq!(
        t,
        ReplayTable {
            offset_m: [1.0, 2.0],
            start_s: ReplayStart::AtSeconds(1.0),
            ..table("walk.txt")
        }
    );
    let t = parse(&GOOD_TABLE.replace("start_s = 1", "start_s = \"random\"\nrotate_deg = -45.5"))
        .unwrap();
    assert_eq!(t.start_s, ReplayStart::Random);
    assert_eq!(t.rotate_deg, -45.5);
    assert_eq!(t.validate(), Ok(()));
}

#[test]
fn replay_table_errors_name_the_field() {
    // Errors of the TOML reader: the key, the length, the kind of value.
    for (from, to, problem) in [
        (
            "start_s = 1",
            "start_s = 1\nspeed = 2",
            "unknown field `speed`",
        ),
        (
            "[1.0, 2]",
            "[1.0, 2, 3]",
            "invalid length 3, expected an array of exactly 2 values",
        ),
        (
            "start_s = 1",
            "start_s = \"later\"",
            "invalid value: string \"later\", expected a number of seconds from the recording's first frame or the string \"random\"",
        ),
        (
            "seconds_per_frame = 0.5\n",
            "",
            "missing field `seconds_per_frame`",
        ),
    ] {
        let err = parse(&GOOD_TABLE.replace(from, to)).unwrap_err();
        assert!(err.contains(problem), "{to}: {err}");
    }

    // Errors of the table's own checks.
    let (_guard, dir) = scratch_folder("replay");
    std::fs::write(dir.join("walk.txt"), THREE_WALKERS).unwrap();
    let scenario = dir.join("scenario.toml");
    for (from, to, field, problem) in [
        (
            "0.5",
            "0",
            "seconds_per_frame",
            "0 must be above 0 and at most 60 s",
        ),
        ("0.5", "-0.4", "seconds_per_frame", "-0.4 must be above 0"),
        ("0.5", "nan", "seconds_per_frame", "NaN must be above 0"),
        (
            "0.5",
            "61",
            "seconds_per_frame",
            "61 must be above 0 and at most 60 s",
        ),
        (
            "[1.0, 2]",
            "[1.0, inf]",
            "offset_m",
            "[1, inf] must be finite and within +-10000 m",
        ),
        (
            "[1.0, 2]",
            "[-20000, 2]",
            "offset_m",
            "[-20000, 2] must be finite",
        ),
        (
            "start_s = 1",
            "start_s = -1",
            "start_s",
            "-1 must be a finite number of seconds >= 0",
        ),
        (
            "start_s = 1",
            "start_s = 3.5",
            "start_s",
            "3.5 s is beyond the end of",
        ),
        (
            "start_s = 1",
            "start_s = 1\nrotate_deg = 400",
            "rotate_deg",
            "400 must be a finite angle",
        ),
        ("\"walk.txt\"", "\"\"", "file", "is empty"),
        (
            "start_s = 1",
            "start_s = 1\nmax_speed_mps = 11",
            "max_speed_mps",
            "11 must be above 0 and at most 10 m/s",
        ),
        (
            "start_s = 1",
            "start_s = 1\nmax_speed_mps = 0",
            "max_speed_mps",
            "0 must be above 0",
        ),
    ] {
        let t = parse(&GOOD_TABLE.replace(from, to)).unwrap();
        let err = t.load(&scenario).unwrap_err();
        let text = err.to_string();
        assert!(
            matches!(&err, ReplayError::Field { field: f, .. } if *f == format!("replay.{field}")),
            "{to}: {text}"
        );
        assert!(
            text.starts_with(&format!("{}: field `replay.{field}`: ", scenario.display()))
                && text.contains(problem),
            "{to}: {text}"
        );
    }
    // The recording lasts 3 s: a start at its very end passes.
    let t = parse(&GOOD_TABLE.replace("start_s = 1", "start_s = 3")).unwrap();
    assert_eq!(t.load(&scenario).unwrap().duration_s(), 3.0);
}

#[test]
fn a_random_start_depends_on_the_seed_alone_and_stays_in_range() {
    let (_guard, dir) = scratch_folder("replay");
    // Frames 0 to 100 at 0.4 s: 40 s.
    let rows: String = (0..=100)
        .map(|f| format!("{f} 5 {} 0\n", f as f64 * 0.1))
        .collect();
    let random = ReplayTable {
        seconds_per_frame: 0.4,
        start_s: ReplayStart::Random,
        ..table("long.txt")
    };
    let recording = load(&dir, &rows, &random).unwrap();
    assert!((recording.duration_s() - 40.0).abs() < 1e-9);
    let starts: Vec<f64> = (0..200)
        .map(|seed| random.run_start_s(&recording, seed, 10.0))
        .collect();
    assert!(
        starts.iter().all(|s| (0.0..=30.0).contains(s)),
        "{starts:?}"
    );
    for (seed, &s) in starts.iter().enumerate() {
        assert_eq!(recording.random_start_s(seed as u64, 10.0), s);
    }
    // Spread over the range, not one value.
    assert!(starts.iter().any(|&s| s < 10.0) && starts.iter().any(|&s| s > 20.0));

    // No room for the minimum run: the start is 0; an unusable minimum counts as 0.
    assert_eq!(recording.random_start_s(7, 40.0), 0.0);
    assert_eq!(recording.random_start_s(7, f64::INFINITY), 0.0);
    for min_run_s in [f64::NAN, -5.0, f64::NEG_INFINITY] {
        let s = recording.random_start_s(7, min_run_s);
        assert!((0.0..=40.0).contains(&s), "{min_run_s}: {s}");
        assert_eq!(s, recording.random_start_s(7, 0.0));
    }

    // A start in seconds is the table's.
    let fixed = ReplayTable {
        start_s: ReplayStart::AtSeconds(12.5),
        ..random
    };
    assert_eq!(fixed.run_start_s(&recording, 3, 10.0), 12.5);
}

#[test]
fn mutated_trajectory_files_load_or_name_the_file_never_panic() {
    use rand::{RngExt, SeedableRng};
    let (guard, dir) = scratch_folder("replay");
    let hostile = [
        "nan",
        "-inf",
        "1e30",
        "-1",
        "0.5",
        "4294967296",
        "x",
        "",
        "7 7",
        "18446744073709551615",
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..200 {
        let mut rows: Vec<Vec<String>> = THREE_WALKERS
            .lines()
            .map(|l| l.split_whitespace().map(str::to_string).collect())
            .collect();
        let line = rng.random_range(0..rows.len());
        if !rows[line].is_empty() {
            let field = rng.random_range(0..rows[line].len());
            rows[line][field] = hostile[rng.random_range(0..hostile.len())].to_string();
        }
        if rng.random_bool(0.3) {
            let a = rng.random_range(0..rows.len());
            let b = rng.random_range(0..rows.len());
            rows.swap(a, b);
        }
        let text: Vec<String> = rows.iter().map(|r| r.join(" ")).collect();
        match load(&dir, &text.join("\n"), &table("walk.txt")) {
            Ok(recording) => {
                accepted += 1;
                let end = recording.duration_s();
                assert!(end.is_finite() && end >= 0.0);
                for t in [0.0, 0.5 * end, end] {
                    for (_, p) in recording.positions_at(t) {
                        assert!(p[0].is_finite() && p[1].is_finite());
                    }
                }
            }
            Err(e) => {
                refused += 1;
                assert!(e.to_string().contains("walk.txt"), "{e}");
            }
        }
    }
    assert!(
        accepted > 0 && refused > 0,
        "{accepted} accepted, {refused} refused"
    );
    guard.close().unwrap();
}

/// A scenario in the open plaza whose `[replay]` table reads `rows` from `walkers.txt`.
fn plaza_scenario(dir: &Path, rows: &str, table_tail: &str) -> PathBuf {
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../maps/open-plaza.yaml");
    std::fs::write(dir.join("walkers.txt"), rows).unwrap();
    let file = dir.join("plaza.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"plaza\"\nmap = \"{}\"\nresolution_factor = 1.0\nmax_steps = 50\n\
             [robot]\nstart = [3.0, 3.0]\nheading = 0.0\ngoal = [20.0, 3.0]\n\
             [replay]\nfile = \"walkers.txt\"\nseconds_per_frame = 0.5\n\
             offset_m = [10.0, 10.0]\n{table_tail}\n",
            map.display()
        ),
    )
    .unwrap();
    file
}

#[test]
fn a_scenario_replays_its_recording_in_the_environment_walkers_coming_and_going() {
    use nav_sim::config::EnvConfig;
    use nav_sim::env::{EnvSource, NavEnv};
    use nav_sim::scenario::Scenario;
    use std::sync::Arc;

    let (_guard, dir) = scratch_folder("replay");
    // Walker 1 walks +x at 1 m/s from 0 s to 4 s; walker 2 appears at 1 s and stays to 2 s.
    let rows = "0 1 0 0\n2 1 1 0\n2 2 5 5\n4 2 5 5\n8 1 4 0\n";
    let cfg = EnvConfig::default();
    let scenario = Scenario::load(&plaza_scenario(&dir, rows, "start_s = 0"), &cfg).unwrap();
    let replay = scenario.replay.as_ref().expect("the [replay] table");
    assert_eq!(replay.recording.walkers().len(), 2);
    assert_eq!(replay.recording.most_present(), 2);
    let mut env = NavEnv::new(cfg.clone(), EnvSource::Scenario(Arc::new(scenario))).unwrap();
    env.reset(1).unwrap();
    let at =
        |env: &NavEnv| -> Vec<[f32; 2]> { env.pedestrians().iter().map(|p| p.position).collect() };
    assert_eq!(at(&env), vec![[10.0, 10.0]]);
    // 0.2 s a step: after 5 steps (1 s) walker 1 is 1 m on and walker 2 has come.
    for _ in 0..5 {
        env.step([0.0, 0.0]).unwrap();
    }
    let now = at(&env);
    assert_eq!(now.len(), 2, "{now:?}");
    assert!((now[0][0] - 11.0).abs() < 1e-4 && (now[0][1] - 10.0).abs() < 1e-4);
    assert_eq!(now[1], [15.0, 15.0]);
    let p = &env.pedestrians()[0];
    assert!((p.velocity[0] - 1.0).abs() < 1e-3 && p.velocity[1].abs() < 1e-3);
    assert!(p.is_robot_blind());
    // After 2 s walker 2 has gone; after 4 s nobody is left.
    for _ in 0..6 {
        env.step([0.0, 0.0]).unwrap();
    }
    assert_eq!(at(&env).len(), 1);
    for _ in 0..10 {
        env.step([0.0, 0.0]).unwrap();
    }
    assert!(at(&env).is_empty());
    // The scan sees a walker: a lone walker 1 m ahead of the robot.
    let ahead = "0 7 -6 -7\n100 7 -6 -7\n";
    let file = plaza_scenario(&dir, ahead, "start_s = \"random\"");
    let scenario = Scenario::load(&file, &cfg).unwrap();
    let mut env = NavEnv::new(cfg.clone(), EnvSource::Scenario(Arc::new(scenario))).unwrap();
    let obs = env.reset(4).unwrap();
    let beam_ahead = obs.scan.ranges.len() / 2;
    assert!(
        obs.scan.ranges[beam_ahead] < 1.0,
        "{}",
        obs.scan.ranges[beam_ahead]
    );
    // Routes and a replay together are refused, and so is a missing recording.
    let both = plaza_scenario(
        &dir,
        rows,
        "start_s = 0\n[[pedestrians]]\nstart = [5.0, 5.0]\ngoal = [8.0, 8.0]",
    );
    let err = Scenario::load(&both, &cfg).unwrap_err().to_string();
    assert!(
        err.contains("`replay`") && err.contains("not both"),
        "{err}"
    );
    let file = plaza_scenario(&dir, rows, "start_s = 0");
    std::fs::remove_file(dir.join("walkers.txt")).unwrap();
    let err = Scenario::load(&file, &cfg).unwrap_err().to_string();
    assert!(
        err.contains("replay.file") && err.contains("walkers.txt"),
        "{err}"
    );
}
