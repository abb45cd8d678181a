//! The few building blocks, over plain `Tensor` ops, with PyTorch's variable names
//! (`weight`, `bias`, `running_mean`, `running_var`, `num_batches_tracked`).
//!
//! Every variable is created through [`Params`], which decides whether it is trainable
//! (the fusion model and head) or frozen (the backbone: no gradient, not in the
//! optimiser's list) and whether it starts random or zero (zero when the values are about
//! to be overwritten by a file: much faster for the 124M-parameter `rnr` preset).

use tch::nn::{self, Init};
use tch::{Kind, Tensor};

/// How to initialise new variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InitMode {
    /// PyTorch's default initialisations (seed with `tch::manual_seed`).
    Random,
    /// Zeros (ones for norm scales and running variances): weights come from a file.
    Zeros,
}

/// A path in the var store plus the trainable/frozen decision.
#[derive(Clone)]
pub struct Params<'a> {
    pub path: nn::Path<'a>,
    pub trainable: bool,
    pub init: InitMode,
}

impl<'a> Params<'a> {
    pub fn new(path: nn::Path<'a>, trainable: bool, init: InitMode) -> Self {
        Params {
            path,
            trainable,
            init,
        }
    }

    pub fn sub<S: ToString>(&self, s: S) -> Params<'a> {
        Params {
            path: self.path.sub(s),
            trainable: self.trainable,
            init: self.init,
        }
    }

    /// A float parameter; `init` applies in `InitMode::Random`, `zero_value` otherwise.
    pub fn param(&self, name: &str, dims: &[i64], init: Init, zero_value: f64) -> Tensor {
        let init = match self.init {
            InitMode::Random => init,
            InitMode::Zeros => Init::Const(zero_value),
        };
        let t = nn::init(init, dims, self.path.device());
        self.path.add(name, t, self.trainable)
    }

    /// A buffer: never trainable, never random.
    pub fn buffer(&self, name: &str, t: Tensor) -> Tensor {
        self.path.add(name, t.to_device(self.path.device()), false)
    }
}

/// PyTorch's default for conv and linear weights (kaiming_uniform with a = sqrt(5)) and
/// biases: uniform in +-1/sqrt(fan_in).
pub fn fan_in_uniform(fan_in: i64) -> Init {
    let bound = 1.0 / (fan_in as f64).sqrt();
    Init::Uniform {
        lo: -bound,
        up: bound,
    }
}

/// A 2-D convolution (groups 1).
#[derive(Debug)]
pub struct Conv2d {
    pub weight: Tensor,
    pub bias: Option<Tensor>,
    pub stride: i64,
    pub padding: i64,
    pub dilation: i64,
}

#[derive(Clone, Copy, Debug)]
pub struct ConvOpts {
    pub stride: i64,
    pub padding: i64,
    pub dilation: i64,
    pub bias: bool,
    /// `Some(init)` overrides the default weight init (the backbone uses kaiming normal).
    pub weight_init: Option<Init>,
}

impl Default for ConvOpts {
    fn default() -> Self {
        ConvOpts {
            stride: 1,
            padding: 0,
            dilation: 1,
            bias: false,
            weight_init: None,
        }
    }
}

impl ConvOpts {
    /// Same-size 3x3 (or dilated 3x3) convolution.
    pub fn k3(dilation: i64) -> Self {
        ConvOpts {
            padding: dilation,
            dilation,
            ..Default::default()
        }
    }
    pub fn stride(mut self, s: i64) -> Self {
        self.stride = s;
        self
    }
    pub fn padding(mut self, p: i64) -> Self {
        self.padding = p;
        self
    }
    pub fn bias(mut self, b: bool) -> Self {
        self.bias = b;
        self
    }
    pub fn weight_init(mut self, init: Init) -> Self {
        self.weight_init = Some(init);
        self
    }
}

impl Conv2d {
    pub fn new(p: &Params, cin: i64, cout: i64, k: i64, o: ConvOpts) -> Conv2d {
        let fan_in = cin * k * k;
        let w_init = o.weight_init.unwrap_or(fan_in_uniform(fan_in));
        let weight = p.param("weight", &[cout, cin, k, k], w_init, 0.0);
        let bias = o
            .bias
            .then(|| p.param("bias", &[cout], fan_in_uniform(fan_in), 0.0));
        Conv2d {
            weight,
            bias,
            stride: o.stride,
            padding: o.padding,
            dilation: o.dilation,
        }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.conv2d(
            &self.weight,
            self.bias.as_ref(),
            [self.stride, self.stride],
            [self.padding, self.padding],
            [self.dilation, self.dilation],
            1,
        )
    }
}

/// BatchNorm2d with PyTorch's buffers (eps 1e-5, momentum 0.1).
#[derive(Debug)]
pub struct BatchNorm2d {
    pub weight: Tensor,
    pub bias: Tensor,
    pub running_mean: Tensor,
    pub running_var: Tensor,
    pub num_batches_tracked: Tensor,
}

impl BatchNorm2d {
    pub fn new(p: &Params, c: i64) -> BatchNorm2d {
        let device = p.path.device();
        BatchNorm2d {
            weight: p.param("weight", &[c], Init::Const(1.0), 1.0),
            bias: p.param("bias", &[c], Init::Const(0.0), 0.0),
            running_mean: p.buffer("running_mean", Tensor::zeros([c], (Kind::Float, device))),
            running_var: p.buffer("running_var", Tensor::ones([c], (Kind::Float, device))),
            num_batches_tracked: p.buffer(
                "num_batches_tracked",
                Tensor::zeros([], (Kind::Int64, device)),
            ),
        }
    }

