//! nav-train as a user drives it: bad configs, resuming missing or damaged runs, Ctrl-C, and
//! runs killed at arbitrary moments and resumed until they finish.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn nav_train() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_nav-train"));
    command.current_dir(root());
    command
}

fn run(args: &[&str]) -> Output {
    nav_train().args(args).output().expect("nav-train runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nav-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn smoke() -> String {
    root().join("configs/smoke.toml").display().to_string()
}

/// The smoke config with `steps` and no other change, spawned into `out` (or resumed there).
fn spawn(out: &Path, resume: bool, steps: u64) -> Child {
    let steps = steps.to_string();
    let out = out.display().to_string();
    let config = smoke();
    let args: Vec<&str> = if resume {
        vec!["--resume", &out, "--steps", &steps]
    } else {
        vec!["--config", &config, "--steps", &steps, "--out", &out]
    };
    nav_train()
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("nav-train starts")
}

/// The hidden temporary or retired files left in `out` (the run folder's lock file stays:
/// it is the run's, and a killed process leaves it too).
fn siblings_left(out: &Path) -> Vec<String> {
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n != hrl::train::RUN_LOCK_FILE)
        .collect()
}

#[test]
fn a_config_with_an_unknown_key_names_file_key_and_line_and_writes_nothing() {
    let dir = scratch("badkey");
    let config = dir.join("bad.toml");
    std::fs::write(
        &config,
        "stage = \"low_level\"\nsteps = 10\nlearning_rat = 3\n",
    )
    .unwrap();
    let out = dir.join("run");
    let o = run(&[
        "--config",
        &config.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("bad.toml") && e.contains("learning_rat") && e.contains("line 3"),
        "{e}"
    );
    assert!(!out.exists(), "a rejected config left a run folder");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_high_level_over_a_missing_low_level_fails_before_making_a_folder() {
    let dir = scratch("nolow");
    let out = dir.join("run");
    let o = run(&[
        "--config",
        &smoke(),
        "--stage",
        "ec_hrl",
        "--low-level",
        &dir.join("missing.policy").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.policy"), "{}", stderr(&o));
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resuming_a_missing_or_damaged_run_is_a_clear_error() {
    let dir = scratch("resume-bad");
    let missing = dir.join("nothing-here");
    let o = run(&["--resume", &missing.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nothing-here"), "{}", stderr(&o));
    // Each cause is printed once.
    let o = run(&["--config", &dir.join("absent.toml").display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert_eq!(e.matches("No such file").count(), 1, "{e}");

    let out = dir.join("run");
    let o = run(&["--config", &smoke(), "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Resuming a finished run without a larger budget says so.
    let o = run(&["--resume", &out.display().to_string()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("240 steps already"), "{}", stderr(&o));
    let o = run(&["--resume", &out.display().to_string(), "--steps", "100"]);
    assert_eq!(o.status.code(), Some(1));
    // A damaged learner file is named.
    let actor = out.join("checkpoint").join("actor.bpk");
    let mut bytes = std::fs::read(&actor).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0xff;
    std::fs::write(&actor, bytes).unwrap();
    let o = run(&["--resume", &out.display().to_string(), "--steps", "480"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("actor.bpk") && e.contains("checksum"), "{e}");
    assert_eq!(e.matches("checksum").count(), 1, "{e}");
    assert!(!e.contains("panicked"), "{e}");
    // A missing manifest too.
    std::fs::remove_file(out.join("checkpoint").join("manifest.json")).unwrap();
    let o = run(&["--resume", &out.display().to_string(), "--steps", "480"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no checkpoint"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Waits until `path` exists, or panics after `limit`.
fn wait_for(path: &Path, limit: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < limit, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn ctrl_c_saves_a_checkpoint_and_exits_130_and_the_run_resumes() {
    let dir = scratch("ctrlc");
    let out = dir.join("run");
    let child = spawn(&out, false, 1_000_000);
    wait_for(
        &out.join("checkpoint").join("manifest.json"),
        Duration::from_secs(120),
    );
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("resume"), "{}", stderr(&o));
    assert!(!out.join("low_level.policy").exists());
    let meta = hrl::run::RunDir::new(&out).load_meta().unwrap();
    let done = meta.env_steps;
    assert!(done > 0 && !meta.finished, "{meta:?}");

    let budget = (done + 240).to_string();
    let o = run(&["--resume", &out.display().to_string(), "--steps", &budget]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("low_level.policy").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_killed_at_arbitrary_moments_resumes_to_its_budget() {
    let dir = scratch("sigkill");
    let out = dir.join("run");
    let budget = 2400;
    // An uninterrupted run sets the time scale: the kills land at fixed fractions of its
    // wall time, on every phase (start-up, stepping, updates, checkpoint writes, the end),
    // however fast or busy the machine is.
    let reference = dir.join("reference");
    let started = Instant::now();
    let o = spawn(&reference, false, budget).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let full = started.elapsed().as_secs_f64();
    let fractions = [
        0.3, 0.05, 0.6, 0.45, 0.15, 0.8, 0.35, 0.7, 0.02, 0.5, 0.25, 0.9,
    ];
    let mut finished = false;
    let mut kills = 0;
    // A run that ends before three kills landed (the machine got faster than during the
    // reference run) starts again from nothing, with the time scale halved.
    let mut scale = full;
    for (attempt, fraction) in fractions.iter().cycle().take(60).enumerate() {
        if finished {
            if kills >= 3 {
                break;
            }
            std::fs::remove_dir_all(&out).unwrap();
            (finished, kills, scale) = (false, 0, scale / 2.0);
        }
        // What a script around nav-train does: resume when a checkpoint was committed (a
        // kill between the two renames of a commit leaves it retired beside its folder).
        let committed = out.join("checkpoint").exists()
            || (out.exists()
                && siblings_left(&out)
                    .iter()
                    .any(|n| n.starts_with(".checkpoint.old-")));
        let mut child = spawn(&out, committed, budget);
        std::thread::sleep(Duration::from_secs_f64(scale * fraction));
        match child.try_wait().unwrap() {
            Some(status) => {
                let o = child.wait_with_output().unwrap();
                assert!(status.success(), "attempt {attempt}: {}", stderr(&o));
                finished = true;
            }
            None => {
                child.kill().unwrap();
                let o = child.wait_with_output().unwrap();
                if o.status.success() {
                    finished = true;
                    continue;
                }
                // Killed (no exit code), never an error of its own.
                assert_eq!(o.status.code(), None, "attempt {attempt}: {}", stderr(&o));
                kills += 1;
            }
        }
    }
    if !finished {
        // Let the last resume run to the end.
        let o = run(&[
            "--resume",
            &out.display().to_string(),
            "--steps",
            &budget.to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(kills >= 3, "only {kills} kills landed");
    assert!(out.join("low_level.policy").is_file());
    assert_eq!(siblings_left(&out), Vec::<String>::new());
    assert_eq!(siblings_left(&out.join("checkpoint")), Vec::<String>::new());
    // The metrics log holds each logged step once, in order.
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let steps: Vec<u64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "{steps:?}");
    assert_eq!(steps.last(), Some(&budget));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn validation_scores_the_policy_on_a_suite_and_keeps_the_best_one() {
    let dir = scratch("validation");
    std::fs::write(
        dir.join("tiny.toml"),
        "name = \"tiny\"\nset = \"validation\"\n\n[[entry]]\nfamily = \"hall\"\nseeds = [0]\n\
         distance_m = [6.0, 8.0]\ndetour = [1.0, 1.3]\n",
    )
    .unwrap();
    // The smoke config, half of its episodes in buildings, validated every 120 steps.
    let smoke_text = std::fs::read_to_string(smoke()).unwrap();
    let config = dir.join("validated.toml");
    std::fs::write(
        &config,
        format!(
            "{smoke_text}\n[env.training_buildings]\nratio = 0.5\n\n\
             [validation]\nevery = 120\nsuite = \"tiny.toml\"\nruns = 1\n"
        ),
    )
    .unwrap();
    let out = dir.join("run");
    let o = run(&[
        "--config",
        &config.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).matches("validation on tiny").count(),
        2,
        "{}",
        stderr(&o)
    );
    let log = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let steps: Vec<&str> = log
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(steps, ["120", "240"], "{log}");
    assert!(out.join("low_level.best.policy").is_file());
    assert!(out.join("low_level.best.card.json").is_file());
    // A suite that is not there is named before any training.
    std::fs::write(
        &config,
        format!("{smoke_text}\n[validation]\nevery = 120\nsuite = \"gone.toml\"\nruns = 1\n"),
    )
    .unwrap();
    let other = dir.join("other");
    let o = run(&[
        "--config",
        &config.display().to_string(),
        "--out",
        &other.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("gone.toml"), "{}", stderr(&o));
    assert!(!other.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_safety_filter_in_the_loop_is_read_from_an_evaluation_config_and_checked() {
    let dir = scratch("shield");
    let smoke_text = std::fs::read_to_string(smoke()).unwrap();
    let config = dir.join("shielded.toml");
    let shield = root().join("configs/eval/crowd-shield.toml");
    std::fs::write(
        &config,
        format!("shield = {:?}\n{smoke_text}", shield.display().to_string()),
    )
    .unwrap();
    let out = dir.join("run");
    let args = |config: &Path, out: &Path| {
        vec![
            "--config".to_string(),
            config.display().to_string(),
            "--out".to_string(),
            out.display().to_string(),
        ]
    };
    let o = nav_train().args(args(&config, &out)).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("safety filter: replaced"),
        "{}",
        stderr(&o)
    );
    assert!(out.join("low_level.policy").is_file());
    // A filter with a bad value is named by file and key before any training.
    std::fs::write(dir.join("bad.toml"), "[shield]\nhorizon_s = -1.0\n").unwrap();
    std::fs::write(&config, format!("shield = \"bad.toml\"\n{smoke_text}")).unwrap();
    let other = dir.join("other");
    let o = nav_train().args(args(&config, &other)).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("bad.toml") && stderr(&o).contains("horizon_s"),
        "{}",
        stderr(&o)
    );
    assert!(!other.exists());
    // So is a file without a [shield] table.
    std::fs::write(dir.join("bad.toml"), "[route]\nlookahead_m = 2.0\n").unwrap();
    let o = nav_train().args(args(&config, &other)).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no `[shield]` table"), "{}", stderr(&o));
    assert!(!other.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_training_into_a_running_folder_is_refused_naming_the_first() {
    let dir = scratch("locked");
    let out = dir.join("run");
    std::fs::create_dir_all(&out).unwrap();
    // Hold the run folder's lock as a running nav-train does.
    let held = fileio::FolderLock::acquire(&out, &out.join(hrl::train::RUN_LOCK_FILE)).unwrap();
    let o = run(&[
        "--config",
        &root().join("configs/smoke.toml").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("in use by another process") && e.contains(&std::process::id().to_string()),
        "{e}"
    );
    // Refused before it says it trains.
    assert!(!e.contains("training low_level"), "{e}");
    drop(held);
    std::fs::remove_dir_all(&dir).unwrap();
}
