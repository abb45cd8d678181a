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

use tch::Tensor;
use tch::nn::Init;
use tch::nn::init::{FanInOut, NonLinearity, NormalOrUniform};

use super::config::BackboneKind;
use super::layers::{BatchNorm2d, Conv2d, ConvOpts, Params};

/// torchvision's init for ResNet convs: kaiming normal, fan_out, ReLU.
const KAIMING_FAN_OUT: Init = Init::Kaiming {
    dist: NormalOrUniform::Normal,
    fan: FanInOut::FanOut,
    non_linearity: NonLinearity::ReLU,
};

#[derive(Debug)]
struct Downsample {
    conv: Conv2d,
    bn: BatchNorm2d,
}

#[derive(Debug)]
enum Block {
    Basic {
        conv1: Conv2d,
        bn1: BatchNorm2d,
        conv2: Conv2d,
        bn2: BatchNorm2d,
        downsample: Option<Downsample>,
    },
    Bottleneck {
        conv1: Conv2d,
        bn1: BatchNorm2d,
        conv2: Conv2d,
        bn2: BatchNorm2d,
        conv3: Conv2d,
        bn3: BatchNorm2d,
        downsample: Option<Downsample>,
    },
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
            let d = p.sub("downsample");
            Downsample {
                conv: conv(
                    &d.sub(0),
                    inplanes,
                    planes * expansion,
                    1,
                    ConvOpts::default().stride(stride),
                ),
                bn: BatchNorm2d::new(&d.sub(1), planes * expansion),
            }
        });
        let k3 = ConvOpts::k3(dilation).stride(stride);
        if bottleneck {
            Block::Bottleneck {
                conv1: conv(&p.sub("conv1"), inplanes, planes, 1, ConvOpts::default()),
                bn1: BatchNorm2d::new(&p.sub("bn1"), planes),
                conv2: conv(&p.sub("conv2"), planes, planes, 3, k3),
                bn2: BatchNorm2d::new(&p.sub("bn2"), planes),
                conv3: conv(&p.sub("conv3"), planes, planes * 4, 1, ConvOpts::default()),
                bn3: BatchNorm2d::new(&p.sub("bn3"), planes * 4),
                downsample,
            }
        } else {
            Block::Basic {
                conv1: conv(&p.sub("conv1"), inplanes, planes, 3, k3),
                bn1: BatchNorm2d::new(&p.sub("bn1"), planes),
                conv2: conv(&p.sub("conv2"), planes, planes, 3, ConvOpts::k3(dilation)),
                bn2: BatchNorm2d::new(&p.sub("bn2"), planes),
                downsample,
            }
        }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let bn = |b: &BatchNorm2d, t: &Tensor| b.forward_t(t, false);
        let shortcut = |d: &Option<Downsample>| match d {
            Some(d) => bn(&d.bn, &d.conv.forward(x)),
            None => x.shallow_clone(),
        };
        match self {
            Block::Basic {
                conv1,
                bn1,
                conv2,
                bn2,
                downsample,
            } => {
                let y = bn(bn1, &conv1.forward(x)).relu();
                let y = bn(bn2, &conv2.forward(&y));
                (y + shortcut(downsample)).relu()
            }
            Block::Bottleneck {
                conv1,
                bn1,
                conv2,
                bn2,
                conv3,
                bn3,
                downsample,
            } => {
                let y = bn(bn1, &conv1.forward(x)).relu();
                let y = bn(bn2, &conv2.forward(&y)).relu();
                let y = bn(bn3, &conv3.forward(&y));
                (y + shortcut(downsample)).relu()
            }
        }
    }
}

/// Features of layer2, layer3 and layer4 (at 448: 56, 28 and 28 pixels square).
pub struct Features {
    pub layer2: Tensor,
    pub layer3: Tensor,
    pub layer4: Tensor,
}

#[derive(Debug)]
pub struct Backbone {
    kind: BackboneKind,
    conv1: Conv2d,
    bn1: BatchNorm2d,
    layers: Vec<Vec<Block>>,
}

/// Multi-grid (1, 2, 4) on top of layer4's base dilation 2.
const LAYER4_MULTI_GRID: [i64; 3] = [1, 2, 4];

impl Backbone {
    /// `p` should be the var store root, frozen.
    pub fn new(p: &Params, kind: BackboneKind) -> Backbone {
        let bottleneck = kind.bottleneck();
        let expansion = if bottleneck { 4 } else { 1 };
        let conv1 = conv(
            &p.sub("conv1"),
            3,
            64,
            7,
            ConvOpts::default().stride(2).padding(3),
        );
        let bn1 = BatchNorm2d::new(&p.sub("bn1"), 64);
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
            conv1,
            bn1,
            layers,
        }
    }

    pub fn kind(&self) -> BackboneKind {
        self.kind
    }

    /// Always eval mode and no gradient (frozen).
    pub fn forward(&self, image: &Tensor) -> Features {
        tch::no_grad(|| {
            let x = self.bn1.forward_t(&self.conv1.forward(image), false).relu();
            let x = x.max_pool2d([3, 3], [2, 2], [1, 1], [1, 1], false);
            let run = |x: Tensor, blocks: &[Block]| blocks.iter().fold(x, |x, b| b.forward(&x));
            let l1 = run(x, &self.layers[0]);
            let layer2 = run(l1, &self.layers[1]);
            let layer3 = run(layer2.shallow_clone(), &self.layers[2]);
            let layer4 = run(layer3.shallow_clone(), &self.layers[3]);
            Features {
                layer2,
                layer3,
                layer4,
            }
        })
    }
}
