//! Acting: turning raw observations into scaled actions, and the shippable [`Policy`].

use std::path::Path;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::store::ModuleRecord;
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SacError};
use crate::framed::{FramedReader, FramedWriter};
use crate::layout::ObsLayout;
use crate::nets::{Actor, squashed_gaussian};

/// How actions are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Sample `tanh(mu + sigma * eps)` (exploration while training).
    Stochastic,
    /// The mode `tanh(mu)` (evaluation and deployment).
    Deterministic,
}

/// The action space: one `[low, high]` interval per dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionBounds {
    /// Lower bounds.
    pub low: Vec<f32>,
    /// Upper bounds.
    pub high: Vec<f32>,
}

impl ActionBounds {
    /// Checked bounds: equal lengths, finite, `low < high`.
    pub fn new(low: &[f32], high: &[f32]) -> Result<Self> {
        if low.is_empty() || low.len() != high.len() {
            return Err(SacError::input(format!(
                "action bounds: low has {} values, high {}; need the same non-zero number",
                low.len(),
                high.len()
            )));
        }
        for (i, (&l, &h)) in low.iter().zip(high).enumerate() {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(SacError::input(format!(
                    "action bounds: dimension {i} has low {l}, high {h}; need finite low < high"
                )));
            }
        }
        Ok(Self {
            low: low.to_vec(),
            high: high.to_vec(),
        })
    }

    /// Number of action dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// `[-1, 1]` to `[low, high]`, in place, row-major.
    pub fn scale(&self, squashed: &mut [f32]) {
        let a = self.dim();
        for (i, x) in squashed.iter_mut().enumerate() {
            let (l, h) = (self.low[i % a], self.high[i % a]);
            *x = l + (x.clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l);
        }
    }

    /// `[low, high]` to `[-1, 1]`, in place, row-major.
    pub fn unscale(&self, actions: &mut [f32]) {
        let a = self.dim();
        for (i, x) in actions.iter_mut().enumerate() {
            let (l, h) = (self.low[i % a], self.high[i % a]);
            *x = (2.0 * (*x - l) / (h - l) - 1.0).clamp(-1.0, 1.0);
        }
    }
}

/// Raw observations (`n * raw_dim`) to the stored form, as a `[1, n, stored_dim]` tensor.
pub(crate) fn stored_obs_tensor(
    layout: &ObsLayout,
    obs: &[f32],
    n: usize,
    device: &Device,
) -> Result<Tensor<3>> {
    let raw = layout.raw_dim();
    if n == 0 || obs.len() != n * raw {
        return Err(SacError::input(format!(
            "expected {n} observations of {raw} values ({} in all), got {}",
            n * raw,
            obs.len()
        )));
    }
    if let Some(i) = obs.iter().position(|x| !x.is_finite()) {
        return Err(SacError::input(format!(
            "observation {} holds a non-finite value at index {}",
            i / raw,
            i % raw
        )));
    }
    let mut stored = Vec::with_capacity(n * layout.stored_dim());
    for row in obs.chunks_exact(raw) {
        layout.store_into(row, &mut stored);
    }
    Ok(Tensor::from_data(
        TensorData::new(stored, [1, n, layout.stored_dim()]),
        device,
    ))
}

/// Read a tensor back to the host.
pub(crate) fn to_host<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>> {
    t.try_into_vec_as::<f32>()
        .map_err(|e| SacError::Device(format!("cannot read a tensor back: {e:?}")))
}

/// Actions for `n` raw observations: the mode, or a sample for the given standard normal noise.
pub(crate) fn act(
    actor: &Actor,
    layout: &ObsLayout,
    bounds: &ActionBounds,
    obs: &[f32],
    n: usize,
    noise: Option<Vec<f32>>,
    device: &Device,
) -> Result<Vec<f32>> {
    let obs = stored_obs_tensor(layout, obs, n, device)?;
    let squashed = match noise {
        None => actor.mode(obs),
        Some(noise) => {
            let (mean, log_std) = actor.forward(obs);
            let noise = Tensor::from_data(TensorData::new(noise, [n, bounds.dim()]), device);
            squashed_gaussian(mean, log_std, noise).0
        }
    };
    let mut actions = to_host(squashed)?;
    bounds.scale(&mut actions);
    Ok(actions)
}

/// What a policy file records besides the weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PolicySpec {
    pub(crate) layout: ObsLayout,
    pub(crate) bounds: ActionBounds,
    pub(crate) hidden: Vec<usize>,
    pub(crate) log_std_range: (f64, f64),
}

impl PolicySpec {
    /// An actor of this shape (weights to be loaded; the seed does not matter).
    pub(crate) fn empty_actor(&self, device: &Device) -> Actor {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        Actor::new(
            &self.layout,
            self.bounds.dim(),
            &self.hidden,
            self.log_std_range,
            device,
            &mut rng,
        )
    }
}

