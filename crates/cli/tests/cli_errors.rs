//! nav-eval rejects bad options with a clear message and a non-zero exit status.

use std::path::Path;
use std::process::{Command, Output};

fn nav_eval(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Command::new(env!("CARGO_BIN_EXE_nav-eval"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("nav-eval runs")
}

/// `nav-eval` on 2 corridor runs of `methods` under the strict protocol, as JSON, with
/// `extra` options.
fn tiny_eval(methods: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "--scenario",
        "corridor",
        "--method",
        methods,
        "--runs",
        "2",
        "--protocol",
        "strict",
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    nav_eval(&args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn unknown_scenario_names_the_file_and_the_known_ones() {
    let o = nav_eval(&["--scenario", "atlantis", "--runs", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("unknown scenario `atlantis`") && e.contains("corridor"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn unknown_method_is_rejected() {
    let o = nav_eval(&["--method", "teleport"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("teleport") && e.contains("dwa"), "{e}");
}

#[test]
fn zero_or_bad_runs_are_rejected() {
    for bad in ["0", "1.5", "many"] {
        let o = nav_eval(&["--runs", bad]);
        assert!(!o.status.success(), "--runs {bad} accepted");
        assert!(stderr(&o).contains("--runs"), "{}", stderr(&o));
    }
}

#[test]
fn bad_low_level_weights_are_rejected_with_the_reason() {
    let cases = [
        ("0.1,0.1,0.1,0.1", "5 weights are needed"),
        ("0.1,0.1,0.1,0.1,0.3", "outside [0, 0.2]"),
        ("0.1,0.1,NaN,0.1,0.1", "outside [0, 0.2]"),
        ("0.1,0.1,fast,0.1,0.1", "`fast` is not a number"),
    ];
    for (bad, reason) in cases {
        let o = nav_eval(&["--method", "low-level", "--low-level-weights", bad]);
        assert!(!o.status.success(), "--low-level-weights {bad} accepted");
        let e = stderr(&o);
        assert!(
            e.contains("--low-level-weights") && e.contains(reason),
            "{e}"
        );
    }
}

#[test]
fn a_stuck_recovery_of_no_steps_is_rejected() {
    for bad in ["0", "soon", "2.5"] {
        let o = nav_eval(&["--method", "low-level", "--stuck-recovery", bad]);
        assert!(!o.status.success(), "--stuck-recovery {bad} accepted");
        assert!(stderr(&o).contains("--stuck-recovery"), "{}", stderr(&o));
    }
}

#[test]
fn a_named_method_without_its_model_is_an_error_naming_the_file() {
    let empty = std::env::temp_dir().join(format!("nav-eval-no-models-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let empty_arg = empty.to_string_lossy().into_owned();
    let o = nav_eval(&["--method", "ec-hrl", "--models", &empty_arg, "--runs", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains(&empty_arg) && e.contains("ec_hrl.policy"), "{e}");
    std::fs::remove_dir_all(&empty).unwrap();
    // A models folder that does not exist is an error even for the default methods (which
    // would otherwise fall back to DWA alone).
    let o = nav_eval(&["--models", "no-such-folder", "--runs", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("--models no-such-folder: no such folder"), "{e}");
}

#[test]
fn a_tiny_evaluation_writes_tables_and_figures() {
    let out = std::env::temp_dir().join(format!("nav-eval-test-{}", std::process::id()));
    let out_s = out.to_string_lossy().into_owned();
    let o = tiny_eval("dwa,dwa-route", &["--figure-runs", "2", "--out", &out_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout.lines().next().expect("one JSON line");
    assert!(
        line.contains("\"method\":\"DWA\"") && line.contains("\"protocol\":\"strict\""),
        "{line}"
    );
    assert!(out.join("summary.csv").is_file());
    let command = std::fs::read_to_string(out.join("command.json")).unwrap();
    assert!(
        command.contains("\"--method\"")
            && command.contains("\"dwa,dwa-route\"")
            && command.contains("\"commit\"")
            && command.contains("nav-eval"),
        "{command}"
    );
    let report = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        report.starts_with("### corridor, strict protocol") && report.contains("| DWA |"),
        "{report}"
    );
    assert!(
        stdout
            .lines()
            .nth(1)
            .is_some_and(|l| l.contains("\"method\":\"DWA + A* route\"")),
        "{stdout}"
    );
    assert!(report.contains("| DWA + A* route |"), "{report}");
    assert!(out.join("corridor-strict-dwa.svg").is_file());
    assert!(out.join("corridor-strict-dwa.png").is_file());
    assert!(out.join("corridor-strict-dwa-route.png").is_file());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn the_shipped_flat_baselines_evaluate() {
    let out = std::env::temp_dir().join(format!("nav-eval-flat-{}", std::process::id()));
    let out_s = out.to_string_lossy().into_owned();
    let o = tiny_eval("long,gring", &["--figure-runs", "0", "--out", &out_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let methods: Vec<&str> = stdout
        .lines()
        .filter_map(|l| l.split("\"method\":\"").nth(1)?.split('"').next())
        .collect();
    // Table order: GRING, then LONG.
    assert_eq!(methods, ["GRING", "LONG"], "{stdout}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_tuning_flag_or_table_no_chosen_method_uses_is_an_error_naming_its_users() {
    let out = std::env::temp_dir().join(format!("nav-eval-unused-{}", std::process::id()));
    let out_arg = out.to_string_lossy().into_owned();
    // The default methods follow no route under a learned driver: nothing turns in place.
    let o = nav_eval(&["--turn-in-place", "30", "--out", &out_arg]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("--turn-in-place") && e.contains("ec-hrl-route") && e.contains("gring"),
        "{e}"
    );
    let config = out.with_extension("toml");
    std::fs::write(&config, "[memory]\nmargin_m = 10.0\n").unwrap();
    let o = tiny_eval(
        "ec-hrl-route",
        &["--config", &config.to_string_lossy(), "--out", &out_arg],
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("[memory]") && e.contains("*-memory"), "{e}");
    std::fs::write(&config, "[memory]\n\nmargin = 10.0\n").unwrap();
    let o = tiny_eval(
        "ec-hrl-memory",
        &["--config", &config.to_string_lossy(), "--out", &out_arg],
    );
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("margin") && e.contains("line 3"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written for a refused evaluation");
    std::fs::remove_file(config).unwrap();
}

#[test]
fn every_scenario_loads_before_any_runs_and_none_is_named_twice() {
    let out = std::env::temp_dir().join(format!("nav-eval-scenarios-{}", std::process::id()));
    let out_arg = out.to_string_lossy().into_owned();
    let o = nav_eval(&["--scenario", "corridor,atlantis", "--out", &out_arg]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("atlantis"), "{}", stderr(&o));
    let o = nav_eval(&["--scenario", "corridor,corridor", "--out", &out_arg]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("named twice"), "{}", stderr(&o));
    assert!(
        !out.exists(),
        "nothing is written before every scenario loads"
    );
}

#[test]
fn dwa_has_no_scan_memory_guide() {
    let o = nav_eval(&["--method", "dwa-memory"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("dwa-memory") && e.contains("ec-hrl-memory"),
        "{e}"
    );
}

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn rerunning_into_an_out_folder_replaces_its_results_whole() {
    let dir = std::env::temp_dir().join(format!("nav-eval-rerun-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("eval");
    let out_arg = out.to_string_lossy().into_owned();
    let o = tiny_eval("dwa", &["--figure-runs", "1", "--out", &out_arg]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("corridor-strict-dwa.svg").is_file());
    let o = tiny_eval("dwa-route", &["--figure-runs", "1", "--out", &out_arg]);
    assert!(o.status.success(), "{}", stderr(&o));
    let names = listing(&out);
    assert!(
        names.contains(&"corridor-strict-dwa-route.svg".to_string()),
        "{names:?}"
    );
    assert!(
        !names.contains(&"corridor-strict-dwa.svg".to_string()),
        "{names:?}"
    );
    // Beside the folder only its lock file: no staging or retired copy.
    assert_eq!(listing(&dir), [".eval.lock", "eval"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_evaluation_into_a_folder_in_use_is_refused() {
    let dir = std::env::temp_dir().join(format!("nav-eval-locked-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("eval");
    let held = fileio::FolderLock::acquire(&out, &dir.join(".eval.lock")).unwrap();
    let o = tiny_eval("dwa", &["--out", &out.to_string_lossy()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("in use by another process") && e.contains(&std::process::id().to_string()),
        "{e}"
    );
    assert!(!out.exists());
    drop(held);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctrl_c_exits_130_and_leaves_the_out_folder_as_it_was() {
    let dir = std::env::temp_dir().join(format!("nav-eval-sigint-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("eval");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.md"), "earlier results").unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let child = Command::new(env!("CARGO_BIN_EXE_nav-eval"))
        .args(["--scenario", "mall", "--method", "dwa", "--runs", "2000"])
        .args(["--out", &out.to_string_lossy()])
        .current_dir(root)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Interrupt once the evaluation has started (its staging folder exists).
    let started = std::time::Instant::now();
    while !listing(&dir).iter().any(|n| n.starts_with(".eval.tmp-")) {
        assert!(
            started.elapsed().as_secs() < 60,
            "the evaluation never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    assert_eq!(listing(&out), ["summary.md"]);
    assert_eq!(
        std::fs::read_to_string(out.join("summary.md")).unwrap(),
        "earlier results"
    );
    assert_eq!(listing(&dir), [".eval.lock", "eval"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn negative_values_reach_their_checks_without_an_equals_sign() {
    for (flag, value) in [("--turn-in-place", "-10"), ("--route-lookahead", "-1")] {
        let o = nav_eval(&["--method", "ec-hrl-route", flag, value, "--runs", "1"]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(flag) && e.contains(value), "{e}");
    }
}
