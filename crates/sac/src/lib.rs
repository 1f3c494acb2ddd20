//! Soft Actor-Critic (SAC) for continuous actions, on burn.
//!
//! What it is for: learning a stochastic policy for any task with a flat `f32` observation
//! and a box of continuous actions, on the CPU (burn-flex by default, burn-ndarray
//! selectable) or a GPU (cargo features `cuda`, `wgpu`), with the same code. It holds the
//! tanh-Gaussian actor, twin critics with Polyak-averaged targets, automatic entropy
//! temperature, observation encoders per named segment ([`ObsLayout`]), a compact replay
//! buffer, atomic checkpoints, and a policy file for shipping the actor alone.
//!
//! What it is not for: it knows nothing about robots or navigation (callers describe their
//! observations with an [`ObsLayout`]), and it does not run environments in parallel or
//! own the training loop of a hierarchical agent; [`Trainer`] is a small reference loop.
//!
//! ```no_run
//! use sac::{DeviceChoice, Mode, ObsLayout, ReplayBuffer, Sac, SacConfig, Storage};
//! # fn main() -> sac::Result<()> {
//! let config = SacConfig::default();
//! let layout = ObsLayout::flat(3);
//! let device = DeviceChoice::Flex.device()?;
//! let mut agent = Sac::new(&config, &layout, &[-2.0], &[2.0], &device, 0)?;
//! let mut buffer = ReplayBuffer::new(10_000, &layout, 1, Storage::F32)?;
//! let obs = [1.0, 0.0, 0.0];
//! let act = agent.act_batch(&obs, 1, Mode::Stochastic)?;
//! buffer.push(&obs, &act, -1.0, &[0.9, 0.1, 0.2], false)?;
//! let stats = agent.update(&buffer)?;
//! # let _ = stats; Ok(()) }
//! ```

mod adam;
mod agent;
mod buffer;
mod checkpoint;
mod config;
mod device;
pub mod envs;
mod error;
mod framed;
mod layout;
mod nets;
mod policy;
mod polyak;
mod temperature;
mod train;

pub use agent::{Counters, Sac, UpdateStats};
pub use buffer::{Batch, ReplayBuffer, Storage};
pub use burn::tensor::Device;
pub use checkpoint::read_checkpoint_file;
pub use config::{SacConfig, UpdateOrder};
pub use device::{DeviceChoice, with_cpu_threads};
pub use error::{Result, SacError};
pub use layout::{ConvLayer, EncoderConfig, ObsLayout, Pool, Segment};
pub use policy::{ActionBounds, Mode, NamedTensor, Policy};
pub use polyak::polyak_update;
pub use train::{Trainer, episode_rng, evaluate};
