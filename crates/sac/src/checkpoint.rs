//! Checkpoints: everything needed to continue a run, in one directory, written atomically.
//!
//! A checkpoint directory holds `manifest.json` (configuration, layout, bounds, counters,
//! temperature, RNG state, and the length and checksum of every other file), the weights
//! `actor.bpk`, `critics.bpk`, `targets.bpk`, the Adam states `actor_optim.bin` and
//! `critic_optim.bin`, optionally `replay.bin`, and any files of the caller's (a training
//! loop's own state) so that one rename commits all of them. It is written into a temporary
//! sibling directory that is then renamed over the old one ([`fileio::replace_dir`]).
//!
//! The replay buffer is left out by default: it is by far the largest part (about a
//! kilobyte per transition for raw 512-beam scans, gigabytes for a full buffer) and a
//! policy or a warm restart does not need it. Continuing a run bit for bit does: pass the
//! buffer to [`Sac::save_checkpoint`] and load it back with [`Sac::load_checkpoint`].

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::agent::{Counters, Sac};
use crate::buffer::ReplayBuffer;
use crate::config::SacConfig;
use crate::error::{Result, SacError};
use crate::framed::fnv1a64;
use crate::layout::ObsLayout;
use crate::policy::{ActionBounds, load_module, module_bytes, save_policy};
use crate::temperature::Temperature;

const FORMAT: &str = "sac-checkpoint-2";
const MANIFEST: &str = "manifest.json";
const REPLAY: &str = "replay.bin";

/// The ChaCha8 stream position.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RngState {
    seed: [u8; 32],
    stream: u64,
    /// `u128` as a decimal string (JSON numbers stop at 64 bits).
    word_pos: String,
}

/// One file of the checkpoint, with its size and checksum.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEntry {
    name: String,
    bytes: u64,
    fnv1a64: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    config: SacConfig,
    layout: ObsLayout,
    bounds: ActionBounds,
    counters: Counters,
    temperature: Temperature,
    rng: RngState,
    files: Vec<FileEntry>,
}

impl Sac {
    /// Write a checkpoint to `dir`, replacing any old one in one step: with the replay buffer
    /// if given, and with the caller's `extras` (name, bytes), which the manifest checksums
    /// like its own files and [`read_checkpoint_file`] reads back. A process killed while
    /// writing leaves the old checkpoint (or a retired copy of it that
    /// [`fileio::recover_dir`] puts back), never a mix of two.
    pub fn save_checkpoint(
        &self,
        dir: &Path,
        buffer: Option<&ReplayBuffer>,
        extras: &[(&str, &[u8])],
    ) -> Result<()> {
        let mut parts: Vec<(&str, Vec<u8>)> = vec![
            ("actor.bpk", module_bytes(dir, &self.actor)?),
            ("critics.bpk", module_bytes(dir, &self.critics)?),
            ("targets.bpk", module_bytes(dir, &self.targets)?),
            ("actor_optim.bin", self.actor_optim.to_bytes()),
            ("critic_optim.bin", self.critic_optim.to_bytes()),
        ];
        if let Some(buffer) = buffer {
            parts.push((REPLAY, buffer.to_bytes()));
        }
        for (name, bytes) in extras {
            if *name == MANIFEST || parts.iter().any(|(n, _)| n == name) {
                return Err(SacError::input(format!(
                    "checkpoint file name `{name}` is taken by the learner"
                )));
            }
            parts.push((name, bytes.to_vec()));
        }
        let files = parts
            .iter()
            .map(|(name, bytes)| FileEntry {
                name: name.to_string(),
                bytes: bytes.len() as u64,
                fnv1a64: fnv1a64(bytes),
            })
            .collect();
        let manifest = Manifest {
            format: FORMAT.into(),
            config: self.config.clone(),
            layout: self.layout.clone(),
            bounds: self.bounds.clone(),
            counters: self.counters,
            temperature: self.temperature.clone(),
            rng: RngState {
                seed: self.rng.get_seed(),
                stream: self.rng.get_stream(),
                word_pos: self.rng.get_word_pos().to_string(),
            },
            files,
        };
        let text = fileio::to_json(&dir.join(MANIFEST), &manifest)?;
        let mut all: Vec<(&str, &[u8])> = parts.iter().map(|(n, b)| (*n, b.as_slice())).collect();
        // The manifest goes last: a folder is complete once it is there.
        all.push((MANIFEST, &text));
        Ok(fileio::replace_dir(dir, &all)?)
    }

