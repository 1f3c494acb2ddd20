//! The whole training pipeline on the tiny config: low level, then both high levels over
//! it; interruption and resume; the trained hierarchy driving the simulator.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use hrl::config::{Stage, StageKind, TrainConfig};
use hrl::controller::{BaselineController, LowLevelController, Navigator};
use hrl::model::ModelCard;
use hrl::run::{MetricsRow, RunDir};
use hrl::train::{Finish, train};
use nav_sim::env::{EnvSource, NavEnv};

fn smoke_config() -> TrainConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smoke.toml");
    TrainConfig::from_file(&path).expect("configs/smoke.toml is valid")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrl-pipeline-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run_to_end(config: &TrainConfig, dir: &Path) -> RunDir {
    let run = RunDir::new(dir);
    let stop = AtomicBool::new(false);
    let finish = train(config, &run, false, "test", &stop, &mut |_, _| {}, None).unwrap();
    assert_eq!(finish, Finish::Completed);
    run
}

#[test]
fn every_stage_trains_and_the_hierarchy_drives() {
    let root = scratch("stages");
    let low_config = smoke_config();
    let low = run_to_end(&low_config, &root.join("low"));
    let low_policy = low.policy_path("low_level");
    assert!(low_policy.is_file());
    let meta = low.load_meta().unwrap();
    assert!(meta.finished);
    assert_eq!(meta.env_steps, low_config.steps);
    assert!(meta.updates > 0, "the learner was updated");
    let csv = std::fs::read_to_string(low.metrics_path()).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + (low_config.steps / low_config.log_every) as usize
    );

    for stage in [Stage::EcHrl, Stage::Hrl] {
        let mut config = smoke_config();
        config.stage = stage;
        config.high_level.low_level_policy = low_policy.clone();
        // One high level with hindsight relabelling, one without.
        config.high_level.hindsight_goals = if stage == Stage::EcHrl { 2 } else { 0 };
        // HRL chooses around a prior: its weights stay within 0.1 of it.
        let prior = (stage == Stage::Hrl).then_some([0.0, 0.2, 0.2, 0.0, 0.0]);
        config.high_level.prior_weights = prior;
        let run = run_to_end(&config, &root.join(stage.name()));
        let high_policy = run.policy_path(stage.name());
        let device = config.device.device().unwrap();
        let mut navigator = Navigator::load_hierarchy(&high_policy, &low_policy, &device).unwrap();
        let mut env = NavEnv::new(config.env.clone(), EnvSource::TrainingMaps).unwrap();
        let mut obs = env.reset(3).unwrap();
        for _ in 0..20 {
            let [v, w] = navigator.act(&obs).unwrap();
            assert!((0.0..=config.env.robot.v_max).contains(&v), "v = {v}");
            assert!(w.abs() <= config.env.robot.w_max, "w = {w}");
            let weights = navigator.weights().0;
            assert!(
                weights.iter().all(|x| (0.0..=0.2).contains(x)),
                "{weights:?}"
            );
            if let Some(prior) = prior {
                let near = weights
                    .iter()
                    .zip(prior)
                    .all(|(w, p)| (w - p).abs() <= 0.1001);
                assert!(near, "{weights:?} is not within 0.1 of the prior {prior:?}");
            }
            obs = env.step([v, w]).unwrap().observation;
        }
        assert_eq!(navigator.decisions(), 20, "hold 1 decides every step");
        // The same policy holding each decision for 3 steps decides at steps 0, 3, 6, 9.
        let (card, policy) = ModelCard::load_policy(&high_policy, &device).unwrap();
        assert_eq!(card.prior_weights, prior);
        let StageKind::Level(level) = card.stage.kind() else {
            panic!("{stage} is a level of the hierarchy");
        };
        let low = LowLevelController::load(&low_policy, &device).unwrap();
        let mut held = Navigator::hierarchy(low, card.encoder(level).unwrap(), Arc::new(policy), 3);
        for _ in 0..10 {
            let action = held.act(&obs).unwrap();
            obs = env.step(action).unwrap().observation;
        }
        assert_eq!(held.decisions(), 4);
        held.reset();
        assert_eq!(held.decisions(), 0);
        // A high-level policy is not a low-level one, and the other way round.
        assert!(Navigator::load_hierarchy(&low_policy, &low_policy, &device).is_err());
        assert!(Navigator::load_hierarchy(&high_policy, &high_policy, &device).is_err());
    }
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_flat_baselines_train_and_drive() {
    let root = scratch("baselines");
    for stage in [Stage::Long, Stage::Gring] {
        let mut config = smoke_config();
        config.stage = stage;
        let run = run_to_end(&config, &root.join(stage.name()));
        let policy = run.policy_path(stage.name());
        let device = config.device.device().unwrap();
        let mut controller = BaselineController::load(&policy, &device).unwrap();
        let mut env = NavEnv::new(config.env.clone(), EnvSource::TrainingMaps).unwrap();
        let mut obs = env.reset(5).unwrap();
        controller.reset();
        for _ in 0..20 {
            let [v, w] = controller.act(&obs).unwrap();
            assert!((0.0..=config.env.robot.v_max).contains(&v), "v = {v}");
            assert!(w.abs() <= config.env.robot.w_max, "w = {w}");
            obs = env.step([v, w]).unwrap().observation;
        }
        // A baseline is not a high level, and a high level is not a baseline.
        assert!(Navigator::load_hierarchy(&policy, &policy, &device).is_err());
    }
    let long = RunDir::new(root.join("long")).policy_path("long");
    let gring = RunDir::new(root.join("gring")).policy_path("gring");
    let device = smoke_config().device.device().unwrap();
    // GRING's card with LONG's weights: the layouts differ.
    std::fs::copy(
        hrl::model::ModelCard::path_beside(&gring),
        hrl::model::ModelCard::path_beside(&long),
    )
    .unwrap();
    let err = BaselineController::load(&long, &device)
        .unwrap_err()
        .to_string();
    assert!(err.contains("long.policy"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn same_seed_same_policy_bit_for_bit() {
    let root = scratch("determinism");
    let config = smoke_config();
    let a = run_to_end(&config, &root.join("a"));
    let b = run_to_end(&config, &root.join("b"));
    // Same seed, same config: the same policy file, byte for byte.
    let bytes = |r: &RunDir| std::fs::read(r.policy_path("low_level")).unwrap();
    assert_eq!(bytes(&a), bytes(&b));
    let device = config.device.device().unwrap();
    let probe: Vec<f32> = (0..4 * (512 + 10))
        .map(|i| ((i * 37 % 101) as f32 / 101.0) - 0.5)
        .collect();
    let actions = |r: &RunDir| {
        let policy = sac::Policy::load(&r.policy_path("low_level"), &device).unwrap();
        policy.act_batch(&probe, 4).unwrap()
    };
    let (from_a, from_b) = (actions(&a), actions(&b));
    assert_eq!(
        from_a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        from_b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    let mut other = config.clone();
    other.seed = 1;
    let c = run_to_end(&other, &root.join("c"));
    assert_ne!(from_a, actions(&c));
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn an_interrupted_run_resumes_to_its_budget() {
    let root = scratch("resume");
    let config = smoke_config();
    let run = RunDir::new(root.join("run"));
    let stop = AtomicBool::new(false);
    // Raise the stop flag at the first log row, as Ctrl-C does.
    let mut on_row = |_: &MetricsRow, _: u64| stop.store(true, Ordering::SeqCst);
    let finish = train(&config, &run, false, "test", &stop, &mut on_row, None).unwrap();
    assert_eq!(finish, Finish::Interrupted);
    let meta = run.load_meta().unwrap();
    assert!(!meta.finished);
    assert!(meta.env_steps > 0 && meta.env_steps < config.steps);
    assert!(!run.policy_path("low_level").exists());

    let stop = AtomicBool::new(false);
    let finish = train(&config, &run, true, "test2", &stop, &mut |_, _| {}, None).unwrap();
    assert_eq!(finish, Finish::Completed);
    let meta = run.load_meta().unwrap();
    assert!(meta.finished);
    assert_eq!(meta.env_steps, config.steps);
    assert_eq!(meta.commits, vec!["test".to_string(), "test2".to_string()]);
    assert!(run.policy_path("low_level").is_file());

    // A damaged loop state is an error that names the file.
    std::fs::write(run.loop_state_path(), b"{ not json").unwrap();
    let err = train(&config, &run, true, "test3", &stop, &mut |_, _| {}, None).unwrap_err();
    assert!(err.to_string().contains("loop_state.json"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
