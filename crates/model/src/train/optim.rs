//! AdamW over tch tensors, with its state in the open so a checkpoint can hold it (tch's
//! built-in optimisers keep their moment buffers inside libtorch, with no way to save
//! them).
//!
//! The update is PyTorch's `torch.optim.AdamW` (single-tensor, `amsgrad=False`,
//! `maximize=False`), per parameter with a gradient:
//!
//! ```text
//! step += 1
//! p  *= 1 - lr * weight_decay               (decoupled weight decay)
//! m   = m.lerp(g, 1 - beta1)                (= beta1 m + (1 - beta1) g)
//! v   = beta2 v + (1 - beta2) g^2
//! p  -= lr / (1 - beta1^step) * m / (sqrt(v) / sqrt(1 - beta2^step) + eps)
//! ```
//!
//! Parameters without a gradient are skipped (weight decay included), as PyTorch does,
//! which is why every parameter keeps its own step count.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// AdamW's hyperparameters (PyTorch's defaults except the weight decay, which the caller
/// sets: the paper used 5e-4, the reference command 5e-3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamWConfig {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
}

impl Default for AdamWConfig {
    fn default() -> Self {
        AdamWConfig {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 1e-2,
        }
    }
}

struct Slot {
    name: String,
    param: Tensor,
    m: Tensor,
    v: Tensor,
    step: u64,
}

/// The optimiser: the parameters it updates (by name, sorted), their moments and steps.
pub struct AdamW {
    pub config: AdamWConfig,
    slots: Vec<Slot>,
}

impl AdamW {
    /// Optimises `params` (name, tensor with `requires_grad`), zero moments, step 0.
    pub fn new(config: AdamWConfig, mut params: Vec<(String, Tensor)>) -> AdamW {
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let slots = params
            .into_iter()
            .map(|(name, param)| Slot {
                m: param.zeros_like(),
                v: param.zeros_like(),
                name,
                param,
                step: 0,
            })
            .collect();
        AdamW { config, slots }
    }

    /// Names of the optimised parameters, sorted.
    pub fn names(&self) -> Vec<&str> {
        self.slots.iter().map(|s| s.name.as_str()).collect()
    }

    /// Element count of the optimised parameters.
    pub fn numel(&self) -> usize {
        self.slots.iter().map(|s| s.param.numel()).sum()
    }

    /// One update at learning rate `lr` from the gradients the last `backward` left.
    pub fn step(&mut self, lr: f64) {
        let c = self.config.clone();
        tch::no_grad(|| {
            for s in &mut self.slots {
                let g = s.param.grad();
                if !g.defined() {
                    continue;
                }
                s.step += 1;
                let _ = s.param.g_mul_scalar_(1.0 - lr * c.weight_decay);
                let _ = s.m.lerp_(&g, 1.0 - c.beta1);
                let _ = s.v.g_mul_scalar_(c.beta2);
                let _ = s.v.g_add_(&(&g * &g * (1.0 - c.beta2)));
                let bc1 = 1.0 - c.beta1.powi(s.step as i32);
                let bc2 = 1.0 - c.beta2.powi(s.step as i32);
                let step_size = lr / bc1;
                let denom = s.v.sqrt() / bc2.sqrt() + c.eps;
                let _ = s.param.g_sub_(&(&s.m / &denom * step_size));
            }
        });
    }

    /// Zeroes the gradients of the optimised parameters.
    pub fn zero_grad(&mut self) {
        for s in &mut self.slots {
            s.param.zero_grad();
        }
    }

    /// The moments as named tensors (`adamw.m.<name>`, `adamw.v.<name>`) and the steps.
    pub fn state(&self) -> (Vec<(String, Tensor)>, BTreeMap<String, u64>) {
        let mut tensors = Vec::with_capacity(2 * self.slots.len());
        let mut steps = BTreeMap::new();
        for s in &self.slots {
            tensors.push((format!("adamw.m.{}", s.name), s.m.shallow_clone()));
            tensors.push((format!("adamw.v.{}", s.name), s.v.shallow_clone()));
            steps.insert(s.name.clone(), s.step);
        }
        (tensors, steps)
    }

    /// Restores moments and steps; `get` returns the stored tensor of a name (any
    /// device). Every optimised parameter must be there with its shape.
    pub fn load_state(
        &mut self,
        get: &mut dyn FnMut(&str) -> anyhow::Result<Tensor>,
        steps: &BTreeMap<String, u64>,
    ) -> anyhow::Result<()> {
        for s in &mut self.slots {
            let step = *steps.get(&s.name).ok_or_else(|| {
                anyhow::anyhow!("the checkpoint has no AdamW step for {}", s.name)
            })?;
            for (what, dst) in [("m", &mut s.m), ("v", &mut s.v)] {
                let name = format!("adamw.{what}.{}", s.name);
                let src = get(&name)?;
                anyhow::ensure!(
                    src.size() == dst.size(),
                    "{name}: shape {:?}, the parameter has {:?}",
                    src.size(),
                    dst.size()
                );
                let src = src.to_kind(Kind::Float).to_device(dst.device());
                tch::no_grad(|| dst.copy_(&src));
            }
            s.step = step;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two steps on f(p) = sum(p^2 / 2) (gradient p), checked against the formula in f64.
    #[test]
    fn matches_pytorch_formula() {
        let p = Tensor::from_slice(&[1.0f32, -2.0, 0.5]).set_requires_grad(true);
        let config = AdamWConfig {
            weight_decay: 0.1,
            ..Default::default()
        };
        let mut opt = AdamW::new(config.clone(), vec![("p".into(), p.shallow_clone())]);
        let mut want: Vec<f64> = vec![1.0, -2.0, 0.5];
        let (mut m, mut v) = (vec![0.0f64; 3], vec![0.0f64; 3]);
        let lr = 0.01;
        for step in 1..=2 {
            opt.zero_grad();
            let loss = (&p * &p * 0.5).sum(Kind::Float);
            loss.backward();
            let g = want.clone();
            opt.step(lr);
            for i in 0..3 {
                want[i] *= 1.0 - lr * config.weight_decay;
                m[i] = 0.9 * m[i] + 0.1 * g[i];
                v[i] = 0.999 * v[i] + 0.001 * g[i] * g[i];
                let bc1 = 1.0 - 0.9f64.powi(step);
                let bc2 = 1.0 - 0.999f64.powi(step);
                want[i] -= lr / bc1 * m[i] / (v[i].sqrt() / bc2.sqrt() + 1e-8);
            }
        }
        let got = Vec::<f32>::try_from(p.detach()).unwrap();
        for (a, b) in got.iter().zip(&want) {
            assert!((*a as f64 - b).abs() < 1e-6, "{a} vs {b}");
        }
        let (tensors, steps) = opt.state();
        assert_eq!(tensors.len(), 2);
        assert_eq!(steps["p"], 2);
        // Restoring into a fresh optimiser gives the same next step.
        let q = p.detach().copy().set_requires_grad(true);
        let mut opt2 = AdamW::new(config, vec![("p".into(), q.shallow_clone())]);
        let stored: BTreeMap<String, Tensor> =
            tensors.into_iter().map(|(n, t)| (n, t.copy())).collect();
        opt2.load_state(&mut |n| Ok(stored[n].shallow_clone()), &steps)
            .unwrap();
        for (o, t) in [(&mut opt, &p), (&mut opt2, &q)] {
            o.zero_grad();
            (t * t * 0.5).sum(Kind::Float).backward();
            o.step(lr);
        }
        assert!(p.detach().equal(&q.detach()));
    }
}