    /// Load a checkpoint onto `device`. Returns the agent and the replay buffer if the
    /// checkpoint holds one.
    pub fn load_checkpoint(dir: &Path, device: &Device) -> Result<(Self, Option<ReplayBuffer>)> {
        let manifest = Manifest::load(dir)?;
        let manifest_path = dir.join(MANIFEST);
        let read = |name: &str| manifest.read(dir, name);
        let low = &manifest.bounds.low;
        let mut agent = Sac::new(
            &manifest.config,
            &manifest.layout,
            low,
            &manifest.bounds.high,
            device,
            0,
        )?;
        let (path, bytes) = read("actor.bpk")?;
        agent.actor = load_module(&path, agent.actor, &bytes)?;
        let (path, bytes) = read("critics.bpk")?;
        agent.critics = load_module(&path, agent.critics, &bytes)?;
        let (path, bytes) = read("targets.bpk")?;
        agent.targets = load_module(&path, agent.targets, &bytes)?;
        let load_optim = |name: &str| -> Result<Adam> {
            let (path, bytes) = read(name)?;
            Adam::from_bytes(&path, &bytes)
        };
        agent.actor_optim = load_optim("actor_optim.bin")?;
        agent.critic_optim = load_optim("critic_optim.bin")?;
        agent.temperature = manifest.temperature.clone();
        agent.counters = manifest.counters;
        let word_pos = manifest.rng.word_pos.parse::<u128>().map_err(|e| {
            SacError::checkpoint(
                &manifest_path,
                format!("rng.word_pos `{}`: {e}", manifest.rng.word_pos),
            )
        })?;
        agent.rng = ChaCha8Rng::from_seed(manifest.rng.seed);
        agent.rng.set_stream(manifest.rng.stream);
        agent.rng.set_word_pos(word_pos);

        let buffer = if manifest.files.iter().any(|f| f.name == REPLAY) {
            let (path, bytes) = read(REPLAY)?;
            let buffer = ReplayBuffer::from_bytes(&path, &bytes)?;
            if buffer.layout() != &manifest.layout || buffer.act_dim() != manifest.bounds.dim() {
                return Err(SacError::checkpoint(
                    &path,
                    "the buffer's layout differs from the agent's",
                ));
            }
            Some(buffer)
        } else {
            None
        };
        Ok((agent, buffer))
    }

    /// Check that the agent reads observations of `layout` and acts in `bounds`; the error
    /// says what differs.
    pub fn ensure_compatible(&self, layout: &ObsLayout, bounds: &ActionBounds) -> Result<()> {
        if &self.layout != layout {
            return Err(SacError::input(format!(
                "observation layout differs: the agent has {:?}, expected {:?}",
                self.layout, layout
            )));
        }
        if &self.bounds != bounds {
            return Err(SacError::input(format!(
                "action bounds differ: the agent has {:?}, expected {:?}",
                self.bounds, bounds
            )));
        }
        Ok(())
    }

    /// Write the actor alone (with its layout and bounds) as a policy file, atomically; load it
    /// with [`crate::Policy::load`].
    pub fn save_actor(&self, path: &Path) -> Result<()> {
        save_policy(path, &self.actor, &self.policy_spec())
    }
}

/// Reads the file `name` that the checkpoint in `dir` lists (one of the `extras` given to
/// [`Sac::save_checkpoint`]), checked against the manifest's size and checksum.
pub fn read_checkpoint_file(dir: &Path, name: &str) -> Result<Vec<u8>> {
    Ok(Manifest::load(dir)?.read(dir, name)?.1)
}

impl Manifest {
    /// The manifest of the checkpoint in `dir`, of this format.
    fn load(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST);
        let manifest: Manifest = fileio::read_json(&path)?;
        if manifest.format != FORMAT {
            return Err(SacError::checkpoint(
                &path,
                format!("format `{}`, expected `{FORMAT}`", manifest.format),
            ));
        }
        Ok(manifest)
    }

    /// The listed file `name` of the checkpoint in `dir`, checked against its entry.
    fn read(&self, dir: &Path, name: &str) -> Result<(PathBuf, Vec<u8>)> {
        let entry = self.files.iter().find(|f| f.name == name).ok_or_else(|| {
            SacError::checkpoint(dir.join(MANIFEST), format!("lists no `{name}`"))
        })?;
        let path = dir.join(name);
        let bytes = fileio::read(&path)?;
        if bytes.len() as u64 != entry.bytes {
            return Err(SacError::checkpoint(
                &path,
                format!(
                    "{} bytes, the manifest says {} (truncated?)",
                    bytes.len(),
                    entry.bytes
                ),
            ));
        }
        if fnv1a64(&bytes) != entry.fnv1a64 {
            return Err(SacError::checkpoint(
                &path,
                "checksum mismatch: the file is damaged",
            ));
        }
        Ok((path, bytes))
    }
}
