//! A fixed-capacity replay buffer with compact storage.
//!
//! Observations are kept once, in a ring of *frames* in their stored form (see
//! [`crate::layout`]): when a transition starts where the previous one ended (the usual case
//! inside an episode), its observation is the previous next observation and is not stored
//! again, so a transition costs about one frame instead of two. Frames are f32 or f16.
//! The frame ring holds `capacity + capacity / 32 + 1` frames: full capacity as long as
//! episodes average at least 32 steps; with shorter episodes the oldest transitions leave
//! a little earlier.

use half::f16;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SacError};
use crate::layout::ObsLayout;

/// Number type of stored observations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Storage {
    /// 4 bytes a value, exact.
    #[default]
    F32,
    /// 2 bytes a value (about 3 significant digits), as the reference stores its buffer.
    F16,
}

/// Observation frames in the chosen number type.
#[derive(Debug, Clone)]
enum Frames {
    F32(Vec<f32>),
    F16(Vec<f16>),
}

impl Frames {
    fn write(&mut self, slot: usize, dim: usize, values: &[f32]) {
        match self {
            Self::F32(v) => v[slot * dim..(slot + 1) * dim].copy_from_slice(values),
            Self::F16(v) => {
                for (dst, &src) in v[slot * dim..(slot + 1) * dim].iter_mut().zip(values) {
                    *dst = f16::from_f32(src);
                }
            }
        }
    }

    fn read_into(&self, slot: usize, dim: usize, out: &mut Vec<f32>) {
        match self {
            Self::F32(v) => out.extend_from_slice(&v[slot * dim..(slot + 1) * dim]),
            Self::F16(v) => out.extend(v[slot * dim..(slot + 1) * dim].iter().map(|x| x.to_f32())),
        }
    }
}

/// A sampled minibatch, row-major, observations in stored form.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Number of rows.
    pub len: usize,
    /// `len * stored_dim` observations.
    pub obs: Vec<f32>,
    /// `len * act_dim` actions, as pushed.
    pub act: Vec<f32>,
    /// `len` rewards.
    pub reward: Vec<f32>,
    /// `len * stored_dim` next observations.
    pub next_obs: Vec<f32>,
    /// `len` flags, 1.0 where the episode terminated (no bootstrapping), else 0.0.
    pub terminated: Vec<f32>,
}

