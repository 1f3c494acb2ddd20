//! Adam with PyTorch's update rule, fused into one pass over each parameter on the host.
//!
//! burn's Adam spends about ten tensor operations (each a full pass and a fresh buffer) per
//! parameter and step; on the CPU backends one loop over host memory is several times
//! cheaper, and the two networks of SAC hold only a few hundred thousand parameters.
//! On a GPU the parameters make one round trip per step.

use std::path::Path;

use burn::module::{Module, ModuleMapper, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};

use crate::error::{Result, SacError};
use crate::framed::{FramedReader, FramedWriter};

/// Adam state for one module (or one host vector): first and second moments per parameter,
/// in visiting order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Adam {
    beta1: f32,
    beta2: f32,
    epsilon: f32,
    /// Steps taken.
    t: u64,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
}

impl Adam {
    /// Betas 0.9 and 0.999, as PyTorch.
    pub(crate) fn new(epsilon: f64) -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            epsilon: epsilon as f32,
            t: 0,
            m: Vec::new(),
            v: Vec::new(),
        }
    }

    /// One step: `module`'s parameters with gradients in `grads` move, the others stay.
    pub(crate) fn step<M: Module>(&mut self, lr: f64, module: M, grads: GradientsParams) -> M {
        let (step_size, inv_sqrt_bias2) = self.advance(lr);
        let mut mapper = StepMapper {
            adam: self,
            grads,
            index: 0,
            step_size,
            inv_sqrt_bias2,
        };
        module.map(&mut mapper)
    }

    /// One step of a single host vector `p` with gradient `g`.
    pub(crate) fn step_host(&mut self, lr: f64, p: &mut [f32], g: &[f32]) {
        let (step_size, inv_sqrt_bias2) = self.advance(lr);
        self.update(0, p, g, step_size, inv_sqrt_bias2);
    }

    /// Counts a step; returns its bias-corrected step size and `1 / sqrt(1 - beta2^t)`.
    fn advance(&mut self, lr: f64) -> (f32, f32) {
        self.t += 1;
        let t = self.t as i32;
        let bias1 = 1.0 - f64::from(self.beta1).powi(t);
        let bias2 = 1.0 - f64::from(self.beta2).powi(t);
        ((lr / bias1) as f32, (1.0 / bias2.sqrt()) as f32)
    }

    fn update(
        &mut self,
        index: usize,
        p: &mut [f32],
        g: &[f32],
        step_size: f32,
        inv_sqrt_bias2: f32,
    ) {
        if self.m.len() <= index {
            self.m.resize_with(index + 1, Vec::new);
            self.v.resize_with(index + 1, Vec::new);
        }
        let (m, v) = (&mut self.m[index], &mut self.v[index]);
        if m.len() != p.len() {
            *m = vec![0.0; p.len()];
            *v = vec![0.0; p.len()];
        }
        let (b1, b2, eps) = (self.beta1, self.beta2, self.epsilon);
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            *m = flush_tiny(b1 * *m + (1.0 - b1) * g);
            *v = flush_tiny(b2 * *v + (1.0 - b2) * flush_tiny(g * g));
            *p -= step_size * *m / (v.sqrt() * inv_sqrt_bias2 + eps);
        }
    }

    const MAGIC: &'static [u8] = b"SAC-ADAM-1\n";

    /// The state as a framed file.
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let mut w = FramedWriter::new(Self::MAGIC);
        let mut head = Vec::new();
        for x in [self.beta1, self.beta2, self.epsilon] {
            head.extend_from_slice(&x.to_le_bytes());
        }
        head.extend_from_slice(&self.t.to_le_bytes());
        head.extend_from_slice(&(self.m.len() as u64).to_le_bytes());
        w.section(&head);
        for moment in self.m.iter().chain(&self.v) {
            w.section(
                &moment
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect::<Vec<u8>>(),
            );
        }
        w.finish()
    }

    /// The state from a framed file read from `path`.
    pub(crate) fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self> {
        let mut r = FramedReader::new(path, bytes, Self::MAGIC, "a SAC optimiser state")?;
        let head = r.section("header")?;
        if head.len() != 28 {
            return Err(SacError::checkpoint(
                path,
                "optimiser header has the wrong size",
            ));
        }
        let f = |i: usize| f32::from_le_bytes([head[i], head[i + 1], head[i + 2], head[i + 3]]);
        let u = |i: usize| u64::from_le_bytes(head[i..i + 8].try_into().unwrap_or_default());
        let count = usize::try_from(u(20)).map_err(|_| SacError::checkpoint(path, "bad count"))?;
        let mut moments = Vec::new();
        for i in 0..2 * count {
            let data = r.section(&format!("moment {i}"))?;
            moments.push(
                data.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect::<Vec<f32>>(),
            );
        }
        let v = moments.split_off(count);
        Ok(Self {
            beta1: f(0),
            beta2: f(4),
            epsilon: f(8),
            t: u(12),
            m: moments,
            v,
        })
    }
}

