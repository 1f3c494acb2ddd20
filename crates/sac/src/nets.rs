//! The networks: stacked dense layers, observation encoders, the actor and the twin critics.
//!
//! Every network is an *ensemble* of `members` independent copies whose layers are stored
//! stacked: a weight of shape `[members, in, out]`, so that the two critics run as one
//! batched matrix product instead of two. The actor is an ensemble of one. Activations have
//! shape `[members, batch, features]`; an input shared by all members has `members = 1` and
//! broadcasts in the first product.

use burn::module::{Module, Param};
use burn::tensor::activation::{relu, softplus, tanh};
use burn::tensor::module::conv1d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::layout::{ConvLayer, EncoderConfig, ObsLayout};

/// A stack of `members` affine maps `y = x W_k + b_k`.
#[derive(Module, Debug)]
pub(crate) struct Dense {
    weight: Param<Tensor<3>>,
    bias: Param<Tensor<3>>,
}

impl Dense {
    /// PyTorch's default initialisation of `nn.Linear`: weights and biases uniform in
    /// `[-1/sqrt(in), 1/sqrt(in)]`, drawn from `rng` (so the seed fixes them).
    fn new(
        members: usize,
        d_in: usize,
        d_out: usize,
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let bound = 1.0 / (d_in as f32).sqrt();
        let mut uniform =
            |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-bound..bound)).collect() };
        let weight = uniform(members * d_in * d_out);
        let bias = uniform(members * d_out);
        Self {
            weight: Param::from_data(TensorData::new(weight, [members, d_in, d_out]), device),
            bias: Param::from_data(TensorData::new(bias, [members, 1, d_out]), device),
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        x.matmul(self.weight.val()) + self.bias.val()
    }
}

/// A chain of dense layers; `relu_last` decides whether the last one is followed by a ReLU.
fn chain(layers: &[Dense], mut x: Tensor<3>, relu_last: bool) -> Tensor<3> {
    for (i, layer) in layers.iter().enumerate() {
        x = layer.forward(x);
        if relu_last || i + 1 < layers.len() {
            x = relu(x);
        }
    }
    x
}

/// Dense layers of widths `d_in -> widths[0] -> widths[1] -> ...`.
fn layers(
    members: usize,
    d_in: usize,
    widths: &[usize],
    device: &Device,
    rng: &mut ChaCha8Rng,
) -> Vec<Dense> {
    let mut d = d_in;
    widths
        .iter()
        .map(|&w| {
            let layer = Dense::new(members, d, w, device, rng);
            d = w;
            layer
        })
        .collect()
}

/// `members` independent 1-D convolutions run as one grouped convolution: input
/// `[batch, members * c_in, len]`, output `[batch, members * c_out, len']`.
#[derive(Module, Debug)]
pub(crate) struct GroupedConv {
    weight: Param<Tensor<3>>,
    bias: Param<Tensor<1>>,
    #[module(skip)]
    stride: usize,
    #[module(skip)]
    members: usize,
}

impl GroupedConv {
    /// PyTorch's default initialisation of `nn.Conv1d`: uniform in `[-1/sqrt(fan_in), ..]`.
    fn new(
        members: usize,
        c_in: usize,
        layer: &ConvLayer,
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let bound = 1.0 / ((c_in * layer.kernel) as f32).sqrt();
        let mut uniform =
            |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-bound..bound)).collect() };
        let out = members * layer.channels;
        let weight = uniform(out * c_in * layer.kernel);
        let bias = uniform(out);
        Self {
            weight: Param::from_data(TensorData::new(weight, [out, c_in, layer.kernel]), device),
            bias: Param::from_data(TensorData::new(bias, [out]), device),
            stride: layer.stride,
            members,
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let options = ConvOptions::new([self.stride], [0], [1], self.members);
        relu(conv1d(x, self.weight.val(), Some(self.bias.val()), options))
    }
}

/// The learned part of one segment's encoder: optional convolutions, then dense layers.
#[derive(Module, Debug)]
pub(crate) struct SegmentEncoder {
    convs: Vec<GroupedConv>,
    dense: Vec<Dense>,
}

impl SegmentEncoder {
    fn new(
        members: usize,
        len: usize,
        encoder: &EncoderConfig,
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mut c_in = 1;
        let convs = encoder
            .conv_layers()
            .iter()
            .map(|layer| {
                let conv = GroupedConv::new(members, c_in, layer, device, rng);
                c_in = layer.channels;
                conv
            })
            .collect();
        let dense = layers(
            members,
            encoder.mlp_input_len(len),
            encoder.hidden(),
            device,
            rng,
        );
        Self { convs, dense }
    }

