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

/// The most layers of any MLP (trunk or encoder) a policy file may describe.
pub const MAX_HIDDEN_LAYERS: usize = 8;
/// The widest hidden layer, convolution channel count or kernel a policy file may describe.
pub const MAX_HIDDEN_WIDTH: usize = 4096;
/// The longest observation segment a policy file may describe (values).
pub const MAX_SEGMENT_LEN: usize = 1 << 16;
/// The most parameters a policy file may describe (64 MB of f32; the shipped ones have
/// under 200 000).
pub const MAX_POLICY_PARAMETERS: u128 = 16_000_000;
/// The largest magnitude of an action bound a policy file may state.
pub const MAX_ACTION_BOUND: f32 = 1000.0;
/// The range a policy's log standard deviation clamp must lie in.
pub const LOG_STD_LIMITS: (f64, f64) = (-50.0, 10.0);

impl PolicySpec {
    /// Checks a description read from a file as untrusted input, before anything is
    /// allocated for it: sizes within the limits above, ranges ordered, numbers finite.
    pub(crate) fn validate(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, problem: String| {
            Err(SacError::checkpoint(
                path,
                format!("policy description field `{field}`: {problem}"),
            ))
        };
        let widths = |field: &str, widths: &[usize]| {
            if widths.len() > MAX_HIDDEN_LAYERS {
                return bad(
                    field,
                    format!("{} layers, more than {MAX_HIDDEN_LAYERS}", widths.len()),
                );
            }
            match widths.iter().find(|&&w| w == 0 || w > MAX_HIDDEN_WIDTH) {
                Some(w) => bad(
                    field,
                    format!("width {w} is outside 1..={MAX_HIDDEN_WIDTH}"),
                ),
                None => Ok(()),
            }
        };
        widths("hidden", &self.hidden)?;
        for (i, segment) in self.layout.segments.iter().enumerate() {
            let field = format!("layout.segments[{i}]");
            if segment.len > MAX_SEGMENT_LEN {
                return bad(
                    &field,
                    format!("len {} is more than {MAX_SEGMENT_LEN}", segment.len),
                );
            }
            widths(&format!("{field}.hidden"), segment.encoder.hidden())?;
            let conv = segment.encoder.conv_layers();
            if conv.len() > MAX_HIDDEN_LAYERS {
                return bad(
                    &field,
                    format!("{} convolutions, more than {MAX_HIDDEN_LAYERS}", conv.len()),
                );
            }
            for l in conv {
                if [l.channels, l.kernel, l.stride]
                    .iter()
                    .any(|&x| x > MAX_HIDDEN_WIDTH)
                {
                    return bad(
                        &field,
                        format!("a convolution of {l:?} is larger than {MAX_HIDDEN_WIDTH}"),
                    );
                }
            }
        }
        if let Err(e) = self.layout.validate() {
            return bad("layout", e.to_string());
        }
        let (low, high) = self.log_std_range;
        if !(LOG_STD_LIMITS.0 <= low && low < high && high <= LOG_STD_LIMITS.1) {
            return bad(
                "log_std_range",
                format!(
                    "[{low}, {high}] must be ordered and lie in [{}, {}]",
                    LOG_STD_LIMITS.0, LOG_STD_LIMITS.1
                ),
            );
        }
        if let Err(e) = ActionBounds::new(&self.bounds.low, &self.bounds.high) {
            return bad("bounds", e.to_string());
        }
        if self.bounds.dim() > MAX_HIDDEN_WIDTH {
            return bad("bounds", format!("{} action dimensions", self.bounds.dim()));
        }
        if let Some(x) = self
            .bounds
            .low
            .iter()
            .chain(&self.bounds.high)
            .find(|x| x.abs() > MAX_ACTION_BOUND)
        {
            return bad("bounds", format!("{x} is beyond +-{MAX_ACTION_BOUND}"));
        }
        let parameters = self.parameter_count();
        if parameters > MAX_POLICY_PARAMETERS {
            return bad(
                "hidden",
                format!(
                    "the network would have {parameters} parameters, more than {MAX_POLICY_PARAMETERS}"
                ),
            );
        }
        Ok(())
    }

