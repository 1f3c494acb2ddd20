//! nav-eval --suite: a tiny suite evaluates into per-family tables and figures, and a bad
//! suite file is rejected naming the file and the entry.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn nav_eval(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Command::new(env!("CARGO_BIN_EXE_nav-eval"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("nav-eval runs")
}

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nav-eval-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const TINY: &str = r#"
name = "tiny"
set = "validation"

[[entry]]
family = "hall"
seeds = [0]
distance_m = [6.0, 8.0]
detour = [1.0, 1.3]

[[entry]]
family = "maze"
seeds = [0]
distance_m = [6.0, 8.0]
detour = [1.0, 2.0]
"#;

#[test]
fn a_tiny_suite_writes_family_rows_an_all_row_and_figures() {
    let dir = scratch("suite");
    let file = dir.join("tiny.toml");
    std::fs::write(&file, TINY).unwrap();
    let out = dir.join("out");
    let (file_s, out_s) = (file.to_string_lossy(), out.to_string_lossy());
    let o = nav_eval(&[
        "--suite",
        &file_s,
        "--method",
        "dwa-route",
        "--runs",
        "1",
        "--protocol",
        "strict",
        "--format",
        "json",
        "--figure-runs",
        "1",
        "--figure-failures",
        "5",
        "--out",
        &out_s,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = stdout.lines().collect();
    assert_eq!(rows.len(), 3, "{stdout}");
    for (row, family) in rows.iter().zip(["hall", "maze", "all"]) {
        assert!(
            row.contains(&format!("\"scenario\":\"{family}\""))
                && row.contains("\"method\":\"DWA + A* route\"")
                && row.contains("\"spl\":")
                && row.contains("\"suite\":\"tiny\""),
            "{row}"
        );
    }
    let report = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        report.starts_with("### suite tiny, strict protocol (2 layouts, 1 runs each, seed 0)"),
        "{report}"
    );
    assert!(
        report.contains("| all | DWA + A* route | 2 x 1 |"),
        "{report}"
    );
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",spl,route_length_m"));
    assert!(
        out.join("tiny-hall-validation-0-strict-dwa-route.png")
            .is_file()
    );
    assert!(
        out.join("tiny-maze-validation-0-strict-dwa-route.svg")
            .is_file()
    );
    // One row per run, named by its layout; each failed run drawn on its own.
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let lines: Vec<&str> = runs.lines().collect();
    assert_eq!(lines.len(), 3, "{runs}");
    assert!(lines[0].starts_with("method,scenario,protocol,run,success,"));
    let mut failed = Vec::new();
    for (line, layout) in lines[1..]
        .iter()
        .zip(["hall-validation-0", "maze-validation-0"])
    {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(
            &cells[..4],
            ["DWA + A* route", layout, "strict", "0"],
            "{line}"
        );
        if cells[4] == "false" {
            failed.push(format!("tiny-{layout}-strict-dwa-route-failed-run0.png"));
        }
    }
    let mut drawn: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("-failed-run") && n.ends_with(".png"))
        .collect();
    drawn.sort();
    assert_eq!(drawn, failed);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failure_figures_need_a_suite() {
    let o = nav_eval(&["--method", "dwa", "--figure-failures", "1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--suite"));
}

#[test]
fn a_bad_suite_names_the_file_the_entry_and_the_problem() {
    let dir = scratch("bad-suite");
    let file = dir.join("bad.toml");
    std::fs::write(&file, TINY.replace("\"maze\"", "\"castle\"")).unwrap();
    let o = nav_eval(&["--suite", &file.to_string_lossy(), "--method", "dwa"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("bad.toml: entry 2: unknown family `castle`"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let o = nav_eval(&["--suite", "configs/suites/none.toml", "--method", "dwa"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("none.toml"));
    std::fs::remove_dir_all(&dir).unwrap();
}
