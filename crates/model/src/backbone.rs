//! The frozen visual backbone: a DeepLab-style ResNet at output stride 16.
//!
//! Stem conv1 7x7/2 + bn1 + ReLU + max-pool 3x3/2; layer1..layer4 with strides 1, 2, 2, 1;
//! layer4 dilated with multi-grid (1, 2, 4) x 2, i.e. dilations 2, 4, 8 for its blocks.
//! Bottleneck blocks (ResNet-50/101) or basic blocks (ResNet-18/34). Variable names are
//! torchvision's (`conv1`, `bn1`, `layer3.17.conv2`, `layer4.0.downsample.0`, ...) at the
//! root of the var store, as in the reference checkpoint.
//!
//! Frozen: the variables are created non-trainable, the forward pass always runs under
//! `no_grad` with BatchNorm in eval mode.

use std::sync::Mutex;

use tch::Tensor;
use tch::nn::Init;
use tch::nn::init::{FanInOut, NonLinearity, NormalOrUniform};

use super::layers::{BatchNorm2d, Conv2d, ConvOpts, Params};
use regseg_text::config::BackboneKind;

/// torchvision's init for ResNet convs: kaiming normal, fan_out, ReLU.
const KAIMING_FAN_OUT: Init = Init::Kaiming {
    dist: NormalOrUniform::Normal,
    fan: FanInOut::FanOut,
    non_linearity: NonLinearity::ReLU,
};

/// A conv followed by its BatchNorm.
#[derive(Debug)]
struct ConvBn {
    conv: Conv2d,
    bn: BatchNorm2d,
}

impl ConvBn {
    fn new(p: &Params, (c, b): (&str, &str), cin: i64, cout: i64, k: i64, o: ConvOpts) -> ConvBn {
        ConvBn {
            conv: conv(&p.sub(c), cin, cout, k, o),
            bn: BatchNorm2d::new(&p.sub(b), cout),
        }
    }

    /// BatchNorm (eval) folded into the conv: w * g / sqrt(v + eps), b - m * g / sqrt(v + eps).
    fn fold(&self) -> (Tensor, Tensor) {
        let bn = &self.bn;
        let scale = &bn.weight / (&bn.running_var + 1e-5).sqrt();
        let w = &self.conv.weight * scale.view([-1, 1, 1, 1]);
        let b = &bn.bias - &bn.running_mean * &scale;
        (w, b)
    }

    /// Folds the BatchNorm into the conv in place: the conv's weight becomes the folded
    /// weight, the BatchNorm the identity with the folded bias (mean 0, gamma
    /// sqrt(var + eps), beta the folded bias). The same function, and folding it again
    /// gives back exactly these tensors (a scale of gamma / sqrt(var + eps) = 1.0).
    fn fold_in_place(&self) {
        let (w, b) = self.fold();
        let bn = &self.bn;
        let std = (&bn.running_var + 1e-5).sqrt();
        self.conv.weight.shallow_clone().copy_(&w);
        bn.weight.shallow_clone().copy_(&std);
        bn.bias.shallow_clone().copy_(&b);
        let _ = bn.running_mean.shallow_clone().zero_();
    }

    /// What the folded weights depend on: each tensor's storage and version counter.
    fn key(&self, out: &mut Vec<(usize, i64)>) {
        let bn = &self.bn;
        for t in [
            &self.conv.weight,
            &bn.weight,
            &bn.bias,
            &bn.running_mean,
            &bn.running_var,
        ] {
            out.push((t.data_ptr() as usize, t.internal_version()));
        }
    }

    fn forward(&self, x: &Tensor, (w, b): &(Tensor, Tensor)) -> Tensor {
        let c = &self.conv;
        x.conv2d(
            w,
            Some(b),
            [c.stride, c.stride],
            [c.padding, c.padding],
            [c.dilation, c.dilation],
            1,
        )
    }

    /// Without folding (the reference order of operations; for tests).
    fn forward_unfolded(&self, x: &Tensor) -> Tensor {
        self.bn.forward_t(&self.conv.forward(x), false)
    }
}

/// A basic block (convs 3x3, 3x3) or a bottleneck (1x1, 3x3, 1x1), then the shortcut.
#[derive(Debug)]
struct Block {
    convs: Vec<ConvBn>,
    downsample: Option<ConvBn>,
}