    /// The number of parameters of the actor this describes (its encoders and its trunk, whose
    /// last layer gives a mean and a log standard deviation per action), counted without
    /// overflow on sizes within the limits.
    fn parameter_count(&self) -> u128 {
        fn mlp(input: u128, widths: &[usize]) -> u128 {
            let mut count = 0;
            let mut width = input;
            for &w in widths {
                count += width * w as u128 + w as u128;
                width = w as u128;
            }
            count
        }
        let mut count = 0;
        for segment in &self.layout.segments {
            let mut channels = 1u128;
            for l in segment.encoder.conv_layers() {
                count += channels * l.channels as u128 * l.kernel as u128 + l.channels as u128;
                channels = l.channels as u128;
            }
            let input = segment.encoder.mlp_input_len(segment.len) as u128;
            count += mlp(input, segment.encoder.hidden());
        }
        let out = 2 * self.bounds.dim();
        let widths: Vec<usize> = self.hidden.iter().copied().chain([out]).collect();
        count + mlp(self.layout.encoded_dim() as u128, &widths)
    }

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
        spec.validate(path)?;
        let weights = r.section("weights")?;
        let actor = load_module(path, spec.empty_actor(&device), weights)?;
        let policy = Self {
            actor,
            spec,
            device,
        };
        for tensor in policy.tensors()? {
            if let Some(i) = tensor.values.iter().position(|x| !x.is_finite()) {
                return Err(SacError::checkpoint(
                    path,
                    format!(
                        "weights: parameter `{}` holds {} at index {i}",
                        tensor.name, tensor.values[i]
                    ),
                ));
            }
        }
        Ok(policy)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{EncoderConfig, Pool, Segment};
    use rand::RngExt;

    fn device() -> Device {
        crate::DeviceChoice::Flex.device().unwrap()
    }

    /// A small policy's description: a pooled scan and a state, two hidden layers.
    fn spec() -> PolicySpec {
        PolicySpec {
            layout: ObsLayout {
                segments: vec![
                    Segment {
                        name: "scan".into(),
                        len: 32,
                        encoder: EncoderConfig::Sectors {
                            sectors: 8,
                            pool: Pool::Min,
                            hidden: vec![],
                        },
                    },
                    Segment {
                        name: "state".into(),
                        len: 3,
                        encoder: EncoderConfig::Identity,
                    },
                ],
            },
            bounds: ActionBounds::new(&[0.0, -1.0], &[0.5, 1.0]).unwrap(),
            hidden: vec![16, 16],
            log_std_range: (-20.0, 2.0),
        }
    }

