//! Randomised sweeps over the files a user hands to training and evaluation: training
//! TOML, model cards, policy files and checkpoints. Whatever the bytes, loading ends in a
//! value or an error, never a panic or a hang.
//!
//! The sweeps are long, so they are ignored by default; run them with
//! `cargo test --release -p hrl --test hostile_files -- --ignored` (`PROPTEST_CASES=N` sets
//! the cases per sweep). One short case per sweep runs with the ordinary tests.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use hrl::config::TrainConfig;
use hrl::model::ModelCard;
use hrl::run::RunDir;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrl-hostile-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An edit of a file: replace, insert or delete bytes at a position.
#[derive(Debug, Clone)]
enum Edit {
    Replace(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Replace(i, b)),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..12)
        )
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
    ];
    proptest::collection::vec(edit, 1..6)
}

fn apply(bytes: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for edit in edits {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % (len + 1) };
        match edit {
            Edit::Replace(i, b) if !out.is_empty() => {
                let n = out.len();
                out[i % n] = *b;
            }
            Edit::Replace(..) => {}
            Edit::Insert(i, b) => {
                let p = at(*i, out.len());
                out.splice(p..p, b.iter().copied());
            }
            Edit::Delete(i, n) => {
                let p = at(*i, out.len());
                let end = (p + n).min(out.len());
                out.drain(p..end);
            }
        }
    }
    out
}

/// FNV-1a 64 as the framed files use it, to re-seal an edited file so that the parser
/// behind the checksum sees the damage.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 8 {
        let body = bytes.len() - 8;
        let hash = fnv1a64(&bytes[..body]);
        bytes[body..].copy_from_slice(&hash.to_le_bytes());
    }
    bytes
}

fn training_toml(edits: &[Edit]) {
    for name in ["smoke.toml", "low_level.toml", "ec_hrl.toml"] {
        let text = std::fs::read(repo().join("configs").join(name)).unwrap();
        let text = String::from_utf8_lossy(&apply(&text, edits)).into_owned();
        if let Ok(config) = TrainConfig::from_toml_str(&text) {
            let _ = config.validate();
        }
    }
}

fn model_card(dir: &Path, edits: &[Edit]) {
    let policy = dir.join("x.policy");
    std::fs::copy(repo().join("models/ec_hrl.policy"), &policy).unwrap();
    let card = std::fs::read(repo().join("models/ec_hrl.card.json")).unwrap();
    std::fs::write(ModelCard::path_beside(&policy), apply(&card, edits)).unwrap();
    let device = sac::DeviceChoice::Flex.device().unwrap();
    let _ = ModelCard::load_policy(&policy, &device);
}

fn policy_file(dir: &Path, edits: &[Edit]) {
    let policy = dir.join("low_level.policy");
    let bytes = std::fs::read(repo().join("models/low_level.policy")).unwrap();
    std::fs::write(&policy, reseal(apply(&bytes, edits))).unwrap();
    std::fs::copy(
        repo().join("models/low_level.card.json"),
        ModelCard::path_beside(&policy),
    )
    .unwrap();
    let device = sac::DeviceChoice::Flex.device().unwrap();
    let _ = sac::Policy::load(&policy, &device);
    let _ = hrl::controller::LowLevelController::load(&policy, &device);
}

/// A finished smoke run whose checkpoint the checkpoint sweep damages.
fn smoke_run(dir: &Path) -> RunDir {
    let run = RunDir::new(dir.join("run"));
    if !run.checkpoint_path().join("manifest.json").exists() {
        let config =
            TrainConfig::from_file(&repo().join("configs/smoke.toml")).expect("smoke config");
        let stop = AtomicBool::new(false);
        hrl::train::train(&config, &run, false, "test", &stop, &mut |_, _| {}, None).unwrap();
    }
    run
}

fn checkpoint(run: &RunDir, file: &str, edits: &[Edit]) {
    let path = run.checkpoint_path().join(file);
    let original = std::fs::read(&path).unwrap();
    let damaged = apply(&original, edits);
    let damaged = if file.ends_with(".json") {
        damaged
    } else {
        reseal(damaged)
    };
    std::fs::write(&path, damaged).unwrap();
    let device = sac::DeviceChoice::Flex.device().unwrap();
    let _ = sac::Sac::load_checkpoint(&run.checkpoint_path(), &device);
    let _ = sac::read_checkpoint_file(&run.checkpoint_path(), "loop_state.json");
    std::fs::write(&path, original).unwrap();
}

const CHECKPOINT_FILES: [&str; 6] = [
    "manifest.json",
    "loop_state.json",
    "actor.bpk",
    "critics.bpk",
    "actor_optim.bin",
    "replay.bin",
];

proptest! {
    // A fixed seed: the same files on every run, so a test run is reproducible.
    #![proptest_config(ProptestConfig {
        cases: 1,
        rng_seed: RngSeed::Fixed(0),
        ..ProptestConfig::default()
    })]

    #[test]
    fn one_damaged_file_of_each_kind(e in edits(), k in 0usize..CHECKPOINT_FILES.len()) {
        let dir = scratch("quick");
        training_toml(&e);
        model_card(&dir, &e);
        policy_file(&dir, &e);
        checkpoint(&smoke_run(&dir), CHECKPOINT_FILES[k], &e);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

proptest! {
    #[test]
    #[ignore = "long randomised sweep; run with --ignored"]
    fn sweep_training_toml(e in edits()) {
        training_toml(&e);
    }

    #[test]
    #[ignore = "long randomised sweep; run with --ignored"]
    fn sweep_model_cards(e in edits()) {
        let dir = scratch("cards");
        model_card(&dir, &e);
    }

    #[test]
    #[ignore = "long randomised sweep; run with --ignored"]
    fn sweep_policy_files(e in edits()) {
        let dir = scratch("policies");
        policy_file(&dir, &e);
    }

    #[test]
    #[ignore = "long randomised sweep; run with --ignored"]
    fn sweep_checkpoints(e in edits(), k in 0usize..CHECKPOINT_FILES.len()) {
        let dir = scratch("checkpoints");
        checkpoint(&smoke_run(&dir), CHECKPOINT_FILES[k], &e);
    }
}

#[test]
fn every_shipped_training_config_loads_and_validates() {
    let mut checked = 0;
    for dir in ["configs", "configs/buildings", "configs/crowds"] {
        for entry in std::fs::read_dir(repo().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let config = TrainConfig::from_file(&path)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                config
                    .validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                checked += 1;
            }
        }
    }
    assert!(checked >= 17, "{checked}");
}