/// Replay buffer of fixed capacity; see the module documentation for the storage scheme.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    layout: ObsLayout,
    act_dim: usize,
    capacity: usize,
    storage: Storage,
    /// Stored values per frame.
    dim: usize,
    frame_slots: usize,
    frames: Frames,
    /// Frames written so far; frame `f` lives in slot `f % frame_slots`.
    frames_written: u64,
    /// Per transition slot: the global index of its observation frame (next = + 1).
    obs_frame: Vec<u64>,
    act: Vec<f32>,
    reward: Vec<f32>,
    terminated: Vec<bool>,
    /// Next transition slot to write.
    head: usize,
    len: usize,
    /// The raw next observation of the last push, to recognise a continuing episode.
    last_next_raw: Vec<f32>,
    scratch: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer for raw observations of `layout` and actions of `act_dim` values.
    pub fn new(
        capacity: usize,
        layout: &ObsLayout,
        act_dim: usize,
        storage: Storage,
    ) -> Result<Self> {
        layout.validate()?;
        if capacity == 0 || act_dim == 0 {
            return Err(SacError::input(
                "buffer capacity and act_dim must be at least 1",
            ));
        }
        let dim = layout.stored_dim();
        let frame_slots = capacity + capacity.div_ceil(32) + 1;
        let frames = match storage {
            Storage::F32 => Frames::F32(vec![0.0; frame_slots * dim]),
            Storage::F16 => Frames::F16(vec![f16::ZERO; frame_slots * dim]),
        };
        Ok(Self {
            layout: layout.clone(),
            act_dim,
            capacity,
            storage,
            dim,
            frame_slots,
            frames,
            frames_written: 0,
            obs_frame: vec![0; capacity],
            act: vec![0.0; capacity * act_dim],
            reward: vec![0.0; capacity],
            terminated: vec![false; capacity],
            head: 0,
            len: 0,
            last_next_raw: Vec::new(),
            scratch: Vec::with_capacity(dim),
        })
    }

    /// Transitions held now.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no transition is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Capacity in transitions.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The observation layout (raw observations are pushed, stored ones sampled).
    pub fn layout(&self) -> &ObsLayout {
        &self.layout
    }

    /// Values per action.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Number type of stored observations.
    pub fn storage(&self) -> Storage {
        self.storage
    }

    /// Bytes of storage per transition of capacity (frames, actions, rewards, flags, indices).
    pub fn bytes_per_transition(&self) -> f64 {
        let value = match self.storage {
            Storage::F32 => 4,
            Storage::F16 => 2,
        };
        let frames = self.frame_slots * self.dim * value;
        let per_transition = 8 + 4 * self.act_dim + 4 + 1;
        (frames + self.capacity * per_transition) as f64 / self.capacity as f64
    }

    /// Store one transition. `terminated` cuts bootstrapping; a truncated episode (time
    /// limit) is pushed with `terminated = false`.
    pub fn push(
        &mut self,
        obs: &[f32],
        act: &[f32],
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
    ) -> Result<()> {
        let raw = self.layout.raw_dim();
        if obs.len() != raw || next_obs.len() != raw || act.len() != self.act_dim {
            return Err(SacError::input(format!(
                "push: expected obs and next_obs of {raw} values and an action of {}, got {}, {} and {}",
                self.act_dim,
                obs.len(),
                next_obs.len(),
                act.len()
            )));
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !(finite(obs) && finite(next_obs) && finite(act) && reward.is_finite()) {
            return Err(SacError::input("push: non-finite value in the transition"));
        }
        let continues = self.frames_written > 0 && self.last_next_raw == obs;
        if !continues {
            self.write_frame(obs);
        }
        let obs_frame = self.frames_written - 1;
        self.write_frame(next_obs);
        self.last_next_raw.clear();
        self.last_next_raw.extend_from_slice(next_obs);

        let slot = self.head;
        self.obs_frame[slot] = obs_frame;
        self.act[slot * self.act_dim..(slot + 1) * self.act_dim].copy_from_slice(act);
        self.reward[slot] = reward;
        self.terminated[slot] = terminated;
        self.head = (self.head + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.evict_overwritten();
        Ok(())
    }

    fn write_frame(&mut self, raw: &[f32]) {
        self.scratch.clear();
        self.layout.store_into(raw, &mut self.scratch);
        let slot = (self.frames_written % self.frame_slots as u64) as usize;
        self.frames.write(slot, self.dim, &self.scratch);
        self.frames_written += 1;
    }

    /// Drop the oldest transitions whose observation frame has been overwritten.
    fn evict_overwritten(&mut self) {
        let oldest_live = self.frames_written.saturating_sub(self.frame_slots as u64);
        while self.len > 0 {
            let oldest = (self.head + self.capacity - self.len) % self.capacity;
            if self.obs_frame[oldest] >= oldest_live {
                break;
            }
            self.len -= 1;
        }
    }

    /// Sample `batch_size` transitions uniformly (with replacement) into `out`.
    pub fn sample_into(
        &self,
        rng: &mut ChaCha8Rng,
        batch_size: usize,
        out: &mut Batch,
    ) -> Result<()> {
        if self.len == 0 {
            return Err(SacError::input("cannot sample from an empty replay buffer"));
        }
        out.len = batch_size;
        for v in [
            &mut out.obs,
            &mut out.act,
            &mut out.reward,
            &mut out.next_obs,
            &mut out.terminated,
        ] {
            v.clear();
        }
        let first = self.head + self.capacity - self.len;
        let slots = self.frame_slots as u64;
        for _ in 0..batch_size {
            let slot = (first + rng.random_range(0..self.len)) % self.capacity;
            let frame = self.obs_frame[slot];
            self.frames
                .read_into((frame % slots) as usize, self.dim, &mut out.obs);
            self.frames
                .read_into(((frame + 1) % slots) as usize, self.dim, &mut out.next_obs);
            out.act
                .extend_from_slice(&self.act[slot * self.act_dim..(slot + 1) * self.act_dim]);
            out.reward.push(self.reward[slot]);
            out.terminated
                .push(if self.terminated[slot] { 1.0 } else { 0.0 });
        }
        Ok(())
    }
}

/// Serialisation of the buffer for checkpoints.
mod persist {
    use std::path::Path;

    use super::*;
    use crate::framed::{FramedReader, FramedWriter};

    const MAGIC: &[u8] = b"SAC-REPLAY-1\n";

    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Header {
        layout: ObsLayout,
        act_dim: usize,
        capacity: usize,
        storage: Storage,
        frames_written: u64,
        head: usize,
        len: usize,
    }

    fn f32_bytes(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    fn f32_values(b: &[u8]) -> Vec<f32> {
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    impl ReplayBuffer {
        /// The buffer as the bytes of a framed file.
        pub(crate) fn to_bytes(&self) -> Vec<u8> {
            let header = Header {
                layout: self.layout.clone(),
                act_dim: self.act_dim,
                capacity: self.capacity,
                storage: self.storage,
                frames_written: self.frames_written,
                head: self.head,
                len: self.len,
            };
            let mut w = FramedWriter::new(MAGIC);
            w.section(&serde_json::to_vec(&header).unwrap_or_default());
            w.section(&match &self.frames {
                Frames::F32(v) => f32_bytes(v),
                Frames::F16(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            });
            w.section(
                &self
                    .obs_frame
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect::<Vec<u8>>(),
            );
            w.section(&f32_bytes(&self.act));
            w.section(&f32_bytes(&self.reward));
            w.section(
                &self
                    .terminated
                    .iter()
                    .map(|&t| u8::from(t))
                    .collect::<Vec<u8>>(),
            );
            w.section(&f32_bytes(&self.last_next_raw));
            w.finish()
        }

        /// A buffer from the bytes of a framed file read from `path`.
        pub(crate) fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self> {
            let mut r = FramedReader::new(path, bytes, MAGIC, "a SAC replay buffer file")?;
            let header: Header = serde_json::from_slice(r.section("header")?)
                .map_err(|e| SacError::checkpoint(path, format!("bad header: {e}")))?;
            let mismatch = |what: &str| {
                SacError::checkpoint(path, format!("section `{what}` has the wrong size"))
            };
            // Check the declared sizes against the data that is there before allocating.
            let frames = r.section("frames")?;
            header.layout.validate()?;
            let value_bytes = match header.storage {
                Storage::F32 => 4,
                Storage::F16 => 2,
            };
            let expected = header
                .capacity
                .checked_add(header.capacity.div_ceil(32) + 1)
                .and_then(|slots| slots.checked_mul(header.layout.stored_dim()))
                .and_then(|values| values.checked_mul(value_bytes));
            if expected != Some(frames.len()) {
                return Err(mismatch("frames"));
            }
            let actions = header.capacity.checked_mul(header.act_dim);
            if actions.is_none_or(|n| n.saturating_mul(4) > bytes.len()) {
                return Err(mismatch("act"));
            }
            let mut buffer = Self::new(
                header.capacity,
                &header.layout,
                header.act_dim,
                header.storage,
            )?;
            match &mut buffer.frames {
                Frames::F32(v) if frames.len() == 4 * v.len() => *v = f32_values(frames),
                Frames::F16(v) if frames.len() == 2 * v.len() => {
                    *v = frames
                        .chunks_exact(2)
                        .map(|c| f16::from_le_bytes([c[0], c[1]]))
                        .collect();
                }
                _ => return Err(mismatch("frames")),
            }
            let idx = r.section("obs_frame")?;
            if idx.len() != 8 * header.capacity {
                return Err(mismatch("obs_frame"));
            }
            buffer.obs_frame = idx
                .chunks_exact(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap_or_default()))
                .collect();
            let act = f32_values(r.section("act")?);
            let reward = f32_values(r.section("reward")?);
            let terminated = r.section("terminated")?;
            if act.len() != header.capacity * header.act_dim {
                return Err(mismatch("act"));
            }
            if reward.len() != header.capacity || terminated.len() != header.capacity {
                return Err(mismatch("reward/terminated"));
            }
            buffer.act = act;
            buffer.reward = reward;
            buffer.terminated = terminated.iter().map(|&t| t != 0).collect();
            buffer.last_next_raw = f32_values(r.section("last_next_obs")?);
            if header.head >= header.capacity || header.len > header.capacity {
                return Err(SacError::checkpoint(
                    path,
                    "head or len beyond the capacity",
                ));
            }
            buffer.frames_written = header.frames_written;
            buffer.head = header.head;
            buffer.len = header.len;
            Ok(buffer)
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    fn episode_buffer(storage: Storage) -> ReplayBuffer {
        let mut b = ReplayBuffer::new(8, &ObsLayout::flat(2), 1, storage).unwrap();
        // Two episodes: 0 -> 1 -> 2 (terminal) and 10 -> 11.
        b.push(&[0., 0.], &[0.5], 1.0, &[1., 1.], false).unwrap();
        b.push(&[1., 1.], &[0.5], 2.0, &[2., 2.], true).unwrap();
        b.push(&[10., 10.], &[0.5], 3.0, &[11., 11.], false)
            .unwrap();
        b
    }

    #[test]
    fn continuing_episodes_share_frames() {
        let b = episode_buffer(Storage::F32);
        assert_eq!(b.len(), 3);
        assert_eq!(b.frames_written, 5);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut batch = Batch::default();
        b.sample_into(&mut rng, 64, &mut batch).unwrap();
        for i in 0..64 {
            let (o, n) = (batch.obs[2 * i], batch.next_obs[2 * i]);
            let r = batch.reward[i];
            assert_eq!(n, if o == 1.0 { 2.0 } else { o + 1.0 });
            assert_eq!(
                r,
                match o as i32 {
                    0 => 1.0,
                    1 => 2.0,
                    _ => 3.0,
                }
            );
            assert_eq!(batch.terminated[i], if r == 2.0 { 1.0 } else { 0.0 });
        }
    }

    #[test]
    fn wraps_and_evicts_consistently() {
        let mut b = ReplayBuffer::new(5, &ObsLayout::flat(1), 1, Storage::F16).unwrap();
        // Episodes of one step: two frames each, more than the frame ring's slack.
        for i in 0..40 {
            let x = i as f32;
            b.push(&[x], &[0.0], x, &[x + 0.5], false).unwrap();
        }
        assert!(b.len() >= 3 && b.len() <= 5);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut batch = Batch::default();
        b.sample_into(&mut rng, 100, &mut batch).unwrap();
        for i in 0..100 {
            assert_eq!(batch.obs[i], batch.reward[i]);
            assert_eq!(batch.next_obs[i], batch.reward[i] + 0.5);
            assert!(batch.reward[i] >= 35.0);
        }
    }

    #[test]
    fn rejects_bad_shapes_and_nan() {
        let mut b = ReplayBuffer::new(4, &ObsLayout::flat(2), 1, Storage::F32).unwrap();
        assert!(b.push(&[0.0], &[0.0], 0.0, &[0.0, 0.0], false).is_err());
        assert!(
            b.push(&[0.0, f32::NAN], &[0.0], 0.0, &[0.0, 0.0], false)
                .is_err()
        );
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(b.sample_into(&mut rng, 1, &mut Batch::default()).is_err());
    }

    #[test]
    fn bytes_round_trip_and_compact_size() {
        let b = episode_buffer(Storage::F16);
        let bytes = b.to_bytes();
        let c = ReplayBuffer::from_bytes(std::path::Path::new("buffer.bin"), &bytes).unwrap();
        assert_eq!(c.to_bytes(), bytes);
    }

    #[test]
    fn a_512_beam_transition_stays_compact() {
        use crate::layout::{EncoderConfig, Pool, Segment};
        let segment = |name: &str, len, encoder| Segment {
            name: name.into(),
            len,
            encoder,
        };
        let layout = ObsLayout {
            segments: vec![
                segment(
                    "scan",
                    512,
                    EncoderConfig::Sectors {
                        sectors: 64,
                        pool: Pool::Min,
                        hidden: vec![128],
                    },
                ),
                segment("ec", 72, EncoderConfig::Mlp { hidden: vec![64] }),
                segment("state", 9, EncoderConfig::Identity),
            ],
        };
        let bytes = |layout: &ObsLayout, storage| {
            ReplayBuffer::new(100_000, layout, 2, storage)
                .unwrap()
                .bytes_per_transition()
        };
        // Pooled at insertion: 145 stored values.
        let pooled = bytes(&layout, Storage::F16);
        assert!((pooled - 320.1).abs() < 0.5, "{pooled}");
        assert!(bytes(&layout, Storage::F32) < 1200.0);
        // The raw 593 values (a convolutional scan encoder keeps them all).
        let raw = bytes(&ObsLayout::flat(593), Storage::F16);
        assert!((raw - 1244.1).abs() < 0.5, "{raw}");
    }
}