fn conv(p: &Params, cin: i64, cout: i64, k: i64, o: ConvOpts) -> Conv2d {
    Conv2d::new(p, cin, cout, k, o.weight_init(KAIMING_FAN_OUT))
}

impl Block {
    fn new(
        p: &Params,
        bottleneck: bool,
        inplanes: i64,
        planes: i64,
        stride: i64,
        dilation: i64,
    ) -> Block {
        let expansion = if bottleneck { 4 } else { 1 };
        let downsample = (stride != 1 || inplanes != planes * expansion).then(|| {
            ConvBn::new(
                &p.sub("downsample"),
                ("0", "1"),
                inplanes,
                planes * expansion,
                1,
                ConvOpts::default().stride(stride),
            )
        });
        let k3 = ConvOpts::k3(dilation).stride(stride);
        let one = ConvOpts::default();
        let convs = if bottleneck {
            vec![
                ConvBn::new(p, ("conv1", "bn1"), inplanes, planes, 1, one),
                ConvBn::new(p, ("conv2", "bn2"), planes, planes, 3, k3),
                ConvBn::new(p, ("conv3", "bn3"), planes, planes * 4, 1, one),
            ]
        } else {
            vec![
                ConvBn::new(p, ("conv1", "bn1"), inplanes, planes, 3, k3),
                ConvBn::new(
                    p,
                    ("conv2", "bn2"),
                    planes,
                    planes,
                    3,
                    ConvOpts::k3(dilation),
                ),
            ]
        };
        Block { convs, downsample }
    }

    fn conv_bns(&self) -> impl Iterator<Item = &ConvBn> {
        self.convs.iter().chain(self.downsample.as_ref())
    }

    /// `folded`: this block's folded (weight, bias) pairs, in `conv_bns` order; `None`
    /// runs conv and BatchNorm separately.
    fn forward(&self, x: &Tensor, folded: Option<&[(Tensor, Tensor)]>) -> Tensor {
        let apply = |i: usize, t: &Tensor| match folded {
            Some(f) => self.conv_bns().nth(i).unwrap().forward(t, &f[i]),
            None => self.conv_bns().nth(i).unwrap().forward_unfolded(t),
        };
        let n = self.convs.len();
        let mut y = x.shallow_clone();
        for i in 0..n {
            y = apply(i, &y);
            if i + 1 < n {
                y = y.relu();
            }
        }
        let shortcut = match &self.downsample {
            Some(_) => apply(n, x),
            None => x.shallow_clone(),
        };
        (y + shortcut).relu()
    }
}

/// Features of layer2, layer3 and layer4 (at 448: 56, 28 and 28 pixels square), and for a
/// config with the colour stem the input image average-pooled 4 x 4 (at 448: 112 square),
/// which the stem turns into trainable low-level features (`level_convs.rs`).
pub struct Features {
    pub layer2: Tensor,
    pub layer3: Tensor,
    pub layer4: Tensor,
    pub pixels: Option<Tensor>,
}

impl Features {
    fn tensors(&self) -> impl Iterator<Item = &Tensor> {
        [&self.layer2, &self.layer3, &self.layer4]
            .into_iter()
            .chain(self.pixels.as_ref())
    }

    /// Copies sharing storage (a cache hands these out).
    pub fn shallow(&self) -> Features {
        Features {
            layer2: self.layer2.shallow_clone(),
            layer3: self.layer3.shallow_clone(),
            layer4: self.layer4.shallow_clone(),
            pixels: self.pixels.as_ref().map(Tensor::shallow_clone),
        }
    }

    /// The bytes its tensors take (for sizing a cache).
    pub fn bytes(&self) -> usize {
        self.tensors()
            .map(|t| t.numel() * t.kind().elt_size_in_bytes())
            .sum()
    }

    /// Per-image features stacked into one batch on `device`.
    ///
    /// # Panics
    /// On an empty list.
    pub fn cat(per: &[Features], device: tch::Device) -> Features {
        let level = |pick: fn(&Features) -> &Tensor| {
            let v: Vec<&Tensor> = per.iter().map(pick).collect();
            Tensor::cat(&v, 0).to_device(device)
        };
        let pixels = per[0].pixels.is_some().then(|| {
            let v: Vec<&Tensor> = per.iter().filter_map(|f| f.pixels.as_ref()).collect();
            Tensor::cat(&v, 0).to_device(device)
        });
        Features {
            layer2: level(|f| &f.layer2),
            layer3: level(|f| &f.layer3),
            layer4: level(|f| &f.layer4),
            pixels,
        }
    }
}

