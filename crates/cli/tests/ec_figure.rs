//! ec-figure draws a scan from a file, handles no-return values as a ROS driver sends them,
//! and rejects bad scans with the file, the scan and the problem named; every bad option
//! (numbers that are not finite, a pose off the map or in a wall, too many beams, options
//! that conflict, a view or directions out of range, an output folder that is a file) is an
//! error that names it, with nothing written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ec_figure(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Command::new(env!("CARGO_BIN_EXE_ec-figure"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("ec-figure runs")
}

/// A scan file of `lines` in a fresh folder; returns the folder and the file.
fn scan_file(name: &str, lines: &[String]) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("ec-figure-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let file = dir.join("scans.txt");
    std::fs::write(&file, lines.join("\n")).expect("scan file written");
    (dir, file)
}

fn ring(value: &str, beams: usize) -> String {
    vec![value; beams].join(",")
}

#[test]
fn a_scan_file_gives_a_figure_and_36_finite_pairs_of_numbers() {
    // A scan of 2 m with a block of no-returns (NaN) and one of infinity.
    let mut beams: Vec<String> = vec!["2.0".into(); 512];
    for b in &mut beams[100..110] {
        *b = "nan".into();
    }
    for b in &mut beams[300..320] {
        *b = "inf".into();
    }
    let (dir, file) = scan_file("ok", &[beams.join(",")]);
    let out = dir.join("figure.svg");
    let o = ec_figure(&[
        "--scan",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&out).expect("SVG written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(out.with_extension("png").is_file());
    let stdout = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("direction,"))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 36, "{stdout}");
    for row in rows {
        let fields: Vec<&str> = row.split(',').collect();
        for v in &fields[2..4] {
            let x: f32 = v.parse().expect("a number");
            assert!(x.is_finite() && x >= 0.0, "{row}");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_scans_are_errors_that_name_the_file_scan_and_problem() {
    let (dir, file) = scan_file(
        "bad",
        &[ring("-1", 512), "1,2,3".into(), ring("2.0,x", 256)],
    );
    let path = file.to_str().unwrap();
    for (line, expected) in [
        ("0", "scan 0, beam 0: range -1 is negative"),
        ("1", "scan of 3 beams"),
        ("2", "scan 2: invalid float literal"),
        ("3", "no scan 3"),
    ] {
        let o = ec_figure(&["--scan", path, "--line", line, "--out", "/dev/null/x.svg"]);
        assert!(!o.status.success(), "line {line}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("scans.txt") && e.contains(expected),
            "line {line}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// The corridor scenario shipped with the project, relative to the workspace root.
const CORRIDOR: &str = "configs/scenarios/corridor.toml";

/// A point of the corridor's map inside a wall (the middle of a wall block).
const IN_A_WALL: &str = "7.95,27.2";

/// Checks that `o` failed with `status`, no panic and an error naming every one of `names`;
/// an error of the inputs (status 1) is one line.
fn assert_error(o: &Output, status: i32, names: &[&str]) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(status), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    if status == 1 {
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    for name in names {
        assert!(e.contains(name), "`{name}` not in: {e}");
    }
}

/// The names in `dir`, sorted: what a failed run must leave as it was.
fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("folder listed")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A folder with a valid 512-beam scan file; returns the folder, the file and the SVG path
/// a run would write.
fn valid_scan(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let (dir, file) = scan_file(name, &[ring("2.0", 512)]);
    let out = dir.join("figure.svg");
    (dir, file, out)
}

/// Runs ec-figure on the valid scan of `name` with `extra` options, expecting a failure with
/// `status` naming `names`, and nothing written.
fn rejected_with_scan(name: &str, extra: &[&str], status: i32, names: &[&str]) {
    let (dir, file, out) = valid_scan(name);
    let mut args = vec![
        "--scan",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    assert_error(&ec_figure(&args), status, names);
    assert_eq!(names_in(&dir), ["scans.txt"], "{extra:?}");
    std::fs::remove_dir_all(dir).ok();
}

/// Runs ec-figure on the corridor scenario with `extra` options, expecting a failure with
/// `status` naming `names`, and nothing written.
fn rejected_with_corridor(name: &str, extra: &[&str], status: i32, names: &[&str]) {
    let dir = std::env::temp_dir().join(format!("ec-figure-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let out = dir.join("figure.svg");
    let mut args = vec!["--scenario", CORRIDOR, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    assert_error(&ec_figure(&args), status, names);
    assert!(names_in(&dir).is_empty(), "{extra:?}: {:?}", names_in(&dir));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_pose_and_pedestrians_must_be_finite() {
    // The flag, its value and the part of the value the error names.
    for (flag, value, named) in [
        ("--pose", "nan,23.4,0", "nan,23.4,0"),
        ("--pose", "14,inf,0", "14,inf,0"),
        ("--pose", "14,23.4,1e39", "14,23.4,1e39"),
        ("--pedestrians", "nan,1", "nan,1"),
        ("--pedestrians", "16,24.2;1,-inf", "1,-inf"),
    ] {
        let mut extra = vec![flag, value];
        if flag == "--pedestrians" {
            extra.extend(["--pose", "14,23.4,0"]);
        }
        rejected_with_corridor(
            "finite",
            &extra,
            2,
            &[flag, named, "is not a finite number"],
        );
    }
}

#[test]
fn a_pose_or_pedestrian_off_the_map_or_in_a_wall_is_an_error() {
    let wall_pose = format!("{IN_A_WALL},0");
    let wall_pedestrian = format!("16,24.2;{IN_A_WALL}");
    for (extra, expected) in [
        (
            vec!["--pose", "1e9,23.4,0"],
            "--pose (1000000000, 23.4) is outside the map's extent",
        ),
        (
            vec!["--pose", "-0.5,23.4,0"],
            "--pose (-0.5, 23.4) is outside",
        ),
        (
            vec!["--pose", wall_pose.as_str()],
            "--pose (7.95, 27.2) is inside a wall",
        ),
        (
            vec!["--pose", "14,23.4,0", "--pedestrians", "16,-3"],
            "--pedestrians (16, -3) is outside the map's extent",
        ),
        (
            vec!["--pose", "14,23.4,0", "--pedestrians", &wall_pedestrian],
            "--pedestrians (7.95, 27.2) is inside a wall",
        ),
    ] {
        rejected_with_corridor("off-map", &extra, 1, &[expected, CORRIDOR]);
    }
}

#[test]
fn a_pose_on_the_map_gives_a_figure() {
    let dir = std::env::temp_dir().join(format!("ec-figure-pose-{}", std::process::id()));
    let out = dir.join("figure.svg");
    let o = ec_figure(&[
        "--scenario",
        CORRIDOR,
        "--pose",
        "14,23.4,0",
        "--pedestrians",
        "16,24.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&out).expect("SVG written");
    assert!(!svg.contains("NaN"), "NaN in the SVG");
    assert_eq!(names_in(&dir), ["figure.png", "figure.svg"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_scan_of_too_many_beams_is_refused_before_any_work() {
    let help = ec_figure(&["--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("at most 8192 beams"));
    for (beams, expected) in [
        (
            8193,
            "scans.txt:3: scan 0: 8193 beams, more than the limit of 8192",
        ),
        (
            1_000_000,
            "scans.txt:3: line longer than 524288 bytes: a scan has at most 8192 beams",
        ),
    ] {
        let (dir, file) = scan_file("beams", &[String::new(), " ".into(), ring("2.0", beams)]);
        let out = dir.join("figure.svg");
        let o = ec_figure(&[
            "--scan",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_error(&o, 1, &[expected]);
        assert_eq!(names_in(&dir), ["scans.txt"]);
        std::fs::remove_dir_all(dir).ok();
    }
}

#[test]
fn scan_file_errors_name_the_file_and_its_line() {
    let (dir, file) = scan_file(
        "lines",
        &[
            String::new(),
            ring("2.0", 511) + ",-1",
            String::new(),
            "1,2,3".into(),
            ring("2.0,x", 256),
        ],
    );
    let path = file.to_str().unwrap();
    let out = dir.join("figure.svg");
    for (line, expected) in [
        ("0", "scans.txt:2: scan 0, beam 511: range -1 is negative"),
        ("1", "scans.txt:4: scan 1: EC metrics"),
        (
            "2",
            "scans.txt:5: scan 2: invalid float literal (beam 1: `x`)",
        ),
        ("3", "scans.txt: no scan 3: its 5 lines hold 3 scans"),
    ] {
        let o = ec_figure(&[
            "--scan",
            path,
            "--line",
            line,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_error(&o, 1, &[expected]);
        assert_eq!(names_in(&dir), ["scans.txt"]);
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn step_or_pose_with_a_scan_file_conflict() {
    for extra in [["--step", "3"], ["--pose", "1,2,0"]] {
        rejected_with_scan(
            "conflict",
            &extra,
            2,
            &[extra[0], "--scan", "cannot be used with"],
        );
    }
}

#[test]
fn a_view_outside_its_range_is_refused() {
    for view in ["0", "0.5", "nan", "-3", "inf", "1001"] {
        rejected_with_scan(
            "view",
            &["--view", view],
            2,
            &["--view", view, "[1, 1000] m"],
        );
    }
}

#[test]
fn directions_must_exist_and_be_given_once() {
    for (directions, expected) in [
        (
            "9,9,14",
            "--directions: direction 9 is given more than once",
        ),
        (
            "9,14,36",
            "--directions: direction 36 does not exist: there are 36",
        ),
    ] {
        rejected_with_scan("directions", &["--directions", directions], 1, &[expected]);
    }
}

#[test]
fn an_output_folder_that_is_a_file_is_named() {
    let (dir, file, _) = valid_scan("out-file");
    let afile = dir.join("afile");
    std::fs::write(&afile, "not a folder").expect("file written");
    for out in [afile.join("f.svg"), afile.join("sub/f.svg")] {
        let o = ec_figure(&[
            "--scan",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let expected = format!("{} is a file, not a folder", afile.display());
        assert_error(&o, 1, &["--out", &expected]);
        assert_eq!(names_in(&dir), ["afile", "scans.txt"]);
    }
    std::fs::remove_dir_all(dir).ok();
}