/// Moments below this magnitude are set to zero.
///
/// Such a moment cannot move a parameter: `m` contributes at most about 1e-22 of the
/// step size (the denominator is at least `eps`), and `sqrt(v)` below 1e-15 vanishes next
/// to any `eps` that is not itself tiny. Left alone, a moment of a parameter whose gradient
/// has become (nearly) zero decays through the subnormal numbers, where x86 arithmetic is
/// about a hundred times slower.
const TINY: f32 = 1e-30;

#[inline(always)]
fn flush_tiny(x: f32) -> f32 {
    if x.abs() < TINY { 0.0 } else { x }
}

struct StepMapper<'a> {
    adam: &'a mut Adam,
    grads: GradientsParams,
    index: usize,
    step_size: f32,
    inv_sqrt_bias2: f32,
}

impl ModuleMapper for StepMapper<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let index = self.index;
        self.index += 1;
        let (id, tensor, mapper) = param.consume();
        let Some(grad) = self.grads.remove::<D>(id) else {
            return Param::from_mapped_value(id, tensor, mapper);
        };
        let require_grad = tensor.is_require_grad();
        let dims = tensor.dims();
        let plain = tensor.inner();
        let device = plain.device();
        let host = |t: Tensor<D>| -> Vec<f32> {
            t.try_into_vec_as::<f32>()
                .expect("parameters and gradients are f32 tensors")
        };
        let mut p = host(plain);
        let g = host(grad);
        self.adam
            .update(index, &mut p, &g, self.step_size, self.inv_sqrt_bias2);
        let mut updated =
            Tensor::from_inner(Tensor::<D>::from_data(TensorData::new(p, dims), &device));
        if require_grad {
            updated = updated.require_grad();
        }
        Param::from_mapped_value(id, updated, mapper)
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::Device;

    use super::*;

    #[derive(Module, Debug)]
    struct One {
        w: Param<Tensor<1>>,
    }

    #[test]
    fn matches_pytorch_steps_and_round_trips() {
        let device = Device::flex().autodiff();
        let mut module = One {
            w: Param::from_data(TensorData::new(vec![1.0f32, -2.0], [2]), &device),
        };
        let mut adam = Adam::new(1e-8);
        // Loss sum(g * w) has the constant gradient g.
        let g = [0.5f32, -3.0];
        let mut expected = [1.0f64, -2.0];
        let (mut m, mut v) = ([0.0f64; 2], [0.0f64; 2]);
        for t in 1..=3 {
            let gt = Tensor::<1>::from_data(TensorData::new(g.to_vec(), [2]), &device);
            let grads = (module.w.val() * gt).sum().backward();
            let grads = GradientsParams::from_grads(grads, &module);
            module = adam.step(0.1, module, grads);
            for i in 0..2 {
                let gi = f64::from(g[i]);
                m[i] = 0.9 * m[i] + 0.1 * gi;
                v[i] = 0.999 * v[i] + 0.001 * gi * gi;
                let denom = (v[i] / (1.0 - 0.999f64.powi(t))).sqrt() + 1e-8;
                expected[i] -= 0.1 / (1.0 - 0.9f64.powi(t)) * m[i] / denom;
            }
        }
        let w = module.w.val().try_into_vec_as::<f32>().unwrap();
        for i in 0..2 {
            assert!(
                (f64::from(w[i]) - expected[i]).abs() < 1e-5,
                "{w:?} vs {expected:?}"
            );
        }
        assert!(module.w.val().is_require_grad());
        let back = Adam::from_bytes(Path::new("adam.bin"), &adam.to_bytes()).unwrap();
        assert_eq!(back, adam);
    }

    #[test]
    fn moments_of_a_vanished_gradient_reach_zero_without_subnormals() {
        let mut adam = Adam::new(1e-8);
        let mut p = vec![1.0f32];
        adam.update(0, &mut p, &[1e-3], 1e-3, 1.0);
        let moved = p[0];
        for _ in 0..60_000 {
            adam.update(0, &mut p, &[0.0], 1e-3, 1.0);
            for x in [adam.m[0][0], adam.v[0][0]] {
                assert!(x == 0.0 || x.is_normal(), "subnormal moment {x}");
            }
        }
        assert_eq!((adam.m[0][0], adam.v[0][0]), (0.0, 0.0));
        assert!(
            p[0] < moved,
            "the decaying first moment keeps moving the parameter"
        );
        // A gradient whose square underflows leaves v at zero, not subnormal.
        adam.update(0, &mut p, &[1e-20], 1e-3, 1.0);
        assert_eq!(adam.v[0][0], 0.0);
        assert!(adam.m[0][0].is_normal());
    }
}