/// The folded (weight, bias) pairs and what they were computed from.
struct Folded {
    key: Vec<(usize, i64)>,
    pairs: Vec<(Tensor, Tensor)>,
}

pub struct Backbone {
    kind: BackboneKind,
    stem: ConvBn,
    layers: Vec<Vec<Block>>,
    /// BatchNorm folded into the convs (the backbone only ever runs in eval mode), made on
    /// the first forward pass and remade whenever a weight or statistic has changed since
    /// (loaded, moved): ~100 fewer passes over large feature maps.
    folded: Mutex<Option<Folded>>,
}

impl std::fmt::Debug for Backbone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Backbone")
            .field("kind", &self.kind)
            .finish()
    }
}

/// Multi-grid (1, 2, 4) on top of layer4's base dilation 2.
const LAYER4_MULTI_GRID: [i64; 3] = [1, 2, 4];

impl Backbone {
    /// `p` should be the var store root, frozen.
    pub fn new(p: &Params, kind: BackboneKind) -> Backbone {
        let bottleneck = kind.bottleneck();
        let expansion = if bottleneck { 4 } else { 1 };
        let stem = ConvBn::new(
            p,
            ("conv1", "bn1"),
            3,
            64,
            7,
            ConvOpts::default().stride(2).padding(3),
        );
        let strides = [1, 2, 2, 1];
        let planes = [64, 128, 256, 512];
        let mut inplanes = 64;
        let mut layers = Vec::new();
        for (li, &n) in kind.blocks().iter().enumerate() {
            let lp = p.sub(format!("layer{}", li + 1));
            let blocks = (0..n)
                .map(|bi| {
                    let dilation = if li == 3 {
                        2 * LAYER4_MULTI_GRID[bi.min(2)]
                    } else {
                        1
                    };
                    let stride = if bi == 0 { strides[li] } else { 1 };
                    let b = Block::new(
                        &lp.sub(bi),
                        bottleneck,
                        inplanes,
                        planes[li],
                        stride,
                        dilation,
                    );
                    inplanes = planes[li] * expansion;
                    b
                })
                .collect();
            layers.push(blocks);
        }
        Backbone {
            kind,
            stem,
            layers,
            folded: Mutex::new(None),
        }
    }

    pub fn kind(&self) -> BackboneKind {
        self.kind
    }

    fn conv_bns(&self) -> impl Iterator<Item = &ConvBn> {
        std::iter::once(&self.stem).chain(
            self.layers
                .iter()
                .flat_map(|l| l.iter().flat_map(|b| b.conv_bns())),
        )
    }

    /// The folded pairs, remade if anything they depend on changed.
    fn folded(&self) -> Vec<(Tensor, Tensor)> {
        let mut key = Vec::new();
        self.conv_bns().for_each(|c| c.key(&mut key));
        let mut guard = self.folded.lock().unwrap_or_else(|e| e.into_inner());
        if guard.as_ref().is_none_or(|f| f.key != key) {
            let pairs = self.conv_bns().map(ConvBn::fold).collect();
            *guard = Some(Folded { key, pairs });
        }
        let f = guard.as_ref().unwrap();
        f.pairs
            .iter()
            .map(|(w, b)| (w.shallow_clone(), b.shallow_clone()))
            .collect()
    }

    /// Folds every BatchNorm into its conv's weights in place, so the folded forward pass
    /// keeps no second copy of the weights (45 MB for ResNet-18, most of what a loaded
    /// `demo` model adds to the app's memory). The network computes the same function,
    /// bit for bit on the folded path, and a model saved after it still loads as the same
    /// network; only the parameters are no longer the trained ones as stored. For models
    /// that are only run (pre-annotation, prediction), not trained on.
    pub fn fold_batchnorm_in_place(&self) {
        tch::no_grad(|| self.conv_bns().for_each(ConvBn::fold_in_place));
        let mut key = Vec::new();
        self.conv_bns().for_each(|c| c.key(&mut key));
        let pairs = self
            .conv_bns()
            .map(|c| (c.conv.weight.shallow_clone(), c.bn.bias.shallow_clone()))
            .collect();
        *self.folded.lock().unwrap_or_else(|e| e.into_inner()) = Some(Folded { key, pairs });
    }

