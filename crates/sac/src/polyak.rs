//! Polyak averaging of target networks that keeps their parameter ids.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::Tensor;

/// Collects a module's float parameters (without autodiff), flattened, in visiting order.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val().detach().without_autodiff();
        let n = t.shape().num_elements();
        self.0.push(t.reshape([n]));
    }
}

/// Blends each parameter with the next collected one: `t <- (1 - tau) t + tau s`.
struct Blend {
    sources: std::vec::IntoIter<Tensor<1>>,
    tau: f64,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let source = self
            .sources
            .next()
            .expect("target and online networks have the same structure");
        let tau = self.tau;
        param.map(|t| {
            let dims = t.dims();
            t.mul_scalar(1.0 - tau) + source.reshape(dims).mul_scalar(tau)
        })
    }
}

/// `target <- (1 - tau) target + tau online`, parameter by parameter. `target` and `online`
/// must be two instances of the same network; the target keeps its parameter ids.
pub fn polyak_update<M: Module>(online: &M, target: M, tau: f64) -> M {
    let mut collect = Collect(Vec::new());
    online.visit(&mut collect);
    let mut blend = Blend {
        sources: collect.0.into_iter(),
        tau,
    };
    target.map(&mut blend)
}

#[cfg(test)]
mod tests {
    use burn::module::ParamId;
    use burn::tensor::{Device, TensorData};

    use super::*;

    #[derive(Module, Debug)]
    struct Pair {
        a: Param<Tensor<2>>,
        b: Param<Tensor<1>>,
    }

    fn pair(a: [f32; 4], b: [f32; 2], device: &Device) -> Pair {
        Pair {
            a: Param::from_data(TensorData::new(a.to_vec(), [2, 2]), device),
            b: Param::from_data(TensorData::new(b.to_vec(), [2]), device),
        }
    }

    fn ids(m: &Pair) -> (ParamId, ParamId) {
        (m.a.id, m.b.id)
    }

    #[test]
    fn blends_each_parameter_and_keeps_ids() {
        let device = Device::flex().autodiff();
        let online = pair([1., 2., 3., 4.], [10., 20.], &device);
        let target = pair([0.; 4], [0., 100.], &device.clone().without_autodiff());
        let before = ids(&target);
        let target = polyak_update(&online, target, 0.25);
        assert_eq!(ids(&target), before);
        let a = target
            .a
            .val()
            .into_data()
            .as_slice::<f32>()
            .unwrap()
            .to_vec();
        let b = target
            .b
            .val()
            .into_data()
            .as_slice::<f32>()
            .unwrap()
            .to_vec();
        assert_eq!(a, vec![0.25, 0.5, 0.75, 1.0]);
        assert_eq!(b, vec![2.5, 80.0]);
    }
}