    fn is_identity(&self) -> bool {
        self.convs.is_empty() && self.dense.is_empty()
    }

    /// `x`: `[1, batch, len]` (shared by the members). Returns `[members or 1, batch, out]`.
    fn forward(&self, x: Tensor<3>, members: usize) -> Tensor<3> {
        let x = if self.convs.is_empty() {
            x
        } else {
            let [_, batch, len] = x.dims();
            let mut y = x.reshape([batch, 1, len]).expand([batch, members, len]);
            for conv in &self.convs {
                y = conv.forward(y);
            }
            let [_, channels, len] = y.dims();
            y.reshape([batch, members, channels / members * len])
                .swap_dims(0, 1)
        };
        if self.dense.is_empty() {
            x
        } else {
            chain(&self.dense, x, true)
        }
    }
}

/// Where one segment lies in a stored observation.
#[derive(Debug, Clone)]
struct SegmentSpan {
    start: usize,
    len: usize,
}

/// Encoders per observation segment, then a ReLU trunk, then a linear head.
#[derive(Module, Debug)]
pub(crate) struct Network {
    /// One encoder per segment (an empty one passes the segment unchanged).
    encoders: Vec<SegmentEncoder>,
    /// Trunk layers, each followed by a ReLU, then the head.
    trunk: Vec<Dense>,
    #[module(skip)]
    spans: Vec<SegmentSpan>,
    #[module(skip)]
    members: usize,
}

impl Network {
    /// A network reading stored observations of `layout` plus `extra` trailing inputs (the
    /// action, for critics), with trunk widths `hidden` and `out` outputs.
    pub(crate) fn new(
        members: usize,
        layout: &ObsLayout,
        extra: usize,
        hidden: &[usize],
        out: usize,
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mut spans = Vec::new();
        let mut start = 0;
        let encoders = layout
            .segments
            .iter()
            .map(|s| {
                let len = s.encoder.stored_len(s.len);
                spans.push(SegmentSpan { start, len });
                start += len;
                SegmentEncoder::new(members, s.len, &s.encoder, device, rng)
            })
            .collect();
        let widths: Vec<usize> = hidden.iter().copied().chain([out]).collect();
        let trunk = layers(members, layout.encoded_dim() + extra, &widths, device, rng);
        Self {
            encoders,
            trunk,
            spans,
            members,
        }
    }

    /// `obs`: `[1, batch, stored_dim]`; `extra`: `[1, batch, extra]` or none.
    /// Returns `[members, batch, out]`.
    pub(crate) fn forward(&self, obs: Tensor<3>, extra: Option<Tensor<3>>) -> Tensor<3> {
        let mut parts: Vec<Tensor<3>> = if self.spans.len() == 1 && self.encoders[0].is_identity() {
            vec![obs]
        } else {
            self.spans
                .iter()
                .zip(&self.encoders)
                .map(|(span, enc)| {
                    enc.forward(obs.clone().narrow(2, span.start, span.len), self.members)
                })
                .collect()
        };
        parts.extend(extra);
        let x = if parts.len() == 1 {
            parts.remove(0)
        } else {
            // Parts shared by all members have a leading 1: give them the members' size.
            let widest = parts.iter().map(|p| p.dims()[0]).max().unwrap_or(1);
            let parts = parts
                .into_iter()
                .map(|p| {
                    let [m, b, f] = p.dims();
                    if m < widest {
                        p.expand([widest, b, f])
                    } else {
                        p
                    }
                })
                .collect();
            Tensor::cat(parts, 2)
        };
        debug_assert!(x.dims()[0] == 1 || x.dims()[0] == self.members);
        chain(&self.trunk, x, false)
    }
}

/// The tanh-squashed Gaussian policy: `a = tanh(mu + sigma * eps)`, `eps ~ N(0, I)`.
#[derive(Module, Debug)]
pub(crate) struct Actor {
    net: Network,
    #[module(skip)]
    act_dim: usize,
    #[module(skip)]
    log_std_range: (f64, f64),
}