    /// A policy file with `spec` as its description (checksummed as it should be) and the
    /// weights of `actor`.
    fn file_with(path: &Path, spec_json: &[u8], actor: &Actor) {
        let mut w = FramedWriter::new(POLICY_MAGIC);
        w.section(spec_json);
        let numbered = actor.clone().map(&mut NumberParams(0));
        w.section(&module_bytes(path, &numbered).unwrap());
        std::fs::write(path, w.finish()).unwrap();
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("sac-policy-{name}-{}.policy", std::process::id()))
    }

    #[test]
    fn a_stranger_s_description_is_checked_before_anything_is_allocated() {
        let path = scratch("header");
        let actor = spec().empty_actor(&device());
        let valid = serde_json::to_value(spec()).unwrap();
        file_with(&path, &serde_json::to_vec(&valid).unwrap(), &actor);
        assert!(Policy::load(&path, &device()).is_ok());
        let cases: [(&str, serde_json::Value, &str); 7] = [
            ("hidden", serde_json::json!([100000, 100000]), "hidden"),
            (
                "hidden",
                serde_json::json!([4096, 4096, 4096]),
                "parameters",
            ),
            ("hidden", serde_json::json!(vec![16; 9]), "layers"),
            (
                "log_std_range",
                serde_json::json!([2.0, -20.0]),
                "log_std_range",
            ),
            (
                "log_std_range",
                serde_json::json!([-1000.0, 2.0]),
                "log_std_range",
            ),
            (
                "bounds",
                serde_json::json!({"low": [0.0, -1e30], "high": [0.5, 1.0]}),
                "bounds",
            ),
            (
                "bounds",
                serde_json::json!({"low": [0.0, 1.0], "high": [0.5, -1.0]}),
                "action bounds",
            ),
        ];
        for (field, value, named) in cases {
            let mut bad = valid.clone();
            bad[field] = value.clone();
            file_with(&path, &serde_json::to_vec(&bad).unwrap(), &actor);
            let err = Policy::load(&path, &device()).unwrap_err().to_string();
            assert!(
                err.contains(&path.display().to_string()) && err.contains(named),
                "{field} = {value}: {err}"
            );
        }
        let mut long = valid.clone();
        long["layout"]["segments"][0]["len"] = serde_json::json!(100_000_000usize);
        file_with(&path, &serde_json::to_vec(&long).unwrap(), &actor);
        let err = Policy::load(&path, &device()).unwrap_err().to_string();
        assert!(err.contains("layout.segments[0]"), "{err}");
        std::fs::remove_file(&path).unwrap();
    }

    /// Every float parameter multiplied by `factor`.
    struct Scale(f32);

    impl ModuleMapper for Scale {
        fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
            let (id, tensor, mapper) = param.consume();
            Param::from_mapped_value(id, tensor.mul_scalar(self.0), mapper)
        }
    }

    #[test]
    fn non_finite_weights_are_an_error_naming_the_parameter() {
        let path = scratch("nan");
        let spec = spec();
        let poisoned = spec.empty_actor(&device()).map(&mut Scale(f32::NAN));
        file_with(&path, &serde_json::to_vec(&spec).unwrap(), &poisoned);
        let err = Policy::load(&path, &device()).unwrap_err().to_string();
        assert!(
            err.contains("weights: parameter") && err.contains("NaN"),
            "{err}"
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn mutated_and_rechecksummed_descriptions_never_panic() {
        let path = scratch("fuzz");
        let actor = spec().empty_actor(&device());
        let valid = serde_json::to_vec(&spec()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let replacements: [&[u8]; 10] = [
            b"0",
            b"-1",
            b"1e30",
            b"-1e30",
            b"4294967296",
            b"100000",
            b"NaN",
            b"[]",
            b"null",
            b"18446744073709551615",
        ];
        let mut accepted = 0;
        for _ in 0..300 {
            // Replace one number of the description with a hostile one.
            let digits: Vec<usize> = (0..valid.len())
                .filter(|&i| {
                    valid[i].is_ascii_digit() && (i == 0 || !valid[i - 1].is_ascii_digit())
                })
                .collect();
            let at = digits[rng.random_range(0..digits.len())];
            let end = (at..valid.len())
                .find(|&i| !(valid[i].is_ascii_digit() || valid[i] == b'.' || valid[i] == b'e'))
                .unwrap_or(valid.len());
            let with = replacements[rng.random_range(0..replacements.len())];
            let mutated = [&valid[..at], with, &valid[end..]].concat();
            file_with(&path, &mutated, &actor);
            match Policy::load(&path, &device()) {
                Ok(policy) => {
                    accepted += 1;
                    let raw = policy.layout().raw_dim();
                    let acted = policy.act_batch(&vec![0.1; raw], 1);
                    assert!(acted.is_err() || acted.unwrap().iter().all(|a| a.is_finite()));
                }
                Err(e) => assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
            }
        }
        assert!(accepted < 300, "every mutation was accepted");
        std::fs::remove_file(&path).unwrap();
    }
}