    /// Always eval mode and no gradient (frozen).
    pub fn forward(&self, image: &Tensor) -> Features {
        tch::no_grad(|| {
            let folded = self.folded();
            self.run(image, Some(&folded))
        })
    }

    /// The same with conv and BatchNorm applied separately (the reference's order of
    /// operations).
    pub fn forward_unfolded(&self, image: &Tensor) -> Features {
        tch::no_grad(|| self.run(image, None))
    }

    fn run(&self, image: &Tensor, folded: Option<&[(Tensor, Tensor)]>) -> Features {
        let mut at = 0;
        let mut take = |n: usize| {
            let s = folded.map(|f| &f[at..at + n]);
            at += n;
            s
        };
        let x = match take(1) {
            Some(f) => self.stem.forward(image, &f[0]),
            None => self.stem.forward_unfolded(image),
        }
        .relu();
        let mut x = x.max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false);
        let mut outs = Vec::new();
        for layer in &self.layers {
            for b in layer {
                let n = b.conv_bns().count();
                x = b.forward(&x, take(n));
            }
            outs.push(x.shallow_clone());
        }
        Features {
            layer2: outs[1].shallow_clone(),
            layer3: outs[2].shallow_clone(),
            layer4: outs[3].shallow_clone(),
            pixels: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layers::InitMode;
    use tch::{Device, Kind};

    #[test]
    fn folded_batchnorm_matches_and_follows_new_weights() {
        tch::manual_seed(4);
        let vs = tch::nn::VarStore::new(Device::Cpu);
        let p = Params::new(vs.root(), false, InitMode::Random);
        let bb = Backbone::new(&p, BackboneKind::Resnet18);
        // Non-trivial statistics.
        tch::no_grad(|| {
            for (name, mut t) in vs.variables() {
                if name.ends_with("running_var") {
                    let _ = t.uniform_(0.5, 2.0);
                } else if name.ends_with("running_mean") || name.ends_with("bn1.bias") {
                    let _ = t.uniform_(-0.2, 0.2);
                }
            }
        });
        let x = Tensor::randn([1, 3, 64, 64], (Kind::Float, Device::Cpu));
        let close = |a: &Features, b: &Features| {
            let d = (&a.layer4 - &b.layer4).abs().max().double_value(&[]);
            let s = a.layer4.abs().max().double_value(&[]);
            assert!(d <= 1e-4 * s, "{d} vs scale {s}");
        };
        let a = bb.forward(&x);
        close(&a, &bb.forward_unfolded(&x));
        assert_eq!(a.layer2.size(), vec![1, 128, 8, 8]);
        assert_eq!(a.layer4.size(), vec![1, 512, 4, 4]);
        // Weights loaded after a forward pass are seen by the next one.
        tch::no_grad(|| {
            let mut v = vs.variables()["layer4.1.bn2.running_var"].shallow_clone();
            let _ = v.fill_(9.0);
        });
        let b = bb.forward(&x);
        close(&b, &bb.forward_unfolded(&x));
        assert!((&a.layer4 - &b.layer4).abs().max().double_value(&[]) > 1e-3);

        // Folded in place: the same features bit for bit, the BatchNorm an identity, and
        // the folded pass runs on the conv weights themselves (no second copy).
        bb.fold_batchnorm_in_place();
        let c = bb.forward(&x);
        assert!(c.layer4.equal(&b.layer4) && c.layer2.equal(&b.layer2));
        close(&c, &bb.forward_unfolded(&x));
        let folded = bb.folded();
        let convs: Vec<_> = bb.conv_bns().collect();
        assert_eq!(folded.len(), convs.len());
        for ((w, b), cb) in folded.iter().zip(&convs) {
            assert_eq!(w.data_ptr(), cb.conv.weight.data_ptr());
            assert_eq!(b.data_ptr(), cb.bn.bias.data_ptr());
        }
        // Folding again changes nothing.
        let before = convs[5].conv.weight.copy();
        bb.fold_batchnorm_in_place();
        assert!(convs[5].conv.weight.equal(&before));
        assert!(bb.forward(&x).layer4.equal(&b.layer4));
    }
}