impl Actor {
    pub(crate) fn new(
        layout: &ObsLayout,
        act_dim: usize,
        hidden: &[usize],
        log_std_range: (f64, f64),
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        Self {
            net: Network::new(1, layout, 0, hidden, 2 * act_dim, device, rng),
            act_dim,
            log_std_range,
        }
    }

    /// Mean and clamped log standard deviation of the pre-squash Gaussian, each `[batch, A]`.
    pub(crate) fn forward(&self, obs: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
        let out = self.net.forward(obs, None);
        let [_, batch, _] = out.dims();
        let out = out.reshape([batch, 2 * self.act_dim]);
        let mean = out.clone().narrow(1, 0, self.act_dim);
        let log_std = out
            .narrow(1, self.act_dim, self.act_dim)
            .clamp(self.log_std_range.0, self.log_std_range.1);
        (mean, log_std)
    }

    /// A reparameterised sample `a = tanh(mu + sigma * eps)` in `[-1, 1]` and its log-density
    /// `[batch, 1]`, for given standard normal `noise`.
    pub(crate) fn sample(&self, obs: Tensor<3>, noise: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let (mean, log_std) = self.forward(obs);
        squashed_gaussian(mean, log_std, noise)
    }

    /// The deterministic action `tanh(mu)` in `[-1, 1]`.
    pub(crate) fn mode(&self, obs: Tensor<3>) -> Tensor<2> {
        tanh(self.forward(obs).0)
    }
}

/// Sample of a tanh-squashed diagonal Gaussian and its log-density.
///
/// With `u = mu + sigma * eps` and `a = tanh(u)`, the change of variables gives
///
/// `log pi(a) = sum_i [ -eps_i^2 / 2 - log sigma_i - log(2 pi) / 2 - log(1 - tanh(u_i)^2) ]`
///
/// and `log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u))`, which stays finite where
/// `tanh(u)` rounds to +-1.
pub(crate) fn squashed_gaussian(
    mean: Tensor<2>,
    log_std: Tensor<2>,
    noise: Tensor<2>,
) -> (Tensor<2>, Tensor<2>) {
    let u = mean + log_std.clone().exp() * noise.clone();
    let log_det = (softplus(u.clone().mul_scalar(-2.0), 1.0) + u.clone())
        .neg()
        .add_scalar(std::f64::consts::LN_2)
        .mul_scalar(2.0);
    let log_normal = noise
        .powi_scalar(2)
        .mul_scalar(-0.5)
        .sub(log_std)
        .sub_scalar(0.5 * (2.0 * std::f64::consts::PI).ln());
    let log_prob = (log_normal - log_det).sum_dim(1);
    (tanh(u), log_prob)
}

/// The twin critics `Q_1(s, a)`, `Q_2(s, a)`, stacked in one ensemble network.
#[derive(Module, Debug)]
pub(crate) struct Critics {
    net: Network,
}

/// Number of critics (the clipped double-Q trick of TD3 and SAC).
pub(crate) const CRITICS: usize = 2;

impl Critics {
    pub(crate) fn new(
        layout: &ObsLayout,
        act_dim: usize,
        hidden: &[usize],
        device: &Device,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        Self {
            net: Network::new(CRITICS, layout, act_dim, hidden, 1, device, rng),
        }
    }

    /// `Q_k(s, a)` for every critic: `[critics, batch, 1]`. `act` is `[batch, A]`, in `[-1, 1]`.
    pub(crate) fn forward(&self, obs: Tensor<3>, act: Tensor<2>) -> Tensor<3> {
        self.net.forward(obs, Some(act.unsqueeze_dim(0)))
    }

