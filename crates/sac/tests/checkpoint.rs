//! Checkpoints: round trip, resume equals a straight run, damaged files are errors.

use std::path::{Path, PathBuf};

use sac::envs::{Env, Pendulum};
use sac::{DeviceChoice, Mode, ObsLayout, Policy, ReplayBuffer, Sac, SacConfig, Storage, Trainer};

fn config() -> SacConfig {
    SacConfig {
        hidden: vec![32, 32],
        batch_size: 32,
        buffer_size: 2000,
        learning_starts: 100,
        tau: 0.01,
        ..SacConfig::default()
    }
}

fn fresh(seed: u64) -> (Sac, ReplayBuffer) {
    let env = Pendulum::new();
    let layout = ObsLayout::flat(env.obs_dim());
    let (low, high) = env.action_bounds();
    let device = DeviceChoice::Flex.device().unwrap();
    let agent = Sac::new(&config(), &layout, &low, &high, &device, seed).unwrap();
    let buffer = ReplayBuffer::new(2000, &layout, 1, Storage::F16).unwrap();
    (agent, buffer)
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sac-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Deterministic actions on a fixed grid of observations, and a few stochastic ones.
fn fingerprint(agent: &mut Sac) -> Vec<f32> {
    let obs: Vec<f32> = (0..20)
        .flat_map(|i| {
            let th = i as f32 * 0.3;
            [th.cos(), th.sin(), (i as f32 - 10.0) * 0.5]
        })
        .collect();
    let mut out = agent.act_batch(&obs, 20, Mode::Deterministic).unwrap();
    out.extend(agent.act_batch(&obs, 20, Mode::Stochastic).unwrap());
    out
}

const SEED: u64 = 5;
/// Checkpoint after two whole episodes; continue one more.
const N: u64 = 400;
const M: u64 = 200;

#[test]
fn resume_continues_the_run_bit_for_bit() {
    let (mut straight, mut straight_buffer) = fresh(SEED);
    Trainer::new(Pendulum::new(), SEED)
        .run(&mut straight, &mut straight_buffer, N + M, |_| {})
        .unwrap();

    let dir = scratch_dir("resume");
    let (mut first, mut buffer) = fresh(SEED);
    Trainer::new(Pendulum::new(), SEED)
        .run(&mut first, &mut buffer, N, |_| {})
        .unwrap();
    first
        .save_checkpoint(&dir.join("ckpt"), Some(&buffer), &[])
        .unwrap();
    drop((first, buffer));

    let device = DeviceChoice::Flex.device().unwrap();
    let (mut resumed, buffer) = Sac::load_checkpoint(&dir.join("ckpt"), &device).unwrap();
    let mut buffer = buffer.expect("the checkpoint holds the buffer");
    assert_eq!(resumed.counters().env_steps, N);
    Trainer::new(Pendulum::new(), SEED)
        .run(&mut resumed, &mut buffer, M, |_| {})
        .unwrap();

    assert_eq!(resumed.counters(), straight.counters());
    assert_eq!(resumed.alpha(), straight.alpha());
    assert_eq!(fingerprint(&mut resumed), fingerprint(&mut straight));
    let stats_a = resumed.update(&buffer).unwrap();
    let stats_b = straight.update(&straight_buffer).unwrap();
    assert_eq!(stats_a, stats_b);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn round_trip_without_buffer_and_overwrite() {
    let dir = scratch_dir("roundtrip");
    let (mut agent, mut buffer) = fresh(1);
    Trainer::new(Pendulum::new(), 1)
        .run(&mut agent, &mut buffer, 150, |_| {})
        .unwrap();
    let ckpt = dir.join("ckpt");
    agent.save_checkpoint(&ckpt, None, &[]).unwrap();
    // Saving again replaces the old checkpoint atomically.
    agent.save_checkpoint(&ckpt, None, &[]).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "temporary directories were left behind");

    let device = DeviceChoice::Flex.device().unwrap();
    let (mut loaded, no_buffer) = Sac::load_checkpoint(&ckpt, &device).unwrap();
    assert!(no_buffer.is_none());
    assert_eq!(loaded.config(), agent.config());
    assert_eq!(loaded.counters(), agent.counters());
    assert_eq!(fingerprint(&mut loaded), fingerprint(&mut agent));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn extra_files_commit_with_the_checkpoint_and_are_checked() {
    let dir = scratch_dir("extras");
    let (agent, _) = fresh(2);
    let ckpt = dir.join("ckpt");
    agent
        .save_checkpoint(&ckpt, None, &[("state.json", &b"{\"k\":1}"[..])])
        .unwrap();
    assert_eq!(
        sac::read_checkpoint_file(&ckpt, "state.json").unwrap(),
        b"{\"k\":1}"
    );
    let err = sac::read_checkpoint_file(&ckpt, "other.json").unwrap_err();
    assert!(err.to_string().contains("lists no `other.json`"), "{err}");
    std::fs::write(ckpt.join("state.json"), b"{\"k\":2}").unwrap();
    let err = sac::read_checkpoint_file(&ckpt, "state.json").unwrap_err();
    assert!(err.to_string().contains("checksum"), "{err}");
    // The learner's own names are not free.
    assert!(
        agent
            .save_checkpoint(&ckpt, None, &[("actor.bpk", &b"x"[..])])
            .is_err()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn actor_alone_ships_and_acts_deterministically() {
    let dir = scratch_dir("policy");
    let (mut agent, mut buffer) = fresh(2);
    Trainer::new(Pendulum::new(), 2)
        .run(&mut agent, &mut buffer, 150, |_| {})
        .unwrap();
    let path = dir.join("policy.bin");
    agent.save_actor(&path).unwrap();
    let device = DeviceChoice::Flex.device().unwrap();
    let policy = Policy::load(&path, &device).unwrap();
    let obs = [1.0, 0.0, 0.5, 0.0, 1.0, -3.0];
    assert_eq!(
        policy.act_batch(&obs, 2).unwrap(),
        agent.act_batch(&obs, 2, Mode::Deterministic).unwrap()
    );
    assert_eq!(policy.bounds(), agent.bounds());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn flip_byte(path: &Path, at: usize) {
    let mut bytes = std::fs::read(path).unwrap();
    let i = at.min(bytes.len() - 1);
    bytes[i] ^= 0x40;
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn damaged_or_foreign_files_are_errors_that_name_the_file() {
    let dir = scratch_dir("damage");
    let (agent, mut buffer) = fresh(3);
    buffer
        .push(&[1.0, 0.0, 0.0], &[0.5], -1.0, &[1.0, 0.0, 0.1], false)
        .unwrap();
    let ckpt = dir.join("ckpt");
    let device = DeviceChoice::Flex.device().unwrap();
    let error = |ckpt: &Path| Sac::load_checkpoint(ckpt, &device).unwrap_err().to_string();

    agent.save_checkpoint(&ckpt, Some(&buffer), &[]).unwrap();
    flip_byte(&ckpt.join("critics.bpk"), 100);
    let err = error(&ckpt);
    assert!(
        err.contains("critics.bpk") && err.contains("checksum"),
        "{err}"
    );

    agent.save_checkpoint(&ckpt, Some(&buffer), &[]).unwrap();
    let replay = ckpt.join("replay.bin");
    let bytes = std::fs::read(&replay).unwrap();
    std::fs::write(&replay, &bytes[..bytes.len() / 2]).unwrap();
    let err = error(&ckpt);
    assert!(
        err.contains("replay.bin") && err.contains("truncated"),
        "{err}"
    );

    agent.save_checkpoint(&ckpt, None, &[]).unwrap();
    std::fs::write(ckpt.join("manifest.json"), b"{\"format\": 3").unwrap();
    let err = error(&ckpt);
    assert!(err.contains("manifest.json"), "{err}");

    // A file of another kind where a policy is expected.
    agent.save_checkpoint(&ckpt, Some(&buffer), &[]).unwrap();
    let err = Policy::load(&ckpt.join("replay.bin"), &device)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("replay.bin") && err.contains("not a SAC policy file"),
        "{err}"
    );
    let policy = dir.join("policy.bin");
    agent.save_actor(&policy).unwrap();
    flip_byte(&policy, 40);
    let err = Policy::load(&policy, &device).unwrap_err().to_string();
    assert!(
        err.contains("policy.bin") && err.contains("checksum"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