const POLICY_MAGIC: &[u8] = b"SAC-POLICY-1\n";

/// A trained actor alone: deterministic actions, no critics, no buffer.
#[derive(Debug)]
pub struct Policy {
    actor: Actor,
    spec: PolicySpec,
    device: Device,
}

impl Policy {
    pub(crate) fn from_parts(actor: Actor, spec: PolicySpec, device: Device) -> Self {
        Self {
            actor,
            spec,
            device,
        }
    }

    /// Load a policy file written by [`crate::Sac::save_actor`] onto `device`.
    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        let device = device.clone().without_autodiff();
        let bytes = fileio::read(path)?;
        let mut r = FramedReader::new(path, &bytes, POLICY_MAGIC, "a SAC policy file")?;
        let spec: PolicySpec = serde_json::from_slice(r.section("spec")?)
            .map_err(|e| SacError::checkpoint(path, format!("bad policy description: {e}")))?;
        spec.layout.validate()?;
        ActionBounds::new(&spec.bounds.low, &spec.bounds.high)?;
        let weights = r.section("weights")?;
        let actor = load_module(path, spec.empty_actor(&device), weights)?;
        Ok(Self {
            actor,
            spec,
            device,
        })
    }

    /// Write the policy file atomically (the format [`Policy::load`] reads).
    pub fn save(&self, path: &Path) -> Result<()> {
        save_policy(path, &self.actor, &self.spec)
    }

    /// Deterministic actions `tanh(mu)`, scaled, for `n` raw observations: `n * act_dim` values.
    pub fn act_batch(&self, obs: &[f32], n: usize) -> Result<Vec<f32>> {
        act(
            &self.actor,
            &self.spec.layout,
            &self.spec.bounds,
            obs,
            n,
            None,
            &self.device,
        )
    }

    /// The observation layout the policy reads.
    pub fn layout(&self) -> &ObsLayout {
        &self.spec.layout
    }

    /// The action bounds.
    pub fn bounds(&self) -> &ActionBounds {
        &self.spec.bounds
    }

    /// The actor's parameters by module path (`net.trunk.0.weight`, ...), for exporting the
    /// weights to other runtimes. Dense weights are `[members = 1, in, out]` and applied as
    /// `x W + b`; convolution weights are `[out, in, kernel]`.
    pub fn tensors(&self) -> Result<Vec<NamedTensor>> {
        let mut collector = TensorCollector::default();
        self.actor.visit(&mut collector);
        collector.tensors.into_iter().collect()
    }
}

/// One parameter tensor of a network: its module path, shape and row-major values.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedTensor {
    /// Dotted module path of the parameter.
    pub name: String,
    /// Shape.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub values: Vec<f32>,
}

/// Collects float parameters with their module paths.
#[derive(Default)]
struct TensorCollector {
    path: Vec<String>,
    tensors: Vec<Result<NamedTensor>>,
}

impl ModuleVisitor for TensorCollector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        let shape = value.dims().to_vec();
        let name = self.path.join(".");
        self.tensors.push(to_host(value).map(|values| NamedTensor {
            name,
            shape,
            values,
        }));
    }
}

/// Write an actor and its description as a policy file. The parameters are numbered in
/// visiting order in the file instead of carrying their random ids, so the same weights
/// always give the same bytes.
pub(crate) fn save_policy(path: &Path, actor: &Actor, spec: &PolicySpec) -> Result<()> {
    let mut w = FramedWriter::new(POLICY_MAGIC);
    w.section(&serde_json::to_vec(spec).map_err(|e| SacError::checkpoint(path, e.to_string()))?);
    let numbered = actor.clone().map(&mut NumberParams(0));
    w.section(&module_bytes(path, &numbered)?);
    Ok(fileio::write_atomic(path, &w.finish())?)
}

/// Gives every parameter the id of its position in visiting order (1, 2, ...).
struct NumberParams(u64);

impl ModuleMapper for NumberParams {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        self.0 += 1;
        let (_, tensor, mapper) = param.consume();
        Param::from_mapped_value(ParamId::from(self.0), tensor, mapper)
    }
}

/// A module's parameters as burnpack bytes.
pub(crate) fn module_bytes<M: Module>(path: &Path, module: &M) -> Result<Vec<u8>> {
    let bytes = module
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| SacError::checkpoint(path, format!("cannot encode weights: {e}")))?;
    Ok(bytes.to_vec())
}

/// Load burnpack bytes read from `path` into `module`; a shape or name mismatch is an error.
pub(crate) fn load_module<M: Module>(path: &Path, module: M, bytes: &[u8]) -> Result<M> {
    let record = ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| SacError::checkpoint(path, format!("damaged weights: {e}")))?;
    module
        .try_load_record(record)
        .map_err(|e| SacError::checkpoint(path, format!("weights do not fit the network: {e}")))
}