    /// `min_k Q_k(s, a)`: `[batch, 1]`.
    pub(crate) fn min_q(&self, obs: Tensor<3>, act: Tensor<2>) -> Tensor<2> {
        let q = self.forward(obs, act);
        let [_, batch, _] = q.dims();
        q.min_dim(0).reshape([batch, 1])
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    /// log N(u; mu, sigma) - log |d tanh(u)/du|, in f64, with the derivative by finite
    /// differences: an independent reference for the closed form.
    fn reference_log_prob(mean: &[f64], log_std: &[f64], noise: &[f64]) -> f64 {
        mean.iter()
            .zip(log_std)
            .zip(noise)
            .map(|((&m, &ls), &e)| {
                let sigma = ls.exp();
                let u = m + sigma * e;
                let log_normal =
                    -0.5 * ((u - m) / sigma).powi(2) - ls - 0.5 * (2.0 * std::f64::consts::PI).ln();
                let h = 1e-6;
                let slope = ((u + h).tanh() - (u - h).tanh()) / (2.0 * h);
                log_normal - slope.ln()
            })
            .sum()
    }

    #[test]
    fn tanh_gaussian_log_prob_matches_a_numerical_reference() {
        let device = Device::flex();
        let mean = [0.3, -1.2, 2.0, 0.0, -0.5, 4.0];
        let log_std = [-0.5, 0.2, -1.0, 0.0, 0.7, 0.1];
        let noise = [1.1, -0.4, 0.9, 0.0, -2.0, 1.5];
        let t = |v: &[f64]| {
            let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            Tensor::<2>::from_data(TensorData::new(v, [3, 2]), &device)
        };
        let (act, log_prob) = squashed_gaussian(t(&mean), t(&log_std), t(&noise));
        let act = act.into_data().as_slice::<f32>().unwrap().to_vec();
        let log_prob = log_prob.into_data().as_slice::<f32>().unwrap().to_vec();
        for (row, &got) in log_prob.iter().enumerate() {
            let r = 2 * row..2 * row + 2;
            let expected =
                reference_log_prob(&mean[r.clone()], &log_std[r.clone()], &noise[r.clone()]);
            assert!(
                (f64::from(got) - expected).abs() < 2e-3 * expected.abs().max(1.0),
                "row {row}: {got} vs {expected}"
            );
            for i in r {
                let u = mean[i] + log_std[i].exp() * noise[i];
                assert!((f64::from(act[i]) - u.tanh()).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn stacked_critics_are_independent_networks() {
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let layout = ObsLayout::flat(3);
        let critics = Critics::new(&layout, 1, &[8], &device, &mut rng);
        let obs = Tensor::<3>::from_data(
            TensorData::new(vec![0.1f32, 0.2, 0.3, -1., 0., 1.], [1, 2, 3]),
            &device,
        );
        let act = Tensor::<2>::from_data(TensorData::new(vec![0.5f32, -0.5], [2, 1]), &device);
        let q = critics.forward(obs.clone(), act.clone());
        assert_eq!(q.dims(), [2, 2, 1]);
        let q = q.into_data().as_slice::<f32>().unwrap().to_vec();
        assert_ne!(q[0], q[2], "the two critics must differ");
        let min = critics
            .min_q(obs, act)
            .into_data()
            .as_slice::<f32>()
            .unwrap()
            .to_vec();
        assert_eq!(min, vec![q[0].min(q[2]), q[1].min(q[3])]);
    }

    #[test]
    fn segmented_layouts_encode_each_segment() {
        use crate::layout::{Pool, Segment};
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let conv = EncoderConfig::Conv1d {
            layers: vec![ConvLayer {
                channels: 4,
                kernel: 5,
                stride: 2,
            }],
            hidden: vec![8],
        };
        let sectors = EncoderConfig::Sectors {
            sectors: 4,
            pool: Pool::Min,
            hidden: vec![6],
        };
        for scan_encoder in [conv, sectors] {
            let layout = ObsLayout {
                segments: vec![
                    Segment {
                        name: "scan".into(),
                        len: 16,
                        encoder: scan_encoder,
                    },
                    Segment {
                        name: "ec".into(),
                        len: 5,
                        encoder: EncoderConfig::Mlp { hidden: vec![3] },
                    },
                    Segment {
                        name: "state".into(),
                        len: 2,
                        encoder: EncoderConfig::Identity,
                    },
                ],
            };
            layout.validate().unwrap();
            let d = layout.stored_dim();
            let critics = Critics::new(&layout, 2, &[8], &device, &mut rng);
            let actor = Actor::new(&layout, 2, &[8], (-20.0, 2.0), &device, &mut rng);
            let obs: Vec<f32> = (0..3 * d).map(|i| (i as f32 * 0.37).sin()).collect();
            let obs = Tensor::<3>::from_data(TensorData::new(obs, [1, 3, d]), &device);
            let act = Tensor::<2>::from_data(TensorData::new(vec![0.1f32; 6], [3, 2]), &device);
            assert_eq!(critics.forward(obs.clone(), act).dims(), [2, 3, 1]);
            let (mean, log_std) = actor.forward(obs);
            assert_eq!(mean.dims(), [3, 2]);
            assert_eq!(log_std.dims(), [3, 2]);
        }
    }
}