    /// `train`: batch statistics, and the running statistics updated (momentum 0.1).
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        if train {
            tch::no_grad(|| {
                let mut n = self.num_batches_tracked.shallow_clone();
                let _ = n.g_add_scalar_(1);
            });
        }
        Tensor::batch_norm(
            x,
            Some(&self.weight),
            Some(&self.bias),
            Some(&self.running_mean),
            Some(&self.running_var),
            train,
            0.1,
            1e-5,
            true,
        )
    }
}

#[derive(Debug)]
pub struct Linear {
    pub weight: Tensor,
    pub bias: Tensor,
}

impl Linear {
    pub fn new(p: &Params, cin: i64, cout: i64) -> Linear {
        Linear {
            weight: p.param("weight", &[cout, cin], fan_in_uniform(cin), 0.0),
            bias: p.param("bias", &[cout], fan_in_uniform(cin), 0.0),
        }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.linear(&self.weight, Some(&self.bias))
    }
}

#[derive(Debug)]
pub struct LayerNorm {
    pub weight: Tensor,
    pub bias: Tensor,
    dim: i64,
}

impl LayerNorm {
    pub fn new(p: &Params, dim: i64) -> LayerNorm {
        LayerNorm {
            weight: p.param("weight", &[dim], Init::Const(1.0), 1.0),
            bias: p.param("bias", &[dim], Init::Const(0.0), 0.0),
            dim,
        }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.layer_norm([self.dim], Some(&self.weight), Some(&self.bias), 1e-5, true)
    }
}

/// Activation after a conv + BN pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Act {
    Relu,
    /// LeakyReLU with slope 0.01.
    Leaky,
}

/// `Sequential(conv, BN, act)` named `<path>.0` (conv) and `<path>.1` (BN), as in the
/// reference (`conv_3x3.layer2`, `conv_fuse`, ASPP branches, upsampling stages).
#[derive(Debug)]
pub struct ConvBnAct {
    pub conv: Conv2d,
    pub bn: BatchNorm2d,
    pub act: Act,
}

impl ConvBnAct {
    pub fn new(p: &Params, cin: i64, cout: i64, k: i64, o: ConvOpts, act: Act) -> ConvBnAct {
        ConvBnAct::with_indices(p, (0, 1), cin, cout, k, o, act)
    }

    /// The same with other Sequential indices (ASPP pooling: conv `.1`, BN `.2`).
    pub fn with_indices(
        p: &Params,
        (ci, bi): (usize, usize),
        cin: i64,
        cout: i64,
        k: i64,
        o: ConvOpts,
        act: Act,
    ) -> ConvBnAct {
        ConvBnAct {
            conv: Conv2d::new(&p.sub(ci), cin, cout, k, o),
            bn: BatchNorm2d::new(&p.sub(bi), cout),
            act,
        }
    }

    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        let y = self.bn.forward_t(&self.conv.forward(x), train);
        match self.act {
            Act::Relu => y.relu(),
            Act::Leaky => y.leaky_relu(),
        }
    }
}

/// Mean of `x` [B,T,C] over the positions where `mask` [B,T] (bool) is true; zeros for a
/// row without any true position.
pub fn masked_mean(x: &Tensor, mask: &Tensor) -> Tensor {
    let m = mask.to_kind(x.kind()).unsqueeze(-1);
    let count = m
        .sum_dim_intlist([1i64].as_slice(), false, x.kind())
        .clamp_min(1.0);
    (x * &m).sum_dim_intlist([1i64].as_slice(), false, x.kind()) / count
}

/// Tiles a [B,C] vector over an h x w grid -> [B,C,h,w].
pub fn tile(v: &Tensor, h: i64, w: i64) -> Tensor {
    let s = v.size();
    v.view([s[0], s[1], 1, 1]).expand([s[0], s[1], h, w], false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_mean_ignores_padding() {
        let x = Tensor::from_slice(&[1f32, 2., 3., 4., 100., 200., 0., 0., 0., 0., 0., 0.])
            .view([2, 3, 2]);
        let mask = Tensor::from_slice(&[true, true, false, false, false, false]).view([2, 3]);
        let m = masked_mean(&x, &mask);
        let v = Vec::<f32>::try_from(m.flatten(0, -1)).unwrap();
        assert_eq!(v, vec![2.0, 3.0, 0.0, 0.0]);
    }

    #[test]
    fn zero_mode_is_deterministic_and_frozen_params_need_no_grad() {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let p = Params::new(vs.root().sub("a"), false, InitMode::Zeros);
        let c = Conv2d::new(&p, 2, 3, 3, ConvOpts::k3(1).bias(true));
        assert!(!c.weight.requires_grad());
        assert_eq!(c.weight.abs().sum(Kind::Float).double_value(&[]), 0.0);
        let q = Params::new(vs.root().sub("b"), true, InitMode::Random);
        let bn = BatchNorm2d::new(&q, 4);
        assert!(bn.weight.requires_grad());
        assert!(!bn.running_mean.requires_grad());
        assert_eq!(vs.trainable_variables().len(), 2);
        assert_eq!(vs.variables().len(), 2 + 5);
        assert!(vs.variables().contains_key("b.num_batches_tracked"));
    }
}
